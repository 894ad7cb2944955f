//! Reset noise as Gymnasium's envs draw it (same distributions; the bits differ from NumPy's).
//!
//! The envs crate keeps `rand`'s samplers rather than `tb_util::rng`'s (the agents' and the
//! statistics'): it stands alone as a MuJoCo gym, and switching would change every reset, and
//! so every result recorded so far.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::sim::Sim;

/// `base + U(-scale, scale)` per element, as `np_random.uniform(low=-scale, high=scale)`.
pub fn uniform(rng: &mut ChaCha8Rng, base: &[f64], scale: f64) -> Vec<f64> {
    base.iter().map(|b| b + (-scale + 2.0 * scale * rng.random::<f64>())).collect()
}

/// `init + U(-scale, scale)` for both qpos and qvel, drawn in that order.
pub fn uniform_state(rng: &mut ChaCha8Rng, sim: &Sim, scale: f64) -> (Vec<f64>, Vec<f64>) {
    let qpos = uniform(rng, &sim.init_qpos, scale);
    let qvel = uniform(rng, &sim.init_qvel, scale);
    (qpos, qvel)
}

/// `base + N(0, 1) * scale` per element, as `np_random.standard_normal(n) * scale`.
pub fn normal(rng: &mut ChaCha8Rng, base: &[f64], scale: f64) -> Vec<f64> {
    base.iter().map(|b| b + rng.sample::<f64, _>(StandardNormal) * scale).collect()
}
