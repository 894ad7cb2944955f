//! Claims as data: what a paper (or a researcher) says about the results, in a form the report
//! can judge (`[[claim]]` in a spec, docs/spec.md; the report's Claims section judges each one
//! as holds, fails or inconclusive, docs/metrics.md).

use serde::{Deserialize, Serialize};

use crate::Convention;

/// What a claim says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClaimKind {
    /// The mean of the metric across seeds is above 0 (e.g. the transfer run ends above its
    /// baseline: `asymptotic` under the strong convention).
    Positive,
    /// The mean of the metric is below 0.
    Negative,
    /// `algorithm`'s mean is above `versus`'s (below, with `better = "lower"`).
    Beats,
    /// After a dynamics change, the share of runs that reach the threshold is above `rate`.
    Recovers,
    /// The share of runs that reach the threshold is below `rate`.
    Fails,
}

impl ClaimKind {
    /// Every kind's name, for errors.
    pub const NAMES: &'static str = "positive, negative, beats, recovers, fails";
}

/// Which threshold `recovers` and `fails` count against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ThresholdKind {
    /// The spec's: the mean of the last `threshold_k` evaluations before the change.
    #[default]
    Spec,
    /// The paper's: the last evaluation before the change.
    Paper,
}

/// One claim, as the spec states it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Claim {
    /// The claim in words, quoted where it comes from a paper.
    pub text: String,
    /// Where the words come from (`paper, section VII`).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub source: String,
    /// The experiment.
    pub experiment: String,
    /// The condition (`transfer`, `pole.mass*=3`); required by `recovers` and `fails`, and by
    /// the other kinds when the experiment has more than one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub condition: Option<String>,
    /// The algorithm.
    pub algorithm: String,
    /// What is claimed.
    pub kind: ClaimKind,
    /// The metric (`asymptotic`, `jumpstart`, `transfer_ratio`, ...); `recovers` and `fails`
    /// count `time_to_threshold` and need none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metric: Option<String>,
    /// `weak` (the default) or `strong`; baselines and chains have `final` alone.
    #[serde(default = "weak")]
    pub convention: Convention,
    /// `beats`: the other algorithm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub versus: Option<String>,
    /// `beats`: whether higher or lower values are better.
    #[serde(default, skip_serializing_if = "is_higher")]
    pub better: Better,
    /// `recovers`, `fails`: the share of runs the claim is judged against.
    #[serde(default = "half")]
    pub rate: f64,
    /// `recovers`, `fails`: the threshold.
    #[serde(default, skip_serializing_if = "is_spec")]
    pub threshold: ThresholdKind,
}

/// Which direction of a metric is better.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Better {
    /// Higher values (returns, areas).
    #[default]
    Higher,
    /// Lower values (steps to a threshold).
    Lower,
}

fn weak() -> Convention {
    Convention::Weak
}

fn half() -> f64 {
    0.5
}

fn is_higher(b: &Better) -> bool {
    *b == Better::Higher
}

fn is_spec(t: &ThresholdKind) -> bool {
    *t == ThresholdKind::Spec
}

/// The fields of a `[[claim]]`, for errors.
pub const CLAIM_FIELDS: &str = "text, source, experiment, condition, algorithm, kind, metric, convention, versus, better, rate, threshold";
