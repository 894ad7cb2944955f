//! What TD3 and "Our DDPG" share: a deterministic actor `max_action * tanh(f(s))` with its
//! target and optimizer, one or more critics with theirs, on the off-policy [`Core`]. Each
//! algorithm's file keeps only its own update rule ([`ActorCriticAlgorithm::update`]), as
//! sfujim's `TD3.py` and `OurDDPG.py`.

use crate::agent::TrainStats;
use crate::config::CommonConfig;
use crate::error::Result;
use crate::nets::{Actor, Critic};
use crate::nn::Adam;
use crate::off_policy::{Core, OffPolicy};
use crate::params::{mlp_params, mlp_params_mut, Param, ParamMut};
use crate::registry::Algorithm;
use crate::replay::Batch;
use crate::rng::standard_normal;
use rand_core::RngCore;

/// A critic as it learns: the online net, its Polyak target and its Adam state.
pub struct CriticWithTarget {
    /// The online critic.
    pub net: Critic,
    /// Its target (Polyak-averaged).
    pub target: Critic,
    /// Its Adam state.
    pub optimizer: Adam,
}

/// The networks and optimizers of a deterministic actor-critic agent, on its [`Core`].
pub struct ActorCritic {
    /// The shared settings.
    pub common: CommonConfig,
    /// Sizes, bounds, generator, counter.
    pub core: Core,
    /// The policy.
    pub actor: Actor,
    /// Its target.
    pub actor_target: Actor,
    /// Its Adam state.
    pub actor_optimizer: Adam,
    /// The critics, named `critic1`, `critic2`, ...
    pub critics: Vec<CriticWithTarget>,
    /// The critics' target `y` of the current batch (scratch, sized once).
    pub target_q: Vec<f32>,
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
        let mut core = Core::new(obs_dim, max_action, common.batch_size, seed)?;
        let (h, b, na) = (&common.hidden, common.batch_size, max_action.len());
        let rng = &mut core.rng;
        let actor = Actor::new(obs_dim, h, max_action, b, rng);
        let nets: Vec<Critic> = (0..critics).map(|_| Critic::new(obs_dim, na, h, b, rng)).collect();
        let critics = nets
            .into_iter()
            .map(|net| CriticWithTarget {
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
            target_q: vec![0.0; b],
            core,
            common: common.clone(),
        })
    }

    /// The deterministic policy `pi(obs)`, within the action bounds.
    pub fn select_action(&mut self, obs: &[f64]) -> Vec<f64> {
        let x: Vec<f32> = obs.iter().map(|&v| v as f32).collect();
        let a = self.actor.forward(&x, 1);
        self.core.clamp(a)
    }

    /// `pi(obs) + N(0, expl_noise * max_action)`, clipped to the bounds (sfujim's main.py).
    pub fn explore_action(&mut self, obs: &[f64], rng: &mut dyn RngCore) -> Vec<f64> {
        let sd = self.common.expl_noise;
        let mut a = self.select_action(obs);
        for (a, m) in a.iter_mut().zip(self.core.scale_f64()) {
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

/// An algorithm built on [`ActorCritic`]: it gives its config, its networks and its update
/// rule; acting, the tensors and the [`OffPolicy`] (hence `Agent`) implementation come with it.
pub trait ActorCriticAlgorithm: Algorithm + Send {
    /// The full config (serialised into checkpoints).
    fn config(&self) -> &Self::Config;
    /// The networks.
    fn actor_critic(&self) -> &ActorCritic;
    /// The networks, mutable.
    fn actor_critic_mut(&mut self) -> &mut ActorCritic;
    /// One training iteration on `batch` (the iteration counter is already advanced to `it`).
    fn update(&mut self, batch: &Batch, it: u64) -> Result<TrainStats>;
}

impl<T: ActorCriticAlgorithm> OffPolicy for T {
    fn config(&self) -> &Self::Config {
        ActorCriticAlgorithm::config(self)
    }
    fn core(&self) -> &Core {
        &self.actor_critic().core
    }
    fn core_mut(&mut self) -> &mut Core {
        &mut self.actor_critic_mut().core
    }
    fn policy_action(&mut self, obs: &[f64]) -> Vec<f64> {
        self.actor_critic_mut().select_action(obs)
    }
    fn exploring_action(&mut self, obs: &[f64], rng: &mut dyn RngCore) -> Vec<f64> {
        self.actor_critic_mut().explore_action(obs, rng)
    }
    fn tensors(&self) -> Vec<Param<'_>> {
        self.actor_critic().params()
    }
    fn tensors_mut(&mut self) -> Vec<ParamMut<'_>> {
        self.actor_critic_mut().params_mut()
    }
    fn update(&mut self, batch: &Batch, it: u64) -> Result<TrainStats> {
        ActorCriticAlgorithm::update(self, batch, it)
    }
}
