//! HalfCheetah-v5: a planar cat-like robot that learns to run forward.
//!
//! Constructor arguments: [`HalfCheetahConfig`] (`transfer-bench envs HalfCheetah-v5` lists them
//! with their defaults).
//!
//! Observation (17): `qpos[1:]`, `qvel`. Action (6): torques in [-1, 1].
//! Reward: `forward_reward_weight·ẋ − ctrl_cost_weight·Σa²`. Never terminates.

use mujoco_rs::prelude::MjModel;
use rand_chacha::ChaCha8Rng;

use super::locomotion::step_x_velocity;
use crate::changes::Param;
use crate::mujoco_env::Task;
use crate::noise;
use crate::numpy;
use crate::sim::Sim;

tb_util::settings! {
    /// Constructor options of HalfCheetah-v5, with Gymnasium's defaults.
    #[serde(deny_unknown_fields)]
    pub struct HalfCheetahConfig {
        /// Weight of the forward velocity.
        pub forward_reward_weight: f64 = 1.0,
        /// Weight of `sum(a²)`.
        pub ctrl_cost_weight: f64 = 0.1,
        /// qpos starts at init + U(-s, s), qvel at init + s·N(0, 1).
        pub reset_noise_scale: f64 = 0.1,
        /// Drop x from the observation.
        pub exclude_current_positions_from_observation: bool = true,
        /// MuJoCo steps (0.01 s each) per env step.
        pub frame_skip: usize = 5,
    }
}

impl Task for HalfCheetahConfig {
    const ID: &'static str = "HalfCheetah-v5";
    const MODEL_FILE: &'static str = "half_cheetah.xml";

    fn params() -> Vec<Param> {
        // No masses: half_cheetah.xml sets `<compiler settotalmass="14">`, so MuJoCo rescales
        // every body after a density change and a "torso x1.5" would really be x1.23 with the
        // rest x0.82.
        let mut v = Param::joints(&["bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot"]);
        v.extend([Param::friction(), Param::gravity()]);
        v
    }

    fn frame_skip(&self) -> usize {
        self.frame_skip
    }

    fn obs_dim(&self, model: &MjModel) -> usize {
        let skip = usize::from(self.exclude_current_positions_from_observation);
        (model.ffi().nq + model.ffi().nv) as usize - skip
    }

    fn observe(&self, sim: &Sim, out: &mut Vec<f64>) {
        let d = sim.data();
        out.clear();
        out.extend_from_slice(
            &d.qpos()[usize::from(self.exclude_current_positions_from_observation)..],
        );
        out.extend_from_slice(d.qvel());
    }

    fn reset_state(&self, sim: &Sim, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
        let qpos = noise::uniform(rng, &sim.init_qpos, self.reset_noise_scale);
        let qvel = noise::normal(rng, &sim.init_qvel, self.reset_noise_scale);
        (qpos, qvel)
    }

    fn step(&self, sim: &mut Sim, action: &[f64]) -> (f64, bool) {
        let x_velocity = step_x_velocity(sim, action);
        let forward = self.forward_reward_weight * x_velocity;
        let ctrl = self.ctrl_cost_weight * numpy::sum_of_squares(action);
        (forward - ctrl, false)
    }
}
