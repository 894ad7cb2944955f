//! The results folder: plain files a researcher can open.
//!
//! ```text
//! DIR/spec.toml                 the spec as given
//! DIR/plan.json                 the compiled plan: runs, roles, pairings, settings (its hash identifies the experiment)
//! DIR/nodes/<node>/             one per training node (shared phases are trained once)
//!     status.json               pending | running | done | diverged | failed | blocked
//!     evals.json                the node's evaluations
//!     train.csv                 training diagnostics every `log_every` steps
//!     detection.json            a watched node's scores and alarms (detect_change)
//!     checkpoint/               latest full training state (the final one when done)
//! DIR/runs/<run>/
//!     evals.csv                 one row per evaluation episode of the run
//!     train.csv                 the diagnostics of the run's phases, on the run's step axis
//!     tensorboard/              TensorBoard events of the run (returns, losses, Q values)
//!     manifest.json             spec hash, seed, algorithm, config, role, phases, versions, status
//!     checkpoints/<phase>       link to the node's checkpoint
//! ```
//! Every file is written atomically (temp, fsync, rename).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::detection::NodeDetection;
use crate::evals::{self, Eval, EvalRow, RowContext};
use crate::json::{read_json, read_json_if_exists, write_atomic, write_json};
use crate::plan::{Plan, RunPlan};
use crate::train_log::{self, RunTrainRow, TrainRow};
use crate::ResultsError;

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

impl std::fmt::Display for Status {
    /// As `status.json` writes it: `done`, `diverged`, ...
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Status::Pending => "pending",
            Status::Running => "running",
            Status::Done => "done",
            Status::Diverged => "diverged",
            Status::Failed => "failed",
            Status::Blocked => "blocked",
        })
    }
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
    /// SHA-256 of the node's result files, recorded when it ended ([`crate::complete`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub files: Option<std::collections::BTreeMap<String, String>>,
}

impl Default for NodeStatus {
    fn default() -> Self {
        Self { status: Status::Pending, phase_step: 0, error: None, wall_s: 0.0, files: None }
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

    /// The plan stored in the folder, if any (a folder from before roles were stored is
    /// migrated; an inconsistent plan is an error naming what is wrong).
    pub fn read_plan(&self) -> Result<Option<Plan>, ResultsError> {
        let path = self.plan_path();
        let Some(mut value) = read_json_if_exists::<serde_json::Value>(&path)? else {
            return Ok(None);
        };
        crate::plan::migrate(&mut value);
        let plan: Plan = serde_json::from_value(value)
            .map_err(|e| ResultsError::io(&path, format!("not a transfer-bench plan ({e})")))?;
        let problems = plan.problems();
        if !problems.is_empty() {
            return Err(ResultsError::io(&path, problems.join("; ")));
        }
        Ok(Some(plan))
    }

    /// The plan stored in the folder; an error saying so when there is none.
    pub fn plan(&self) -> Result<Plan, ResultsError> {
        self.read_plan()?.ok_or_else(|| {
            ResultsError::invalid(format!(
                "{}: no plan.json; is this a results folder?",
                self.dir.display()
            ))
        })
    }

    /// The status of node `id` (pending if none was written); a corrupt file is an error.
    pub fn node_status(&self, id: &str) -> Result<NodeStatus, ResultsError> {
        Ok(read_json_if_exists(&self.node_dir(id).join("status.json"))?.unwrap_or_default())
    }

    /// Writes the status of node `id`.
    pub fn set_node_status(&self, id: &str, s: &NodeStatus) -> Result<(), ResultsError> {
        write_json(&self.node_dir(id).join("status.json"), s)
    }

    /// The evaluations of node `id` (none if none were written).
    pub fn node_evals(&self, id: &str) -> Result<Vec<Eval>, ResultsError> {
        Ok(read_json_if_exists(&self.node_dir(id).join("evals.json"))?.unwrap_or_default())
    }

    /// Writes the evaluations of node `id`.
    pub fn set_node_evals(&self, id: &str, evals: &[Eval]) -> Result<(), ResultsError> {
        write_json(&self.node_dir(id).join("evals.json"), &evals)
    }

    /// The detection record of watched node `id` (none before it started).
    pub fn node_detection(&self, id: &str) -> Result<Option<NodeDetection>, ResultsError> {
        read_json_if_exists(&self.node_dir(id).join("detection.json"))
    }

    /// Writes the detection record of node `id`.
    pub fn set_node_detection(&self, id: &str, d: &NodeDetection) -> Result<(), ResultsError> {
        write_json(&self.node_dir(id).join("detection.json"), d)
    }

    /// The training diagnostics of node `id`.
    pub fn node_train_rows(&self, id: &str) -> Result<Vec<TrainRow>, ResultsError> {
        train_log::read(&self.node_dir(id).join("train.csv"))
    }

    /// Writes the training diagnostics of node `id`.
    pub fn set_node_train_rows(&self, id: &str, rows: &[TrainRow]) -> Result<(), ResultsError> {
        train_log::write(&self.node_dir(id).join("train.csv"), rows)
    }

    /// Every evaluation row of `run`, from its nodes' evaluations.
    pub fn run_rows(&self, run: &RunPlan) -> Result<Vec<EvalRow>, ResultsError> {
        self.run_rows_except(run, &[])
    }

    /// [`Store::run_rows`] without the phases of the nodes in `skip` (damaged ones).
    pub fn run_rows_except(
        &self,
        run: &RunPlan,
        skip: &[String],
    ) -> Result<Vec<EvalRow>, ResultsError> {
        let mut rows = Vec::new();
        for p in run.phases.iter().filter(|p| !skip.contains(&p.node)) {
            let ctx = RowContext {
                run: run.id.clone(),
                algorithm: run.algo.clone(),
                seed: run.seed,
                experiment: run.experiment.clone(),
                condition: run.condition.clone(),
                phase: p.name.clone(),
                env: p.env.id.clone(),
                changes: p.env.changes_text(),
                step_offset: p.step_offset,
            };
            for e in self.node_evals(&p.node)? {
                rows.extend(ctx.rows(&e));
            }
        }
        Ok(rows)
    }

    /// Every evaluation row of `plan`'s runs, in plan order and without the nodes in `skip`,
    /// each with its node id and whether an earlier run already listed that node's rows (a
    /// phase several runs share): what `transfer-bench export` writes.
    pub fn export_rows(
        &self,
        plan: &Plan,
        skip: &[String],
    ) -> Result<Vec<(EvalRow, String, bool)>, ResultsError> {
        let mut out = Vec::new();
        let mut listed: std::collections::BTreeSet<&str> = Default::default();
        for r in &plan.runs {
            for row in self.run_rows_except(r, skip)? {
                let node = r.phases.iter().find(|p| p.name == row.phase).map_or("", |p| &p.node);
                let repeat = listed.contains(node);
                out.push((row, node.to_string(), repeat));
            }
            listed.extend(r.phases.iter().map(|p| p.node.as_str()));
        }
        Ok(out)
    }

    /// Every training-diagnostics row of `run`, on the run's step axis.
    pub fn run_train_rows(&self, run: &RunPlan) -> Result<Vec<RunTrainRow>, ResultsError> {
        self.run_train_rows_except(run, &[])
    }

    /// [`Store::run_train_rows`] without the phases of the nodes in `skip`.
    pub fn run_train_rows_except(
        &self,
        run: &RunPlan,
        skip: &[String],
    ) -> Result<Vec<RunTrainRow>, ResultsError> {
        let mut rows = Vec::new();
        for p in run.phases.iter().filter(|p| !skip.contains(&p.node)) {
            for row in self.node_train_rows(&p.node)? {
                rows.push(RunTrainRow {
                    phase: p.name.clone(),
                    global_step: p.step_offset + row.phase_step,
                    row,
                });
            }
        }
        Ok(rows)
    }

    /// Rewrites `runs/<run>/evals.csv` and `train.csv` from the nodes, and the run's
    /// TensorBoard events when `tensorboard` is set.
    pub fn write_run_logs(&self, run: &RunPlan, tensorboard: bool) -> Result<(), ResultsError> {
        let dir = self.run_dir(&run.id);
        let evals = self.run_rows(run)?;
        evals::write(&dir.join("evals.csv"), &evals)?;
        let train = self.run_train_rows(run)?;
        train_log::write_run(&dir.join("train.csv"), &train)?;
        if tensorboard {
            crate::tensorboard::write(&dir.join("tensorboard"), &evals, &train)?;
        }
        Ok(())
    }

    /// The status of a run: the first phase that is not done decides.
    pub fn run_status(&self, run: &RunPlan) -> Result<(Status, Option<String>), ResultsError> {
        for p in &run.phases {
            let s = self.node_status(&p.node)?;
            match s.status {
                Status::Done => continue,
                Status::Pending => return Ok((Status::Pending, None)),
                other => return Ok((other, s.error)),
            }
        }
        Ok((Status::Done, None))
    }

    /// Writes `runs/<run>/manifest.json` and the checkpoint links.
    pub fn write_manifest(&self, plan: &Plan, run: &RunPlan) -> Result<(), ResultsError> {
        let dir = self.run_dir(&run.id);
        let (status, error) = self.run_status(run)?;
        let mut phases = Vec::new();
        for p in &run.phases {
            let s = self.node_status(&p.node)?;
            phases.push(json!({
                "name": p.name, "env": p.env.id, "changes": p.env.changes, "steps": p.steps,
                "step_offset": p.step_offset, "transfer_in": p.transfer_in, "node": p.node,
                "status": s.status, "phase_step": s.phase_step, "wall_s": s.wall_s, "error": s.error,
            }));
        }
        let manifest = json!({
            "spec": plan.name, "spec_hash": plan.hash, "scale": plan.scale, "run": run.id,
            "experiment": run.experiment, "kind": run.kind, "condition": run.condition,
            "role": run.role, "algorithm": run.algo, "seed": run.seed, "config": run.agent,
            "loop": plan.loop_config, "phases": phases, "status": status, "error": error,
            "versions": versions(),
        });
        let mut manifest = manifest;
        if let Some(d) = &run.detection {
            manifest["detection"] = json!(d);
        }
        write_json(&dir.join("manifest.json"), &manifest)?;
        for p in &run.phases {
            link(&self.checkpoint_dir(&p.node), &dir.join("checkpoints").join(&p.name));
        }
        Ok(())
    }

    /// Writes `spec.toml` and `plan.json`.
    pub fn write_plan(&self, plan: &Plan, spec_text: &str) -> Result<(), ResultsError> {
        write_atomic(&self.dir.join("spec.toml"), spec_text.as_bytes())?;
        write_json(&self.plan_path(), plan)
    }
}

/// Reads `path` as JSON of type `T` (re-exported for callers holding a path).
pub fn read<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, ResultsError> {
    read_json(path)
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
        target.strip_prefix(at.ancestors().nth(4).unwrap_or(Path::new(""))).unwrap_or(target),
    );
    let _ = std::os::unix::fs::symlink(rel, at);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_corrupt_status_is_an_error_naming_the_file() {
        let d = tempfile::tempdir().unwrap();
        let store = Store::new(d.path());
        assert_eq!(store.node_status("n").unwrap(), NodeStatus::default());
        std::fs::create_dir_all(store.node_dir("n")).unwrap();
        std::fs::write(store.node_dir("n").join("status.json"), b"{\"status\": \"don").unwrap();
        let e = store.node_status("n").unwrap_err().to_string();
        assert!(e.contains("nodes/n/status.json") && e.contains("unreadable"), "{e}");
    }
}
