//! `[[claim]]`: what the report is to judge (docs/spec.md, "Claims"). Each claim is checked
//! here against the spec's experiments and algorithms; its condition is checked by the plan,
//! which names the conditions.

use tb_results::claims::{ClaimKind, CLAIM_FIELDS};
use tb_results::{Claim, Comparison, Convention};

use super::{Check, Experiment};

/// The `[[claim]]` tables of `doc`, each checked; bad ones are reported and left out.
pub(super) fn parse(
    c: &mut Check,
    v: Option<&toml::Value>,
    experiments: &[Experiment],
    algorithms: &[String],
) -> Vec<Claim> {
    let Some(v) = v else {
        return Vec::new();
    };
    let Some(items) = v.as_array() else {
        c.problem("claim", "expected [[claim]] tables");
        return Vec::new();
    };
    let mut out = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let path = format!("claim[{i}]");
        let mut claim = match item.clone().try_into::<Claim>() {
            Ok(claim) => claim,
            Err(e) => {
                c.problem(
                    &path,
                    format!("{}; fields: {CLAIM_FIELDS}; kinds: {}", e.message(), ClaimKind::NAMES),
                );
                continue;
            }
        };
        let before = c.problems.len();
        check(c, &mut claim, &path, experiments, algorithms);
        if c.problems.len() == before {
            out.push(claim);
        }
    }
    out
}

/// Reports every problem of `claim`; a baseline's or chain's claim left at the default
/// convention (`weak`) becomes `final`, the one such experiments have.
fn check(
    c: &mut Check,
    claim: &mut Claim,
    path: &str,
    experiments: &[Experiment],
    algos: &[String],
) {
    let at = |k: &str| format!("{path}.{k}");
    if claim.text.trim().is_empty() {
        c.problem(&at("text"), "empty: say what is claimed (quote the paper)");
    }
    let Some(exp) = experiments.iter().find(|e| e.name == claim.experiment) else {
        let names: Vec<&str> = experiments.iter().map(|e| e.name.as_str()).collect();
        c.problem(
            &at("experiment"),
            format!(
                "`{}` is not an experiment of this spec; valid: {}",
                claim.experiment,
                names.join(", ")
            ),
        );
        return;
    };
    for (key, name) in [("algorithm", Some(&claim.algorithm)), ("versus", claim.versus.as_ref())] {
        if let Some(name) = name.filter(|n| !algos.contains(n)) {
            c.problem(
                &at(key),
                format!("`{name}` is not an algorithm of this spec; valid: {}", algos.join(", ")),
            );
        }
    }
    check_kind(c, claim, &at, exp.kind.comparison());
    check_unused(c, claim, &at);
    check_convention(c, claim, &at, exp.kind.comparison());
}

/// What the claim's kind needs: a dynamics change and one condition for `recovers`/`fails`,
/// a metric of the experiment's kind for the others.
fn check_kind(c: &mut Check, claim: &Claim, at: &dyn Fn(&str) -> String, kind: Comparison) {
    let dynamics = kind == Comparison::Change;
    match claim.kind {
        ClaimKind::Recovers | ClaimKind::Fails => {
            if !dynamics {
                c.problem(&at("kind"), "recovers and fails judge a dynamics change (the share of runs that reach the pre-change threshold); use positive, negative or beats here");
            }
            if claim.condition.is_none() {
                c.problem(&at("condition"), "missing: recovers and fails judge one change (runs of one seed share their training before the change, so changes are not pooled)");
            }
            if claim.metric.is_some() {
                c.problem(&at("metric"), "not used by recovers and fails (they count the runs that reach the threshold; `threshold` picks spec or paper)");
            }
            if !(claim.rate > 0.0 && claim.rate < 1.0) {
                c.problem(
                    &at("rate"),
                    format!("must be a share strictly between 0 and 1, got {}", claim.rate),
                );
            }
        }
        ClaimKind::Positive | ClaimKind::Negative | ClaimKind::Beats => {
            let valid = kind.metrics();
            match &claim.metric {
                None => c.problem(&at("metric"), format!("missing; valid: {}", valid.join(", "))),
                Some(m) if !valid.contains(&m.as_str()) => c.problem(
                    &at("metric"),
                    format!(
                        "`{m}` is not a metric of this kind of experiment; valid: {}",
                        valid.join(", ")
                    ),
                ),
                _ => {}
            }
        }
    }
}

/// Options only some kinds use, set where they mean nothing.
fn check_unused(c: &mut Check, claim: &Claim, at: &dyn Fn(&str) -> String) {
    if (claim.kind == ClaimKind::Beats) != claim.versus.is_some() {
        let msg = if claim.kind == ClaimKind::Beats {
            "missing: beats compares `algorithm` with `versus`"
        } else {
            "only beats compares with another algorithm"
        };
        c.problem(&at("versus"), msg);
    }
    let counts = matches!(claim.kind, ClaimKind::Recovers | ClaimKind::Fails);
    if !counts && claim.rate != 0.5 {
        c.problem(&at("rate"), "only recovers and fails use a rate");
    }
    if !counts && claim.threshold != tb_results::claims::ThresholdKind::Spec {
        c.problem(&at("threshold"), "only recovers and fails use a threshold (other claims name a metric, e.g. asymptotic_paper)");
    }
    if claim.kind != ClaimKind::Beats && claim.better != tb_results::claims::Better::Higher {
        c.problem(&at("better"), "only beats uses `better`");
    }
    if claim.versus.as_ref() == Some(&claim.algorithm) {
        c.problem(&at("versus"), "the same algorithm as `algorithm`");
    }
}

/// The convention must be one the experiment has; a baseline's or chain's default `weak`
/// becomes `final`.
fn check_convention(
    c: &mut Check,
    claim: &mut Claim,
    at: &dyn Fn(&str) -> String,
    kind: Comparison,
) {
    let conventions = kind.conventions();
    if conventions == [Convention::Final] && claim.convention == Convention::Weak {
        claim.convention = Convention::Final;
    }
    if !conventions.contains(&claim.convention) {
        let valid: Vec<&str> = conventions.iter().map(|c| c.name()).collect();
        c.problem(
            &at("convention"),
            format!("`{}`; valid: {}", claim.convention, valid.join(", ")),
        );
    }
}
