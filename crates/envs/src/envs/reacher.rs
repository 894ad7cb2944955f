//! Reacher-v5: a two-link arm that learns to put its fingertip on a random target.
//!
//! Constructor arguments: [`ReacherConfig`] (`transfer-bench envs Reacher-v5` lists them with their
//! defaults).
//!
//! Episodes are truncated after 50 steps (Gymnasium's registration).
//!
//! Observation (10): `cos(qpos[:2])`, `sin(qpos[:2])`, `qpos[2:]` (the target), `qvel[:2]`,
//! `(fingertip − target)[:2]`. Action (2): torques in [-1, 1]. Reward, after the step:
//! `−reward_dist_weight·‖fingertip − target‖ − reward_control_weight·Σa²`. Never terminates.
//! Reset: qpos at init + U(-0.1, 0.1), the target drawn from U(-0.2, 0.2)² until within 0.2 of
//! the centre, qvel at init + U(-0.005, 0.005) with the target's set to 0.

use mujoco_rs::prelude::{MjModel, MjtObjBase};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::changes::{Param, Segment};
use crate::mujoco_env::Task;
use crate::noise;
use crate::numpy;
use crate::sim::Sim;

tb_util::settings! {
    /// Constructor options of Reacher-v5, with Gymnasium's defaults.
    #[serde(deny_unknown_fields)]
    pub struct ReacherConfig {
        /// Weight of the fingertip-target distance.
        pub reward_dist_weight: f64 = 1.0,
        /// Weight of `sum(a²)`.
        pub reward_control_weight: f64 = 1.0,
        /// MuJoCo steps (0.01 s each) per env step.
        pub frame_skip: usize = 2,
    }
}

/// `fingertip − target` (body frame positions, as Gymnasium's `get_body_com`).
fn tip_to_target(sim: &Sim) -> [f64; 3] {
    let m = sim.model();
    let id = |name: &str| m.name_to_id(MjtObjBase::mjOBJ_BODY, name).expect("reacher body");
    let x = sim.data().xpos();
    let (f, t) = (x[id("fingertip")], x[id("target")]);
    [f[0] - t[0], f[1] - t[1], f[2] - t[2]]
}

impl Task for ReacherConfig {
    const ID: &'static str = "Reacher-v5";
    const MODEL_FILE: &'static str = "reacher.xml";
    const MAX_EPISODE_STEPS: u32 = 50; // Gymnasium registers Reacher-v5 with max_episode_steps=50

    fn params() -> Vec<Param> {
        let mut v = vec![
            Param::mass("link0", "body0", "link0"),
            Param::length("link0", "link0", Segment::FromTo, &["body1"], &[], "the shoulder end"),
            Param::mass("link1", "body1", "link1"),
            Param::length("link1", "link1", Segment::FromTo, &["fingertip"], &[], "the elbow end"),
        ];
        v.extend(Param::joints(&["joint0", "joint1"]));
        v
    }

    fn frame_skip(&self) -> usize {
        self.frame_skip
    }

    fn obs_dim(&self, _model: &MjModel) -> usize {
        10
    }

    fn observe(&self, sim: &Sim, out: &mut Vec<f64>) {
        let d = sim.data();
        let (q, v) = (d.qpos(), d.qvel());
        out.clear();
        out.extend(q[..2].iter().map(|t| t.cos()));
        out.extend(q[..2].iter().map(|t| t.sin()));
        out.extend_from_slice(&q[2..]);
        out.extend_from_slice(&v[..2]);
        out.extend_from_slice(&tip_to_target(sim)[..2]);
    }

    fn reset_state(&self, sim: &Sim, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
        let mut qpos = noise::uniform(rng, &sim.init_qpos, 0.1);
        let goal = loop {
            let g = [uniform(rng, 0.2), uniform(rng, 0.2)];
            if (g[0] * g[0] + g[1] * g[1]).sqrt() < 0.2 {
                break g;
            }
        };
        let n = qpos.len();
        qpos[n - 2..].copy_from_slice(&goal);
        let mut qvel = noise::uniform(rng, &sim.init_qvel, 0.005);
        let n = qvel.len();
        qvel[n - 2..].fill(0.0);
        (qpos, qvel)
    }

    fn step(&self, sim: &mut Sim, action: &[f64]) -> (f64, bool) {
        sim.do_simulation(action);
        let v = tip_to_target(sim);
        // np.linalg.norm of 3 values: sqrt of the left-to-right sum of squares.
        let dist = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let reward_dist = -dist * self.reward_dist_weight;
        let reward_ctrl = -numpy::sum_of_squares(action) * self.reward_control_weight;
        (reward_dist + reward_ctrl, false)
    }
}

/// U(-s, s), as `np_random.uniform(low=-s, high=s)` draws it.
fn uniform(rng: &mut ChaCha8Rng, s: f64) -> f64 {
    -s + 2.0 * s * rng.random::<f64>()
}
