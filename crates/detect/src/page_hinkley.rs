//! The Page-Hinkley test (Page 1954; Hinkley 1971), two-sided: the naive detector that needs no
//! model, used here on standardised episode returns.
//!
//! With `x̄_t` the mean of the scores since the last restart, `m_t = Σ (x_i - x̄_t - δ)` grows
//! when the scores rise and `n_t = Σ (x_i - x̄_t + δ)` falls when they drop; an alarm when
//! `m_t - min m > λ` (a rise) or `max n - n_t > λ` (a drop). The running mean is the one at each
//! step (the test's usual online form), so the sums are kept incrementally.

use serde::{Deserialize, Serialize};

use crate::Rule;

/// Two-sided Page-Hinkley test with tolerance `delta` and threshold `lambda`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PageHinkley {
    delta: f64,
    lambda: f64,
    n: u64,
    mean: f64,
    up: f64,
    up_min: f64,
    down: f64,
    down_max: f64,
}

impl PageHinkley {
    /// A test tolerating changes up to `delta`, alarming above `lambda`.
    pub fn new(delta: f64, lambda: f64) -> Self {
        Self { delta, lambda, n: 0, mean: 0.0, up: 0.0, up_min: 0.0, down: 0.0, down_max: 0.0 }
    }
}

impl Rule for PageHinkley {
    fn update(&mut self, x: f64) -> bool {
        if x.is_nan() {
            return false;
        }
        self.n += 1;
        self.mean += (x - self.mean) / self.n as f64;
        self.up += x - self.mean - self.delta;
        self.down += x - self.mean + self.delta;
        self.up_min = self.up_min.min(self.up);
        self.down_max = self.down_max.max(self.down);
        if self.statistic() > self.lambda {
            self.reset();
            return true;
        }
        false
    }

    fn statistic(&self) -> f64 {
        (self.up - self.up_min).max(self.down_max - self.down)
    }

    fn reset(&mut self) {
        *self = Self::new(self.delta, self.lambda);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_rise() {
        let mut ph = PageHinkley::new(0.5, 2.0);
        // x = 0: mean 0, up = -0.5 (min -0.5), down = 0.5 (max 0.5); statistic 0.
        assert!(!ph.update(0.0));
        assert_eq!(ph.statistic(), 0.0);
        // x = 4: mean 2, up = -0.5 + 4 - 2 - 0.5 = 1, up - min = 1.5; down = 0.5 + 2.5 = 3.
        assert!(!ph.update(4.0));
        assert_eq!(ph.statistic(), 1.5);
        // x = 4: mean 8/3, up = 1 + 4/3 - 0.5 = 11/6, up - min = 7/3 > 2: alarm.
        assert!(ph.update(4.0));
        assert_eq!(ph.statistic(), 0.0);
    }

    #[test]
    fn finds_drops_as_well_as_rises() {
        let drop: Vec<f64> = (0..100).map(|i| if i < 50 { 1.0 } else { -1.0 }).collect();
        let a = crate::alarms(&mut PageHinkley::new(0.1, 5.0), &drop);
        assert!(!a.is_empty() && a[0] >= 50 && a[0] < 60, "{a:?}");
        // A constant stream never alarms, whatever its level.
        let flat = vec![3.0; 1000];
        assert!(crate::alarms(&mut PageHinkley::new(0.1, 5.0), &flat).is_empty());
    }
}
