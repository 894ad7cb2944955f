//! `train.csv`: what the training did between two rows (every `log_every` env steps): the
//! training episodes' returns, the critic and actor losses, the Q values, the gradient norms
//! and the speed. The paper's story of figure 3 ("the critic diverges") is read here.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::json::write_atomic;
use crate::ResultsError;

/// One row of a node's `train.csv`: means over the training iterations since the last row
/// (empty when there were none, e.g. during the random start steps).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainRow {
    /// Env steps of the phase done.
    pub phase_step: u64,
    /// Unix time of the row, seconds.
    pub wall_time: f64,
    /// Training episodes finished since the last row.
    pub episodes: u64,
    /// Mean return of those episodes.
    #[serde(with = "crate::num::option", default)]
    pub episode_return: Option<f64>,
    /// Training iterations since the last row.
    pub iterations: u64,
    /// Mean critic loss.
    #[serde(with = "crate::num::option", default)]
    pub critic_loss: Option<f64>,
    /// Mean actor loss (over the iterations that updated the actor).
    #[serde(with = "crate::num::option", default)]
    pub actor_loss: Option<f64>,
    /// Mean of the batch means of `Q1(s, a)`.
    #[serde(with = "crate::num::option", default)]
    pub q_mean: Option<f64>,
    /// Largest `Q1(s, a)` seen.
    #[serde(with = "crate::num::option", default)]
    pub q_max: Option<f64>,
    /// Mean of `|y|`, the critic's target.
    #[serde(with = "crate::num::option", default)]
    pub target_abs: Option<f64>,
    /// Mean L2 norm of the critics' gradients.
    #[serde(with = "crate::num::option", default)]
    pub critic_grad_norm: Option<f64>,
    /// Mean L2 norm of the actor's gradient.
    #[serde(with = "crate::num::option", default)]
    pub actor_grad_norm: Option<f64>,
    /// Env steps per second since the last row.
    pub steps_per_s: f64,
    /// Mean share of the actor's action components in tanh's flat region (`|a| / max_action >
    /// 0.999`) over the batches of its updates (empty in files from before it was measured).
    #[serde(with = "crate::num::option", default)]
    pub action_saturated: Option<f64>,
    /// Mean `|a| / max_action` of the actor's actions on those batches.
    #[serde(with = "crate::num::option", default)]
    pub action_abs: Option<f64>,
    /// Mean L2 norm of `dQ/da` at the actor's actions on those batches.
    #[serde(with = "crate::num::option", default)]
    pub dq_da_norm: Option<f64>,
}

impl TrainRow {
    /// The numeric columns as (name, value), for plots and TensorBoard.
    pub fn scalars(&self) -> Vec<(&'static str, Option<f64>)> {
        vec![
            ("episode_return", self.episode_return),
            ("critic_loss", self.critic_loss),
            ("actor_loss", self.actor_loss),
            ("q_mean", self.q_mean),
            ("q_max", self.q_max),
            ("target_abs", self.target_abs),
            ("critic_grad_norm", self.critic_grad_norm),
            ("actor_grad_norm", self.actor_grad_norm),
            ("steps_per_s", Some(self.steps_per_s)),
            ("action_saturated", self.action_saturated),
            ("action_abs", self.action_abs),
            ("dq_da_norm", self.dq_da_norm),
        ]
    }
}

/// A row of a run's `train.csv`: a node's row with the run's phase and global step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunTrainRow {
    /// Phase name.
    pub phase: String,
    /// Env steps of the run done (earlier phases included).
    pub global_step: u64,
    /// The node's row.
    #[serde(flatten)]
    pub row: TrainRow,
}

fn write_csv<T: Serialize>(path: &Path, rows: &[T], header: &[&str]) -> Result<(), ResultsError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    if rows.is_empty() {
        w.write_record(header).map_err(|e| ResultsError::io(path, e))?;
    }
    for r in rows {
        w.serialize(r).map_err(|e| ResultsError::io(path, e))?;
    }
    let bytes = w.into_inner().map_err(|e| ResultsError::io(path, e))?;
    write_atomic(path, &bytes)
}

/// The columns of a node's `train.csv`.
pub const HEADER: [&str; 16] = [
    "phase_step",
    "wall_time",
    "episodes",
    "episode_return",
    "iterations",
    "critic_loss",
    "actor_loss",
    "q_mean",
    "q_max",
    "target_abs",
    "critic_grad_norm",
    "actor_grad_norm",
    "steps_per_s",
    "action_saturated",
    "action_abs",
    "dq_da_norm",
];

/// Writes a node's rows to `path`, atomically.
pub fn write(path: &Path, rows: &[TrainRow]) -> Result<(), ResultsError> {
    write_csv(path, rows, &HEADER)
}

/// Writes a run's rows to `path`, atomically.
pub fn write_run(path: &Path, rows: &[RunTrainRow]) -> Result<(), ResultsError> {
    let mut header = vec!["phase", "global_step"];
    header.extend(HEADER);
    // csv cannot serialise a flattened struct: write the columns by hand.
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&header).map_err(|e| ResultsError::io(path, e))?;
    let cell = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    for r in rows {
        let t = &r.row;
        let mut rec = vec![
            r.phase.clone(),
            r.global_step.to_string(),
            t.phase_step.to_string(),
            t.wall_time.to_string(),
            t.episodes.to_string(),
            cell(t.episode_return),
            t.iterations.to_string(),
        ];
        rec.extend(
            [
                t.critic_loss,
                t.actor_loss,
                t.q_mean,
                t.q_max,
                t.target_abs,
                t.critic_grad_norm,
                t.actor_grad_norm,
            ]
            .map(cell),
        );
        rec.push(t.steps_per_s.to_string());
        rec.extend([t.action_saturated, t.action_abs, t.dq_da_norm].map(cell));
        w.write_record(&rec).map_err(|e| ResultsError::io(path, e))?;
    }
    let bytes = w.into_inner().map_err(|e| ResultsError::io(path, e))?;
    write_atomic(path, &bytes)
}

/// Reads a node's `train.csv`; a missing file is no rows (results from before diagnostics).
pub fn read(path: &Path) -> Result<Vec<TrainRow>, ResultsError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let mut r = csv::Reader::from_path(path).map_err(|e| ResultsError::io(path, e))?;
    r.deserialize().collect::<Result<_, _>>().map_err(|e| ResultsError::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_with_empty_and_non_finite_cells() {
        let d = tempfile::tempdir().unwrap();
        let row = TrainRow {
            phase_step: 1000,
            wall_time: 1.5,
            episodes: 0,
            episode_return: None,
            iterations: 3,
            critic_loss: Some(f64::INFINITY),
            actor_loss: None,
            q_mean: Some(f64::NAN),
            q_max: Some(-2.0),
            target_abs: Some(0.25),
            critic_grad_norm: Some(1.0),
            actor_grad_norm: None,
            steps_per_s: 200.0,
            action_saturated: None,
            action_abs: None,
            dq_da_norm: None,
        };
        let p = d.path().join("train.csv");
        write(&p, std::slice::from_ref(&row)).unwrap();
        let back = read(&p).unwrap();
        assert_eq!(back.len(), 1);
        assert!(back[0].q_mean.unwrap().is_nan());
        assert_eq!(back[0].critic_loss, Some(f64::INFINITY));
        assert_eq!((back[0].episode_return, back[0].q_max), (None, Some(-2.0)));
        write(&p, &[]).unwrap();
        assert!(read(&p).unwrap().is_empty());
    }
}
