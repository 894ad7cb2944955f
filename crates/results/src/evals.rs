//! `evals.csv`: one row per evaluation episode, with everything needed to plot it alone.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::json::write_atomic;
use crate::ResultsError;

/// One evaluation: the return and length of each episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Eval {
    /// Env steps of the phase done before this evaluation.
    pub phase_step: u64,
    /// Undiscounted return of each episode.
    pub returns: Vec<f64>,
    /// Length of each episode.
    pub lengths: Vec<u32>,
}

impl Eval {
    /// Mean return over the episodes.
    pub fn mean_return(&self) -> f64 {
        self.returns.iter().sum::<f64>() / self.returns.len().max(1) as f64
    }
}

/// One evaluation episode, as a row of `evals.csv` (and of `transfer-bench export`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    /// Run id.
    pub run: String,
    /// Algorithm (registry name).
    pub algorithm: String,
    /// Seed of the run.
    pub seed: u64,
    /// Experiment name from the spec.
    pub experiment: String,
    /// Condition within the experiment (`transfer`, `baseline`, `pole.mass*=3`, ...).
    pub condition: String,
    /// Phase name (`source`, `target`, `pre`, `post`, `train`, ...).
    pub phase: String,
    /// Env id of the phase.
    pub env: String,
    /// Dynamics changes of the phase, canonical, joined with `;`.
    pub changes: String,
    /// Env steps done in this phase before the evaluation.
    pub phase_step: u64,
    /// Env steps done in the whole run (source phases included).
    pub global_step: u64,
    /// Episode index within the evaluation.
    pub episode: usize,
    /// Undiscounted return.
    #[serde(rename = "return")]
    pub ret: f64,
    /// Episode length.
    pub length: u32,
}

/// What every row of one phase shares.
#[derive(Debug, Clone)]
pub struct RowContext {
    /// Run id.
    pub run: String,
    /// Algorithm name.
    pub algorithm: String,
    /// Seed.
    pub seed: u64,
    /// Experiment name.
    pub experiment: String,
    /// Condition.
    pub condition: String,
    /// Phase name.
    pub phase: String,
    /// Env id.
    pub env: String,
    /// Changes, canonical, `;`-joined.
    pub changes: String,
    /// Global step at the start of the phase.
    pub step_offset: u64,
}

impl RowContext {
    /// The rows of one evaluation.
    pub fn rows(&self, eval: &Eval) -> Vec<EvalRow> {
        (0..eval.returns.len())
            .map(|i| EvalRow {
                run: self.run.clone(),
                algorithm: self.algorithm.clone(),
                seed: self.seed,
                experiment: self.experiment.clone(),
                condition: self.condition.clone(),
                phase: self.phase.clone(),
                env: self.env.clone(),
                changes: self.changes.clone(),
                phase_step: eval.phase_step,
                global_step: self.step_offset + eval.phase_step,
                episode: i,
                ret: eval.returns[i],
                length: eval.lengths[i],
            })
            .collect()
    }
}

/// Writes `rows` as CSV to `path`, atomically.
pub fn write(path: &Path, rows: &[EvalRow]) -> Result<(), ResultsError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    if rows.is_empty() {
        w.write_record(HEADER).map_err(|e| ResultsError::io(path, e))?;
    }
    for r in rows {
        w.serialize(r).map_err(|e| ResultsError::io(path, e))?;
    }
    let bytes = w.into_inner().map_err(|e| ResultsError::io(path, e))?;
    write_atomic(path, &bytes)
}

/// Writes `rows` as `transfer-bench export` does: the columns of `evals.csv`, then `node` (the
/// phase's node id) and `duplicate` (`true` when an earlier row of the file's run order already
/// gave this evaluation: a phase that several runs share, such as the training before a
/// change, is listed under each of them), as [`crate::Store::export_rows`] gives them.
pub fn write_export(path: &Path, rows: &[(EvalRow, String, bool)]) -> Result<(), ResultsError> {
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    let mut header = HEADER.to_vec();
    header.extend(["node", "duplicate"]);
    w.write_record(&header).map_err(|e| ResultsError::io(path, e))?;
    for row in rows {
        w.serialize(row).map_err(|e| ResultsError::io(path, e))?;
    }
    let bytes = w.into_inner().map_err(|e| ResultsError::io(path, e))?;
    write_atomic(path, &bytes)
}

/// The columns of `evals.csv`.
pub const HEADER: [&str; 13] = [
    "run",
    "algorithm",
    "seed",
    "experiment",
    "condition",
    "phase",
    "env",
    "changes",
    "phase_step",
    "global_step",
    "episode",
    "return",
    "length",
];
