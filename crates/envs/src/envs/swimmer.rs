//! Swimmer-v5: a three-link robot in a viscous fluid that learns to swim forward.
//!
//! | constructor argument | default | meaning |
//! |---|---|---|
//! | `forward_reward_weight` | 1.0 | weight of the forward velocity |
//! | `ctrl_cost_weight` | 1e-4 | weight of `sum(a²)` |
//! | `reset_noise_scale` | 0.1 | qpos and qvel start at init + U(-s, s) |
//! | `exclude_current_positions_from_observation` | true | drop x and y from the observation |
//! | `frame_skip` | 4 | MuJoCo steps (0.01 s each) per env step |
//!
//! Observation (8): `qpos[2:]`, `qvel`. Action (2): torques in [-1, 1].
//! Reward: `forward_reward_weight·ẋ − ctrl_cost_weight·Σa²`. Never terminates.

use mujoco_rs::prelude::MjModel;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::locomotion::step_x_velocity;
use crate::changes::Param;
use crate::mujoco_env::Task;
use crate::noise;
use crate::numpy;
use crate::sim::Sim;

/// Constructor options of Swimmer-v5, with Gymnasium's defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SwimmerConfig {
    /// Weight of the forward velocity in the reward.
    pub forward_reward_weight: f64,
    /// Weight of the control cost `sum(a²)`.
    pub ctrl_cost_weight: f64,
    /// Scale of the uniform reset noise on qpos and qvel.
    pub reset_noise_scale: f64,
    /// Drop the x and y position from the observation.
    pub exclude_current_positions_from_observation: bool,
    /// MuJoCo steps per env step.
    pub frame_skip: usize,
}

impl Default for SwimmerConfig {
    fn default() -> Self {
        Self {
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 1e-4,
            reset_noise_scale: 0.1,
            exclude_current_positions_from_observation: true,
            frame_skip: 4,
        }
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
