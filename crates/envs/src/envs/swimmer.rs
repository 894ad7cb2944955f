//! Swimmer-v5: a three-link robot in a viscous fluid that learns to swim forward.
//!
//! Constructor arguments: [`SwimmerConfig`] (`transfer-bench envs Swimmer-v5` lists them with their
//! defaults).
//!
//! Observation (8): `qpos[2:]`, `qvel`. Action (2): torques in [-1, 1].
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
    /// Constructor options of Swimmer-v5, with Gymnasium's defaults.
    #[serde(deny_unknown_fields)]
    pub struct SwimmerConfig {
        /// Weight of the forward velocity.
        pub forward_reward_weight: f64 = 1.0,
        /// Weight of `sum(a²)`.
        pub ctrl_cost_weight: f64 = 1e-4,
        /// qpos and qvel start at init + U(-s, s).
        pub reset_noise_scale: f64 = 0.1,
        /// Drop x and y from the observation.
        pub exclude_current_positions_from_observation: bool = true,
        /// MuJoCo steps (0.01 s each) per env step.
        pub frame_skip: usize = 4,
    }
}

impl Task for SwimmerConfig {
    const ID: &'static str = "Swimmer-v5";
    const MODEL_FILE: &'static str = "swimmer.xml";

    fn params() -> Vec<Param> {
        // The links' geoms have no names; their masses are reachable as `geom:...` only by
        // name, so Swimmer lists its motors (and `option.viscosity`, the fluid, is a generic
        // change).
        Param::joints(&["motor1_rot", "motor2_rot"])
    }

    fn frame_skip(&self) -> usize {
        self.frame_skip
    }

    fn obs_dim(&self, model: &MjModel) -> usize {
        let skip = 2 * usize::from(self.exclude_current_positions_from_observation);
        (model.ffi().nq + model.ffi().nv) as usize - skip
    }

    fn observe(&self, sim: &Sim, out: &mut Vec<f64>) {
        let d = sim.data();
        out.clear();
        out.extend_from_slice(
            &d.qpos()[2 * usize::from(self.exclude_current_positions_from_observation)..],
        );
        out.extend_from_slice(d.qvel());
    }

    fn reset_state(&self, sim: &Sim, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
        noise::uniform_state(rng, sim, self.reset_noise_scale)
    }

    fn step(&self, sim: &mut Sim, action: &[f64]) -> (f64, bool) {
        // Gymnasium takes the velocity of qpos[0:2]; only x enters the reward.
        let x_velocity = step_x_velocity(sim, action);
        let forward = self.forward_reward_weight * x_velocity;
        let ctrl = self.ctrl_cost_weight * numpy::sum_of_squares(action);
        (forward - ctrl, false)
    }
}
