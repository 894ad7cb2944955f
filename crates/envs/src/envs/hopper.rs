//! Hopper-v5: a one-legged robot that learns to hop forward.
//!
//! | constructor argument | default | meaning |
//! |---|---|---|
//! | `forward_reward_weight` | 1.0 | weight of the forward velocity |
//! | `ctrl_cost_weight` | 1e-3 | weight of `sum(a²)` |
//! | `healthy_reward` | 1.0 | reward per step while healthy |
//! | `terminate_when_unhealthy` | true | end the episode when unhealthy |
//! | `healthy_state_range` | (-100, 100) | bounds on `state_vector()[2:]` |
//! | `healthy_z_range` | (0.7, inf) | bounds on the torso height `qpos[1]` |
//! | `healthy_angle_range` | (-0.2, 0.2) | bounds on the torso angle `qpos[2]` |
//! | `reset_noise_scale` | 5e-3 | qpos and qvel start at init + U(-s, s) |
//! | `exclude_current_positions_from_observation` | true | drop x from the observation |
//! | `frame_skip` | 4 | MuJoCo steps (0.002 s each) per env step |
//!
//! Observation (11): `qpos[1:]`, `clip(qvel, ±10)`. Action (3): torques in [-1, 1].
//! Reward: `forward_reward_weight·ẋ + healthy_reward·healthy − ctrl_cost_weight·Σa²`.
//! All bounds are strict (`low < v < high`).

use serde::{Deserialize, Serialize};

use super::locomotion::{within, Common, Locomotion};
use crate::sim::Sim;

/// Constructor options of Hopper-v5, with Gymnasium's defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HopperConfig {
    /// Weight of the forward velocity in the reward.
    pub forward_reward_weight: f64,
    /// Weight of the control cost `sum(a²)`.
    pub ctrl_cost_weight: f64,
    /// Reward per step while healthy.
    pub healthy_reward: f64,
    /// End the episode when the robot is unhealthy.
    pub terminate_when_unhealthy: bool,
    /// Bounds on every element of `state_vector()[2:]`.
    pub healthy_state_range: (f64, f64),
    /// Bounds on the torso height `qpos[1]`.
    pub healthy_z_range: (f64, f64),
    /// Bounds on the torso angle `qpos[2]`.
    pub healthy_angle_range: (f64, f64),
    /// Scale of the uniform reset noise.
    pub reset_noise_scale: f64,
    /// Drop the x position from the observation.
    pub exclude_current_positions_from_observation: bool,
    /// MuJoCo steps per env step.
    pub frame_skip: usize,
}

impl Default for HopperConfig {
    fn default() -> Self {
        Self {
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 1e-3,
            healthy_reward: 1.0,
            terminate_when_unhealthy: true,
            healthy_state_range: (-100.0, 100.0),
            healthy_z_range: (0.7, f64::INFINITY),
            healthy_angle_range: (-0.2, 0.2),
            reset_noise_scale: 5e-3,
            exclude_current_positions_from_observation: true,
            frame_skip: 4,
        }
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
