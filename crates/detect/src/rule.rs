//! What every detector is: a rule fed one score at a time that says when to raise an alarm.

use serde::{Deserialize, Serialize};

use crate::{Bocpd, Cusum, PageHinkley};

/// A sequential change detector over a stream of scores.
pub trait Rule {
    /// Takes the next score; `true` raises an alarm. After an alarm the rule has restarted, as
    /// if the stream began after the alarmed score.
    fn update(&mut self, x: f64) -> bool;
    /// The rule's decision statistic after the last score (what is compared with the
    /// threshold), for plots.
    fn statistic(&self) -> f64;
    /// Forgets everything seen, as a new rule with the same settings.
    fn reset(&mut self);
}

/// The indices of `scores` at which `rule` raises an alarm (restarting after each).
pub fn alarms(rule: &mut dyn Rule, scores: &[f64]) -> Vec<usize> {
    scores.iter().enumerate().filter(|(_, &x)| rule.update(x)).map(|(i, _)| i).collect()
}

/// A rule's settings as they appear in a spec and a plan: which rule, with its threshold and
/// its other parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case")]
pub enum RuleConfig {
    /// [`Cusum`] with drift `k` and threshold `h`.
    Cusum {
        /// Drift subtracted from every score (half the shift to detect, in score units).
        k: f64,
        /// Alarm threshold on the cumulative sum.
        h: f64,
    },
    /// [`PageHinkley`] with tolerance `delta` and threshold `lambda`.
    PageHinkley {
        /// Magnitude of change tolerated (in score units).
        delta: f64,
        /// Alarm threshold.
        lambda: f64,
    },
    /// [`Bocpd`] with expected run length `lambda` and alarm probability `p`.
    Bocpd {
        /// Expected run length between changes (the hazard is `1 / lambda`), in scores.
        lambda: f64,
        /// Alarm when the posterior probability of a run shorter than `window` exceeds this.
        p: f64,
        /// Run lengths counted as "a change just happened", in scores.
        window: usize,
    },
}

/// A rule with its state, serialisable (for checkpoints).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AnyRule {
    /// A [`Cusum`].
    Cusum(Cusum),
    /// A [`PageHinkley`].
    PageHinkley(PageHinkley),
    /// A [`Bocpd`].
    Bocpd(Bocpd),
}

impl AnyRule {
    fn inner(&mut self) -> &mut dyn Rule {
        match self {
            AnyRule::Cusum(r) => r,
            AnyRule::PageHinkley(r) => r,
            AnyRule::Bocpd(r) => r,
        }
    }
}

impl Rule for AnyRule {
    fn update(&mut self, x: f64) -> bool {
        self.inner().update(x)
    }

    fn statistic(&self) -> f64 {
        match self {
            AnyRule::Cusum(r) => r.statistic(),
            AnyRule::PageHinkley(r) => r.statistic(),
            AnyRule::Bocpd(r) => r.statistic(),
        }
    }

    fn reset(&mut self) {
        self.inner().reset()
    }
}

impl RuleConfig {
    /// A new rule with these settings.
    pub fn build(&self) -> AnyRule {
        match *self {
            RuleConfig::Cusum { k, h } => AnyRule::Cusum(Cusum::new(k, h)),
            RuleConfig::PageHinkley { delta, lambda } => {
                AnyRule::PageHinkley(PageHinkley::new(delta, lambda))
            }
            RuleConfig::Bocpd { lambda, p, window } => {
                AnyRule::Bocpd(Bocpd::new(lambda, p, window))
            }
        }
    }

    /// The threshold: `h`, `lambda` or `p`.
    pub fn threshold(&self) -> f64 {
        match *self {
            RuleConfig::Cusum { h, .. } => h,
            RuleConfig::PageHinkley { lambda, .. } => lambda,
            RuleConfig::Bocpd { p, .. } => p,
        }
    }

    /// The same settings with threshold `t` (for sweeps).
    pub fn with_threshold(&self, t: f64) -> RuleConfig {
        let mut c = self.clone();
        match &mut c {
            RuleConfig::Cusum { h, .. } => *h = t,
            RuleConfig::PageHinkley { lambda, .. } => *lambda = t,
            RuleConfig::Bocpd { p, .. } => *p = t,
        }
        c
    }

    /// Problems with the settings, each naming the field (empty when valid).
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut check = |ok: bool, name: &str, what: &str, v: f64| {
            if !ok {
                out.push(format!("`{name}` must be {what}, not {v}"));
            }
        };
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        let positive = |v: f64| v.is_finite() && v > 0.0;
        match *self {
            RuleConfig::Cusum { k, h } => {
                check(nonneg(k), "k", "a number >= 0", k);
                check(positive(h), "h", "a positive number", h);
            }
            RuleConfig::PageHinkley { delta, lambda } => {
                check(nonneg(delta), "delta", "a number >= 0", delta);
                check(positive(lambda), "lambda", "a positive number", lambda);
            }
            RuleConfig::Bocpd { lambda, p, window } => {
                check(lambda.is_finite() && lambda > 1.0, "lambda", "a number > 1", lambda);
                check(p > 0.0 && p < 1.0, "p", "strictly between 0 and 1", p);
                check(window >= 1, "window", "at least 1", window as f64);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn with_threshold_changes_only_the_threshold() {
        let c = RuleConfig::Cusum { k: 0.5, h: 10.0 };
        assert_eq!(c.with_threshold(3.0), RuleConfig::Cusum { k: 0.5, h: 3.0 });
        assert_eq!(c.with_threshold(3.0).threshold(), 3.0);
        let b = RuleConfig::Bocpd { lambda: 100.0, p: 0.5, window: 5 };
        assert_eq!(b.with_threshold(0.9), RuleConfig::Bocpd { lambda: 100.0, p: 0.9, window: 5 });
    }

    #[test]
    fn problems_name_the_field() {
        assert!(RuleConfig::Cusum { k: 0.5, h: 10.0 }.problems().is_empty());
        assert_eq!(RuleConfig::Cusum { k: -1.0, h: 0.0 }.problems().len(), 2);
        let p = RuleConfig::Bocpd { lambda: 1.0, p: 1.0, window: 0 }.problems();
        assert!(p[0].contains("`lambda`") && p[1].contains("`p`") && p[2].contains("`window`"));
        assert!(RuleConfig::PageHinkley { delta: 0.1, lambda: f64::NAN }.problems()[0]
            .contains("`lambda`"));
    }

    #[test]
    fn serialises_with_a_rule_tag() {
        let c = RuleConfig::PageHinkley { delta: 0.1, lambda: 5.0 };
        let s = serde_json::to_string(&c).unwrap();
        assert_eq!(s, r#"{"rule":"page_hinkley","delta":0.1,"lambda":5.0}"#);
        assert_eq!(serde_json::from_str::<RuleConfig>(&s).unwrap(), c);
    }
}
