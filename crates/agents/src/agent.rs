//! The `Agent` trait that TD3 and DDPG implement, and what it shares between them.

use crate::error::Result;
use crate::nets::Actor;
use crate::nn::{Adam, Mlp};
use crate::replay::{Batch, ReplayBuffer};
use crate::rng::{standard_normal, uniform, Rng};
use rand_core::RngCore;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What one training iteration reports.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainStats {
    /// Iteration number (1-based, counted over the agent's life).
    pub iteration: u64,
    /// Critic loss (TD3: `mse(Q1, y) + mse(Q2, y)`).
    pub critic_loss: f64,
    /// Actor loss `-Q1(s, pi(s)).mean()`, on iterations that update the actor.
    pub actor_loss: Option<f64>,
    /// Mean of `Q1(s, a)` over the batch.
    pub q_mean: f64,
}

/// A network of an agent, by name (`actor`, `critic1`, `actor_target`, ...).
pub struct NetRef<'a> {
    /// Network name; target networks end in `_target`.
    pub name: &'static str,
    /// Its parameters.
    pub mlp: &'a Mlp,
    /// Its optimizer (none for target networks).
    pub adam: Option<&'a Adam>,
}

/// A network of an agent, mutable.
pub struct NetMut<'a> {
    /// Network name; target networks end in `_target`.
    pub name: &'static str,
    /// Its parameters.
    pub mlp: &'a mut Mlp,
    /// Its optimizer (none for target networks).
    pub adam: Option<&'a mut Adam>,
}

/// Counters and random state that, with the networks and optimizers, make up an agent's state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Training iterations done.
    pub iterations: u64,
    /// The agent's generator (replay sampling, target policy noise).
    pub rng: Rng,
}

/// A parameter tensor seen by name: `actor.l1.weight` with shape `[400, obs]`, row-major.
#[derive(Clone, Debug)]
pub struct NamedTensor<'a> {
    /// Full name, `net.lN.weight` or `net.lN.bias`.
    pub name: String,
    /// PyTorch shape: `[out, in]` for weights, `[out]` for biases.
    pub shape: Vec<usize>,
    /// Values, row-major.
    pub data: &'a [f32],
}

/// An off-policy actor-critic agent with named layers. Object safe: use `Box<dyn Agent>`.
///
/// Action bounds are symmetric, `[-max_action[i], max_action[i]]`; an environment with
/// asymmetric bounds must be rescaled by the caller.
pub trait Agent: Send {
    /// `"td3"` or `"ddpg"`.
    fn algorithm(&self) -> &'static str;
    /// The configuration as JSON (the typed config serialised).
    fn config_json(&self) -> serde_json::Value;
    /// Standard deviation of exploration noise, as a fraction of `max_action`.
    fn expl_noise(&self) -> f64;
    /// Environment steps of uniform random actions before the policy is used.
    fn start_steps(&self) -> u64;
    /// Replay capacity the configuration asks for (`None`: unbounded).
    fn buffer_capacity(&self) -> Option<usize>;
    /// The online actor.
    fn actor(&self) -> &Actor;
    /// The online actor, mutable (its buffers are used by `select_action`).
    fn actor_mut(&mut self) -> &mut Actor;
    /// Every network with its optimizer, in a fixed order (online nets first, then targets).
    fn nets(&self) -> Vec<NetRef<'_>>;
    /// Every network with its optimizer, mutable, in the order of [`Agent::nets`].
    fn nets_mut(&mut self) -> Vec<NetMut<'_>>;
    /// Counters and generator state.
    fn train_state(&self) -> TrainState;
    /// Restore counters and generator state.
    fn set_train_state(&mut self, state: TrainState);
    /// One training iteration on a batch sampled from `buffer`; a non-finite loss, Q value or
    /// (on checked iterations) weight returns [`crate::AgentError::Diverged`]. After that error
    /// the weights may hold NaN: restore a checkpoint or start again.
    fn train(&mut self, buffer: &ReplayBuffer) -> Result<TrainStats>;
    /// One training iteration on a given batch of `batch_size` rows (what [`Agent::train`] does
    /// after sampling): for tests, or callers that sample themselves.
    fn train_batch(&mut self, batch: &Batch) -> Result<TrainStats>;

    /// Observation width.
    fn obs_dim(&self) -> usize {
        self.actor().net.input_dim()
    }
    /// Action width.
    fn act_dim(&self) -> usize {
        self.actor().max_action().len()
    }
    /// Per-dimension bound of the symmetric action box.
    fn max_action(&self) -> Vec<f64> {
        self.actor()
            .max_action()
            .iter()
            .map(|&m| m as f64)
            .collect()
    }
    /// Training iterations done so far.
    fn iterations(&self) -> u64 {
        self.train_state().iterations
    }
    /// The deterministic policy `pi(obs)`, within the action bounds.
    fn select_action(&mut self, obs: &[f64]) -> Vec<f64> {
        assert_eq!(
            obs.len(),
            self.obs_dim(),
            "select_action: observation length"
        );
        let x: Vec<f32> = obs.iter().map(|&v| v as f32).collect();
        let actor = self.actor_mut();
        let a: Vec<f64> = actor.forward(&x, 1).iter().map(|&a| a as f64).collect();
        // Clamp to the f64 bounds: `max_action` rounded to f32 may lie just outside them.
        a.iter()
            .zip(actor.bounds())
            .map(|(a, m)| a.clamp(-m, *m))
            .collect()
    }
    /// `pi(obs) + N(0, expl_noise * max_action)`, clipped to the action bounds (sfujim's main.py).
    fn explore_action(&mut self, obs: &[f64], rng: &mut dyn RngCore) -> Vec<f64> {
        let sd = self.expl_noise();
        let max = self.max_action();
        let mut a = self.select_action(obs);
        for (a, m) in a.iter_mut().zip(&max) {
            *a = (*a + standard_normal(rng) * sd * m).clamp(-m, *m);
        }
        a
    }
    /// A uniform random action in the bounds (as `env.action_space.sample()`).
    fn random_action(&self, rng: &mut dyn RngCore) -> Vec<f64> {
        self.max_action()
            .iter()
            .map(|&m| uniform(rng, -m, m))
            .collect()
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
    /// Every parameter tensor by name (`actor.l1.weight`, ..., `critic1_target.l3.bias`).
    fn named_parameters(&self) -> Vec<NamedTensor<'_>> {
        let mut out = Vec::new();
        for net in self.nets() {
            let mlp = net.mlp;
            for (name, shape, range) in mlp.tensors() {
                out.push(NamedTensor {
                    name: format!("{}.{}", net.name, name),
                    shape,
                    data: &mlp.params()[range],
                });
            }
        }
        out
    }
    /// Save the agent's full state (networks, targets, optimizers, counters, generator) to `dir`.
    fn save(&self, dir: &Path) -> Result<()> {
        crate::checkpoint::save_agent(self, dir)
    }
    /// Restore a state written by [`Agent::save`] from an agent of the same algorithm, sizes and config.
    fn load(&mut self, dir: &Path) -> Result<()> {
        crate::checkpoint::load_agent(self, dir)
    }
}

/// Check every network for non-finite weights; the first found is a `Diverged` error.
pub(crate) fn check_weights<A: Agent + ?Sized>(agent: &A, iteration: u64) -> Result<()> {
    for net in agent.nets() {
        if let Some((name, v)) = net.mlp.first_non_finite() {
            return Err(crate::AgentError::Diverged {
                iteration,
                what: format!("{}.{name}", net.name),
                value: v as f64,
            });
        }
    }
    Ok(())
}

/// `Err(Diverged)` if `value` is not finite.
pub(crate) fn finite(iteration: u64, what: &str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(crate::AgentError::Diverged {
            iteration,
            what: what.into(),
            value,
        })
    }
}

/// Problems with the hyperparameters TD3 and DDPG share.
#[allow(clippy::too_many_arguments)]
pub(crate) fn check_common(
    hidden: &[usize],
    actor_lr: f64,
    critic_lr: f64,
    batch_size: usize,
    tau: f64,
    gamma: f64,
    expl_noise: f64,
    capacity: Option<usize>,
) -> Vec<String> {
    let mut p = Vec::new();
    if hidden.is_empty() || hidden.contains(&0) {
        p.push(format!(
            "hidden must be a non-empty list of positive widths, got {hidden:?}"
        ));
    }
    for (name, lr) in [("actor_lr", actor_lr), ("critic_lr", critic_lr)] {
        if !(lr > 0.0 && lr.is_finite()) {
            p.push(format!("{name} must be positive, got {lr}"));
        }
    }
    if batch_size == 0 {
        p.push("batch_size must be >= 1".into());
    }
    if !(tau > 0.0 && tau <= 1.0) {
        p.push(format!("tau must be in (0, 1], got {tau}"));
    }
    if !(0.0..=1.0).contains(&gamma) {
        p.push(format!("gamma must be in [0, 1], got {gamma}"));
    }
    if expl_noise.is_nan() || expl_noise < 0.0 {
        p.push(format!("expl_noise must be >= 0, got {expl_noise}"));
    }
    if capacity == Some(0) {
        p.push("buffer_capacity must be positive or null (unbounded)".into());
    }
    p
}

/// Observation and action sizes must be positive and bounds symmetric, positive, finite.
pub(crate) fn check_dims(obs_dim: usize, max_action: &[f64]) -> Result<()> {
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
