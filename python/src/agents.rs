//! `NativeAgent`: the Rust agents (TD3, "Our DDPG", SAC and any registered algorithm) with
//! their replay buffer and exploration RNG, for `transfer_bench.TD3` and friends. Training
//! steps run with the GIL released.

use std::path::Path;

use numpy::{PyArray1, PyReadonlyArray1, ToPyArray};
use pyo3::prelude::*;

use tb_agents::checkpoint::{load_saved_agent, save_agent, AGENT_FILE};
use tb_agents::{transfer_layers, Agent, AgentConfig, ReplayBuffer, TransferOptions};
use tb_util::rng::Rng;

use crate::{runtime_error, value_error};

/// One agent, its replay buffer and the count of env steps it has acted for.
#[pyclass(module = "transfer_bench._native", unsendable)]
pub struct NativeAgent {
    agent: Box<dyn Agent>,
    buffer: ReplayBuffer,
    rng: Rng,
    steps: u64,
}

fn floats<'py>(a: &'py PyReadonlyArray1<'py, f64>, what: &str, n: usize) -> PyResult<&'py [f64]> {
    let s = a.as_slice().map_err(value_error)?;
    if s.len() != n {
        return Err(value_error(format!("{what} has {} values, the agent takes {n}", s.len())));
    }
    Ok(s)
}

impl NativeAgent {
    fn wrap(agent: Box<dyn Agent>, seed: u64) -> Self {
        let buffer = agent.new_replay_buffer();
        // The training loop's own exploration RNG, so that learn() is `train` bit for bit.
        Self { agent, buffer, rng: tb_bench::train::explore_rng(seed), steps: 0 }
    }
}

#[pymethods]
impl NativeAgent {
    /// `NativeAgent(algorithm, config_json, obs_dim, max_action, seed)`: a fresh agent; an
    /// unknown algorithm or config field is a ValueError listing the valid ones.
    #[new]
    fn new(
        algorithm: &str,
        config_json: &str,
        obs_dim: usize,
        max_action: Vec<f64>,
        seed: u64,
    ) -> PyResult<Self> {
        let v: serde_json::Value = serde_json::from_str(config_json).map_err(value_error)?;
        let overrides = v.as_object().ok_or_else(|| value_error("config must be a mapping"))?;
        let config = AgentConfig::parse(algorithm, overrides).map_err(value_error)?;
        let agent = config.build(obs_dim, &max_action, seed).map_err(value_error)?;
        Ok(Self::wrap(agent, seed))
    }

    /// The agent saved in `dir` (a folder holding agent.json, or one whose `agent/` does):
    /// weights, optimizer state and config; its buffer starts empty.
    #[staticmethod]
    fn load(dir: &str, seed: u64) -> PyResult<Self> {
        let path = Path::new(dir);
        let dir =
            if path.join(AGENT_FILE).exists() { path.to_path_buf() } else { path.join("agent") };
        Ok(Self::wrap(load_saved_agent(&dir).map_err(value_error)?, seed))
    }

    /// The policy of phase `phase` (default: the last) of `run` of results folder `dir`:
    /// `(agent, env id, changes)`.
    #[staticmethod]
    #[pyo3(signature = (dir, run=None, phase=None))]
    fn load_phase(
        dir: &str,
        run: Option<&str>,
        phase: Option<&str>,
    ) -> PyResult<(Self, String, Vec<String>)> {
        let found = tb_bench::saved::find(Path::new(dir), run, phase).map_err(value_error)?;
        let agent = load_saved_agent(&found.agent_dir).map_err(value_error)?;
        Ok((Self::wrap(agent, found.eval_seed), found.env, found.changes))
    }

    /// Writes the agent (weights, Adam state, config; not the buffer) into `dir/agent/`, the
    /// checkpoint layout `transfer-bench evaluate DIR` reads.
    fn save(&self, dir: &str) -> PyResult<()> {
        std::fs::create_dir_all(dir).map_err(|e| runtime_error(format!("{dir}: {e}")))?;
        let agent_dir = Path::new(dir).join("agent");
        tb_util::fs::write_dir_atomic(&agent_dir, |tmp| {
            save_agent(self.agent.as_ref(), tmp).map_err(|e| std::io::Error::other(e.to_string()))
        })
        .map_err(runtime_error)
    }

    /// The action for the current env step: uniform random before `start_steps`, then the
    /// policy with exploration noise (the training loop's rule).
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let o = floats(&obs, "the observation", self.agent.obs_dim())?;
        Ok(self.agent.act(o, self.steps, &mut self.rng).to_pyarray(py))
    }

    /// The policy's action without exploration noise.
    fn predict<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let o = floats(&obs, "the observation", self.agent.obs_dim())?;
        Ok(self.agent.select_action(o).to_pyarray(py))
    }

    /// Records a transition and counts the step; from `start_steps` on, one training
    /// iteration follows (the loop's per-step schedule). Returns the critic loss when it trained.
    fn observe(
        &mut self,
        py: Python<'_>,
        obs: PyReadonlyArray1<'_, f64>,
        action: PyReadonlyArray1<'_, f64>,
        reward: f64,
        next_obs: PyReadonlyArray1<'_, f64>,
        terminated: bool,
    ) -> PyResult<Option<f64>> {
        let n = self.agent.obs_dim();
        let (o, a) = (floats(&obs, "obs", n)?, floats(&action, "action", self.agent.act_dim())?);
        self.buffer.add(o, a, reward, floats(&next_obs, "next_obs", n)?, terminated);
        let trained = self.steps >= self.agent.start_steps();
        self.steps += 1;
        if !trained {
            return Ok(None);
        }
        let Self { agent, buffer, .. } = self;
        let stats = py.detach(|| agent.train(buffer)).map_err(runtime_error)?;
        Ok(Some(stats.critic_loss))
    }

    /// `learn()`'s loop for an env made by `tb.make`, in Rust: `steps` times act (with
    /// exploration), step `env`, observe and train as `observe` does, and reset the env at an
    /// episode's end (terminated, the env's truncation, or `elapsed` reaching `max_steps`, the
    /// time limit's count). Returns the last observation and the time limit's new count. The
    /// GIL is released throughout.
    #[allow(clippy::too_many_arguments)]
    fn learn_native<'py>(
        &mut self,
        py: Python<'py>,
        mut env: PyRefMut<'py, crate::NativeEnv>,
        obs: PyReadonlyArray1<'py, f64>,
        steps: u64,
        elapsed: u64,
        max_steps: u64,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, u64)> {
        let mut o = floats(&obs, "the observation", self.agent.obs_dim())?.to_vec();
        let env = &mut env.env;
        let Self { agent, buffer, rng, steps: done } = self;
        let mut elapsed = elapsed;
        let result = py.detach(|| -> Result<(), String> {
            for _ in 0..steps {
                let a = agent.act(&o, *done, rng);
                let s = env.step(&a).map_err(|e| e.to_string())?;
                elapsed += 1;
                buffer.add(&o, &a, s.reward, &s.obs, s.terminated);
                let trained = *done >= agent.start_steps();
                *done += 1;
                if trained {
                    agent.train(buffer).map_err(|e| e.to_string())?;
                }
                if s.terminated || s.truncated || elapsed >= max_steps {
                    o = env.reset(None).map_err(|e| e.to_string())?;
                    elapsed = 0;
                } else {
                    o = s.obs;
                }
            }
            Ok(())
        });
        result.map_err(runtime_error)?;
        Ok((o.to_pyarray(py), elapsed))
    }

    /// Copies the layers that `layers` selects (the spec's grammar, e.g. "l1,l2") from `src`
    /// into this agent, their target copies too; the Adam state is reset, as a transfer does.
    fn copy_layers_from(&mut self, src: &NativeAgent, layers: &str) -> PyResult<Vec<String>> {
        let opts = TransferOptions::parse(layers);
        let copies =
            transfer_layers(src.agent.as_ref(), self.agent.as_mut(), &opts).map_err(value_error)?;
        Ok(copies.into_iter().map(|c| c.dst).collect())
    }

    /// Empties the replay buffer.
    fn clear_buffer(&mut self) {
        self.buffer = self.agent.new_replay_buffer();
    }

    /// The registered algorithm's name.
    #[getter]
    fn algorithm(&self) -> &'static str {
        self.agent.algorithm()
    }

    /// The config with every field, as JSON.
    #[getter]
    fn config_json(&self) -> String {
        self.agent.config_json().to_string()
    }

    /// Observation size.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.agent.obs_dim()
    }

    /// The symmetric action bound, per dimension.
    #[getter]
    fn max_action(&self) -> Vec<f64> {
        self.agent.max_action().to_vec()
    }

    /// Env steps acted for (the count `start_steps` compares with).
    #[getter]
    fn steps(&self) -> u64 {
        self.steps
    }

    /// Training iterations so far.
    #[getter]
    fn iterations(&self) -> u64 {
        self.agent.iterations()
    }

    /// Transitions in the replay buffer.
    #[getter]
    fn buffer_len(&self) -> usize {
        self.buffer.len()
    }

    /// Every layer name, in parameter order.
    #[getter]
    fn layer_names(&self) -> Vec<String> {
        self.agent.layer_names()
    }
}
