//! What Hopper-v5 and Walker2d-v5 share: observation, reset noise, forward reward and
//! control cost. Each implements [`Locomotion`]; the [`Task`] impl is common.

use mujoco_rs::prelude::MjModel;
use rand_chacha::ChaCha8Rng;

use crate::changes::{Param, Segment};
use crate::mujoco_env::Task;
use crate::noise;
use crate::sim::Sim;

/// The reward and reset options that Hopper and Walker2d share.
pub struct Common {
    pub forward_reward_weight: f64,
    pub ctrl_cost_weight: f64,
    pub healthy_reward: f64,
    pub terminate_when_unhealthy: bool,
    pub reset_noise_scale: f64,
    pub exclude_x: bool,
    pub frame_skip: usize,
}

/// A planar walker: its registration, shared options and health check.
pub trait Locomotion:
    tb_util::settings::Settings
    + Clone
    + std::fmt::Debug
    + PartialEq
    + serde::de::DeserializeOwned
    + Send
    + Sync
    + 'static
{
    /// Gymnasium id.
    const ID: &'static str;
    /// Gymnasium's model file.
    const MODEL_FILE: &'static str;
    /// Whether it has a left leg too (Walker2d) or one leg (Hopper).
    const LEFT_LEG: bool;
    /// The shared options.
    fn common(&self) -> Common;
    /// Gymnasium's `is_healthy`, after the step.
    fn is_healthy(&self, sim: &Sim) -> bool;
}

impl<L: Locomotion> Task for L {
    const ID: &'static str = L::ID;
    const MODEL_FILE: &'static str = L::MODEL_FILE;

    fn params() -> Vec<Param> {
        walker_params(L::LEFT_LEG)
    }

    fn frame_skip(&self) -> usize {
        self.common().frame_skip
    }

    fn obs_dim(&self, model: &MjModel) -> usize {
        (model.ffi().nq + model.ffi().nv) as usize - usize::from(self.common().exclude_x)
    }

    fn observe(&self, sim: &Sim, out: &mut Vec<f64>) {
        observe(sim, self.common().exclude_x, out);
    }

    fn reset_state(&self, sim: &Sim, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
        noise::uniform_state(rng, sim, self.common().reset_noise_scale)
    }

    fn step(&self, sim: &mut Sim, action: &[f64]) -> (f64, bool) {
        let c = self.common();
        let x_velocity = step_x_velocity(sim, action);
        let healthy = self.is_healthy(sim);
        let healthy_reward = if healthy { c.healthy_reward } else { 0.0 };
        let rewards = c.forward_reward_weight * x_velocity + healthy_reward;
        let reward = rewards - control_cost(c.ctrl_cost_weight, action);
        (reward, !healthy && c.terminate_when_unhealthy)
    }
}

/// `qpos` (without x when `exclude_x`), then `clip(qvel, ±10)`.
pub fn observe(sim: &Sim, exclude_x: bool, out: &mut Vec<f64>) {
    let d = sim.data();
    out.clear();
    out.extend_from_slice(&d.qpos()[usize::from(exclude_x)..]);
    out.extend(d.qvel().iter().map(|v| v.clamp(-10.0, 10.0)));
}

/// `ctrl_cost_weight * sum(a²)`, summed in order as NumPy does for short arrays.
pub fn control_cost(weight: f64, action: &[f64]) -> f64 {
    weight * action.iter().fold(0.0, |s, a| s + a * a)
}

/// Steps the simulation and returns the forward velocity of the root (x), as Gymnasium:
/// `(x_after - x_before) / dt`.
pub fn step_x_velocity(sim: &mut Sim, action: &[f64]) -> f64 {
    let before = sim.data().qpos()[0];
    sim.do_simulation(action);
    let after = sim.data().qpos()[0];
    (after - before) / sim.dt()
}

/// `low < x < high`, false for NaN.
pub fn within(x: f64, (low, high): (f64, f64)) -> bool {
    low < x && x < high
}

/// The parameters of Hopper-v5, and with `left` of Walker2d-v5: each link's mass and length,
/// each joint's damping and gear, friction and gravity.
fn walker_params(left: bool) -> Vec<Param> {
    let top = Segment::FixedEnd { axis: 2, sign: -1.0 };
    let thighs: &[&str] = if left { &["thigh", "thigh_left"] } else { &["thigh"] };
    let mut v = vec![
        Param::mass("torso", "torso", "torso_geom"),
        Param::length(
            "torso",
            "torso_geom",
            Segment::Centred { axis: 2, sign: -1.0 },
            thighs,
            &[],
            "the centre",
        ),
    ];
    let sides: &[&str] = if left { &["", "_left"] } else { &[""] };
    for s in sides {
        let (thigh, leg, foot) = (format!("thigh{s}"), format!("leg{s}"), format!("foot{s}"));
        let geom = |l: &str| format!("{l}_geom");
        v.push(Param::mass(&thigh, &thigh, &geom(&thigh)));
        v.push(Param::length(&thigh, &geom(&thigh), top.clone(), &[&leg], &[], "the hip end"));
        v.push(Param::mass(&leg, &leg, &geom(&leg)));
        v.push(Param::length(&leg, &geom(&leg), top.clone(), &[&foot], &[], "the knee end"));
        v.push(Param::mass(&foot, &foot, &geom(&foot)));
        let heel = Segment::FixedEnd { axis: 0, sign: 1.0 };
        v.push(Param::length(&foot, &geom(&foot), heel, &[], &[], "the heel"));
    }
    for s in sides {
        for l in ["thigh", "leg", "foot"] {
            let link = format!("{l}{s}");
            v.push(Param::damping(&link, &format!("{l}{s}_joint")));
            v.push(Param::gear(&link, &format!("{l}{s}_joint")));
        }
    }
    v.extend([Param::friction(), Param::gravity()]);
    v
}
