//! The Claims section: each `[[claim]]` of the plan judged from the per-run metrics. A claim
//! **holds** when its 95% interval lies wholly on the claimed side, **fails** when it lies
//! wholly on the other, and is **inconclusive** otherwise (docs/metrics.md, "Claims"). Runs
//! stuck before the change (no threshold), and threshold metrics against a stuck baseline, are
//! left out and counted beside the verdict.

use std::collections::BTreeMap;

use tb_results::claims::{Better, ClaimKind, ThresholdKind};
use tb_results::{Claim, Convention};

use crate::data::{MetricRow, ReportData};
use crate::format::{metric_value, tally};
use crate::stats::{Interval, CONFIDENCE};
use crate::student::{clopper_pearson, mean_t_interval, welch_interval};

/// A claim's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The interval lies on the claimed side.
    Holds,
    /// The interval lies on the other side.
    Fails,
    /// The interval allows both, or there is none (too few runs).
    Inconclusive,
}

impl Verdict {
    /// The verdict as a word.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Fails => "fails",
            Verdict::Inconclusive => "inconclusive",
        }
    }
}

/// One claim judged.
#[derive(Debug, Clone)]
pub struct Judgment {
    /// The claim.
    pub claim: Claim,
    /// The condition judged (the claim's, or the experiment's only one).
    pub condition: String,
    /// What was tested, in words (`mean of asymptotic (strong) > 0`).
    pub test: String,
    /// The runs counted (for `beats`, of each algorithm).
    pub n: Vec<usize>,
    /// The estimate and its 95% interval, if one exists.
    pub interval: Option<Interval>,
    /// The interval's method.
    pub method: &'static str,
    /// Runs left out, by reason.
    pub excluded: Vec<(String, usize)>,
    /// The verdict.
    pub verdict: Verdict,
}

/// Holds when `iv` lies above `at` (`above`) or below it; fails when on the other side.
fn side(iv: Option<Interval>, at: f64, above: bool) -> Verdict {
    let Some(iv) = iv else {
        return Verdict::Inconclusive;
    };
    let (claimed, other) = if above { (iv.lo > at, iv.hi < at) } else { (iv.hi < at, iv.lo > at) };
    if claimed {
        Verdict::Holds
    } else if other {
        Verdict::Fails
    } else {
        Verdict::Inconclusive
    }
}

/// The runs of one group, counted and not.
struct Group<'a> {
    counted: Vec<&'a MetricRow>,
    excluded: BTreeMap<String, usize>,
}

fn group<'a>(rows: &'a [MetricRow], c: &Claim, cond: &str, algo: &str, metric: &str) -> Group<'a> {
    let mut g = Group { counted: Vec::new(), excluded: BTreeMap::new() };
    for r in rows.iter().filter(|r| {
        r.experiment == c.experiment
            && r.condition == cond
            && r.algorithm == algo
            && r.convention == c.convention
            && r.metric == metric
    }) {
        if r.excluded.is_empty() {
            g.counted.push(r);
        } else {
            *g.excluded.entry(r.excluded.clone()).or_default() += 1;
        }
    }
    g
}

fn values(g: &Group) -> Vec<f64> {
    g.counted.iter().filter_map(|r| r.value).filter(|v| v.is_finite()).collect()
}

/// The condition a claim judges: its own, or the experiment's only judged one.
fn condition_of(data: &ReportData, c: &Claim) -> String {
    if let Some(cond) = &c.condition {
        return cond.clone();
    }
    data.experiment_runs(&c.experiment)
        .find(|r| !data.is_reference(r))
        .map(|r| r.plan.condition.clone())
        .unwrap_or_default()
}

/// Judges claim `c` from the metric rows.
pub fn judge(data: &ReportData, rows: &[MetricRow], c: &Claim) -> Judgment {
    let cond = condition_of(data, c);
    let metric = c.metric.clone().unwrap_or_default();
    let conv = if c.convention == Convention::Weak {
        String::new()
    } else {
        format!(" ({})", c.convention)
    };
    let (test, n, interval, method, excluded, verdict) = match c.kind {
        ClaimKind::Positive | ClaimKind::Negative => {
            let g = group(rows, c, &cond, &c.algorithm, &metric);
            let v = values(&g);
            let iv = mean_t_interval(&v, CONFIDENCE);
            let above = c.kind == ClaimKind::Positive;
            let test = format!("mean {metric}{conv} {} 0", if above { ">" } else { "<" });
            (test, vec![v.len()], iv, "Student t", g.excluded, side(iv, 0.0, above))
        }
        ClaimKind::Beats => {
            let versus = c.versus.clone().unwrap_or_default();
            let (ga, gb) = (
                group(rows, c, &cond, &c.algorithm, &metric),
                group(rows, c, &cond, &versus, &metric),
            );
            let (a, b) = (values(&ga), values(&gb));
            let iv = welch_interval(&a, &b, CONFIDENCE);
            let higher = c.better == Better::Higher;
            let test = format!(
                "mean {metric}{conv}: {} {} {}",
                c.algorithm.to_uppercase(),
                if higher { ">" } else { "<" },
                versus.to_uppercase()
            );
            let mut excluded = ga.excluded;
            for (k, v) in gb.excluded {
                *excluded.entry(k).or_default() += v;
            }
            (test, vec![a.len(), b.len()], iv, "Welch t", excluded, side(iv, 0.0, higher))
        }
        ClaimKind::Recovers | ClaimKind::Fails => {
            let (th, t) = match c.threshold {
                ThresholdKind::Spec => ("threshold", "time_to_threshold"),
                ThresholdKind::Paper => ("threshold_paper", "time_to_threshold_paper"),
            };
            // The runs with a threshold; those that reach it have a time to it.
            let g = group(rows, c, &cond, &c.algorithm, th);
            let reached = group(rows, c, &cond, &c.algorithm, t);
            let n = g.counted.iter().filter(|r| r.value.is_some()).count();
            let k = reached.counted.iter().filter(|r| r.value.is_some()).count();
            let iv = clopper_pearson(k, n, CONFIDENCE);
            let recovers = c.kind == ClaimKind::Recovers;
            let which = if c.threshold == ThresholdKind::Paper { "paper's" } else { "spec's" };
            let test = format!(
                "share reaching the {which} threshold {} {} ({k} of {n})",
                if recovers { ">" } else { "<" },
                c.rate
            );
            (test, vec![n], iv, "Clopper-Pearson", g.excluded, side(iv, c.rate, recovers))
        }
    };
    Judgment {
        claim: c.clone(),
        condition: cond,
        test,
        n,
        interval,
        method,
        excluded: excluded.into_iter().collect(),
        verdict,
    }
}

/// Every claim of the plan, judged.
pub fn judge_all(data: &ReportData, rows: &[MetricRow]) -> Vec<Judgment> {
    data.plan.claims.iter().map(|c| judge(data, rows, c)).collect()
}

/// How the Claims section is read.
pub const HOW_TO_READ: &str = "Each claim is judged from the runs counted: it holds when its 95% interval lies wholly on the claimed side, fails when it lies wholly on the other, and is inconclusive otherwise (or when too few runs give no interval). Means use a Student-t interval, differences of two algorithms Welch's, shares of runs that recover Clopper-Pearson's. Runs stuck before the change (no threshold), and threshold metrics against a stuck multi-task baseline, are not counted and are listed with why.";

impl Judgment {
    /// The table cells (plain text): claim, where, test, n, estimate [interval] (method), not
    /// counted, verdict.
    pub fn cells(&self) -> Vec<String> {
        let c = &self.claim;
        let quote =
            if c.source.is_empty() { c.text.clone() } else { format!("{} ({})", c.text, c.source) };
        let n = self.n.iter().map(ToString::to_string).collect::<Vec<_>>().join(" and ");
        let estimate = match self.interval {
            Some(iv) if matches!(c.kind, ClaimKind::Recovers | ClaimKind::Fails) => {
                format!("{:.2} [{:.2}, {:.2}] ({})", iv.point, iv.lo, iv.hi, self.method)
            }
            Some(iv) => {
                let v = |x| metric_value(c.metric.as_deref().unwrap_or(""), x);
                format!("{} [{}, {}] ({})", v(iv.point), v(iv.lo), v(iv.hi), self.method)
            }
            None => "no interval (fewer than 2 runs)".into(),
        };
        vec![
            quote,
            format!("{} / {} / {}", c.experiment, self.condition, c.algorithm),
            self.test.clone(),
            n,
            estimate,
            tally(&self.excluded),
            self.verdict.word().to_string(),
        ]
    }
}

/// The header of the claims table.
pub fn header() -> Vec<String> {
    [
        "claim",
        "experiment / condition / algorithm",
        "test",
        "n",
        "estimate [95% interval]",
        "not counted",
        "verdict",
    ]
    .map(String::from)
    .to_vec()
}

/// The claims of several results folders as one Markdown table (`transfer-bench claims`), with
/// a column naming each claim's folder.
pub fn markdown_table(folders: &[(String, Vec<Judgment>)]) -> String {
    let mut header = vec!["folder".to_string()];
    header.extend(self::header());
    let mut rows = Vec::new();
    for (name, judgments) in folders {
        for j in judgments {
            rows.push(std::iter::once(name.clone()).chain(markdown_cells(j)).collect());
        }
    }
    crate::format::markdown_table(&header, &rows)
}

/// A judgment's cells for a Markdown table: `|` escaped, the verdict in bold.
pub fn markdown_cells(j: &Judgment) -> Vec<String> {
    let mut cells: Vec<String> = j.cells().iter().map(|c| c.replace('|', "\\|")).collect();
    if let Some(v) = cells.last_mut() {
        *v = format!("**{v}**");
    }
    cells
}

/// The claims of results folder `dir`, judged (what its report's Claims section shows).
pub fn judge_folder(dir: &std::path::Path) -> Result<Vec<Judgment>, tb_results::ResultsError> {
    let data = ReportData::load(dir)?;
    let rows = data.metric_rows();
    Ok(judge_all(&data, &rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data() -> ReportData {
        ReportData {
            plan: tb_results::Plan {
                name: "t".into(),
                hash: "0".into(),
                scale: 1.0,
                loop_config: Default::default(),
                report: Default::default(),
                claims: Vec::new(),
                agent_defaults: Default::default(),
                external: Vec::new(),
                runs: Vec::new(),
                nodes: Vec::new(),
            },
            spec_text: String::new(),
            metrics_config: Default::default(),
            runs: Vec::new(),
            wall_s: 0.0,
            clips: Default::default(),
        }
    }

    fn row(algo: &str, seed: u64, metric: &str, value: Option<f64>, excluded: &str) -> MetricRow {
        MetricRow {
            experiment: "e".into(),
            condition: "c".into(),
            algorithm: algo.into(),
            seed,
            convention: Convention::Weak,
            metric: metric.into(),
            value,
            stuck: String::new(),
            excluded: excluded.into(),
            diverged: false,
        }
    }

    fn claim(kind: ClaimKind, metric: Option<&str>) -> Claim {
        Claim {
            text: "x".into(),
            source: String::new(),
            experiment: "e".into(),
            condition: Some("c".into()),
            algorithm: "a".into(),
            kind,
            metric: metric.map(String::from),
            convention: Convention::Weak,
            versus: None,
            better: Better::Higher,
            rate: 0.5,
            threshold: ThresholdKind::Spec,
        }
    }

    #[test]
    fn the_interval_decides_and_a_straddling_one_is_inconclusive() {
        let iv = |lo, hi| Some(Interval { point: 0.5 * (lo + hi), lo, hi });
        assert_eq!(side(iv(1.0, 2.0), 0.0, true), Verdict::Holds);
        assert_eq!(side(iv(-2.0, -1.0), 0.0, true), Verdict::Fails);
        assert_eq!(side(iv(-1.0, 1.0), 0.0, true), Verdict::Inconclusive);
        assert_eq!(
            side(iv(0.0, 1.0), 0.0, true),
            Verdict::Inconclusive,
            "touching is not excluding"
        );
        assert_eq!(side(iv(-2.0, -1.0), 0.0, false), Verdict::Holds);
        assert_eq!(side(None, 0.0, true), Verdict::Inconclusive);
    }

    #[test]
    fn means_leave_out_the_runs_without_a_reference() {
        // 10, 12, 14 counted (mean 12, s = 2, t = 4.303: [7.03, 16.97]); -500 not counted.
        let rows = vec![
            row("a", 0, "asymptotic", Some(10.0), ""),
            row("a", 1, "asymptotic", Some(12.0), ""),
            row("a", 2, "asymptotic", Some(14.0), ""),
            row("a", 3, "asymptotic", Some(-500.0), "stuck before the change"),
        ];
        let j = judge(&data(), &rows, &claim(ClaimKind::Positive, Some("asymptotic")));
        assert_eq!((j.verdict, j.n.clone()), (Verdict::Holds, vec![3]));
        assert_eq!(j.excluded, vec![("stuck before the change".to_string(), 1)]);
        let iv = j.interval.unwrap();
        assert!((iv.lo - (12.0 - 4.302_652_729_749_46 * 2.0 / 3f64.sqrt())).abs() < 1e-9);
        let j = judge(&data(), &rows, &claim(ClaimKind::Negative, Some("asymptotic")));
        assert_eq!(j.verdict, Verdict::Fails);
        // One run: no interval, inconclusive.
        let j = judge(&data(), &rows[..1], &claim(ClaimKind::Positive, Some("asymptotic")));
        assert_eq!((j.verdict, j.interval), (Verdict::Inconclusive, None));
    }

    #[test]
    fn beats_uses_welch_and_recovers_counts_runs_that_reach_the_threshold() {
        let mut rows: Vec<MetricRow> = (0..3)
            .flat_map(|s| {
                [
                    row("a", s, "asymptotic", Some(100.0 + s as f64), ""),
                    row("b", s, "asymptotic", Some(10.0 + s as f64), ""),
                ]
            })
            .collect();
        let mut c = claim(ClaimKind::Beats, Some("asymptotic"));
        c.versus = Some("b".into());
        let j = judge(&data(), &rows, &c);
        assert_eq!((j.verdict, j.n.clone()), (Verdict::Holds, vec![3, 3]));
        c.better = Better::Lower;
        assert_eq!(judge(&data(), &rows, &c).verdict, Verdict::Fails);
        // 10 of 10 reach the threshold: Clopper-Pearson [0.69, 1] is above 0.5.
        rows.clear();
        for s in 0..10 {
            rows.push(row("a", s, "threshold", Some(5.0), ""));
            rows.push(row("a", s, "time_to_threshold", Some(1000.0), ""));
        }
        let j = judge(&data(), &rows, &claim(ClaimKind::Recovers, None));
        assert_eq!((j.verdict, j.n.clone()), (Verdict::Holds, vec![10]));
        assert_eq!(judge(&data(), &rows, &claim(ClaimKind::Fails, None)).verdict, Verdict::Fails);
        // 6 of 10: [0.26, 0.88] allows both.
        for r in rows.iter_mut().filter(|r| r.metric == "time_to_threshold").take(4) {
            r.value = None;
        }
        let j = judge(&data(), &rows, &claim(ClaimKind::Recovers, None));
        assert_eq!(j.verdict, Verdict::Inconclusive);
        assert!(j.test.contains("(6 of 10)"), "{}", j.test);
    }
}
