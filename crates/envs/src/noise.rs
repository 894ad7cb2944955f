//! Reset noise as Gymnasium's envs draw it (same distributions; the bits differ from NumPy's).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// `base + U(-scale, scale)` per element, as `np_random.uniform(low=-scale, high=scale)`.
pub fn uniform(rng: &mut ChaCha8Rng, base: &[f64], scale: f64) -> Vec<f64> {
    base.iter()
        .map(|b| b + (-scale + 2.0 * scale * rng.random::<f64>()))
        .collect()
}

/// `base + N(0, 1) * scale` per element, as `np_random.standard_normal(n) * scale`.
pub fn normal(rng: &mut ChaCha8Rng, base: &[f64], scale: f64) -> Vec<f64> {
    base.iter()
        .map(|b| b + rng.sample::<f64, _>(StandardNormal) * scale)
        .collect()
}
