//! # tb-envs
//!
//! Gymnasium's MuJoCo v5 environments (InvertedPendulum, InvertedDoublePendulum, Hopper,
//! Walker2d, HalfCheetah, Ant, Swimmer, Reacher) reproduced bit for bit on MuJoCo 3.17, with
//! dynamics changes as data.
//!
//! ```no_run
//! use tb_envs::{make, Change, Env};
//! let changes: Vec<Change> = vec!["pole.mass*=3".parse().unwrap()];
//! let mut env = make("InvertedPendulum-v5", &changes).unwrap();
//! let mut obs = env.reset(Some(0));
//! loop {
//!     let step = env.step(&[0.0]);
//!     obs = step.obs;
//!     if step.terminated || step.truncated { break; }
//! }
//! # let _ = obs;
//! ```
//!
//! Model files come from Gymnasium's wheel (`scripts/setup.sh`); see [`model::assets_dir`].

#![warn(missing_docs)]

pub mod changes;
mod env;
pub mod envs;
mod error;
pub mod model;
mod mujoco_env;
mod noise;
mod numpy;
mod rng;
pub mod sim;

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

pub use changes::{Change, Op, Param, Target};
pub use env::{BoxSpace, Env, EnvState, RngState, Step};
pub use envs::ant::AntConfig;
pub use envs::half_cheetah::HalfCheetahConfig;
pub use envs::hopper::HopperConfig;
pub use envs::inverted_double_pendulum::InvertedDoublePendulumConfig;
pub use envs::inverted_pendulum::InvertedPendulumConfig;
pub use envs::reacher::ReacherConfig;
pub use envs::swimmer::SwimmerConfig;
pub use envs::walker2d::Walker2dConfig;
pub use error::EnvError;
pub use mujoco_env::{MujocoEnv, Task, MAX_EPISODE_STEPS};

/// The env ids this crate provides.
pub const ENV_IDS: [&str; 8] = [
    "InvertedPendulum-v5",
    "InvertedDoublePendulum-v5",
    "Hopper-v5",
    "Walker2d-v5",
    "HalfCheetah-v5",
    "Ant-v5",
    "Swimmer-v5",
    "Reacher-v5",
];

/// The constructor options of one env (Gymnasium's keyword arguments), tagged by env id.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "env", deny_unknown_fields)]
pub enum EnvConfig {
    /// InvertedPendulum-v5.
    #[serde(rename = "InvertedPendulum-v5")]
    InvertedPendulum(InvertedPendulumConfig),
    /// InvertedDoublePendulum-v5.
    #[serde(rename = "InvertedDoublePendulum-v5")]
    InvertedDoublePendulum(InvertedDoublePendulumConfig),
    /// Hopper-v5.
    #[serde(rename = "Hopper-v5")]
    Hopper(HopperConfig),
    /// Walker2d-v5.
    #[serde(rename = "Walker2d-v5")]
    Walker2d(Walker2dConfig),
    /// HalfCheetah-v5.
    #[serde(rename = "HalfCheetah-v5")]
    HalfCheetah(HalfCheetahConfig),
    /// Ant-v5.
    #[serde(rename = "Ant-v5")]
    Ant(AntConfig),
    /// Swimmer-v5.
    #[serde(rename = "Swimmer-v5")]
    Swimmer(SwimmerConfig),
    /// Reacher-v5.
    #[serde(rename = "Reacher-v5")]
    Reacher(ReacherConfig),
}

impl EnvConfig {
    /// Gymnasium's defaults for env `id`.
    pub fn default_for(id: &str) -> Result<Self, EnvError> {
        Ok(match id {
            "InvertedPendulum-v5" => Self::InvertedPendulum(Default::default()),
            "InvertedDoublePendulum-v5" => Self::InvertedDoublePendulum(Default::default()),
            "Hopper-v5" => Self::Hopper(Default::default()),
            "Walker2d-v5" => Self::Walker2d(Default::default()),
            "HalfCheetah-v5" => Self::HalfCheetah(Default::default()),
            "Ant-v5" => Self::Ant(Default::default()),
            "Swimmer-v5" => Self::Swimmer(Default::default()),
            "Reacher-v5" => Self::Reacher(Default::default()),
            _ => return Err(EnvError::UnknownEnv { id: id.to_string() }),
        })
    }

    /// The env id.
    pub fn id(&self) -> &'static str {
        match self {
            Self::InvertedPendulum(c) => c.id(),
            Self::InvertedDoublePendulum(c) => c.id(),
            Self::Hopper(c) => c.id(),
            Self::Walker2d(c) => c.id(),
            Self::HalfCheetah(c) => c.id(),
            Self::Ant(c) => c.id(),
            Self::Swimmer(c) => c.id(),
            Self::Reacher(c) => c.id(),
        }
    }

    /// The env's task (its Gymnasium logic), without a model.
    fn task(&self) -> &dyn Task {
        match self {
            Self::InvertedPendulum(c) => c,
            Self::InvertedDoublePendulum(c) => c,
            Self::Hopper(c) => c,
            Self::Walker2d(c) => c,
            Self::HalfCheetah(c) => c,
            Self::Ant(c) => c,
            Self::Swimmer(c) => c,
            Self::Reacher(c) => c,
        }
    }

    /// The episode step limit of Gymnasium's registration (1000; Reacher 50).
    pub fn max_episode_steps(&self) -> u32 {
        self.task().max_episode_steps()
    }

    /// MuJoCo steps per env step.
    pub fn frame_skip(&self) -> usize {
        self.task().frame_skip()
    }

    /// Gymnasium's model file for this env.
    pub fn xml_file(&self) -> &'static str {
        match self {
            Self::InvertedPendulum(_) => "inverted_pendulum.xml",
            Self::InvertedDoublePendulum(_) => "inverted_double_pendulum.xml",
            Self::Hopper(_) => "hopper.xml",
            Self::Walker2d(_) => "walker2d_v5.xml",
            Self::HalfCheetah(_) => "half_cheetah.xml",
            Self::Ant(_) => "ant.xml",
            Self::Swimmer(_) => "swimmer.xml",
            Self::Reacher(_) => "reacher.xml",
        }
    }

    /// Full path of the model file.
    pub fn xml_path(&self) -> PathBuf {
        model::assets_dir().join(self.xml_file())
    }
}

/// Makes env `id` with Gymnasium's default options and `changes` applied to its model.
pub fn make(id: &str, changes: &[Change]) -> Result<Box<dyn Env>, EnvError> {
    make_with(&EnvConfig::default_for(id)?, changes)
}

/// Checks that env `id` exists and that `changes` are valid for it, without calling MuJoCo.
pub fn validate(id: &str, changes: &[Change]) -> Result<(), EnvError> {
    let config = EnvConfig::default_for(id)?;
    model::read_and_validate(id, &config.xml_path(), changes).map(|_| ())
}

/// Steps with a zero action before [`check_physics`] accepts a model.
pub const PHYSICS_CHECK_STEPS: u64 = 100;

/// Compiles env `id` with `changes` (as training would) and steps it with a zero action for
/// [`PHYSICS_CHECK_STEPS`] steps from a reset: an error when MuJoCo refuses the model or the
/// state goes non-finite. `plan` calls it so that impossible physics fails before training.
pub fn check_physics(id: &str, changes: &[Change]) -> Result<(), EnvError> {
    let mut env = make(id, changes)?;
    let zero = vec![0.0; env.action_space().low.len()];
    let unstable = |what, step| {
        let label = changes.iter().map(ToString::to_string).collect::<Vec<_>>().join(";");
        EnvError::Unstable { env: format!("{id}[{label}]"), what, step }
    };
    let obs = env.reset(Some(0));
    if let Some(what) = non_finite(&obs, 0.0) {
        return Err(unstable(what, 0));
    }
    let mut step = 0;
    for _ in 0..PHYSICS_CHECK_STEPS {
        let s = env.step(&zero);
        step += 1;
        if let Some(what) = non_finite(&s.obs, s.reward) {
            return Err(unstable(what, step));
        }
        if s.terminated || s.truncated {
            step = 0;
            if let Some(what) = non_finite(&env.reset(None), 0.0) {
                return Err(unstable(what, 0));
            }
        }
    }
    Ok(())
}

/// Beyond this magnitude a value counts as blown up: MuJoCo's own `mjMAXVAL`, past which it
/// warns of an unstable simulation and resets the state (so that the values then look fine).
pub const HUGE: f64 = 1e10;

/// What is NaN, infinite or beyond [`HUGE`] in an observation and reward
/// ("observation[3] = NaN"), if anything.
pub fn non_finite(obs: &[f64], reward: f64) -> Option<String> {
    let bad = |x: f64| x.is_nan() || x.abs() > HUGE;
    if let Some(i) = obs.iter().position(|&x| bad(x)) {
        return Some(format!("observation[{i}] = {:e}", obs[i]));
    }
    bad(reward).then(|| format!("reward = {reward:e}"))
}

/// Makes an env from its options and `changes`.
pub fn make_with(config: &EnvConfig, changes: &[Change]) -> Result<Box<dyn Env>, EnvError> {
    let m = model::compile(config.id(), &config.xml_path(), changes)?;
    Ok(match config.clone() {
        EnvConfig::InvertedPendulum(c) => Box::new(MujocoEnv::new(c, m)),
        EnvConfig::InvertedDoublePendulum(c) => Box::new(MujocoEnv::new(c, m)),
        EnvConfig::Hopper(c) => Box::new(MujocoEnv::new(c, m)),
        EnvConfig::Walker2d(c) => Box::new(MujocoEnv::new(c, m)),
        EnvConfig::HalfCheetah(c) => Box::new(MujocoEnv::new(c, m)),
        EnvConfig::Ant(c) => Box::new(MujocoEnv::new(c, m)),
        EnvConfig::Swimmer(c) => Box::new(MujocoEnv::new(c, m)),
        EnvConfig::Reacher(c) => Box::new(MujocoEnv::new(c, m)),
    })
}
