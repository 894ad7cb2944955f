//! What TD3 and "Our DDPG" share: a deterministic actor `max_action * tanh(f(s))` with its
//! target and optimizer, one or more critics with theirs, and the plumbing of the `Agent`
//! trait (acting, sampling, named parameters, counters). Each algorithm's file keeps only its
//! own update rule ([`ActorCriticAlgorithm::update`]), as sfujim's `TD3.py` and `OurDDPG.py`.

use crate::agent::{check_dims, check_weights, Agent, TrainState, TrainStats};
use crate::config::CommonConfig;
use crate::error::{AgentError, Result};
use crate::nets::{Actor, Critic};
use crate::nn::Adam;
use crate::params::{mlp_params, mlp_params_mut, Param, ParamMut};
use crate::registry::Algorithm;
use crate::replay::{Batch, ReplayBuffer};
use crate::rng::{seeded, standard_normal, Rng};
use rand_core::RngCore;

/// A critic with its target and optimizer.
pub struct CriticSet {
    /// The online critic.
    pub net: Critic,
    /// Its target (Polyak-averaged).
    pub target: Critic,
    /// Its Adam state.
    pub optimizer: Adam,
}

/// The networks, optimizers and counters of a deterministic actor-critic agent.
pub struct ActorCritic {
    /// The shared settings.
    pub common: CommonConfig,
    /// The policy.
    pub actor: Actor,
    /// Its target.
    pub actor_target: Actor,
    /// Its Adam state.
    pub actor_optimizer: Adam,
    /// The critics, named `critic1`, `critic2`, ...
    pub critics: Vec<CriticSet>,
    /// The agent's generator (replay sampling, target policy noise).
    pub rng: Rng,
    /// Training iterations done.
    pub total_it: u64,
    /// The critics' target `y` of the current batch (scratch, sized once).
    pub target_q: Vec<f32>,
    batch: Batch,
    obs_dim: usize,
    /// The bounds as given (the evaluation action is clamped to them).
    bounds: Vec<f64>,
    /// The bounds as the actor computes with them, f32 rounded, as f64: exploration, random
    /// actions and checkpoints use these, as they always have.
    max_action: Vec<f64>,
}

impl ActorCritic {
    /// Fresh networks: the actor, then each critic, initialised from `seed` in that order.
    pub fn new(
        obs_dim: usize,
        max_action: &[f64],
        common: &CommonConfig,
        critics: usize,
        seed: u64,
    ) -> Result<Self> {
        check_dims(obs_dim, max_action)?;
        let (h, b, na) = (&common.hidden, common.batch_size, max_action.len());
        let mut rng = seeded(seed);
        let actor = Actor::new(obs_dim, h, max_action, b, &mut rng);
        let nets: Vec<Critic> =
            (0..critics).map(|_| Critic::new(obs_dim, na, h, b, &mut rng)).collect();
        let critics = nets
            .into_iter()
            .map(|net| CriticSet {
                optimizer: Adam::new(common.critic_lr, net.net.tensor_ranges()),
                target: net.clone(),
                net,
            })
            .collect();
        Ok(ActorCritic {
            actor_optimizer: Adam::new(common.actor_lr, actor.net.tensor_ranges()),
            actor_target: actor.clone(),
            actor,
            critics,
            rng,
            total_it: 0,
            target_q: vec![0.0; b],
            batch: Batch::new(b, obs_dim, na),
            obs_dim,
            bounds: max_action.to_vec(),
            max_action: max_action.iter().map(|&m| m as f32 as f64).collect(),
            common: common.clone(),
        })
    }

    /// The deterministic policy `pi(obs)`, within the action bounds.
    pub fn select_action(&mut self, obs: &[f64]) -> Vec<f64> {
        assert_eq!(obs.len(), self.obs_dim, "select_action: observation length");
        let x: Vec<f32> = obs.iter().map(|&v| v as f32).collect();
        let a = self.actor.forward(&x, 1);
        // Clamp to the f64 bounds: `max_action` rounded to f32 may lie just outside them.
        a.iter().zip(&self.bounds).map(|(&a, m)| (a as f64).clamp(-m, *m)).collect()
    }

    /// `pi(obs) + N(0, expl_noise * max_action)`, clipped to the bounds (sfujim's main.py).
    pub fn explore_action(&mut self, obs: &[f64], rng: &mut dyn RngCore) -> Vec<f64> {
        let sd = self.common.expl_noise;
        let mut a = self.select_action(obs);
        for (a, m) in a.iter_mut().zip(&self.max_action) {
            *a = (*a + standard_normal(rng) * sd * m).clamp(-m, *m);
        }
        a
    }

    /// Polyak update of every target: critics first, then the actor (sfujim's order).
    pub fn soft_update_targets(&mut self) {
        let tau = self.common.tau;
        for c in &mut self.critics {
            c.target.net.soft_update_from(&c.net.net, tau);
        }
        self.actor_target.net.soft_update_from(&self.actor.net, tau);
    }

    /// The nets in parameter order: online (actor, critic1, ...), then the targets.
    fn net_names(&self) -> (Vec<String>, Vec<String>) {
        let critics = (1..=self.critics.len()).map(|i| format!("critic{i}"));
        let online: Vec<String> = std::iter::once("actor".to_string()).chain(critics).collect();
        let targets = online.iter().map(|n| format!("{n}_target")).collect();
        (online, targets)
    }

    /// Every parameter: `actor.*`, `critic1.*`, ..., `actor_target.*`, `critic1_target.*`, ...
    pub fn params(&self) -> Vec<Param<'_>> {
        let (online, targets) = self.net_names();
        let mut v = mlp_params(&online[0], &self.actor.net, Some(&self.actor_optimizer));
        for (c, name) in self.critics.iter().zip(&online[1..]) {
            v.extend(mlp_params(name, &c.net.net, Some(&c.optimizer)));
        }
        v.extend(mlp_params(&targets[0], &self.actor_target.net, None));
        for (c, name) in self.critics.iter().zip(&targets[1..]) {
            v.extend(mlp_params(name, &c.target.net, None));
        }
        v
    }

    /// As [`ActorCritic::params`], mutable.
    pub fn params_mut(&mut self) -> Vec<ParamMut<'_>> {
        let (online, targets) = self.net_names();
        let mut v =
            mlp_params_mut(&online[0], &mut self.actor.net, Some(&mut self.actor_optimizer));
        let mut target_params = mlp_params_mut(&targets[0], &mut self.actor_target.net, None);
        let mut critic_targets = Vec::new();
        for ((c, name), tname) in self.critics.iter_mut().zip(&online[1..]).zip(&targets[1..]) {
            v.extend(mlp_params_mut(name, &mut c.net.net, Some(&mut c.optimizer)));
            critic_targets.extend(mlp_params_mut(tname, &mut c.target.net, None));
        }
        target_params.extend(critic_targets);
        v.extend(target_params);
        v
    }
}

/// An algorithm built on [`ActorCritic`]: it gives its name, its config and its update rule;
/// the [`Agent`] implementation comes with it.
pub trait ActorCriticAlgorithm: Algorithm + Send {
    /// The full config (serialised into checkpoints).
    fn config(&self) -> &Self::Config;
    /// The shared networks.
    fn parts(&self) -> &ActorCritic;
    /// The shared networks, mutable.
    fn parts_mut(&mut self) -> &mut ActorCritic;
    /// One training iteration on `batch` (the iteration counter is already advanced to `it`).
    fn update(&mut self, batch: &Batch, it: u64) -> Result<TrainStats>;
}

impl<T: ActorCriticAlgorithm> Agent for T {
    fn algorithm(&self) -> &'static str {
        T::NAME
    }
    fn config_json(&self) -> serde_json::Value {
        serde_json::to_value(ActorCriticAlgorithm::config(self)).expect("configs serialise")
    }
    fn obs_dim(&self) -> usize {
        self.parts().obs_dim
    }
    fn max_action(&self) -> &[f64] {
        &self.parts().max_action
    }
    fn start_steps(&self) -> u64 {
        self.parts().common.start_steps
    }
    fn buffer_capacity(&self) -> Option<usize> {
        self.parts().common.buffer_capacity
    }
    fn select_action(&mut self, obs: &[f64]) -> Vec<f64> {
        self.parts_mut().select_action(obs)
    }
    fn explore_action(&mut self, obs: &[f64], rng: &mut dyn RngCore) -> Vec<f64> {
        self.parts_mut().explore_action(obs, rng)
    }
    fn params(&self) -> Vec<Param<'_>> {
        self.parts().params()
    }
    fn params_mut(&mut self) -> Vec<ParamMut<'_>> {
        self.parts_mut().params_mut()
    }
    fn train_state(&self) -> TrainState {
        let p = self.parts();
        TrainState { iterations: p.total_it, rng: p.rng.clone() }
    }
    fn set_train_state(&mut self, state: TrainState) {
        let p = self.parts_mut();
        p.total_it = state.iterations;
        p.rng = state.rng;
    }
    fn train(&mut self, replay_buffer: &ReplayBuffer) -> Result<TrainStats> {
        let p = self.parts_mut();
        let mut batch = std::mem::take(&mut p.batch); // moved out and back: no allocation
        let sampled = replay_buffer.sample(&mut p.rng, &mut batch);
        let stats = sampled.and_then(|_| self.train_batch(&batch));
        self.parts_mut().batch = batch;
        stats
    }
    fn train_batch(&mut self, batch: &Batch) -> Result<TrainStats> {
        let p = self.parts_mut();
        let b = p.common.batch_size;
        if batch.size != b {
            return Err(AgentError::Dimension(format!(
                "batch of {} rows, config batch_size is {b}",
                batch.size
            )));
        }
        p.total_it += 1;
        let it = p.total_it;
        let every = p.common.check_weights_every;
        let stats = self.update(batch, it)?;
        if every > 0 && it.is_multiple_of(every) {
            check_weights(self, it)?;
        }
        Ok(stats)
    }
}
