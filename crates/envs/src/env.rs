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

/// Everything needed to continue an episode exactly: physics state, step count and the
/// reset-noise RNG. Restoring it with [`Env::set_state`] makes the following steps and resets
/// bitwise identical to those of the env it was taken from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvState {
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
    pub word_pos: u128,
}

/// A reinforcement-learning environment shaped like Gymnasium's `Env`.
///
/// ```no_run
/// use tb_envs::{make, Env};
/// let mut env = make("Hopper-v5", &[]).unwrap();
/// let obs = env.reset(Some(0));
/// let step = env.step(&vec![0.0; env.action_space().dim()]);
/// assert_eq!(obs.len(), step.obs.len());
/// ```
pub trait Env: Send {
    /// The Gymnasium id, e.g. `Hopper-v5`.
    fn id(&self) -> &str;
    /// Observation space.
    fn observation_space(&self) -> &BoxSpace;
    /// Action space. Actions outside it are clamped by MuJoCo, as in Gymnasium.
    fn action_space(&self) -> &BoxSpace;
    /// Starts an episode; `Some(seed)` reseeds the reset-noise RNG first, `None` continues it.
    fn reset(&mut self, seed: Option<u64>) -> Vec<f64>;
    /// Applies one action.
    fn step(&mut self, action: &[f64]) -> Step;
    /// Sets joint positions and velocities, as Gymnasium's `MujocoEnv.set_state`, and returns
    /// the observation of that state. The step counter is left as it is.
    fn set_qpos_qvel(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<Vec<f64>, EnvError>;
    /// The full state, for checkpoints.
    fn state(&self) -> EnvState;
    /// Restores a state taken with [`Env::state`] from an env of the same id and changes.
    fn set_state(&mut self, state: &EnvState) -> Result<(), EnvError>;
    /// Seconds of simulated time per step (Gymnasium's `dt`).
    fn dt(&self) -> f64;
    /// Episode step limit (1000 for the v5 envs).
    fn max_episode_steps(&self) -> u32;
}
