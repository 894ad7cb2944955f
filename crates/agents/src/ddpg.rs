//! "Our DDPG" from the TD3 paper (sfujim's `OurDDPG.py`): the TD3 networks (400-300, action into
//! the critic's first layer), one critic, no target policy smoothing, no delay.
//!
//! Its single critic is named `critic1` (and `critic1_target`), so layer names match TD3's.

use crate::actor_critic::{ActorCritic, ActorCriticAlgorithm};
use crate::agent::{finite, Agent, TrainStats};
use crate::config::CommonConfig;
use crate::error::{AgentError, Result};
use crate::registry::Algorithm;
use crate::replay::Batch;
use crate::saturation::ActionStats;

crate::hyperparameters! {
    /// DDPG's hyperparameters; defaults are the TD3 paper's "Our DDPG" (it has none of its own).
    pub struct DdpgConfig {
        #[flatten]
        pub common: CommonConfig = CommonConfig::default(),
    }
}

impl DdpgConfig {
    /// sfujim/TD3 HEAD's sizes: 256-256 nets, lr 3e-4, batch 256, 25k random steps, 1e6 buffer.
    pub fn sfujim_head() -> Self {
        DdpgConfig { common: CommonConfig::sfujim_head() }
    }

    /// Every out-of-range value, reported together.
    pub fn validate(&self) -> Result<()> {
        let p = self.common.problems();
        AgentError::from_list(p.into_iter().map(AgentError::Config).collect())
    }
}

/// A DDPG agent: actor, critic, their targets and optimizers.
pub struct Ddpg {
    config: DdpgConfig,
    ac: ActorCritic,
}

impl Ddpg {
    /// A new agent for observations of `obs_dim` and actions in `[-max_action, max_action]`.
    pub fn new(obs_dim: usize, max_action: &[f64], config: DdpgConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        let ac = ActorCritic::new(obs_dim, max_action, &config.common, 1, seed)?;
        Ok(Ddpg { config, ac })
    }

    /// The configuration.
    pub fn config(&self) -> &DdpgConfig {
        &self.config
    }
}

impl Algorithm for Ddpg {
    type Config = DdpgConfig;
    const NAME: &'static str = "ddpg";
    const ABOUT: &'static str =
        "\"Our DDPG\" of the TD3 paper (Fujimoto et al. 2018): DDPG with TD3's networks and hyperparameters";
    /// One critic and an actor update every step: 1.14-1.17x TD3's speed on every env
    /// (`transfer-bench bench-loop`, docs/benchmarks.md).
    const RELATIVE_SPEED: f64 = 1.15;

    fn validate(config: &DdpgConfig) -> Result<()> {
        config.validate()
    }
    fn build(
        config: &DdpgConfig,
        obs_dim: usize,
        max_action: &[f64],
        seed: u64,
    ) -> Result<Box<dyn Agent>> {
        Ok(Box::new(Ddpg::new(obs_dim, max_action, config.clone(), seed)?))
    }
}

impl ActorCriticAlgorithm for Ddpg {
    fn config(&self) -> &DdpgConfig {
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
        let ActorCritic { actor, actor_target, actor_optimizer, critics, target_q, common, .. } =
            &mut self.ac;
        let critic = &mut critics[0];

        // Target: y = r + gamma * not_done * Q'(s', pi'(s')).
        let next_action = actor_target.forward(next_state, b);
        let next_q = critic.target.forward(next_state, next_action, b);
        let gamma = common.gamma as f32;
        let mut target_abs = 0.0;
        for i in 0..b {
            target_q[i] = reward[i] + not_done[i] * gamma * next_q[i];
            target_abs += target_q[i].abs() as f64;
        }

        // Critic loss mse(Q, y).
        let c = critic.net.mse_backward_step(state, action, target_q, &mut critic.optimizer);
        let critic_grad_norm = critic.net.net.grad_sq_norm().sqrt();
        finite(it, "critic_loss", c.loss)?;
        finite(it, "q1", c.q_mean)?;

        // Actor loss -Q(s, pi(s)).mean().
        let pi = actor.forward(state, b);
        let (actor_loss, dq_da) = critic.net.neg_mean_action_grad(state, pi);
        finite(it, "actor_loss", actor_loss)?;
        actor.backward_step(dq_da, actor_optimizer);
        let action_stats = ActionStats::measure(actor.last_actions(b), actor.scale(), dq_da);
        let actor_grad_norm = actor.net.grad_sq_norm().sqrt();

        self.ac.soft_update_targets();
        Ok(TrainStats {
            iteration: it,
            critic_loss: c.loss,
            actor_loss: Some(actor_loss),
            q_mean: c.q_mean,
            q_max: c.q_max,
            target_abs_mean: target_abs / b as f64,
            critic_grad_norm,
            actor_grad_norm: Some(actor_grad_norm),
            action: Some(action_stats),
        })
    }
}
