//! Ant-v5: a four-legged robot that learns to walk forward.
//!
//! Constructor arguments: [`AntConfig`] (`transfer-bench envs Ant-v5` lists them with their
//! defaults).
//!
//! Observation (105): `qpos[2:]`, `qvel`, `clip(cfrc_ext[1:])` (13 bodies × 6). Action (8):
//! torques in [-1, 1]. Reward: `forward_reward_weight·ẋ + healthy_reward·healthy −
//! ctrl_cost_weight·Σa² − contact_cost_weight·Σ clip(cfrc_ext)²` (sums as NumPy's).
//! Healthy: the state is finite and `qpos[2]` is within `healthy_z_range`.

use mujoco_rs::prelude::MjModel;
use rand_chacha::ChaCha8Rng;

use crate::changes::{Param, Segment};
use crate::mujoco_env::Task;
use crate::noise;
use crate::numpy;
use crate::sim::Sim;

tb_util::settings! {
    /// Constructor options of Ant-v5, with Gymnasium's defaults.
    #[serde(deny_unknown_fields)]
    pub struct AntConfig {
        /// Weight of the forward velocity of the main body.
        pub forward_reward_weight: f64 = 1.0,
        /// Weight of `sum(a²)`.
        pub ctrl_cost_weight: f64 = 0.5,
        /// Weight of `sum(clip(cfrc_ext)²)`.
        pub contact_cost_weight: f64 = 5e-4,
        /// Reward per step while healthy.
        pub healthy_reward: f64 = 1.0,
        /// Body whose x velocity is rewarded (1: the torso).
        pub main_body: usize = 1,
        /// End the episode when unhealthy.
        pub terminate_when_unhealthy: bool = true,
        /// Bounds on the torso height `qpos[2]`, inclusive.
        pub healthy_z_range: (f64, f64) = (0.2, 1.0),
        /// Clip of the contact forces.
        pub contact_force_range: (f64, f64) = (-1.0, 1.0),
        /// qpos starts at init + U(-s, s), qvel at init + s·N(0, 1).
        pub reset_noise_scale: f64 = 0.1,
        /// Drop x and y from the observation.
        pub exclude_current_positions_from_observation: bool = true,
        /// Append the clipped contact forces of every body but the world.
        pub include_cfrc_ext_in_observation: bool = true,
        /// MuJoCo steps (0.01 s each) per env step.
        pub frame_skip: usize = 5,
    }
}

impl AntConfig {
    /// `np.clip(cfrc_ext, low, high)`, flattened (every body, the world's included).
    fn contact_forces(&self, sim: &Sim) -> Vec<f64> {
        let (lo, hi) = self.contact_force_range;
        // np.clip keeps NaN (f64::max would turn it into `lo`).
        sim.data()
            .cfrc_ext()
            .iter()
            .flatten()
            .map(|&f| if f.is_nan() { f } else { f.max(lo).min(hi) })
            .collect()
    }

    fn is_healthy(&self, sim: &Sim) -> bool {
        let d = sim.data();
        let finite = d.qpos().iter().chain(d.qvel()).all(|v| v.is_finite());
        let (lo, hi) = self.healthy_z_range;
        finite && lo <= d.qpos()[2] && d.qpos()[2] <= hi
    }
}

impl Task for AntConfig {
    const ID: &'static str = "Ant-v5";
    const MODEL_FILE: &'static str = "ant.xml";

    fn params() -> Vec<Param> {
        let mut v = vec![Param::mass("torso", "torso", "torso_geom")];
        let ankles =
            ["left_ankle_geom", "right_ankle_geom", "third_ankle_geom", "fourth_ankle_geom"];
        for (i, geom) in ankles.iter().enumerate() {
            let name = format!("ankle_{}", i + 1);
            v.push(Param::length(&name, geom, Segment::FromTo, &[], &[], "the ankle joint"));
        }
        v.extend(Param::joints(&[
            "hip_1", "ankle_1", "hip_2", "ankle_2", "hip_3", "ankle_3", "hip_4", "ankle_4",
        ]));
        v.extend([Param::friction(), Param::gravity()]);
        v
    }

    fn frame_skip(&self) -> usize {
        self.frame_skip
    }

    fn obs_dim(&self, model: &MjModel) -> usize {
        let f = model.ffi();
        let skip = 2 * usize::from(self.exclude_current_positions_from_observation);
        let forces =
            if self.include_cfrc_ext_in_observation { 6 * (f.nbody as usize - 1) } else { 0 };
        (f.nq + f.nv) as usize - skip + forces
    }

    fn observe(&self, sim: &Sim, out: &mut Vec<f64>) {
        let d = sim.data();
        out.clear();
        out.extend_from_slice(
            &d.qpos()[2 * usize::from(self.exclude_current_positions_from_observation)..],
        );
        out.extend_from_slice(d.qvel());
        if self.include_cfrc_ext_in_observation {
            out.extend_from_slice(&self.contact_forces(sim)[6..]);
        }
    }

    fn reset_state(&self, sim: &Sim, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
        let qpos = noise::uniform(rng, &sim.init_qpos, self.reset_noise_scale);
        let qvel = noise::normal(rng, &sim.init_qvel, self.reset_noise_scale);
        (qpos, qvel)
    }

    fn step(&self, sim: &mut Sim, action: &[f64]) -> (f64, bool) {
        let before = sim.data().xpos()[self.main_body][0];
        sim.do_simulation(action);
        let after = sim.data().xpos()[self.main_body][0];
        let x_velocity = (after - before) / sim.dt();
        let healthy = self.is_healthy(sim);
        let forward = x_velocity * self.forward_reward_weight;
        let healthy_reward = if healthy { self.healthy_reward } else { 0.0 };
        let rewards = forward + healthy_reward;
        let ctrl = self.ctrl_cost_weight * numpy::sum_of_squares(action);
        let contact = self.contact_cost_weight * numpy::sum_of_squares(&self.contact_forces(sim));
        (rewards - (ctrl + contact), !healthy && self.terminate_when_unhealthy)
    }
}
