//! Walker2d-v5: a two-legged robot that learns to walk forward.
//!
//! | constructor argument | default | meaning |
//! |---|---|---|
//! | `forward_reward_weight` | 1.0 | weight of the forward velocity |
//! | `ctrl_cost_weight` | 1e-3 | weight of `sum(a²)` |
//! | `healthy_reward` | 1.0 | reward per step while healthy |
//! | `terminate_when_unhealthy` | true | end the episode when unhealthy |
//! | `healthy_z_range` | (0.8, 2.0) | bounds on the torso height `qpos[1]` |
//! | `healthy_angle_range` | (-1, 1) | bounds on the torso angle `qpos[2]` |
//! | `reset_noise_scale` | 5e-3 | qpos and qvel start at init + U(-s, s) |
//! | `exclude_current_positions_from_observation` | true | drop x from the observation |
//! | `frame_skip` | 4 | MuJoCo steps (0.002 s each) per env step |
//!
//! Observation (17): `qpos[1:]`, `clip(qvel, ±10)`. Action (6): torques in [-1, 1].
//! Reward: `forward_reward_weight·ẋ + healthy_reward·healthy − ctrl_cost_weight·Σa²`.
//! All bounds are strict (`low < v < high`).

use serde::{Deserialize, Serialize};

use super::locomotion::{within, Common, Locomotion};
use crate::sim::Sim;

/// Constructor options of Walker2d-v5, with Gymnasium's defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Walker2dConfig {
    /// Weight of the forward velocity in the reward.
    pub forward_reward_weight: f64,
    /// Weight of the control cost `sum(a²)`.
    pub ctrl_cost_weight: f64,
    /// Reward per step while healthy.
    pub healthy_reward: f64,
    /// End the episode when the robot is unhealthy.
    pub terminate_when_unhealthy: bool,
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

impl Default for Walker2dConfig {
    fn default() -> Self {
        Self {
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 1e-3,
            healthy_reward: 1.0,
            terminate_when_unhealthy: true,
            healthy_z_range: (0.8, 2.0),
            healthy_angle_range: (-1.0, 1.0),
            reset_noise_scale: 5e-3,
            exclude_current_positions_from_observation: true,
            frame_skip: 4,
        }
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
