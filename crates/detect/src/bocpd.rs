//! Bayesian online change-point detection (Adams and MacKay, "Bayesian Online Changepoint
//! Detection", 2007), for Gaussian scores of unknown mean and precision.
//!
//! The posterior over the run length `r` (scores since the last change) is updated with each
//! score: every run grows with probability `1 - H` times the score's predictive density under
//! that run's Normal-Gamma posterior (a Student t), or restarts with probability `H`, the
//! constant hazard `1 / lambda`. An alarm when, `window` or more scores after the last
//! restart, the posterior puts more than `p` on runs shorter than `window`: the scores
//! since then fit a new segment better than the old one. Runs longer than `max_run` are
//! merged into it (their parameters barely move), which bounds the cost per score.
//!
//! The `changepoint` crate implements the same recursion; it is not used because it brings
//! `nalgebra`, `ndarray`, `rayon` and `rv`, and a checkpointed run needs the state serialisable
//! and resettable, which it is here in a few lines.

use serde::{Deserialize, Serialize};

use crate::special::ln_gamma;
use crate::Rule;

/// Normal-Gamma prior: mean 0 with pseudo-count 1, precision Gamma(1, 1); the scores are
/// standardised, so a unit prior is weak.
const PRIOR: Suff = Suff { mu: 0.0, kappa: 1.0, alpha: 1.0, beta: 1.0 };
const MAX_RUN: usize = 1000;

/// The Normal-Gamma posterior of one run length.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct Suff {
    mu: f64,
    kappa: f64,
    alpha: f64,
    beta: f64,
}

impl Suff {
    /// `ln p(x)` under the posterior predictive: Student t with `2α` degrees of freedom,
    /// location `μ`, squared scale `β(κ + 1) / (ακ)`.
    fn ln_predictive(&self, x: f64) -> f64 {
        let nu = 2.0 * self.alpha;
        let scale2 = self.beta * (self.kappa + 1.0) / (self.alpha * self.kappa);
        let z2 = (x - self.mu) * (x - self.mu) / scale2;
        ln_gamma((nu + 1.0) / 2.0)
            - ln_gamma(nu / 2.0)
            - 0.5 * (nu * std::f64::consts::PI * scale2).ln()
            - (nu + 1.0) / 2.0 * (1.0 + z2 / nu).ln()
    }

    fn updated(&self, x: f64) -> Suff {
        Suff {
            mu: (self.kappa * self.mu + x) / (self.kappa + 1.0),
            kappa: self.kappa + 1.0,
            alpha: self.alpha + 0.5,
            beta: self.beta
                + self.kappa * (x - self.mu) * (x - self.mu) / (2.0 * (self.kappa + 1.0)),
        }
    }
}

/// Bayesian online change-point detection with hazard `1 / lambda`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bocpd {
    lambda: f64,
    p: f64,
    window: usize,
    /// `probs[r]`: posterior probability of run length `r`.
    probs: Vec<f64>,
    suff: Vec<Suff>,
    seen: usize,
}

impl Bocpd {
    /// A detector expecting a change every `lambda` scores, alarming when the posterior puts
    /// more than `p` on runs shorter than `window`.
    pub fn new(lambda: f64, p: f64, window: usize) -> Self {
        Self { lambda, p, window, probs: vec![1.0], suff: vec![PRIOR], seen: 0 }
    }

    /// The posterior over run lengths after the last score (`[r]` = P(run length r)).
    pub fn run_length_posterior(&self) -> &[f64] {
        &self.probs
    }

    fn short_run_mass(&self) -> f64 {
        self.probs.iter().take(self.window).sum()
    }
}

impl Rule for Bocpd {
    fn update(&mut self, x: f64) -> bool {
        if !x.is_finite() {
            return false;
        }
        let h = 1.0 / self.lambda;
        let pred: Vec<f64> = self.suff.iter().map(|s| s.ln_predictive(x)).collect();
        // Scale by the largest predictive before exponentiating, so no run underflows alone.
        let top = pred.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let weighted: Vec<f64> =
            self.probs.iter().zip(&pred).map(|(p, l)| p * (l - top).exp()).collect();
        let mut probs = Vec::with_capacity(weighted.len() + 1);
        probs.push(weighted.iter().sum::<f64>() * h);
        probs.extend(weighted.iter().map(|w| w * (1.0 - h)));
        let mut suff = Vec::with_capacity(self.suff.len() + 1);
        suff.push(PRIOR);
        suff.extend(self.suff.iter().map(|s| s.updated(x)));
        if probs.len() > MAX_RUN {
            let tail = probs.pop().unwrap();
            suff.pop();
            *probs.last_mut().unwrap() += tail;
        }
        let total: f64 = probs.iter().sum();
        probs.iter_mut().for_each(|p| *p /= total);
        self.probs = probs;
        self.suff = suff;
        self.seen += 1;
        if self.seen > self.window && self.short_run_mass() > self.p {
            self.reset();
            return true;
        }
        false
    }

    fn statistic(&self) -> f64 {
        if self.seen > self.window {
            self.short_run_mass()
        } else {
            0.0
        }
    }

    fn reset(&mut self) {
        *self = Self::new(self.lambda, self.p, self.window);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_score_splits_by_the_hazard() {
        // With one run (r = 0) before the first score, the predictive cancels:
        // P(r = 0) = H, P(r = 1) = 1 - H.
        let mut b = Bocpd::new(4.0, 0.5, 2);
        assert!(!b.update(0.3));
        let post = b.run_length_posterior();
        assert!((post[0] - 0.25).abs() < 1e-15 && (post[1] - 0.75).abs() < 1e-15);
    }

    #[test]
    fn second_score_hand_computed() {
        // After x1 = 1: run 0 has the prior (t_2(0, 2)); run 1 has μ = 1/2, κ = 2, α = 3/2,
        // β = 1 + 1·1/4 = 5/4, so a t_3 with squared scale (5/4)(3)/(3/2 · 2) = 5/4.
        // x2 = 1: t_2(0, 2) density = Γ(3/2)/(Γ(1) √(4π)) (1 + 1/4)^(-3/2) = 0.178885...;
        // t_3(1/2, 5/4) density = Γ(2)/(Γ(3/2) √(15π/4)) (1 + 0.25/3.75)^(-2) = 0.25783...
        // P(r2) ∝ [H·(0.25·a + 0.75·b), (1 - H)·0.25·a, (1 - H)·0.75·b], H = 1/4.
        let t2 = |x: f64| {
            0.5 * std::f64::consts::PI.sqrt() / (4.0 * std::f64::consts::PI).sqrt()
                * (1.0 + x * x / 4.0).powf(-1.5)
        };
        let t3 = |x: f64| {
            let s2: f64 = 1.25;
            1.0 / (0.5 * std::f64::consts::PI.sqrt() * (3.0 * std::f64::consts::PI * s2).sqrt())
                * (1.0 + (x - 0.5).powi(2) / (3.0 * s2)).powi(-2)
        };
        let (a, b) = (t2(1.0), t3(1.0));
        assert!((a - 0.178_885_438_199_983).abs() < 1e-12);
        let w = [0.25 * (0.25 * a + 0.75 * b), 0.75 * 0.25 * a, 0.75 * 0.75 * b];
        let z: f64 = w.iter().sum();
        let mut d = Bocpd::new(4.0, 0.99, 5);
        d.update(1.0);
        d.update(1.0);
        for (got, want) in d.run_length_posterior().iter().zip(w.iter().map(|v| v / z)) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }

    #[test]
    fn finds_a_mean_shift_soon_and_not_before() {
        // Deterministic in-control noise in [-0.5, 0.5], then the same noise shifted by 3.
        let noise = |i: usize| ((i * 7919) % 101) as f64 / 100.0 - 0.5;
        let s: Vec<f64> = (0..400).map(|i| noise(i) + if i < 300 { 0.0 } else { 3.0 }).collect();
        let a = crate::alarms(&mut Bocpd::new(250.0, 0.5, 5), &s);
        assert!(!a.is_empty() && a[0] >= 300 && a[0] <= 310, "{a:?}");
    }
}
