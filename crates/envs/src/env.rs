//! The Gymnasium-shaped environment interface.

use serde::{Deserialize, Serialize};

use crate::EnvError;

/// A box-shaped space: one `[low, high]` interval per dimension (bounds may be infinite).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoxSpace {
    /// Lower bound of each dimension.
    pub low: Vec<f64>,
    /// Upper bound of each dimension.
    pub high: Vec<f64>,
}

impl BoxSpace {
    /// A space of `dim` dimensions, unbounded in every direction.
    pub fn unbounded(dim: usize) -> Self {
        Self { low: vec![f64::NEG_INFINITY; dim], high: vec![f64::INFINITY; dim] }
    }

    /// Number of dimensions.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// Whether every value lies within its bounds.
    pub fn contains(&self, x: &[f64]) -> bool {
        x.len() == self.dim()
            && x.iter().zip(&self.low).zip(&self.high).all(|((v, l), h)| l <= v && v <= h)
    }
}

/// The result of one [`Env::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Observation after the step.
    pub obs: Vec<f64>,
    /// Reward of the step.
    pub reward: f64,
    /// The episode ended inside the task (fell, left the healthy range).
    pub terminated: bool,
    /// The episode was cut by the time limit.
    pub truncated: bool,
}

/// What a checkpoint holds of an env, by backend ([`Env::state`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum EnvState {
    /// A MuJoCo env: restored exactly.
    Mujoco(MujocoState),
    /// A Gymnasium env in a worker: its RNG only, so the episode restarts.
    Gym(GymState),
}

/// What a Gymnasium env's checkpoint holds: the env's RNG (numpy's bit-generator state, as
/// the worker wrote it) right after the episode's reset. Physics and Python state are not
/// saved, so a resumed run restarts the interrupted episode ([`Restored::Restarted`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GymState {
    /// The env, `gym:...`.
    pub gym_id: String,
    /// The RNG state as JSON text (its integers exceed 64 bits, so it stays text).
    pub rng: String,
}

impl EnvState {
    /// The MuJoCo state, if it is one.
    pub fn mujoco(&self) -> Option<&MujocoState> {
        match self {
            EnvState::Mujoco(m) => Some(m),
            EnvState::Gym(_) => None,
        }
    }
}

/// How [`Env::set_state`] restored a state.
#[derive(Debug, Clone, PartialEq)]
pub enum Restored {
    /// Exactly: the following steps are bitwise those of the env the state came from.
    Exactly,
    /// The backend cannot restore a running episode: it started a new one (its RNG restored),
    /// whose first observation this is.
    Restarted(Vec<f64>),
}

/// Everything needed to continue a MuJoCo episode exactly: physics state, step count and the
/// reset-noise RNG. Restoring it with [`Env::set_state`] makes the following steps and resets
/// bitwise identical to those of the env it was taken from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MujocoState {
    /// Joint positions.
    pub qpos: Vec<f64>,
    /// Joint velocities.
    pub qvel: Vec<f64>,
    /// Solver warm start (MuJoCo's `qacc_warmstart`): part of the state for bitwise resumes.
    pub qacc_warmstart: Vec<f64>,
    /// Actuator activations (empty for these models).
    pub act: Vec<f64>,
    /// Simulation time.
    pub time: f64,
    /// Steps taken since the last reset (the time limit counts these).
    pub elapsed_steps: u32,
    /// The observation the env last returned.
    pub obs: Vec<f64>,
    /// State of the reset-noise RNG.
    pub rng: RngState,
    /// Body positions (MuJoCo's `xpos`, flattened) as the last step left them: they lag the
    /// state by one substep, and Ant's reward reads them before stepping, as Gymnasium does.
    /// Empty in states saved before this field existed.
    #[serde(default)]
    pub xpos: Vec<f64>,
}

/// Serialisable state of a ChaCha8 RNG.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RngState {
    /// The 32-byte seed.
    pub seed: [u8; 32],
    /// Stream number.
    pub stream: u64,
    /// Position in the stream, in 32-bit words.
    #[serde(deserialize_with = "word_pos")]
    pub word_pos: u128,
}

/// Reads `word_pos` as any integer: serde's buffered path (an untagged [`EnvState`]) has no
/// u128, and the positions written are below 2^64 (they are written as plain integers).
fn word_pos<'de, D: serde::Deserializer<'de>>(d: D) -> Result<u128, D::Error> {
    struct Words;
    impl serde::de::Visitor<'_> for Words {
        type Value = u128;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a non-negative integer")
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<u128, E> {
            Ok(u128::from(v))
        }
        fn visit_u128<E: serde::de::Error>(self, v: u128) -> Result<u128, E> {
            Ok(v)
        }
    }
    d.deserialize_any(Words)
}

/// A reinforcement-learning environment shaped like Gymnasium's `Env`.
///
/// ```no_run
/// use tb_envs::{make, Env};
/// let mut env = make("Hopper-v5", &[]).unwrap();
/// let obs = env.reset(Some(0)).unwrap();
/// let step = env.step(&vec![0.0; env.action_space().dim()]).unwrap();
/// assert_eq!(obs.len(), step.obs.len());
/// ```
///
/// Two backends implement it: [`crate::MujocoEnv`] (in process, bit for bit Gymnasium's v5
/// envs) and [`crate::gym::GymEnv`] (any Gymnasium env, in a Python worker). A call fails only
/// when a worker does (a MuJoCo env's calls always succeed).
pub trait Env: Send {
    /// The id, e.g. `Hopper-v5` or `gym:HopperBulletEnv-v0`.
    fn id(&self) -> &str;
    /// Observation space.
    fn observation_space(&self) -> &BoxSpace;
    /// Action space. Actions outside it are clamped by MuJoCo, as in Gymnasium.
    fn action_space(&self) -> &BoxSpace;
    /// Starts an episode; `Some(seed)` reseeds the reset-noise RNG first, `None` continues it.
    fn reset(&mut self, seed: Option<u64>) -> Result<Vec<f64>, EnvError>;
    /// Applies one action.
    fn step(&mut self, action: &[f64]) -> Result<Step, EnvError>;
    /// The state a checkpoint keeps.
    fn state(&self) -> EnvState;
    /// Restores a state taken with [`Env::state`] from an env of the same id and changes.
    fn set_state(&mut self, state: &EnvState) -> Result<Restored, EnvError>;
    /// Seconds of simulated time per step (Gymnasium's `dt`; NaN where the env does not say).
    fn dt(&self) -> f64;
    /// Episode step limit (1000 for the v5 envs).
    fn max_episode_steps(&self) -> u32;
    /// Whether [`Env::set_state`] continues an episode exactly (else it restarts it).
    fn restores_exactly(&self) -> bool {
        true
    }
    /// The joint state of a MuJoCo env (`None` for other backends).
    fn joints(&mut self) -> Option<&mut dyn Joints> {
        None
    }
}

/// What a MuJoCo env also offers: its joint state, as Gymnasium's `MujocoEnv` has it.
pub trait Joints {
    /// Joint positions and velocities.
    fn qpos_qvel(&self) -> (Vec<f64>, Vec<f64>);
    /// Sets joint positions and velocities, as Gymnasium's `MujocoEnv.set_state`, and returns
    /// the observation of that state. The step counter is left as it is.
    fn set_qpos_qvel(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<Vec<f64>, EnvError>;
    /// The simulation itself (what [`crate::render::Renderer`] draws).
    fn sim(&mut self) -> &mut crate::sim::Sim;
}
