//! What Hopper-v5 and Walker2d-v5 share: observation, forward reward and control cost.

use crate::sim::Sim;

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
