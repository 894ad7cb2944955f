//! One off-policy core: what every off-policy agent holds and does the same way (sizes, action
//! bounds, the generator, the iteration counter, batch sampling, the batch-size and weight
//! checks), and the one implementation of [`Agent`] built on it. An algorithm implements
//! [`OffPolicy`]: its config, its acting, its tensors and its update rule, as SB3's
//! `OffPolicyAlgorithm` subclasses give only `train()`.

use crate::agent::{check_dims, check_weights, Agent, TrainState, TrainStats};
use crate::config::Hyperparameters;
use crate::error::{AgentError, Result};
use crate::params::{Param, ParamMut};
use crate::registry::Algorithm;
use crate::replay::{Batch, ReplayBuffer};
use crate::rng::{seeded, Rng};
use rand_core::RngCore;

/// The state every off-policy agent has, whatever its networks.
pub struct Core {
    /// The agent's generator: network initialisation first, then replay sampling and whatever
    /// noise the update draws.
    pub rng: Rng,
    /// Training iterations done.
    pub iterations: u64,
    obs_dim: usize,
    /// The action box as given; the actions an agent returns are clamped to it.
    bounds: Vec<f64>,
    /// The bounds rounded to f32: what the networks scale their `tanh` by.
    scale: Vec<f32>,
    /// `scale` widened again: exploration noise, random actions and checkpoints use these.
    scale_f64: Vec<f64>,
    /// The sampled batch, kept between iterations so that sampling allocates nothing.
    batch: Batch,
}

impl Core {
    /// A core for observations of `obs_dim`, actions in `[-max_action, max_action]` and
    /// batches of `batch_size`; its generator starts from `seed`.
    pub fn new(obs_dim: usize, max_action: &[f64], batch_size: usize, seed: u64) -> Result<Self> {
        check_dims(obs_dim, max_action)?;
        Ok(Core {
            rng: seeded(seed),
            iterations: 0,
            obs_dim,
            bounds: max_action.to_vec(),
            scale: max_action.iter().map(|&m| m as f32).collect(),
            scale_f64: max_action.iter().map(|&m| m as f32 as f64).collect(),
            batch: Batch::new(batch_size, obs_dim, max_action.len()),
        })
    }

    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Action width.
    pub fn act_dim(&self) -> usize {
        self.bounds.len()
    }

    /// The action bounds rounded to f32, as the networks compute with them.
    pub fn scale(&self) -> &[f32] {
        &self.scale
    }

    /// The f32 bounds as f64 (what [`Agent::max_action`] reports).
    pub fn scale_f64(&self) -> &[f64] {
        &self.scale_f64
    }

    /// `action` as f64, clamped to the bounds as given (the f32 scale may lie just outside).
    pub fn clamp(&self, action: &[f32]) -> Vec<f64> {
        action.iter().zip(&self.bounds).map(|(&a, m)| (a as f64).clamp(-m, *m)).collect()
    }
}

/// An off-policy algorithm on a [`Core`]: it gives its config, its acting, its tensors and its
/// update rule, and the [`Agent`] implementation comes with it.
pub trait OffPolicy: Algorithm + Send {
    /// The full config (serialised into checkpoints).
    fn config(&self) -> &Self::Config;
    /// The shared state.
    fn core(&self) -> &Core;
    /// The shared state, mutable.
    fn core_mut(&mut self) -> &mut Core;
    /// The deterministic action for evaluation, within the bounds ([`Core::clamp`]).
    fn policy_action(&mut self, obs: &[f64]) -> Vec<f64>;
    /// The action while training, after the random start steps (policy plus exploration).
    fn exploring_action(&mut self, obs: &[f64], rng: &mut dyn RngCore) -> Vec<f64>;
    /// Every tensor with its optimizer state, in a fixed order (online nets first).
    fn tensors(&self) -> Vec<Param<'_>>;
    /// Every tensor, mutable, in the order of [`OffPolicy::tensors`].
    fn tensors_mut(&mut self) -> Vec<ParamMut<'_>>;
    /// The algorithm's update on `batch`; the counter is already advanced to `it`.
    fn update(&mut self, batch: &Batch, it: u64) -> Result<TrainStats>;
}

impl<T: OffPolicy> Agent for T {
    fn algorithm(&self) -> &'static str {
        T::NAME
    }
    fn config_json(&self) -> serde_json::Value {
        serde_json::to_value(OffPolicy::config(self)).expect("configs serialise")
    }
    fn obs_dim(&self) -> usize {
        self.core().obs_dim
    }
    fn max_action(&self) -> &[f64] {
        &self.core().scale_f64
    }
    fn start_steps(&self) -> u64 {
        OffPolicy::config(self).common().start_steps
    }
    fn buffer_capacity(&self) -> Option<usize> {
        OffPolicy::config(self).common().buffer_capacity
    }
    fn select_action(&mut self, obs: &[f64]) -> Vec<f64> {
        assert_eq!(obs.len(), self.core().obs_dim, "select_action: observation length");
        self.policy_action(obs)
    }
    fn explore_action(&mut self, obs: &[f64], rng: &mut dyn RngCore) -> Vec<f64> {
        assert_eq!(obs.len(), self.core().obs_dim, "explore_action: observation length");
        self.exploring_action(obs, rng)
    }
    fn params(&self) -> Vec<Param<'_>> {
        self.tensors()
    }
    fn params_mut(&mut self) -> Vec<ParamMut<'_>> {
        self.tensors_mut()
    }
    fn train_state(&self) -> TrainState {
        let c = self.core();
        TrainState { iterations: c.iterations, rng: c.rng.clone() }
    }
    fn set_train_state(&mut self, state: TrainState) {
        let c = self.core_mut();
        c.iterations = state.iterations;
        c.rng = state.rng;
    }
    fn train(&mut self, buffer: &ReplayBuffer) -> Result<TrainStats> {
        let c = self.core_mut();
        let mut batch = std::mem::take(&mut c.batch); // moved out and back: no allocation
        let sampled = buffer.sample(&mut c.rng, &mut batch);
        let stats = sampled.and_then(|_| self.train_batch(&batch));
        self.core_mut().batch = batch;
        stats
    }
    fn train_batch(&mut self, batch: &Batch) -> Result<TrainStats> {
        let common = OffPolicy::config(self).common();
        let (b, every) = (common.batch_size, common.check_weights_every);
        if batch.size != b {
            return Err(AgentError::Dimension(format!(
                "batch of {} rows, config batch_size is {b}",
                batch.size
            )));
        }
        let c = self.core_mut();
        c.iterations += 1;
        let it = c.iterations;
        let stats = self.update(batch, it)?;
        if every > 0 && it.is_multiple_of(every) {
            check_weights(self, it)?;
        }
        Ok(stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CommonConfig, Td3, Td3Config};

    #[test]
    fn clamp_keeps_actions_inside_the_bounds_as_given() {
        // 0.1 rounds up in f32, so `scale * tanh` at saturation lies just outside 0.1.
        let core = Core::new(2, &[0.1, 2.0], 4, 0).unwrap();
        assert!(core.scale()[0] as f64 > 0.1);
        assert_eq!(core.clamp(&[core.scale()[0], -3.0]), vec![0.1, -2.0]);
        assert_eq!(core.scale_f64()[0], 0.1f32 as f64);
        assert!(Core::new(0, &[1.0], 4, 0).is_err());
    }

    #[test]
    fn a_wrong_batch_is_refused_before_the_counter_moves() {
        let common = CommonConfig { hidden: vec![8, 8], batch_size: 4, ..CommonConfig::default() };
        let mut agent =
            Td3::new(3, &[1.0], Td3Config { common, ..Td3Config::default() }, 0).unwrap();
        let e = agent.train_batch(&Batch::new(5, 3, 1)).unwrap_err();
        assert!(e.to_string().contains("batch of 5 rows, config batch_size is 4"), "{e}");
        assert_eq!(agent.iterations(), 0);
        let stats = agent.train_batch(&Batch::new(4, 3, 1)).unwrap();
        assert_eq!((stats.iteration, agent.iterations()), (1, 1));
    }
}
