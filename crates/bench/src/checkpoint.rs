//! Checkpoints of a running phase: agent, optimizer, replay buffer, env state and loop state,
//! written as one directory atomically. Restoring one continues bitwise identically on MuJoCo;
//! a Gymnasium env restarts the interrupted episode (see [`tb_envs::Restored`]).

use std::path::Path;

use tb_agents::checkpoint::{load_training, save_training};
use tb_envs::{EnvState, Restored};

use crate::train::{LoopState, Trainer};
use crate::BenchError;
use tb_results::json::{read_json, write_json};
use tb_util::fs::write_dir_atomic;

/// Writes the trainer's full state to directory `dir` (atomically replacing it).
pub fn save(trainer: &Trainer, dir: &Path) -> Result<(), BenchError> {
    write_dir_atomic(dir, |tmp| -> Result<(), BenchError> {
        save_training(&tmp.join("agent"), trainer.agent.as_ref(), &trainer.buffer)?;
        write_json(&tmp.join("env.json"), &trainer.env.state())?;
        if let Some(w) = &trainer.watcher {
            write_json(&tmp.join(WATCH_FILE), &w.state)?;
        }
        Ok(write_json(&tmp.join("loop.json"), &trainer.state)?)
    })
}

/// Restores a trainer saved by [`save`] into `trainer`, which must have been built with the
/// same env, changes, algorithm and config.
pub fn restore(trainer: &mut Trainer, dir: &Path) -> Result<(), BenchError> {
    trainer.buffer = load_training(&dir.join("agent"), trainer.agent.as_mut())?;
    let env: EnvState = read_json(&dir.join("env.json"))?;
    let restored = trainer.env.set_state(&env)?;
    trainer.state = read_json::<LoopState>(&dir.join("loop.json"))?;
    if let Restored::Restarted(obs) = restored {
        // The backend restarted the interrupted episode: it is dropped, uncounted.
        let s = &mut trainer.state;
        s.obs = obs;
        s.episode_steps = 0;
        s.episode_return = 0.0;
    }
    if let Some(w) = &mut trainer.watcher {
        w.restore(read_json(&dir.join(WATCH_FILE))?);
    }
    Ok(())
}

/// The watcher's state in a checkpoint of a watched phase.
pub const WATCH_FILE: &str = "watch.json";

/// Continues the training saved by [`save`] in `dir` (a parent node's final state) as a new
/// phase: the agent, buffer, env state (into this phase's env, whose physics may differ) and
/// episode carry on; the phase's own counters, evaluations and diagnostics start afresh.
pub fn continue_from(trainer: &mut Trainer, dir: &Path) -> Result<(), BenchError> {
    let watcher = trainer.watcher.take();
    restore(trainer, dir)?;
    trainer.watcher = watcher;
    let s = &mut trainer.state;
    s.agent_steps = Some(s.agent_steps.unwrap_or(s.phase_step));
    s.phase_step = 0;
    s.evals.clear();
    s.train_rows.clear();
    s.window = Default::default();
    Ok(())
}
