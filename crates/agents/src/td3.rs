//! TD3 (Fujimoto, van Hoof & Meger, 2018): twin critics, target policy smoothing, delayed
//! policy updates. Reads as sfujim's `TD3.py`; the networks and the `Agent` plumbing it shares
//! with DDPG are in [`crate::actor_critic`].

use crate::actor_critic::{ActorCritic, ActorCriticAlgorithm};
use crate::agent::{finite, Agent, TrainStats};
use crate::config::{non_negative, CommonConfig};
use crate::error::{AgentError, Result};
use crate::registry::Algorithm;
use crate::replay::Batch;
use crate::rng::standard_normal;
use crate::saturation::ActionStats;

crate::hyperparameters! {
    /// TD3's hyperparameters; defaults are the TD3 paper's.
    pub struct Td3Config {
        #[flatten]
        pub common: CommonConfig = CommonConfig::default(),
        /// Target policy smoothing noise std, as a fraction of max_action.
        pub policy_noise: f64 = 0.2,
        /// Clip of the target policy noise, as a fraction of max_action.
        pub noise_clip: f64 = 0.5,
        /// Actor and target updates every policy_freq critic updates.
        pub policy_freq: u64 = 2,
    }
}

impl Td3Config {
    /// sfujim/TD3 HEAD: 256-256 nets, lr 3e-4, batch 256, 25k random steps, 1e6 buffer.
    pub fn sfujim_head() -> Self {
        Td3Config { common: CommonConfig::sfujim_head(), ..Self::default() }
    }

    /// Every out-of-range value, reported together.
    pub fn validate(&self) -> Result<()> {
        let mut p = self.common.problems();
        non_negative(&mut p, "policy_noise", self.policy_noise);
        non_negative(&mut p, "noise_clip", self.noise_clip);
        if self.policy_freq == 0 {
            p.push("policy_freq must be >= 1".into());
        }
        AgentError::from_list(p.into_iter().map(AgentError::Config).collect())
    }
}

/// A TD3 agent: actor, twin critics, their targets and optimizers.
pub struct Td3 {
    config: Td3Config,
    ac: ActorCritic,
    next_action: Vec<f32>,
    noise_sd: Vec<f32>,
    noise_clip: Vec<f32>,
}

impl Td3 {
    /// A new agent for observations of `obs_dim` and actions in `[-max_action, max_action]`.
    pub fn new(obs_dim: usize, max_action: &[f64], config: Td3Config, seed: u64) -> Result<Self> {
        config.validate()?;
        let ac = ActorCritic::new(obs_dim, max_action, &config.common, 2, seed)?;
        let scaled = |f: f64| max_action.iter().map(|&m| (f * m) as f32).collect();
        Ok(Td3 {
            next_action: vec![0.0; config.common.batch_size * max_action.len()],
            noise_sd: scaled(config.policy_noise),
            noise_clip: scaled(config.noise_clip),
            ac,
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Td3Config {
        &self.config
    }
}

impl Algorithm for Td3 {
    type Config = Td3Config;
    const NAME: &'static str = "td3";
    const ABOUT: &'static str =
        "TD3 (Fujimoto, van Hoof & Meger 2018): twin critics, target policy smoothing, delayed policy updates";

    fn validate(config: &Td3Config) -> Result<()> {
        config.validate()
    }
    fn build(
        config: &Td3Config,
        obs_dim: usize,
        max_action: &[f64],
        seed: u64,
    ) -> Result<Box<dyn Agent>> {
        Ok(Box::new(Td3::new(obs_dim, max_action, config.clone(), seed)?))
    }
}

impl ActorCriticAlgorithm for Td3 {
    fn config(&self) -> &Td3Config {
        &self.config
    }
    fn actor_critic(&self) -> &ActorCritic {
        &self.ac
    }
    fn actor_critic_mut(&mut self) -> &mut ActorCritic {
        &mut self.ac
    }

    fn update(&mut self, batch: &Batch, it: u64) -> Result<TrainStats> {
        let b = batch.size;
        let Batch { obs: state, action, reward, next_obs: next_state, not_done, .. } = batch;
        let ActorCritic {
            actor,
            actor_target,
            actor_optimizer,
            critics,
            core,
            target_q,
            common,
            ..
        } = &mut self.ac;
        let [q1, q2] = &mut critics[..] else { unreachable!("TD3 has two critics") };

        // Target policy smoothing: a' = clip(pi'(s') + clip(N(0, sigma), -c, c), -max, max).
        let pi_next = actor_target.forward(next_state, b);
        let max = actor.scale().iter().cycle();
        let per_dim = self.noise_sd.iter().zip(&self.noise_clip).cycle();
        for ((a, &pi), (m, (sd, clip))) in
            self.next_action.iter_mut().zip(pi_next).zip(max.zip(per_dim))
        {
            let noise = (standard_normal(&mut core.rng) as f32 * sd).clamp(-clip, *clip);
            *a = (pi + noise).clamp(-m, *m);
        }
        // Clipped double-Q target: y = r + gamma * not_done * min(Q1'(s', a'), Q2'(s', a')).
        let target_q1 = q1.target.forward(next_state, &self.next_action, b);
        let target_q2 = q2.target.forward(next_state, &self.next_action, b);
        let gamma = common.gamma as f32;
        let mut target_abs = 0.0;
        for i in 0..b {
            let min_q = nan_min(target_q1[i], target_q2[i]);
            target_q[i] = reward[i] + not_done[i] * gamma * min_q;
            target_abs += target_q[i].abs() as f64;
        }

        // Critic loss mse(Q1, y) + mse(Q2, y); backward and Adam step for each critic.
        let c1 = q1.net.mse_backward_step(state, action, target_q, &mut q1.optimizer);
        let c2 = q2.net.mse_backward_step(state, action, target_q, &mut q2.optimizer);
        let critic_loss = c1.loss + c2.loss;
        let critic_grad_sq = q1.net.net.grad_sq_norm() + q2.net.net.grad_sq_norm();
        finite(it, "critic_loss", critic_loss)?;
        finite(it, "q1", c1.q_mean)?;

        // Delayed policy update: actor loss -Q1(s, pi(s)).mean(), then the soft target updates.
        let (mut actor_loss, mut actor_grad_norm, mut action_stats) = (None, None, None);
        if it.is_multiple_of(self.config.policy_freq) {
            let pi = actor.forward(state, b);
            let (loss, dq_da) = q1.net.neg_mean_action_grad(state, pi);
            finite(it, "actor_loss", loss)?;
            actor.backward_step(dq_da, actor_optimizer);
            let acts = actor.last_actions(b);
            action_stats = Some(ActionStats::measure(acts, actor.scale(), dq_da));
            actor_loss = Some(loss);
            actor_grad_norm = Some(actor.net.grad_sq_norm().sqrt());
            self.ac.soft_update_targets();
        }
        Ok(TrainStats {
            iteration: it,
            critic_loss,
            actor_loss,
            q_mean: c1.q_mean,
            q_max: c1.q_max,
            target_abs_mean: target_abs / b as f64,
            critic_grad_norm: critic_grad_sq.sqrt(),
            actor_grad_norm,
            action: action_stats,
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
