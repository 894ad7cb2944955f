//! Page's one-sided cumulative sum (CUSUM), as MBCD (Alegre, Bazzan and da Silva, "Minimum-
//! Delay Adaptation in Non-Stationary Reinforcement Learning via Online High-Confidence
//! Change-Point Detection", AAMAS 2021) uses it on the log-likelihood ratio of new transitions.
//!
//! On a score that is about 0 while nothing has changed and larger after a change,
//! `g_t = max(0, g_{t-1} + x_t - k)`; an alarm when `g_t > h`, then `g` restarts at 0. The drift
//! `k` (half the smallest shift worth finding) keeps in-control noise from accumulating; `h`
//! trades delay against false alarms: a shift of `d` is found after about `h / (d - k)` scores.

use serde::{Deserialize, Serialize};

use crate::Rule;

/// One-sided CUSUM with drift `k` and threshold `h`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cusum {
    k: f64,
    h: f64,
    g: f64,
}

impl Cusum {
    /// A CUSUM with drift `k` and alarm threshold `h`.
    pub fn new(k: f64, h: f64) -> Self {
        Self { k, h, g: 0.0 }
    }
}

impl Rule for Cusum {
    fn update(&mut self, x: f64) -> bool {
        // A NaN score (a model that broke) counts as no evidence rather than poisoning g.
        let x = if x.is_nan() { self.k } else { x };
        self.g = (self.g + x - self.k).max(0.0);
        if self.g > self.h {
            self.g = 0.0;
            return true;
        }
        false
    }

    fn statistic(&self) -> f64 {
        self.g
    }

    fn reset(&mut self) {
        self.g = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::alarms;

    #[test]
    fn sums_excess_over_the_drift_and_restarts_after_an_alarm() {
        let mut c = Cusum::new(1.0, 4.0);
        // g: max(0, 0 + 3 - 1) = 2; 2 + 0 - 1 = 1; 1 + 3 - 1 = 3; 3 + 3 - 1 = 5 > 4: alarm, g = 0.
        let alarms: Vec<bool> = [3.0, 0.0, 3.0, 3.0].iter().map(|&x| c.update(x)).collect();
        assert_eq!(alarms, [false, false, false, true]);
        assert_eq!(c.statistic(), 0.0);
        // Scores below the drift never take g under 0.
        assert!(!c.update(-10.0));
        assert_eq!(c.statistic(), 0.0);
        assert!(!c.update(2.5));
        assert_eq!(c.statistic(), 1.5);
        c.reset();
        assert_eq!(c.statistic(), 0.0);
    }

    #[test]
    fn threshold_trades_delay_for_false_alarms() {
        // A shift of 2 with k = 0.5 needs h / 1.5 scores: 7 for h = 10, 67 for h = 100.
        let s: Vec<f64> = (0..300).map(|i| if i < 100 { 0.0 } else { 2.0 }).collect();
        assert_eq!(alarms(&mut Cusum::new(0.5, 10.0), &s)[0], 106);
        assert_eq!(alarms(&mut Cusum::new(0.5, 100.0), &s)[0], 166);
    }

    #[test]
    fn a_nan_score_is_no_evidence() {
        let mut c = Cusum::new(0.5, 1.0);
        c.update(1.0);
        assert!(!c.update(f64::NAN));
        assert_eq!(c.statistic(), 0.5);
    }
}
