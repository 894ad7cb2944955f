//! InvertedPendulum-v5: a cart on a rail balancing a pole.
//!
//! Constructor arguments: [`InvertedPendulumConfig`] (`transfer-bench envs InvertedPendulum-v5`
//! lists them with their defaults).
//!
//! Observation (4): `qpos` (cart x, pole angle), `qvel`. Action (1): cart force in [-3, 3].
//! Reward: 1 per step. Terminates when an observation is non-finite or |angle| > 0.2.

use mujoco_rs::prelude::MjModel;
use rand_chacha::ChaCha8Rng;

use crate::changes::{Param, Segment};
use crate::mujoco_env::Task;
use crate::noise;
use crate::sim::Sim;

tb_util::settings! {
    /// Constructor options of InvertedPendulum-v5, with Gymnasium's defaults.
    #[serde(deny_unknown_fields)]
    pub struct InvertedPendulumConfig {
        /// qpos and qvel start at U(-s, s).
        pub reset_noise_scale: f64 = 0.01,
        /// MuJoCo steps (0.02 s each) per env step.
        pub frame_skip: usize = 2,
    }
}

impl Task for InvertedPendulumConfig {
    const ID: &'static str = "InvertedPendulum-v5";
    const MODEL_FILE: &'static str = "inverted_pendulum.xml";

    fn params() -> Vec<Param> {
        pendulum_params(false)
    }

    fn frame_skip(&self) -> usize {
        self.frame_skip
    }

    fn obs_dim(&self, model: &MjModel) -> usize {
        (model.ffi().nq + model.ffi().nv) as usize
    }

    fn observe(&self, sim: &Sim, out: &mut Vec<f64>) {
        out.clear();
        out.extend_from_slice(sim.data().qpos());
        out.extend_from_slice(sim.data().qvel());
    }

    fn reset_state(&self, sim: &Sim, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
        noise::uniform_state(rng, sim, self.reset_noise_scale)
    }

    fn step(&self, sim: &mut Sim, action: &[f64]) -> (f64, bool) {
        sim.do_simulation(action);
        let d = sim.data();
        let finite = d.qpos().iter().chain(d.qvel()).all(|v| v.is_finite());
        let terminated = !finite || d.qpos()[1].abs() > 0.2;
        (if terminated { 0.0 } else { 1.0 }, terminated)
    }
}

/// The parameters of InvertedPendulum-v5, and with `double` of InvertedDoublePendulum-v5.
pub(crate) fn pendulum_params(double: bool) -> Vec<Param> {
    let poles: &[&str] = if double { &["pole2"] } else { &[] };
    let mut v = vec![
        Param::mass("pole", "pole", "cpole"),
        Param::length("pole", "cpole", Segment::FromTo, poles, &[], "the hinge end"),
        Param::mass("cart", "cart", "cart"),
        Param::damping("hinge", "hinge"),
    ];
    if double {
        v.push(Param::mass("pole2", "pole2", "cpole2"));
        v.push(Param::length("pole2", "cpole2", Segment::FromTo, &[], &["tip"], "the hinge end"));
        v.push(Param::damping("hinge2", "hinge2"));
    }
    v.push(Param::gravity());
    v
}
