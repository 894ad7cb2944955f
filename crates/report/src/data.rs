//! What a report is made of, read from the store: runs with their rows and status, the
//! per-seed transfer metrics, and their summaries across seeds.

use std::collections::BTreeMap;
use std::path::Path;

use tb_results::train_log::RunTrainRow;
use tb_results::{EvalRow, Plan, ResultsError, Role, RunPlan, Status, Store};

use crate::curve::Curve;
use crate::metrics::{dynamics_change, is_stuck, multi_task, MetricsConfig, RunMetrics};
use crate::stats;

/// One run as stored.
pub struct RunData {
    /// The plan of the run.
    pub plan: RunPlan,
    /// Its evaluation rows.
    pub rows: Vec<EvalRow>,
    /// Its training diagnostics.
    pub train: Vec<RunTrainRow>,
    /// Its status.
    pub status: Status,
    /// Its error, if diverged or failed.
    pub error: Option<String>,
    /// Env steps done over all phases.
    pub steps_done: u64,
    /// The scores and alarms of its watched phases, in order (`detect_change`).
    pub detection: Option<tb_results::detection::NodeDetection>,
}

impl RunData {
    /// Curve of phase `name`.
    pub fn curve(&self, name: &str) -> Curve {
        Curve::from_rows(&self.rows, name)
    }

    /// The phase the run's result is read from (the target / post / only phase).
    pub fn last_phase(&self) -> &str {
        &self.plan.evaluated_phase().name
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
    /// Reads results folder `dir`: plan.json and the run and node files, nothing else (the
    /// spec text is shown when present, never parsed).
    pub fn load(dir: &Path) -> Result<Self, ResultsError> {
        let store = Store::new(dir);
        let plan = store.plan()?;
        let spec_text = std::fs::read_to_string(dir.join("spec.toml")).unwrap_or_default();
        let metrics_config = plan.report.clone();
        let mut runs = Vec::new();
        for r in &plan.runs {
            let (mut status, mut error) = store.run_status(r)?;
            // A damaged phase (shown only with --allow-damaged) makes its run not done, and
            // its files are not read.
            let mut damaged = Vec::new();
            for p in &r.phases {
                if let Some(d) =
                    plan.node(&p.node).map(|n| store.damage(&plan, n)).transpose()?.flatten()
                {
                    if damaged.is_empty() {
                        (status, error) =
                            (tb_results::Status::Failed, Some(format!("damaged: {}", d.what)));
                    }
                    damaged.push(d.node);
                }
            }
            let mut steps_done = 0;
            let mut detection: Option<tb_results::detection::NodeDetection> = None;
            for p in r.phases.iter().filter(|p| !damaged.contains(&p.node)) {
                steps_done += store.node_status(&p.node)?.phase_step;
                if let Some(d) = store.node_detection(&p.node)? {
                    detection.get_or_insert_with(Default::default).extend(&d);
                }
            }
            runs.push(RunData {
                plan: r.clone(),
                rows: store.run_rows_except(r, &damaged)?,
                train: store.run_train_rows_except(r, &damaged)?,
                status,
                error,
                steps_done,
                detection,
            });
        }
        let mut wall_s = 0.0;
        for n in &plan.nodes {
            wall_s += store.node_status(&n.id)?.wall_s;
        }
        Ok(ReportData { plan, spec_text, metrics_config, runs, wall_s })
    }

    /// Runs of `experiment`.
    pub fn experiment_runs<'a>(&'a self, experiment: &'a str) -> impl Iterator<Item = &'a RunData> {
        self.runs.iter().filter(move |r| r.plan.experiment == experiment)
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

    /// The run `run` is compared with (its role's reference), if it is in the folder.
    pub fn reference_of(&self, run: &RunData) -> Option<&RunData> {
        let id = run.plan.role.reference()?;
        self.runs.iter().find(|r| r.plan.id == id)
    }

    /// The runs of `experiment` that are references of its other runs.
    pub fn is_reference(&self, run: &RunData) -> bool {
        run.plan.role == Role::Reference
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
            let mut row = |convention: &str, metric: String, value: Option<f64>| {
                out.push(MetricRow {
                    experiment: p.experiment.clone(),
                    condition: p.condition.clone(),
                    algorithm: p.algo.clone(),
                    seed: p.seed,
                    convention: convention.into(),
                    metric,
                    value,
                    stuck,
                    diverged,
                });
            };
            if let Some((d, _)) = crate::detection::outcome(run) {
                row("detection", "delay".into(), d.delay.map(|x| x as f64));
                row("detection", "false_alarms".into(), Some(d.false_alarms as f64));
                row("detection", "steps_before_change".into(), Some(d.steps_before_change as f64));
                if p.detection.as_ref().is_some_and(|d| d.change_step.is_some()) {
                    row("detection", "missed".into(), Some(if d.missed { 1.0 } else { 0.0 }));
                    row("detection", "later_alarms".into(), Some(d.later_alarms as f64));
                }
            }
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
                    row(convention, metric.into(), value);
                }
            };
            match &p.role {
                Role::Transfer { phase, strong_offset, .. } => {
                    if let Some(b) = self.reference_of(run) {
                        let target = run.curve(&p.phases[*phase].name);
                        let base = b.curve(b.last_phase());
                        let s = *strong_offset as f64;
                        if !target.is_empty() && !base.is_empty() {
                            push("weak", &multi_task(&target, &base, s, false, cfg));
                            push("strong", &multi_task(&target, &base, s, true, cfg));
                        }
                    }
                }
                Role::Change { phase, threshold_phase, threshold_k, strong_offset, .. } => {
                    let pre = run.curve(&p.phases[*threshold_phase].name);
                    let post = run.curve(&p.phases[*phase].name);
                    if let (Some(th), false) = (pre.last_mean(*threshold_k), post.is_empty()) {
                        let scratch = self.reference_of(run).map(|s| s.curve(s.last_phase()));
                        let s = *strong_offset as f64;
                        push("weak", &dynamics_change(&post, th, scratch.as_ref(), s, false, cfg));
                        push("strong", &dynamics_change(&post, th, scratch.as_ref(), s, true, cfg));
                        // The paper's threshold: the last evaluation before the change.
                        if let Some(paper) = pre.last_mean(1) {
                            for (conv, strong) in [("weak", false), ("strong", true)] {
                                let m = dynamics_change(&post, paper, None, s, strong, cfg);
                                for (metric, value) in [
                                    ("threshold_paper", m.threshold),
                                    ("jumpstart_paper", m.jumpstart),
                                    ("asymptotic_paper", m.asymptotic),
                                    ("time_to_threshold_paper", m.time_to_threshold),
                                ] {
                                    row(conv, metric.into(), value);
                                }
                            }
                        }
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
        .map(|((experiment, condition, algorithm, convention, metric), rs)| {
            let vals: Vec<f64> =
                rs.iter().filter_map(|r| r.value).filter(|v| v.is_finite()).collect();
            let (mean, std, iqm, ci) = if vals.is_empty() {
                (f64::NAN, f64::NAN, f64::NAN, (f64::NAN, f64::NAN))
            } else {
                let iv = stats::aggregate(
                    std::slice::from_ref(&vals),
                    stats::aggregate_mean,
                    cfg.bootstrap_reps,
                    cfg.bootstrap_seed,
                );
                (stats::mean(&vals), stats::std_dev(&vals), stats::iqm(&vals), (iv.lo, iv.hi))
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
        })
        .collect()
}

/// `metrics.csv`: one row per run, convention and metric.
pub fn metrics_csv(rows: &[MetricRow]) -> Result<Vec<u8>, ResultsError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| ResultsError::io("metrics.csv", e))?;
    }
    w.into_inner().map_err(|e| ResultsError::io("metrics.csv", e))
}
