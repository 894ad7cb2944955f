//! Checkpoints of a running phase: agent, optimizer, replay buffer, env state and loop state,
//! written as one directory atomically. Restoring one continues bitwise identically.

use std::path::Path;

use tb_agents::checkpoint::{load_training, save_training};
use tb_envs::EnvState;

use crate::train::{LoopState, Trainer};
use crate::BenchError;
use tb_results::json::{read_json, write_json};
use tb_util::fs::write_dir_atomic;

/// Writes the trainer's full state to directory `dir` (atomically replacing it).
pub fn save(trainer: &Trainer, dir: &Path) -> Result<(), BenchError> {
    write_dir_atomic(dir, |tmp| -> Result<(), BenchError> {
        save_training(&tmp.join("agent"), trainer.agent.as_ref(), &trainer.buffer)?;
        write_json(&tmp.join("env.json"), &trainer.env.state())?;
        Ok(write_json(&tmp.join("loop.json"), &trainer.state)?)
    })
}

/// Restores a trainer saved by [`save`] into `trainer`, which must have been built with the
/// same env, changes, algorithm and config.
pub fn restore(trainer: &mut Trainer, dir: &Path) -> Result<(), BenchError> {
    trainer.buffer = load_training(&dir.join("agent"), trainer.agent.as_mut())?;
    let env: EnvState = read_json(&dir.join("env.json"))?;
    trainer.env.set_state(&env)?;
    trainer.state = read_json::<LoopState>(&dir.join("loop.json"))?;
    Ok(())
}
