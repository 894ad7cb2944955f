//! Walker2d-v5: a two-legged robot that learns to walk forward.
//!
//! Constructor arguments: [`Walker2dConfig`] (`transfer-bench envs Walker2d-v5` lists them with
//! their defaults).
//!
//! Observation (17): `qpos[1:]`, `clip(qvel, ±10)`. Action (6): torques in [-1, 1].
//! Reward: `forward_reward_weight·ẋ + healthy_reward·healthy − ctrl_cost_weight·Σa²`.
//! All bounds are strict (`low < v < high`).

use super::locomotion::{within, Common, Locomotion};
use crate::sim::Sim;

tb_util::settings! {
    /// Constructor options of Walker2d-v5, with Gymnasium's defaults.
    #[serde(deny_unknown_fields)]
    pub struct Walker2dConfig {
        /// Weight of the forward velocity.
        pub forward_reward_weight: f64 = 1.0,
        /// Weight of `sum(a²)`.
        pub ctrl_cost_weight: f64 = 1e-3,
        /// Reward per step while healthy.
        pub healthy_reward: f64 = 1.0,
        /// End the episode when unhealthy.
        pub terminate_when_unhealthy: bool = true,
        /// Bounds on the torso height `qpos[1]`.
        pub healthy_z_range: (f64, f64) = (0.8, 2.0),
        /// Bounds on the torso angle `qpos[2]`.
        pub healthy_angle_range: (f64, f64) = (-1.0, 1.0),
        /// qpos and qvel start at init + U(-s, s).
        pub reset_noise_scale: f64 = 5e-3,
        /// Drop x from the observation.
        pub exclude_current_positions_from_observation: bool = true,
        /// MuJoCo steps (0.002 s each) per env step.
        pub frame_skip: usize = 4,
    }
}

impl Locomotion for Walker2dConfig {
    const ID: &'static str = "Walker2d-v5";
    const MODEL_FILE: &'static str = "walker2d_v5.xml";
    const LEFT_LEG: bool = true;

    fn common(&self) -> Common {
        Common {
            forward_reward_weight: self.forward_reward_weight,
            ctrl_cost_weight: self.ctrl_cost_weight,
            healthy_reward: self.healthy_reward,
            terminate_when_unhealthy: self.terminate_when_unhealthy,
            reset_noise_scale: self.reset_noise_scale,
            exclude_x: self.exclude_current_positions_from_observation,
            frame_skip: self.frame_skip,
        }
    }

    fn is_healthy(&self, sim: &Sim) -> bool {
        let qpos = sim.data().qpos();
        within(qpos[1], self.healthy_z_range) && within(qpos[2], self.healthy_angle_range)
    }
}
