//! The `Agent` trait: what the training loop, layer transfer and checkpoints need of an
//! algorithm, and nothing of how its networks are built.

use crate::error::Result;
use crate::params::{Param, ParamMut};
use crate::replay::{Batch, ReplayBuffer};
use crate::rng::{uniform, Rng};
use rand_core::RngCore;
use serde::{Deserialize, Serialize};

/// What one training iteration reports (the diagnostics of `train.csv`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainStats {
    /// Iteration number (1-based, counted over the agent's life).
    pub iteration: u64,
    /// Critic loss (TD3: `mse(Q1, y) + mse(Q2, y)`).
    pub critic_loss: f64,
    /// Actor loss (`-Q1(s, pi(s)).mean()`), on iterations that update the actor.
    pub actor_loss: Option<f64>,
    /// Mean of `Q1(s, a)` over the batch.
    pub q_mean: f64,
    /// Largest `Q1(s, a)` of the batch.
    pub q_max: f64,
    /// Mean of `|y|`, the critic's target, over the batch.
    pub target_abs_mean: f64,
    /// L2 norm of the critics' gradients (all critics together).
    pub critic_grad_norm: f64,
    /// L2 norm of the actor's gradient, on iterations that update the actor.
    pub actor_grad_norm: Option<f64>,
    /// How saturated the actor's actions are on the batch, on iterations that update the
    /// actor ([`crate::saturation`]).
    #[serde(default)]
    pub action: Option<crate::saturation::ActionStats>,
}

/// Counters and random state that, with the parameters and optimizer states, make up an
/// agent's state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Training iterations done.
    pub iterations: u64,
    /// The agent's generator (replay sampling, target policy noise).
    pub rng: Rng,
}

/// An off-policy agent with named parameters. Object safe: use `Box<dyn Agent>`.
///
/// Action bounds are symmetric, `[-max_action[i], max_action[i]]`; an environment with
/// asymmetric bounds must be rescaled by the caller. Parameters are listed by name
/// ([`crate::params`]), which is all that transfer and checkpoints use.
pub trait Agent: Send {
    /// The registry name (`"td3"`, `"ddpg"`, ...).
    fn algorithm(&self) -> &'static str;
    /// The configuration as JSON (the typed config serialised), for checkpoints.
    fn config_json(&self) -> serde_json::Value;
    /// Observation width.
    fn obs_dim(&self) -> usize;
    /// Per-dimension bound of the symmetric action box, as given.
    fn max_action(&self) -> &[f64];
    /// Environment steps of uniform random actions before the policy is used.
    fn start_steps(&self) -> u64;
    /// Replay capacity the configuration asks for (`None`: unbounded).
    fn buffer_capacity(&self) -> Option<usize>;
    /// The action for evaluation (deterministic: the policy's mean), within the bounds.
    fn select_action(&mut self, obs: &[f64]) -> Vec<f64>;
    /// The action while training after the random start steps (policy plus exploration).
    fn explore_action(&mut self, obs: &[f64], rng: &mut dyn RngCore) -> Vec<f64>;
    /// Every parameter tensor with its optimizer state, in a fixed order (online nets first).
    fn params(&self) -> Vec<Param<'_>>;
    /// Every parameter tensor, mutable, in the order of [`Agent::params`].
    fn params_mut(&mut self) -> Vec<ParamMut<'_>>;
    /// Counters and generator state.
    fn train_state(&self) -> TrainState;
    /// Restore counters and generator state.
    fn set_train_state(&mut self, state: TrainState);
    /// One training iteration on a batch sampled from `buffer`; a non-finite loss, Q value or
    /// (on checked iterations) weight returns [`crate::AgentError::Diverged`]. After that error
    /// the weights may hold NaN: restore a checkpoint or start again.
    fn train(&mut self, buffer: &ReplayBuffer) -> Result<TrainStats>;
    /// One training iteration on a given batch (what [`Agent::train`] does after sampling):
    /// for tests, or callers that sample themselves.
    fn train_batch(&mut self, batch: &Batch) -> Result<TrainStats>;

    /// Action width.
    fn act_dim(&self) -> usize {
        self.max_action().len()
    }
    /// Training iterations done so far.
    fn iterations(&self) -> u64 {
        self.train_state().iterations
    }
    /// A uniform random action in the bounds (as `env.action_space.sample()`).
    fn random_action(&self, rng: &mut dyn RngCore) -> Vec<f64> {
        self.max_action().iter().map(|&m| uniform(rng, -m, m)).collect()
    }
    /// The action for environment step `step` (0-based): random before `start_steps`, then
    /// [`Agent::explore_action`].
    fn act(&mut self, obs: &[f64], step: u64, rng: &mut dyn RngCore) -> Vec<f64> {
        if step < self.start_steps() {
            self.random_action(rng)
        } else {
            self.explore_action(obs, rng)
        }
    }
    /// A replay buffer as the configuration asks for.
    fn new_replay_buffer(&self) -> ReplayBuffer {
        ReplayBuffer::new(self.obs_dim(), self.act_dim(), self.buffer_capacity())
    }
    /// Every layer name (`actor.l1`, ..., `critic2_target.l3`), in parameter order.
    fn layer_names(&self) -> Vec<String> {
        let params = self.params();
        crate::params::layer_names(params.iter().map(|p| p.name.as_str()))
    }
}

/// Check every parameter for non-finite values; the first found is a `Diverged` error.
pub fn check_weights<A: Agent + ?Sized>(agent: &A, iteration: u64) -> Result<()> {
    for p in agent.params() {
        if let Some(&v) = p.data.iter().find(|v| !v.is_finite()) {
            return Err(crate::AgentError::Diverged { iteration, what: p.name, value: v as f64 });
        }
    }
    Ok(())
}

/// `Err(Diverged)` if `value` is not finite.
pub fn finite(iteration: u64, what: &str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(crate::AgentError::Diverged { iteration, what: what.into(), value })
    }
}

/// Observation and action sizes must be positive and bounds symmetric, positive, finite.
pub fn check_dims(obs_dim: usize, max_action: &[f64]) -> Result<()> {
    let mut p = Vec::new();
    if obs_dim == 0 {
        p.push(crate::AgentError::Dimension("obs_dim must be >= 1".into()));
    }
    if max_action.is_empty() || max_action.iter().any(|m| !(*m > 0.0 && m.is_finite())) {
        p.push(crate::AgentError::Dimension(format!(
            "max_action must be a non-empty list of positive finite bounds, got {max_action:?}"
        )));
    }
    crate::AgentError::from_list(p)
}
