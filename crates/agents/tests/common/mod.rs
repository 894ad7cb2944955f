//! Helpers shared by the integration tests.
#![allow(dead_code)]

use tb_agents::rng::{seeded, standard_normal, uniform};
use tb_agents::{Agent, ReplayBuffer};

/// A buffer of `n` synthetic transitions with smooth, bounded values.
pub fn synthetic_buffer(obs_dim: usize, act_dim: usize, n: usize, seed: u64) -> ReplayBuffer {
    let mut rng = seeded(seed);
    let mut buf = ReplayBuffer::new(obs_dim, act_dim, None);
    for _ in 0..n {
        let obs: Vec<f64> = (0..obs_dim).map(|_| standard_normal(&mut rng)).collect();
        let act: Vec<f64> = (0..act_dim).map(|_| uniform(&mut rng, -1.0, 1.0)).collect();
        let next: Vec<f64> =
            obs.iter().map(|o| 0.9 * o + 0.1 * standard_normal(&mut rng)).collect();
        let r = -obs[0].abs() - 0.1 * act[0] * act[0];
        buf.add(&obs, &act, r, &next, uniform(&mut rng, 0.0, 1.0) < 0.02);
    }
    buf
}

/// Every parameter of every network, flattened in name order.
pub fn all_params(agent: &dyn Agent) -> Vec<(String, Vec<u32>)> {
    agent
        .params()
        .into_iter()
        .map(|t| (t.name, t.data.iter().map(|v| v.to_bits()).collect()))
        .collect()
}
