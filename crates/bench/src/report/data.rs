//! What a report is made of, read from the store: runs with their rows and status, the
//! per-seed transfer metrics, and their summaries across seeds.

use std::collections::BTreeMap;
use std::path::Path;

use crate::curve::Curve;
use crate::evals::EvalRow;
use crate::metrics::{dynamics_change, is_stuck, multi_task, MetricsConfig, RunMetrics};
use crate::plan::{Plan, RunPlan};
use crate::spec::Spec;
use crate::stats;
use crate::store::{Status, Store};
use crate::BenchError;

/// One run as stored.
pub struct RunData {
    /// The plan of the run.
    pub plan: RunPlan,
    /// Its evaluation rows.
    pub rows: Vec<EvalRow>,
    /// Its status.
    pub status: Status,
    /// Its error, if diverged or failed.
    pub error: Option<String>,
    /// Env steps done over all phases.
    pub steps_done: u64,
}

impl RunData {
    /// Curve of phase `name`.
    pub fn curve(&self, name: &str) -> Curve {
        Curve::from_rows(&self.rows, name)
    }

    /// The phase whose curve shows what the run learned last (the target / post / only phase).
    pub fn last_phase(&self) -> &str {
        &self.plan.phases.last().expect("a run has phases").name
    }
}

/// Everything a report shows.
pub struct ReportData {
    /// The plan.
    pub plan: Plan,
    /// The spec text as given.
    pub spec_text: String,
    /// Metric options (the spec's `[report]` table).
    pub metrics_config: MetricsConfig,
    /// Runs in plan order.
    pub runs: Vec<RunData>,
    /// Training wall time over all nodes, seconds.
    pub wall_s: f64,
}

/// One metric of one run, as a row of `metrics.csv`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MetricRow {
    /// Experiment.
    pub experiment: String,
    /// Condition.
    pub condition: String,
    /// Algorithm.
    pub algorithm: String,
    /// Seed.
    pub seed: u64,
    /// `weak` (phase steps, source steps free), `strong` (source steps counted).
    pub convention: String,
    /// Metric name.
    pub metric: String,
    /// Value; empty: not defined (e.g. threshold not reached).
    pub value: Option<f64>,
    /// The run learned nothing (its evaluations never rose above the first).
    pub stuck: bool,
    /// The run diverged.
    pub diverged: bool,
}

impl ReportData {
    /// Reads results folder `dir`.
    pub fn load(dir: &Path) -> Result<Self, BenchError> {
        let store = Store::new(dir);
        let plan = store.read_plan()?.ok_or_else(|| {
            BenchError::invalid(format!(
                "{}: no plan.json; is this a results folder?",
                dir.display()
            ))
        })?;
        let spec_text = std::fs::read_to_string(dir.join("spec.toml")).unwrap_or_default();
        let metrics_config = Spec::parse(&spec_text)
            .ok()
            .map(|s| s.report)
            .unwrap_or_default();
        let runs = plan
            .runs
            .iter()
            .map(|r| {
                let (status, error) = store.run_status(r);
                let steps_done = r
                    .phases
                    .iter()
                    .map(|p| store.node_status(&p.node).phase_step)
                    .sum();
                RunData {
                    plan: r.clone(),
                    rows: store.run_rows(r),
                    status,
                    error,
                    steps_done,
                }
            })
            .collect();
        let wall_s = plan
            .nodes
            .iter()
            .map(|n| store.node_status(&n.id).wall_s)
            .sum();
        Ok(ReportData {
            plan,
            spec_text,
            metrics_config,
            runs,
            wall_s,
        })
    }

    /// Runs of `experiment`.
    pub fn experiment_runs<'a>(&'a self, experiment: &'a str) -> impl Iterator<Item = &'a RunData> {
        self.runs
            .iter()
            .filter(move |r| r.plan.experiment == experiment)
    }

    /// Experiment names in plan order.
    pub fn experiments(&self) -> Vec<String> {
        let mut v: Vec<String> = Vec::new();
        for r in &self.runs {
            if !v.contains(&r.plan.experiment) {
                v.push(r.plan.experiment.clone());
            }
        }
        v
    }

    fn baseline_for<'a>(&'a self, run: &RunData, condition: &str) -> Option<&'a RunData> {
        self.runs.iter().find(|b| {
            b.plan.experiment == run.plan.experiment
                && b.plan.condition == condition
                && b.plan.algo == run.plan.algo
                && b.plan.seed == run.plan.seed
        })
    }

    /// Every metric of every run.
    pub fn metric_rows(&self) -> Vec<MetricRow> {
        let cfg = &self.metrics_config;
        let mut out = Vec::new();
        for run in &self.runs {
            let p = &run.plan;
            let last = run.curve(run.last_phase());
            let stuck = is_stuck(&last, cfg.stuck_tolerance);
            let diverged = run.status == Status::Diverged;
            let mut push = |convention: &str, m: &RunMetrics| {
                for (metric, value) in [
                    ("jumpstart", m.jumpstart),
                    ("asymptotic", m.asymptotic),
                    ("time_to_threshold", m.time_to_threshold),
                    ("reference_time_to_threshold", m.reference_time_to_threshold),
                    ("threshold", m.threshold),
                    ("area", m.area),
                    ("reference_area", m.reference_area),
                    ("transfer_ratio", m.transfer_ratio),
                ] {
                    out.push(MetricRow {
                        experiment: p.experiment.clone(),
                        condition: p.condition.clone(),
                        algorithm: p.algo.name().into(),
                        seed: p.seed,
                        convention: convention.into(),
                        metric: metric.into(),
                        value,
                        stuck,
                        diverged,
                    });
                }
            };
            match (p.kind.as_str(), p.condition.as_str()) {
                ("multi_task", "transfer") => {
                    if let Some(b) = self.baseline_for(run, "baseline") {
                        let (target, base) = (run.curve("target"), b.curve("baseline"));
                        let s = p.phases[1].step_offset as f64;
                        if !target.is_empty() && !base.is_empty() {
                            push("weak", &multi_task(&target, &base, s, false, cfg));
                            push("strong", &multi_task(&target, &base, s, true, cfg));
                        }
                    }
                }
                ("dynamics_change", c) if !c.starts_with("scratch:") => {
                    let (pre, post) = (run.curve("pre"), run.curve("post"));
                    let k = p.threshold_k.unwrap_or(cfg.asymptote_k);
                    if let (Some(th), false) = (pre.last_mean(k), post.is_empty()) {
                        let scratch = self
                            .baseline_for(run, &format!("scratch:{c}"))
                            .map(|s| s.curve("scratch"));
                        let s = p.phases[1].step_offset as f64;
                        push(
                            "weak",
                            &dynamics_change(&post, th, scratch.as_ref(), s, false, cfg),
                        );
                        push(
                            "strong",
                            &dynamics_change(&post, th, scratch.as_ref(), s, true, cfg),
                        );
                    }
                }
                _ => {
                    let m = RunMetrics {
                        asymptotic: last.last_mean(cfg.asymptote_k),
                        jumpstart: last.first(),
                        ..Default::default()
                    };
                    let mut m = m;
                    m.area = last
                        .points
                        .last()
                        .and_then(|l| crate::metrics::area(&last, 0.0, l.phase_step, 0.0, false));
                    push("final", &m);
                }
            }
        }
        out
    }
}

/// A metric summarised across seeds for one (experiment, condition, algorithm, convention).
#[derive(Debug, Clone)]
pub struct Summary {
    /// Experiment.
    pub experiment: String,
    /// Condition.
    pub condition: String,
    /// Algorithm.
    pub algorithm: String,
    /// Convention.
    pub convention: String,
    /// Metric.
    pub metric: String,
    /// Runs.
    pub n: usize,
    /// Runs where the metric is defined.
    pub defined: usize,
    /// Mean, standard deviation, IQM of the defined values.
    pub mean: f64,
    /// Sample standard deviation.
    pub std: f64,
    /// Interquartile mean.
    pub iqm: f64,
    /// 95% bootstrap interval of the mean (over seeds).
    pub ci: (f64, f64),
    /// Stuck runs.
    pub stuck: usize,
    /// Diverged runs.
    pub diverged: usize,
}

/// Groups metric rows and summarises each group across seeds.
pub fn summarize(rows: &[MetricRow], cfg: &MetricsConfig) -> Vec<Summary> {
    let mut groups: BTreeMap<(String, String, String, String, String), Vec<&MetricRow>> =
        BTreeMap::new();
    for r in rows {
        groups
            .entry((
                r.experiment.clone(),
                r.condition.clone(),
                r.algorithm.clone(),
                r.convention.clone(),
                r.metric.clone(),
            ))
            .or_default()
            .push(r);
    }
    groups
        .into_iter()
        .map(
            |((experiment, condition, algorithm, convention, metric), rs)| {
                let vals: Vec<f64> = rs
                    .iter()
                    .filter_map(|r| r.value)
                    .filter(|v| v.is_finite())
                    .collect();
                let (mean, std, iqm, ci) = if vals.is_empty() {
                    (f64::NAN, f64::NAN, f64::NAN, (f64::NAN, f64::NAN))
                } else {
                    let iv = stats::aggregate(
                        std::slice::from_ref(&vals),
                        stats::aggregate_mean,
                        cfg.bootstrap_reps,
                        cfg.bootstrap_seed,
                    );
                    (
                        stats::mean(&vals),
                        stats::std_dev(&vals),
                        stats::iqm(&vals),
                        (iv.lo, iv.hi),
                    )
                };
                Summary {
                    experiment,
                    condition,
                    algorithm,
                    convention,
                    metric,
                    n: rs.len(),
                    defined: vals.len(),
                    mean,
                    std,
                    iqm,
                    ci,
                    stuck: rs.iter().filter(|r| r.stuck).count(),
                    diverged: rs.iter().filter(|r| r.diverged).count(),
                }
            },
        )
        .collect()
}

/// `metrics.csv`: one row per run, convention and metric.
pub fn metrics_csv(rows: &[MetricRow]) -> Result<Vec<u8>, BenchError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)
            .map_err(|e| BenchError::io("metrics.csv", e))?;
    }
    w.into_inner().map_err(|e| BenchError::io("metrics.csv", e))
}
