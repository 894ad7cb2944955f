//! TD3 (Fujimoto, van Hoof & Meger, 2018): twin critics, target policy smoothing, delayed
//! policy updates. Reads as sfujim's `TD3.py`.

use crate::agent::{
    check_common, check_weights, finite, Agent, NetMut, NetRef, TrainState, TrainStats,
};
use crate::error::{AgentError, Result};
use crate::nets::{Actor, Critic};
use crate::nn::Adam;
use crate::replay::{Batch, ReplayBuffer};
use crate::rng::{seeded, standard_normal, Rng};
use serde::{Deserialize, Serialize};

/// TD3's hyperparameters; defaults are the TD3 paper's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Td3Config {
    /// Hidden layer widths of the actor and of each critic.
    pub hidden: Vec<usize>,
    /// Adam learning rate of the actor.
    pub actor_lr: f64,
    /// Adam learning rate of the critics.
    pub critic_lr: f64,
    /// Transitions per mini-batch.
    pub batch_size: usize,
    /// Soft target update rate: `target = tau * online + (1 - tau) * target`.
    pub tau: f64,
    /// Discount factor.
    pub gamma: f64,
    /// Exploration noise std, as a fraction of `max_action`.
    pub expl_noise: f64,
    /// Target policy smoothing noise std, as a fraction of `max_action`.
    pub policy_noise: f64,
    /// Clip of the target policy noise, as a fraction of `max_action`.
    pub noise_clip: f64,
    /// Actor and target updates every `policy_freq` critic updates.
    pub policy_freq: u64,
    /// Environment steps of uniform random actions before the policy acts.
    pub start_steps: u64,
    /// Replay capacity; `None` keeps every transition (the TD3 paper).
    pub buffer_capacity: Option<usize>,
    /// Check all weights for NaN/inf every this many iterations (0: never; losses are always checked).
    pub check_weights_every: u64,
}

impl Default for Td3Config {
    fn default() -> Self {
        Td3Config {
            hidden: vec![400, 300],
            actor_lr: 1e-3,
            critic_lr: 1e-3,
            batch_size: 100,
            tau: 0.005,
            gamma: 0.99,
            expl_noise: 0.1,
            policy_noise: 0.2,
            noise_clip: 0.5,
            policy_freq: 2,
            start_steps: 1000,
            buffer_capacity: None,
            check_weights_every: 1000,
        }
    }
}

impl Td3Config {
    /// sfujim/TD3 HEAD: 256-256 nets, lr 3e-4, batch 256, 25k random steps, 1e6 buffer.
    pub fn sfujim_head() -> Self {
        Td3Config {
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
        let mut p = check_common(
            &self.hidden,
            self.actor_lr,
            self.critic_lr,
            self.batch_size,
            self.tau,
            self.gamma,
            self.expl_noise,
            self.buffer_capacity,
        );
        if self.policy_noise.is_nan() || self.policy_noise < 0.0 {
            p.push(format!(
                "policy_noise must be >= 0, got {}",
                self.policy_noise
            ));
        }
        if self.noise_clip.is_nan() || self.noise_clip < 0.0 {
            p.push(format!("noise_clip must be >= 0, got {}", self.noise_clip));
        }
        if self.policy_freq == 0 {
            p.push("policy_freq must be >= 1".into());
        }
        AgentError::from_list(p.into_iter().map(AgentError::Config).collect())
    }
}

/// A TD3 agent: actor, twin critics, their targets and optimizers.
pub struct Td3 {
    config: Td3Config,
    actor: Actor,
    actor_target: Actor,
    actor_optimizer: Adam,
    critic1: Critic,
    critic2: Critic,
    critic1_target: Critic,
    critic2_target: Critic,
    critic1_optimizer: Adam,
    critic2_optimizer: Adam,
    rng: Rng,
    total_it: u64,
    batch: Batch,
    next_action: Vec<f32>,
    target_q: Vec<f32>,
    noise_sd: Vec<f32>,
    noise_clip: Vec<f32>,
}

impl Td3 {
    /// A new agent for observations of `obs_dim` and actions in `[-max_action, max_action]`.
    pub fn new(obs_dim: usize, max_action: &[f64], config: Td3Config, seed: u64) -> Result<Self> {
        config.validate()?;
        crate::agent::check_dims(obs_dim, max_action)?;
        let (h, b, na) = (&config.hidden, config.batch_size, max_action.len());
        let mut rng = seeded(seed);
        let actor = Actor::new(obs_dim, h, max_action, b, &mut rng);
        let critic1 = Critic::new(obs_dim, na, h, b, &mut rng);
        let critic2 = Critic::new(obs_dim, na, h, b, &mut rng);
        let scaled = |f: f64| {
            max_action
                .iter()
                .map(|&m| (f * m) as f32)
                .collect::<Vec<_>>()
        };
        Ok(Td3 {
            actor_optimizer: Adam::new(config.actor_lr, actor.net.tensor_ranges()),
            critic1_optimizer: Adam::new(config.critic_lr, critic1.net.tensor_ranges()),
            critic2_optimizer: Adam::new(config.critic_lr, critic2.net.tensor_ranges()),
            actor_target: actor.clone(),
            critic1_target: critic1.clone(),
            critic2_target: critic2.clone(),
            batch: Batch::new(b, obs_dim, na),
            next_action: vec![0.0; b * na],
            target_q: vec![0.0; b],
            noise_sd: scaled(config.policy_noise),
            noise_clip: scaled(config.noise_clip),
            actor,
            critic1,
            critic2,
            rng,
            total_it: 0,
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Td3Config {
        &self.config
    }
}

impl Agent for Td3 {
    fn algorithm(&self) -> &'static str {
        "td3"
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
            n("critic1", &self.critic1.net, Some(&self.critic1_optimizer)),
            n("critic2", &self.critic2.net, Some(&self.critic2_optimizer)),
            n("actor_target", &self.actor_target.net, None),
            n("critic1_target", &self.critic1_target.net, None),
            n("critic2_target", &self.critic2_target.net, None),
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
                &mut self.critic1.net,
                Some(&mut self.critic1_optimizer),
            ),
            n(
                "critic2",
                &mut self.critic2.net,
                Some(&mut self.critic2_optimizer),
            ),
            n("actor_target", &mut self.actor_target.net, None),
            n("critic1_target", &mut self.critic1_target.net, None),
            n("critic2_target", &mut self.critic2_target.net, None),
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

        // Target policy smoothing: a' = clip(pi'(s') + clip(N(0, sigma), -c, c), -max, max).
        let pi_next = self.actor_target.forward(next_state, b);
        let max = self.actor.max_action().iter().cycle();
        let per_dim = self.noise_sd.iter().zip(&self.noise_clip).cycle();
        for ((a, &pi), (m, (sd, clip))) in self
            .next_action
            .iter_mut()
            .zip(pi_next)
            .zip(max.zip(per_dim))
        {
            let noise = (standard_normal(&mut self.rng) as f32 * sd).clamp(-clip, *clip);
            *a = (pi + noise).clamp(-m, *m);
        }
        // Clipped double-Q target: y = r + gamma * not_done * min(Q1'(s', a'), Q2'(s', a')).
        let target_q1 = self
            .critic1_target
            .forward(next_state, &self.next_action, b);
        let target_q2 = self
            .critic2_target
            .forward(next_state, &self.next_action, b);
        let gamma = self.config.gamma as f32;
        for i in 0..b {
            let min_q = nan_min(target_q1[i], target_q2[i]);
            self.target_q[i] = reward[i] + not_done[i] * gamma * min_q;
        }

        // Critic loss mse(Q1, y) + mse(Q2, y); backward and Adam step for each critic.
        let (loss1, q_mean) = self.critic1.mse_backward_step(
            state,
            action,
            &self.target_q,
            &mut self.critic1_optimizer,
        );
        let (loss2, _) = self.critic2.mse_backward_step(
            state,
            action,
            &self.target_q,
            &mut self.critic2_optimizer,
        );
        let critic_loss = loss1 + loss2;
        finite(it, "critic_loss", critic_loss)?;
        finite(it, "q1", q_mean)?;

        // Delayed policy update: actor loss -Q1(s, pi(s)).mean(), then the soft target updates.
        let mut actor_loss = None;
        if it.is_multiple_of(self.config.policy_freq) {
            let pi = self.actor.forward(state, b);
            self.critic1.forward(state, pi, b);
            let (loss, dq_da) = self.critic1.neg_mean_action_grad();
            finite(it, "actor_loss", loss)?;
            self.actor.backward_step(dq_da, &mut self.actor_optimizer);
            actor_loss = Some(loss);

            let tau = self.config.tau;
            self.critic1_target
                .net
                .soft_update_from(&self.critic1.net, tau);
            self.critic2_target
                .net
                .soft_update_from(&self.critic2.net, tau);
            self.actor_target.net.soft_update_from(&self.actor.net, tau);
        }
        let every = self.config.check_weights_every;
        if every > 0 && it.is_multiple_of(every) {
            check_weights(self, it)?;
        }
        Ok(TrainStats {
            iteration: it,
            critic_loss,
            actor_loss,
            q_mean,
        })
    }
}

/// `torch.min(a, b)`: NaN if either is NaN (`f32::min` would hide it).
fn nan_min(a: f32, b: f32) -> f32 {
    if a.is_nan() || b.is_nan() {
        f32::NAN
    } else {
        a.min(b)
    }
}
