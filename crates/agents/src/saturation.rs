//! How saturated the actor's tanh output is on a training batch, measured where the actor is
//! updated: the share of action components in tanh's flat region, the mean |action| against
//! its bound, and the size of dQ/da at the actor's action (the signal the actor learns from).
//! A stuck DDPG (docs/metrics.md) shows all three: share near 1, |a| near 1, gradient of no use.

use serde::{Deserialize, Serialize};

/// `|tanh(x)| > FLAT` counts as the flat region (|x| > 3.8, where tanh' < 0.002).
pub const FLAT: f32 = 0.999;

/// The actor's actions on one batch.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ActionStats {
    /// Share of action components (all rows and dimensions) with `|a| / max_action > FLAT`.
    pub saturated: f64,
    /// Mean of `|a| / max_action` over the components.
    pub action_abs: f64,
    /// Mean over rows of the L2 norm of `dQ/da` at `a = pi(s)`.
    pub dq_da_norm: f64,
}

impl ActionStats {
    /// From the batch's actions (`[b x na]`), the bounds (`[na]`), and the gradient of the
    /// actor's Q term w.r.t. the actions, `d(-mean Q)/da` (`[b x na]`, what TD3's and DDPG's
    /// actor loss seeds; `dQ/da = -b` times it). Reads only: nothing of the training changes.
    pub fn measure(action: &[f32], max_action: &[f32], dneg_mean_q_da: &[f32]) -> Self {
        let na = max_action.len();
        let b = action.len() / na.max(1);
        if b == 0 {
            return Self::default();
        }
        let (mut flat, mut abs, mut norms) = (0usize, 0.0f64, 0.0f64);
        for (row, grad) in action.chunks_exact(na).zip(dneg_mean_q_da.chunks_exact(na)) {
            let mut sq = 0.0f64;
            for ((a, m), g) in row.iter().zip(max_action).zip(grad) {
                let y = (a / m).abs();
                flat += usize::from(y > FLAT);
                abs += f64::from(y);
                let g = f64::from(*g) * b as f64;
                sq += g * g;
            }
            norms += sq.sqrt();
        }
        let n = (b * na) as f64;
        Self { saturated: flat as f64 / n, action_abs: abs / n, dq_da_norm: norms / b as f64 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn by_hand() {
        // Two rows, two dims, bounds 1 and 2: |a| / max = (1.0, 0.5), (0.2, 0.9995).
        let a = [1.0, -1.0, -0.2, 1.999];
        // d(-mean Q)/da over b = 2 rows: dQ/da = -2 g: (3, 4) and (0, -1) -> norms 5 and 1.
        let g = [-1.5, -2.0, 0.0, 0.5];
        let s = ActionStats::measure(&a, &[1.0, 2.0], &g);
        assert_eq!(s.saturated, 0.5, "1.0 and 0.9995 are flat");
        assert!((s.action_abs - (1.0 + 0.5 + 0.2 + 0.9995) / 4.0).abs() < 1e-6);
        assert!((s.dq_da_norm - 3.0).abs() < 1e-12);
        assert_eq!(ActionStats::measure(&[], &[1.0], &[]), ActionStats::default());
    }
}
