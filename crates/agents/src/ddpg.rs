//! "Our DDPG" from the TD3 paper (sfujim's `OurDDPG.py`): the TD3 networks (400-300, action into
//! the critic's first layer), one critic, no target policy smoothing, no delay.
//!
//! Its single critic is named `critic1` (and `critic1_target`), so layer names match TD3's.

use crate::agent::{
    check_common, check_weights, finite, Agent, NetMut, NetRef, TrainState, TrainStats,
};
use crate::error::{AgentError, Result};
use crate::nets::{Actor, Critic};
use crate::nn::Adam;
use crate::replay::{Batch, ReplayBuffer};
use crate::rng::{seeded, Rng};
use serde::{Deserialize, Serialize};

/// DDPG's hyperparameters; defaults are the TD3 paper's "Our DDPG".
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DdpgConfig {
    /// Hidden layer widths of the actor and the critic.
    pub hidden: Vec<usize>,
    /// Adam learning rate of the actor.
    pub actor_lr: f64,
    /// Adam learning rate of the critic.
    pub critic_lr: f64,
    /// Transitions per mini-batch.
    pub batch_size: usize,
    /// Soft target update rate: `target = tau * online + (1 - tau) * target`.
    pub tau: f64,
    /// Discount factor.
    pub gamma: f64,
    /// Exploration noise std, as a fraction of `max_action`.
    pub expl_noise: f64,
    /// Environment steps of uniform random actions before the policy acts.
    pub start_steps: u64,
    /// Replay capacity; `None` keeps every transition (the TD3 paper).
    pub buffer_capacity: Option<usize>,
    /// Check all weights for NaN/inf every this many iterations (0: never; losses are always checked).
    pub check_weights_every: u64,
}

impl Default for DdpgConfig {
    fn default() -> Self {
        DdpgConfig {
            hidden: vec![400, 300],
            actor_lr: 1e-3,
            critic_lr: 1e-3,
            batch_size: 100,
            tau: 0.005,
            gamma: 0.99,
            expl_noise: 0.1,
            start_steps: 1000,
            buffer_capacity: None,
            check_weights_every: 1000,
        }
    }
}

impl DdpgConfig {
    /// sfujim/TD3 HEAD's sizes: 256-256 nets, lr 3e-4, batch 256, 25k random steps, 1e6 buffer.
    pub fn sfujim_head() -> Self {
        DdpgConfig {
            hidden: vec![256, 256],
            actor_lr: 3e-4,
            critic_lr: 3e-4,
            batch_size: 256,
            start_steps: 25_000,
            buffer_capacity: Some(1_000_000),
            ..Self::default()
        }
    }

    /// Every out-of-range value, reported together.
    pub fn validate(&self) -> Result<()> {
        let p = check_common(
            &self.hidden,
            self.actor_lr,
            self.critic_lr,
            self.batch_size,
            self.tau,
            self.gamma,
            self.expl_noise,
            self.buffer_capacity,
        );
        AgentError::from_list(p.into_iter().map(AgentError::Config).collect())
    }
}

/// A DDPG agent: actor, critic, their targets and optimizers.
pub struct Ddpg {
    config: DdpgConfig,
    actor: Actor,
    actor_target: Actor,
    actor_optimizer: Adam,
    critic: Critic,
    critic_target: Critic,
    critic_optimizer: Adam,
    rng: Rng,
    total_it: u64,
    batch: Batch,
    target_q: Vec<f32>,
}

impl Ddpg {
    /// A new agent for observations of `obs_dim` and actions in `[-max_action, max_action]`.
    pub fn new(obs_dim: usize, max_action: &[f64], config: DdpgConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        crate::agent::check_dims(obs_dim, max_action)?;
        let (h, b, na) = (&config.hidden, config.batch_size, max_action.len());
        let mut rng = seeded(seed);
        let actor = Actor::new(obs_dim, h, max_action, b, &mut rng);
        let critic = Critic::new(obs_dim, na, h, b, &mut rng);
        Ok(Ddpg {
            actor_optimizer: Adam::new(config.actor_lr, actor.net.tensor_ranges()),
            critic_optimizer: Adam::new(config.critic_lr, critic.net.tensor_ranges()),
            actor_target: actor.clone(),
            critic_target: critic.clone(),
            batch: Batch::new(b, obs_dim, na),
            target_q: vec![0.0; b],
            actor,
            critic,
            rng,
            total_it: 0,
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &DdpgConfig {
        &self.config
    }
}

impl Agent for Ddpg {
    fn algorithm(&self) -> &'static str {
        "ddpg"
    }
    fn config_json(&self) -> serde_json::Value {
        serde_json::to_value(&self.config).expect("config serialises")
    }
    fn expl_noise(&self) -> f64 {
        self.config.expl_noise
    }
    fn start_steps(&self) -> u64 {
        self.config.start_steps
    }
    fn buffer_capacity(&self) -> Option<usize> {
        self.config.buffer_capacity
    }
    fn actor(&self) -> &Actor {
        &self.actor
    }
    fn actor_mut(&mut self) -> &mut Actor {
        &mut self.actor
    }
    fn nets(&self) -> Vec<NetRef<'_>> {
        let n = |name, mlp, adam| NetRef { name, mlp, adam };
        vec![
            n("actor", &self.actor.net, Some(&self.actor_optimizer)),
            n("critic1", &self.critic.net, Some(&self.critic_optimizer)),
            n("actor_target", &self.actor_target.net, None),
            n("critic1_target", &self.critic_target.net, None),
        ]
    }
    fn nets_mut(&mut self) -> Vec<NetMut<'_>> {
        let n = |name, mlp, adam| NetMut { name, mlp, adam };
        vec![
            n(
                "actor",
                &mut self.actor.net,
                Some(&mut self.actor_optimizer),
            ),
            n(
                "critic1",
                &mut self.critic.net,
                Some(&mut self.critic_optimizer),
            ),
            n("actor_target", &mut self.actor_target.net, None),
            n("critic1_target", &mut self.critic_target.net, None),
        ]
    }
    fn train_state(&self) -> TrainState {
        TrainState {
            iterations: self.total_it,
            rng: self.rng.clone(),
        }
    }
    fn set_train_state(&mut self, state: TrainState) {
        self.total_it = state.iterations;
        self.rng = state.rng;
    }

    fn train(&mut self, replay_buffer: &ReplayBuffer) -> Result<TrainStats> {
        let mut batch = std::mem::take(&mut self.batch); // moved out and back: no allocation
        let sampled = replay_buffer.sample(&mut self.rng, &mut batch);
        let stats = sampled.and_then(|_| self.train_batch(&batch));
        self.batch = batch;
        stats
    }

    fn train_batch(&mut self, batch: &Batch) -> Result<TrainStats> {
        let b = self.config.batch_size;
        if batch.size != b {
            return Err(AgentError::Dimension(format!(
                "batch of {} rows, config batch_size is {b}",
                batch.size
            )));
        }
        self.total_it += 1;
        let it = self.total_it;
        let Batch {
            obs: state,
            action,
            reward,
            next_obs: next_state,
            not_done,
            ..
        } = batch;

        // Target: y = r + gamma * not_done * Q'(s', pi'(s')).
        let next_action = self.actor_target.forward(next_state, b);
        let target_q = self.critic_target.forward(next_state, next_action, b);
        let gamma = self.config.gamma as f32;
        for i in 0..b {
            self.target_q[i] = reward[i] + not_done[i] * gamma * target_q[i];
        }

        // Critic loss mse(Q, y).
        let (critic_loss, q_mean) = self.critic.mse_backward_step(
            state,
            action,
            &self.target_q,
            &mut self.critic_optimizer,
        );
        finite(it, "critic_loss", critic_loss)?;
        finite(it, "q1", q_mean)?;

        // Actor loss -Q(s, pi(s)).mean().
        let pi = self.actor.forward(state, b);
        self.critic.forward(state, pi, b);
        let (actor_loss, dq_da) = self.critic.neg_mean_action_grad();
        finite(it, "actor_loss", actor_loss)?;
        self.actor.backward_step(dq_da, &mut self.actor_optimizer);

        // Soft target updates.
        let tau = self.config.tau;
        self.critic_target
            .net
            .soft_update_from(&self.critic.net, tau);
        self.actor_target.net.soft_update_from(&self.actor.net, tau);

        let every = self.config.check_weights_every;
        if every > 0 && it.is_multiple_of(every) {
            check_weights(self, it)?;
        }
        Ok(TrainStats {
            iteration: it,
            critic_loss,
            actor_loss: Some(actor_loss),
            q_mean,
        })
    }
}
