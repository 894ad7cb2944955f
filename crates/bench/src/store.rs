//! The results folder: plain files a researcher can open.
//!
//! ```text
//! DIR/spec.toml                 the spec as given
//! DIR/plan.json                 the compiled plan (its hash identifies the experiment)
//! DIR/nodes/<node>/             one per training node (shared phases are trained once)
//!     status.json               pending | running | done | diverged | failed | stopped
//!     evals.json                the node's evaluations
//!     checkpoint/               latest full training state (the final one when done)
//! DIR/runs/<run>/
//!     evals.csv                 one row per evaluation episode of the run
//!     manifest.json             spec hash, seed, algorithm, config, phases, versions, status
//!     checkpoints/<phase>       link to the node's checkpoint
//! ```
//! Every file is written atomically (temp, fsync, rename).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::evals::{self, EvalRow, RowContext};
use crate::fsutil::{read_json, write_json};
use crate::plan::{Plan, RunPlan};
use crate::spec::changes_text;
use crate::train::Eval;
use crate::BenchError;

/// The state of a node or run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Not started.
    Pending,
    /// Started, not finished (a rerun continues it).
    Running,
    /// Finished.
    Done,
    /// Stopped by a non-finite loss, Q value or weight.
    Diverged,
    /// Failed with an error.
    Failed,
    /// Not run because an earlier phase diverged or failed.
    Blocked,
}

/// `status.json` of a node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NodeStatus {
    /// State.
    pub status: Status,
    /// Env steps done.
    pub phase_step: u64,
    /// What went wrong (diverged, failed).
    pub error: Option<String>,
    /// Wall time spent training, seconds, over all attempts.
    pub wall_s: f64,
}

impl Default for NodeStatus {
    fn default() -> Self {
        Self {
            status: Status::Pending,
            phase_step: 0,
            error: None,
            wall_s: 0.0,
        }
    }
}

/// Paths of a results folder.
#[derive(Debug, Clone)]
pub struct Store {
    /// The folder.
    pub dir: PathBuf,
}

impl Store {
    /// A store at `dir`.
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    /// `plan.json`.
    pub fn plan_path(&self) -> PathBuf {
        self.dir.join("plan.json")
    }

    /// Folder of node `id`.
    pub fn node_dir(&self, id: &str) -> PathBuf {
        self.dir.join("nodes").join(id)
    }

    /// Checkpoint folder of node `id`.
    pub fn checkpoint_dir(&self, id: &str) -> PathBuf {
        self.node_dir(id).join("checkpoint")
    }

    /// Folder of run `id`.
    pub fn run_dir(&self, id: &str) -> PathBuf {
        self.dir.join("runs").join(id)
    }

    /// The plan stored in the folder, if any.
    pub fn read_plan(&self) -> Result<Option<Plan>, BenchError> {
        let p = self.plan_path();
        if p.exists() {
            read_json(&p).map(Some)
        } else {
            Ok(None)
        }
    }

    /// The status of node `id` (pending if none was written).
    pub fn node_status(&self, id: &str) -> NodeStatus {
        read_json(&self.node_dir(id).join("status.json")).unwrap_or_default()
    }

    /// Writes the status of node `id`.
    pub fn set_node_status(&self, id: &str, s: &NodeStatus) -> Result<(), BenchError> {
        write_json(&self.node_dir(id).join("status.json"), s)
    }

    /// The evaluations of node `id`.
    pub fn node_evals(&self, id: &str) -> Vec<Eval> {
        read_json(&self.node_dir(id).join("evals.json")).unwrap_or_default()
    }

    /// Writes the evaluations of node `id`.
    pub fn set_node_evals(&self, id: &str, evals: &[Eval]) -> Result<(), BenchError> {
        write_json(&self.node_dir(id).join("evals.json"), &evals)
    }

    /// Every evaluation row of `run`, from its nodes' evaluations.
    pub fn run_rows(&self, run: &RunPlan) -> Vec<EvalRow> {
        let mut rows = Vec::new();
        for p in &run.phases {
            let ctx = RowContext {
                run: run.id.clone(),
                algorithm: run.algo.name().to_string(),
                seed: run.seed,
                experiment: run.experiment.clone(),
                condition: run.condition.clone(),
                phase: p.name.clone(),
                env: p.env.id.clone(),
                changes: changes_text(&p.env.changes),
                step_offset: p.step_offset,
            };
            for e in self.node_evals(&p.node) {
                rows.extend(ctx.rows(&e));
            }
        }
        rows
    }

    /// Rewrites `runs/<run>/evals.csv` from the nodes.
    pub fn write_run_evals(&self, run: &RunPlan) -> Result<(), BenchError> {
        evals::write(
            &self.run_dir(&run.id).join("evals.csv"),
            &self.run_rows(run),
        )
    }

    /// The status of a run: the first phase that is not done decides.
    pub fn run_status(&self, run: &RunPlan) -> (Status, Option<String>) {
        for p in &run.phases {
            let s = self.node_status(&p.node);
            match s.status {
                Status::Done => continue,
                Status::Pending => return (Status::Pending, None),
                other => return (other, s.error),
            }
        }
        (Status::Done, None)
    }

    /// Writes `runs/<run>/manifest.json` and the checkpoint links.
    pub fn write_manifest(&self, plan: &Plan, run: &RunPlan) -> Result<(), BenchError> {
        let dir = self.run_dir(&run.id);
        let (status, error) = self.run_status(run);
        let phases: Vec<_> = run
            .phases
            .iter()
            .map(|p| {
                let s = self.node_status(&p.node);
                json!({
                    "name": p.name, "env": p.env.id, "changes": p.env.changes, "steps": p.steps,
                    "step_offset": p.step_offset, "transfer_in": p.transfer_in, "node": p.node,
                    "status": s.status, "phase_step": s.phase_step, "wall_s": s.wall_s, "error": s.error,
                })
            })
            .collect();
        let manifest = json!({
            "spec": plan.name, "spec_hash": plan.hash, "scale": plan.scale, "run": run.id,
            "experiment": run.experiment, "kind": run.kind, "condition": run.condition,
            "algorithm": run.algo, "seed": run.seed, "config": run.agent, "loop": plan.loop_config,
            "threshold_k": run.threshold_k, "phases": phases, "status": status, "error": error,
            "versions": versions(),
        });
        write_json(&dir.join("manifest.json"), &manifest)?;
        for p in &run.phases {
            link(
                &self.checkpoint_dir(&p.node),
                &dir.join("checkpoints").join(&p.name),
            );
        }
        Ok(())
    }
}

/// Versions of the software that produced the results.
pub fn versions() -> serde_json::Value {
    json!({
        "transfer_bench": env!("CARGO_PKG_VERSION"),
        "mujoco": "3.17.0",
        "mujoco_rs": "7.0.0",
        "gymnasium_models": "1.2.2",
    })
}

fn link(target: &Path, at: &Path) {
    if at.symlink_metadata().is_ok() {
        return;
    }
    if let Some(parent) = at.parent() {
        let _ = std::fs::create_dir_all(parent);
    }
    // A relative link keeps the folder movable: runs/<run>/checkpoints/<phase> -> ../../../nodes/..
    let rel = Path::new("../../..").join(
        target
            .strip_prefix(at.ancestors().nth(4).unwrap_or(Path::new("")))
            .unwrap_or(target),
    );
    let _ = std::os::unix::fs::symlink(rel, at);
}
