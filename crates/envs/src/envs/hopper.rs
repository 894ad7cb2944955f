//! Hopper-v5: a one-legged robot that learns to hop forward.
//!
//! Constructor arguments: [`HopperConfig`] (`transfer-bench envs Hopper-v5` lists them with their
//! defaults).
//!
//! Observation (11): `qpos[1:]`, `clip(qvel, ±10)`. Action (3): torques in [-1, 1].
//! Reward: `forward_reward_weight·ẋ + healthy_reward·healthy − ctrl_cost_weight·Σa²`.
//! All bounds are strict (`low < v < high`).

use super::locomotion::{within, Common, Locomotion};
use crate::sim::Sim;

tb_util::settings! {
    /// Constructor options of Hopper-v5, with Gymnasium's defaults.
    #[serde(deny_unknown_fields)]
    pub struct HopperConfig {
        /// Weight of the forward velocity.
        pub forward_reward_weight: f64 = 1.0,
        /// Weight of `sum(a²)`.
        pub ctrl_cost_weight: f64 = 1e-3,
        /// Reward per step while healthy.
        pub healthy_reward: f64 = 1.0,
        /// End the episode when unhealthy.
        pub terminate_when_unhealthy: bool = true,
        /// Bounds on `state_vector()[2:]`.
        pub healthy_state_range: (f64, f64) = (-100.0, 100.0),
        /// Bounds on the torso height `qpos[1]`.
        pub healthy_z_range: (f64, f64) = (0.7, f64::INFINITY),
        /// Bounds on the torso angle `qpos[2]`.
        pub healthy_angle_range: (f64, f64) = (-0.2, 0.2),
        /// qpos and qvel start at init + U(-s, s).
        pub reset_noise_scale: f64 = 5e-3,
        /// Drop x from the observation.
        pub exclude_current_positions_from_observation: bool = true,
        /// MuJoCo steps (0.002 s each) per env step.
        pub frame_skip: usize = 4,
    }
}

impl Locomotion for HopperConfig {
    const ID: &'static str = "Hopper-v5";
    const MODEL_FILE: &'static str = "hopper.xml";
    const LEFT_LEG: bool = false;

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
        let (qpos, qvel) = (sim.data().qpos(), sim.data().qvel());
        let state_ok =
            qpos.iter().chain(qvel).skip(2).all(|&s| within(s, self.healthy_state_range));
        state_ok
            && within(qpos[1], self.healthy_z_range)
            && within(qpos[2], self.healthy_angle_range)
    }
}
