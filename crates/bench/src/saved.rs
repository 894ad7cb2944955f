//! Where a results folder keeps the policy of a run's phase: what `transfer-bench evaluate`
//! and Python's `load_agent` open.

use std::path::{Path, PathBuf};

use tb_agents::checkpoint::AGENT_FILE;
use tb_results::Store;

use crate::BenchError;

/// The saved agent of one phase of one run.
#[derive(Debug, Clone)]
pub struct SavedPhase {
    /// The checkpoint's `agent/` folder.
    pub agent_dir: PathBuf,
    /// `RUN phase PHASE`, for messages.
    pub label: String,
    /// The phase's env.
    pub env: String,
    /// Its dynamics changes.
    pub changes: Vec<String>,
    /// The seed of the run's evaluations (its seed plus the loop's `eval_seed_offset`).
    pub eval_seed: u64,
}

/// The checkpoint of `phase` (default: the last) of `run` (needed when the folder has several)
/// in results folder `dir`; an error naming the valid runs or phases, or saying that the phase
/// kept no checkpoint.
pub fn find(dir: &Path, run: Option<&str>, phase: Option<&str>) -> Result<SavedPhase, BenchError> {
    let store = Store::new(dir);
    let plan = store.plan()?;
    let ids = || plan.runs.iter().map(|r| r.id.as_str()).collect::<Vec<_>>().join(", ");
    let r = match run {
        Some(id) => plan.runs.iter().find(|r| r.id == id).ok_or_else(|| {
            BenchError::invalid(format!("{}: no run `{id}`; runs: {}", dir.display(), ids()))
        })?,
        None if plan.runs.len() == 1 => &plan.runs[0],
        None => {
            return Err(BenchError::invalid(format!(
                "{} holds {} runs: name one (--run, or run= in Python): {}",
                dir.display(),
                plan.runs.len(),
                ids()
            )))
        }
    };
    let p = match phase {
        Some(name) => r.phases.iter().find(|p| p.name == name).ok_or_else(|| {
            let names: Vec<&str> = r.phases.iter().map(|p| p.name.as_str()).collect();
            BenchError::invalid(format!(
                "run {} has no phase `{name}`; phases: {}",
                r.id,
                names.join(", ")
            ))
        })?,
        None => r.phases.last().ok_or_else(|| BenchError::invalid("a run without phases"))?,
    };
    let agent_dir = store.checkpoint_dir(&p.node).join("agent");
    if !agent_dir.join(AGENT_FILE).exists() {
        return Err(BenchError::invalid(format!(
            "{}: phase `{}` of run {} has no checkpoint (not started, or a folder kept without checkpoints, as reproduction/ is)",
            agent_dir.display(),
            p.name,
            r.id
        )));
    }
    Ok(SavedPhase {
        agent_dir,
        label: format!("{} phase {}", r.id, p.name),
        env: p.env.id.clone(),
        changes: p.env.changes.clone(),
        eval_seed: r.seed + plan.loop_config.eval_seed_offset,
    })
}
