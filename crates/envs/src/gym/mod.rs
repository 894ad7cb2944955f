//! Any registered Gymnasium env as a backend: `gym:ID` (e.g. `gym:HopperBulletEnv-v0`, or
//! `gym:my_package:MyEnv-v0` to import a module first, Gymnasium's own `module:id` form) runs
//! in a Python worker process of its own, one per env, so that parallel jobs never share a GIL.
//!
//! Dynamics changes go to the env's adapter (adapters.py: PyBullet's pendulums, Hopper and
//! Walker2D built in; a module of yours can add its own), which lists its parameters and
//! applies a change. The interpreter is `TRANSFER_BENCH_PYTHON`, by default the venv that
//! `make pybullet` creates ([`default_python`]).

mod worker;

use std::path::PathBuf;

use serde::Deserialize;

use crate::changes::{Change, Target};
use crate::env::{BoxSpace, Env, EnvState, GymState, Restored, Step};
use crate::EnvError;
use worker::Worker;

/// The prefix that marks a Gymnasium id.
pub const PREFIX: &str = "gym:";

/// The setting that names the Python interpreter of the workers.
pub const PYTHON_VAR: &str = "TRANSFER_BENCH_PYTHON";

/// Whether `id` names a Gymnasium env (`gym:...`).
pub fn is_gym(id: &str) -> bool {
    id.starts_with(PREFIX)
}

/// The venv `make pybullet` creates: `$XDG_CACHE_HOME/transfer-bench/pybullet-venv` (or
/// `~/.cache/...`), outside any clone so that CI caches it and every checkout shares it.
pub fn default_venv() -> PathBuf {
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .filter(|s| !s.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(|| PathBuf::from(".cache"));
    cache.join("transfer-bench").join("pybullet-venv")
}

/// The interpreter of [`default_venv`].
pub fn default_python() -> PathBuf {
    default_venv().join("bin").join("python")
}

/// The interpreter the workers run: `TRANSFER_BENCH_PYTHON`, else [`default_python`].
pub fn python() -> PathBuf {
    std::env::var_os(PYTHON_VAR)
        .filter(|s| !s.is_empty())
        .map(PathBuf::from)
        .unwrap_or_else(default_python)
}

/// A changeable parameter of a Gymnasium env, as its adapter lists it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct GymParam {
    /// The name changes target, e.g. `pole.mass`.
    pub name: String,
    /// What it edits.
    pub doc: String,
}

#[derive(Deserialize)]
struct Spaces {
    obs_dim: usize,
    low: Vec<f64>,
    high: Vec<f64>,
    max_episode_steps: Option<u32>,
    dt: Option<f64>,
    parameters: serde_json::Map<String, serde_json::Value>,
}

/// A Gymnasium env in its worker process.
pub struct GymEnv {
    id: String,
    worker: Worker,
    observation_space: BoxSpace,
    action_space: BoxSpace,
    max_episode_steps: u32,
    dt: f64,
    params: Vec<GymParam>,
    rng: String,
    request: Vec<u8>,
    reply: Vec<u8>,
}

impl GymEnv {
    /// Starts a worker for `id` (`gym:...`) and makes the env there with `changes`, which its
    /// adapter checks: an unknown parameter is an error listing the valid ones.
    pub fn new(id: &str, changes: &[Change]) -> Result<Self, EnvError> {
        let gym_id = id.strip_prefix(PREFIX).unwrap_or(id);
        let mut named = Vec::with_capacity(changes.len());
        for c in changes {
            match &c.target {
                Target::Param(p) => named.push(serde_json::json!([p, c.op.symbol(), c.value])),
                other => {
                    return Err(EnvError::GymChanges {
                        env: id.into(),
                        message: format!(
                            "`{c}`: a Gymnasium env takes its adapter's named parameters, not \
                             MuJoCo's generic form `{other}` (`transfer-bench envs {id}` lists them)"
                        ),
                    })
                }
            }
        }
        let mut worker = Worker::start(id)?;
        let request = serde_json::json!({ "id": gym_id, "changes": named });
        let mut reply = Vec::new();
        worker.call(b'M', request.to_string().as_bytes(), &mut reply)?;
        let s: Spaces = serde_json::from_slice(&reply)
            .map_err(|e| worker.error(format!("bad reply to make: {e}")))?;
        if s.low.len() != s.high.len() || s.low.is_empty() {
            return Err(worker.error("the action space has no dimensions".into()));
        }
        let params = s
            .parameters
            .into_iter()
            .map(|(name, doc)| GymParam { name, doc: doc.as_str().unwrap_or_default().into() })
            .collect();
        Ok(Self {
            id: id.into(),
            worker,
            observation_space: BoxSpace::unbounded(s.obs_dim),
            action_space: BoxSpace { low: s.low, high: s.high },
            max_episode_steps: s.max_episode_steps.unwrap_or(u32::MAX),
            dt: s.dt.unwrap_or(f64::NAN),
            params,
            rng: String::new(),
            request: Vec::new(),
            reply,
        })
    }

    /// One empty request and its empty reply: what the protocol costs without the env.
    pub fn round_trip(&mut self) -> Result<(), EnvError> {
        self.worker.call(b'N', &[], &mut self.reply)
    }

    /// The process id of its worker.
    pub fn worker_pid(&self) -> u32 {
        self.worker.pid()
    }

    /// The parameters its adapter lists (none without an adapter).
    pub fn params(&self) -> &[GymParam] {
        &self.params
    }

    /// Each parameter's current value (the env is reset first if it never was).
    pub fn values(&mut self) -> Result<Vec<(GymParam, f64)>, EnvError> {
        self.worker.call(b'V', &[], &mut self.reply)?;
        let v: serde_json::Map<String, serde_json::Value> = serde_json::from_slice(&self.reply)
            .map_err(|e| self.worker.error(format!("bad reply to values: {e}")))?;
        Ok(self
            .params
            .iter()
            .map(|p| (p.clone(), v.get(&p.name).and_then(|x| x.as_f64()).unwrap_or(f64::NAN)))
            .collect())
    }

    fn floats(&self, n: usize) -> Result<Vec<f64>, EnvError> {
        if self.reply.len() < 8 * n {
            return Err(self
                .worker
                .error(format!("short reply: {} bytes for {n} values", self.reply.len())));
        }
        Ok(self.reply[..8 * n]
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
            .collect())
    }

    fn save_rng(&mut self) -> Result<(), EnvError> {
        self.worker.call(b'G', &[], &mut self.reply)?;
        self.rng = String::from_utf8_lossy(&self.reply).into_owned();
        Ok(())
    }
}

impl Env for GymEnv {
    fn id(&self) -> &str {
        &self.id
    }

    fn observation_space(&self) -> &BoxSpace {
        &self.observation_space
    }

    fn action_space(&self) -> &BoxSpace {
        &self.action_space
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Vec<f64>, EnvError> {
        let mut req = [0u8; 9];
        if let Some(s) = seed {
            req[0] = 1;
            req[1..].copy_from_slice(&s.to_le_bytes());
        }
        self.worker.call(b'R', &req, &mut self.reply)?;
        let obs = self.floats(self.observation_space.dim())?;
        self.save_rng()?;
        Ok(obs)
    }

    fn step(&mut self, action: &[f64]) -> Result<Step, EnvError> {
        if action.len() != self.action_space.dim() {
            return Err(self.worker.error(format!(
                "action has {} values, the action space {}",
                action.len(),
                self.action_space.dim()
            )));
        }
        self.request.clear();
        self.request.extend(action.iter().flat_map(|a| a.to_le_bytes()));
        self.worker.call(b'S', &self.request, &mut self.reply)?;
        let n = self.observation_space.dim();
        if self.reply.len() != 8 * n + 10 {
            return Err(self.worker.error(format!(
                "step replied {} bytes, expected {}",
                self.reply.len(),
                8 * n + 10
            )));
        }
        let obs = self.floats(n)?;
        let reward = f64::from_le_bytes(self.reply[8 * n..8 * n + 8].try_into().expect("8 bytes"));
        Ok(Step {
            obs,
            reward,
            terminated: self.reply[8 * n + 8] != 0,
            truncated: self.reply[8 * n + 9] != 0,
        })
    }

    fn state(&self) -> EnvState {
        EnvState::Gym(GymState { gym_id: self.id.clone(), rng: self.rng.clone() })
    }

    fn set_state(&mut self, state: &EnvState) -> Result<Restored, EnvError> {
        let EnvState::Gym(s) = state else {
            return Err(EnvError::StateShape {
                env: self.id.clone(),
                expected: "a Gymnasium env's state".into(),
                got: "a MuJoCo state".into(),
            });
        };
        if !s.rng.is_empty() {
            self.worker.call(b'P', s.rng.as_bytes(), &mut self.reply)?;
        }
        Ok(Restored::Restarted(self.reset(None)?))
    }

    fn restores_exactly(&self) -> bool {
        false
    }

    fn dt(&self) -> f64 {
        self.dt
    }

    fn max_episode_steps(&self) -> u32 {
        self.max_episode_steps
    }
}
