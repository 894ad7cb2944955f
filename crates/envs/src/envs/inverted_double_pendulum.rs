//! InvertedDoublePendulum-v5: a cart balancing two poles, one on top of the other.
//!
//! Constructor arguments: [`InvertedDoublePendulumConfig`] (`transfer-bench envs
//! InvertedDoublePendulum-v5` lists them with their defaults).
//!
//! Observation (9): cart x, sin and cos of both hinge angles, `clip(qvel, ±10)`,
//! `clip(qfrc_constraint[0], ±10)`. Action (1): cart force in [-1, 1].
//! Reward: `healthy_reward·alive − (0.01 x² + (y − 2)²) − (1e-3 v1² + 5e-3 v2²)` at the tip site.
//! Terminates when the tip's y <= 1.

use mujoco_rs::prelude::MjModel;
use rand_chacha::ChaCha8Rng;

use crate::changes::Param;
use crate::mujoco_env::Task;
use crate::noise;
use crate::sim::Sim;

tb_util::settings! {
    /// Constructor options of InvertedDoublePendulum-v5, with Gymnasium's defaults.
    #[serde(deny_unknown_fields)]
    pub struct InvertedDoublePendulumConfig {
        /// Reward per step while the tip is above y = 1.
        pub healthy_reward: f64 = 10.0,
        /// qpos U(-s, s), qvel N(0, 1) * s.
        pub reset_noise_scale: f64 = 0.1,
        /// MuJoCo steps (0.01 s each) per env step.
        pub frame_skip: usize = 5,
    }
}

impl Task for InvertedDoublePendulumConfig {
    const ID: &'static str = "InvertedDoublePendulum-v5";
    const MODEL_FILE: &'static str = "inverted_double_pendulum.xml";

    fn params() -> Vec<Param> {
        super::inverted_pendulum::pendulum_params(true)
    }

    fn frame_skip(&self) -> usize {
        self.frame_skip
    }

    fn obs_dim(&self, _model: &MjModel) -> usize {
        9
    }

    fn observe(&self, sim: &Sim, out: &mut Vec<f64>) {
        let d = sim.data();
        let qpos = d.qpos();
        out.clear();
        out.push(qpos[0]);
        out.extend(qpos[1..].iter().map(|q| q.sin()));
        out.extend(qpos[1..].iter().map(|q| q.cos()));
        out.extend(d.qvel().iter().map(|v| v.clamp(-10.0, 10.0)));
        out.push(d.qfrc_constraint()[0].clamp(-10.0, 10.0));
    }

    fn reset_state(&self, sim: &Sim, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
        let qpos = noise::uniform(rng, &sim.init_qpos, self.reset_noise_scale);
        let qvel = noise::normal(rng, &sim.init_qvel, self.reset_noise_scale);
        (qpos, qvel)
    }

    fn step(&self, sim: &mut Sim, action: &[f64]) -> (f64, bool) {
        sim.do_simulation(action);
        let d = sim.data();
        let [x, _, y] = d.site_xpos()[0];
        let terminated = y <= 1.0;
        let (v1, v2) = (d.qvel()[1], d.qvel()[2]);
        let dist_penalty = 0.01 * (x * x) + (y - 2.0) * (y - 2.0);
        let vel_penalty = 1e-3 * (v1 * v1) + 5e-3 * (v2 * v2);
        let alive_bonus = if terminated { 0.0 } else { self.healthy_reward };
        (alive_bonus - dist_penalty - vel_penalty, terminated)
    }
}
