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
//! let mut obs = env.reset(Some(0)).unwrap();
//! loop {
//!     let step = env.step(&[0.0]).unwrap();
//!     obs = step.obs;
//!     if step.terminated || step.truncated { break; }
//! }
//! # let _ = obs;
//! ```
//!
//! Model files come from Gymnasium's wheel (`scripts/setup.sh`); see [`model::assets_dir`].
//! Any other Gymnasium env (PyBullet's among them) runs as `gym:ID` in a Python worker
//! ([`gym`]).

#![warn(missing_docs)]

pub mod changes;
mod env;
pub mod envs;
mod error;
pub mod gym;
pub mod model;
mod mujoco_env;
pub mod noise;
mod numpy;
pub mod registry;
pub mod render;
mod rng;
pub mod sim;

pub use mujoco_rs::prelude::MjModel;
pub use rand_chacha::ChaCha8Rng;

pub use changes::{Change, Op, Param, ParamKind, Segment, Target};
pub use env::{BoxSpace, Env, EnvState, GymState, Joints, MujocoState, Restored, RngState, Step};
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
pub use registry::{register, EnvConfig};
/// Declares an env's constructor options (`tb_util::settings!`): each field with its doc and
/// default.
pub use tb_util::settings;

/// The ids of every registered env, built-ins first (see [`registry`]).
pub fn env_ids() -> Vec<&'static str> {
    registry::ids()
}

/// Makes env `id` with Gymnasium's default options and `changes` applied to its model (for a
/// `gym:` id, by its adapter in a new worker).
pub fn make(id: &str, changes: &[Change]) -> Result<Box<dyn Env>, EnvError> {
    if gym::is_gym(id) {
        return Ok(Box::new(gym::GymEnv::new(id, changes)?));
    }
    make_with(&EnvConfig::default_for(id)?, changes)
}

/// Checks that env `id` exists and that `changes` are valid for it, without calling MuJoCo
/// (a `gym:` env is made in a worker, whose adapter checks the changes).
pub fn validate(id: &str, changes: &[Change]) -> Result<(), EnvError> {
    if gym::is_gym(id) {
        return gym::GymEnv::new(id, changes).map(|_| ());
    }
    let e = registry::find(id)?;
    model::read_and_validate(id, &e.model_path(), &e.params(), changes).map(|_| ())
}

/// The compiled MuJoCo model of env `id` with `changes` applied.
pub fn compile_model(id: &str, changes: &[Change]) -> Result<MjModel, EnvError> {
    let e = registry::find(id)?;
    model::compile(id, &e.model_path(), &e.params(), changes)
}

/// Each named parameter of env `id` with its value once `changes` are applied (the defaults
/// without changes), as `transfer-bench envs` lists them.
pub fn parameters(id: &str, changes: &[Change]) -> Result<Vec<(Param, f64)>, EnvError> {
    if gym::is_gym(id) {
        let mut env = gym::GymEnv::new(id, changes)?;
        env.reset(Some(0))?;
        return Ok(env
            .values()?
            .into_iter()
            .map(|(p, v)| (Param::external(&p.name, &p.doc), v))
            .collect());
    }
    let m = compile_model(id, changes)?;
    Ok(registry::find(id)?
        .params()
        .into_iter()
        .map(|p| {
            let v = p.current(&m);
            (p, v)
        })
        .collect())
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
    let obs = env.reset(Some(0))?;
    if let Some(what) = non_finite(&obs, 0.0) {
        return Err(unstable(what, 0));
    }
    let mut step = 0;
    for _ in 0..PHYSICS_CHECK_STEPS {
        let s = env.step(&zero)?;
        step += 1;
        if let Some(what) = non_finite(&s.obs, s.reward) {
            return Err(unstable(what, step));
        }
        if s.terminated || s.truncated {
            step = 0;
            if let Some(what) = non_finite(&env.reset(None)?, 0.0) {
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

/// The model of the env with options `config` once `changes` are applied, as MuJoCo XML (to
/// render it elsewhere, e.g. with the `mujoco` Python package).
pub fn changed_xml(config: &EnvConfig, changes: &[Change]) -> Result<String, EnvError> {
    model::changed_xml(config.id(), &config.model_path(), &config.params(), changes)
}

/// Makes an env from its options and `changes`.
pub fn make_with(config: &EnvConfig, changes: &[Change]) -> Result<Box<dyn Env>, EnvError> {
    let m = model::compile(config.id(), &config.model_path(), &config.params(), changes)?;
    Ok(config.build(m))
}
