//! Adam exactly as `torch.optim.Adam` (single-tensor CPU path, no weight decay, no amsgrad).
//!
//! Per tensor, with step count `t` kept per tensor as torch does:
//! ```text
//! t += 1
//! m  = m + (1 - beta1) * (g - m)            # exp_avg.lerp_(grad, 1 - beta1)
//! v  = beta2 * v + (1 - beta2) * g * g      # exp_avg_sq.mul_(beta2).addcmul_(grad, grad, 1 - beta2)
//! step_size = lr / (1 - beta1^t)
//! denom = sqrt(v) / sqrt(1 - beta2^t) + eps
//! p  = p - step_size * m / denom            # param.addcdiv_(exp_avg, denom, value=-step_size)
//! ```
//! Scalars are computed in f64 (as Python floats) and rounded to f32 once, as torch does.

use super::simd::multiversion;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// torch's default `betas=(0.9, 0.999)`.
pub const BETAS: (f64, f64) = (0.9, 0.999);
/// torch's default `eps=1e-8`.
pub const EPS: f64 = 1e-8;

/// Adam state for one network: first and second moments and a step count per tensor.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Adam {
    /// Learning rate.
    pub lr: f64,
    /// `exp_avg`, laid out as the network's flat parameters.
    pub m: Vec<f32>,
    /// `exp_avg_sq`, same layout.
    pub v: Vec<f32>,
    /// Step count of each tensor (torch keeps one per parameter tensor).
    pub steps: Vec<u64>,
    ranges: Vec<Range<usize>>,
}

impl Adam {
    /// Fresh state for parameters split into the given tensor ranges.
    pub fn new(lr: f64, ranges: Vec<Range<usize>>) -> Self {
        let n = ranges.iter().map(|r| r.end).max().unwrap_or(0);
        Adam { lr, m: vec![0.0; n], v: vec![0.0; n], steps: vec![0; ranges.len()], ranges }
    }

    /// Zero the moments and step counts (as creating a new torch optimizer).
    pub fn reset(&mut self) {
        self.m.fill(0.0);
        self.v.fill(0.0);
        self.steps.fill(0);
    }

    /// The flat range of each tensor.
    pub fn ranges(&self) -> &[Range<usize>] {
        &self.ranges
    }

    /// One Adam step on `params` with gradients `grads` (same flat layout).
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        for t in 0..self.ranges.len() {
            self.step_tensor(t, params, grads);
        }
    }

    /// One Adam step on tensor `t` alone (`params` and `grads` are the whole flat vectors).
    pub fn step_tensor(&mut self, t: usize, params: &mut [f32], grads: &[f32]) {
        assert!(
            params.len() == self.m.len() && grads.len() == self.m.len(),
            "Adam: parameter length"
        );
        let (beta1, beta2) = BETAS;
        self.steps[t] += 1;
        let step = self.steps[t] as f64;
        // As Python floats: `1 - beta ** step` (C pow), then rounded to f32 where torch does.
        let bc1 = 1.0 - beta1.powf(step);
        let bc2 = 1.0 - beta2.powf(step);
        let k = Scalars {
            step_size: -(self.lr / bc1) as f32,
            bc2_sqrt: bc2.sqrt() as f32,
            w1: (1.0 - beta1) as f32,
            b2: beta2 as f32,
            w2: (1.0 - beta2) as f32,
            eps: EPS as f32,
        };
        let r = self.ranges[t].clone();
        adam_update(
            &mut params[r.clone()],
            &grads[r.clone()],
            &mut self.m[r.clone()],
            &mut self.v[r],
            k,
        );
    }
}

#[derive(Clone, Copy)]
struct Scalars {
    step_size: f32,
    bc2_sqrt: f32,
    w1: f32,
    b2: f32,
    w2: f32,
    eps: f32,
}

multiversion! {
    fn adam_update(p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], k: Scalars) {
        let n = p.len();
        let (g, m, v) = (&g[..n], &mut m[..n], &mut v[..n]);
        for i in 0..n {
            let gi = g[i];
            let mi = m[i] + k.w1 * (gi - m[i]);
            let vi = v[i] * k.b2 + k.w2 * gi * gi;
            m[i] = mi;
            v[i] = vi;
            let denom = vi.sqrt() / k.bc2_sqrt + k.eps;
            p[i] += k.step_size * mi / denom;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_by_lr() {
        // After one step m_hat = g and v_hat = g^2, so p moves by lr * g / (|g| + eps).
        let mut adam = Adam::new(0.1, std::iter::once(0..2).collect());
        let mut p = vec![1.0f32, -1.0];
        adam.step(&mut p, &[0.5, -2.0]);
        assert!((p[0] - 0.9).abs() < 1e-6 && (p[1] + 0.9).abs() < 1e-6, "{p:?}");
        assert_eq!(adam.steps, vec![1]);
    }
}
