//! What a report is made of, read from the store: runs with their rows and status, the
//! per-seed transfer metrics, and their summaries across seeds.

use std::collections::BTreeMap;
use std::path::Path;

use tb_detect::metrics::{run_detection, RunDetection, Stream};
use tb_results::train_log::RunTrainRow;
use tb_results::{
    Comparison, Convention, EvalRow, Plan, ResultsError, Role, RunPlan, Status, Store,
};

use crate::curve::Curve;
use crate::metrics::{dynamics_change, multi_task, MetricsConfig, RunMetrics};
use crate::stats;
use crate::stuck::{self, Stuck};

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
    /// The phase that diverged and its step, if one did.
    pub diverged_at: Option<(String, u64)>,
    /// The scores and alarms of its watched phases, in order (`detect_change`).
    pub detection: Option<tb_results::detection::NodeDetection>,
    /// Its stuck phases, in phase order ([`crate::stuck`]).
    pub stuck: Vec<(String, Stuck)>,
}

impl RunData {
    /// The detection outcome of a `detect_change` run, with its recorded scores (none for
    /// other runs).
    pub(crate) fn detection_outcome(&self) -> Option<(RunDetection, Stream)> {
        let plan = self.plan.detection.as_ref()?;
        let rec = self.detection.as_ref()?;
        let d =
            run_detection(&rec.alarms, plan.window_start, plan.end, plan.change_step, plan.horizon);
        let stream = Stream {
            steps: rec.steps.clone(),
            scores: rec.scores.clone(),
            start: plan.window_start,
            end: plan.end,
            change: plan.change_step,
        };
        Some((d, stream))
    }

    /// Curve of phase `name`.
    pub fn curve(&self, name: &str) -> Curve {
        Curve::from_rows(&self.rows, name)
    }

    /// The phase the run's result is read from (the target / post / only phase).
    pub fn evaluated_phase(&self) -> &str {
        &self.plan.evaluated_phase().name
    }

    /// Whether phase `name` ended stuck, and how.
    pub fn stuck_in(&self, name: &str) -> Option<Stuck> {
        self.stuck.iter().find(|(p, _)| p == name).map(|(_, s)| *s)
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
    /// The clips `transfer-bench report` drew (`[report] videos = true`), else none.
    pub clips: crate::clips::ClipIndex,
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
    /// `weak` (phase steps, source steps free), `strong` (source steps counted), `final` (a
    /// run's own curve), `detection`.
    pub convention: Convention,
    /// Metric name.
    pub metric: String,
    /// Value; empty: not defined (e.g. threshold not reached).
    pub value: Option<f64>,
    /// What ended stuck, joined with `;`: the run's phases ([`crate::stuck`]), and `baseline`
    /// when its multi-task baseline did.
    pub stuck: String,
    /// Why the row is left out of the aggregates (empty: counted), e.g. `stuck before the
    /// change`: its reference is degenerate, so its value compares with nothing.
    pub excluded: String,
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
            let rows = store.run_rows_except(r, &damaged)?;
            let train = store.run_train_rows_except(r, &damaged)?;
            let stuck = r
                .phases
                .iter()
                .filter_map(|p| {
                    stuck::phase(&rows, &train, &p.name, metrics_config.stuck_evals)
                        .map(|s| (p.name.clone(), s))
                })
                .collect();
            let (mut steps_done, mut diverged_at) = (0, None);
            let mut detection: Option<tb_results::detection::NodeDetection> = None;
            for p in r.phases.iter().filter(|p| !damaged.contains(&p.node)) {
                let s = store.node_status(&p.node)?;
                steps_done += s.phase_step;
                // A diverged node stops at the step of its divergence.
                if s.status == Status::Diverged && diverged_at.is_none() {
                    diverged_at = Some((p.name.clone(), s.phase_step));
                }
                if let Some(d) = store.node_detection(&p.node)? {
                    detection.get_or_insert_with(Default::default).extend(&d);
                }
            }
            runs.push(RunData {
                plan: r.clone(),
                rows,
                train,
                status,
                error,
                steps_done,
                diverged_at,
                detection,
                stuck,
            });
        }
        let mut wall_s = 0.0;
        for n in &plan.nodes {
            wall_s += store.node_status(&n.id)?.wall_s;
        }
        let clips = if metrics_config.videos {
            crate::clips::ClipIndex::read(dir)
        } else {
            Default::default()
        };
        Ok(ReportData { plan, spec_text, metrics_config, runs, wall_s, clips })
    }

    /// Runs of `experiment`.
    pub fn experiment_runs<'a>(&'a self, experiment: &'a str) -> impl Iterator<Item = &'a RunData> {
        self.runs.iter().filter(move |r| r.plan.experiment == experiment)
    }

    /// What the report measures in `experiment`, from its runs' roles.
    pub fn comparison(&self, experiment: &str) -> Option<Comparison> {
        Comparison::of(self.experiment_runs(experiment).map(|r| &r.plan.role))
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

    /// Why none of `run`'s metrics is counted, if so: the training before its change ended
    /// stuck, so it has no threshold ("the performance before the change" is a broken policy's).
    pub fn exclusion(&self, run: &RunData) -> Option<String> {
        let Role::Change { threshold_phase, .. } = &run.plan.role else {
            return None;
        };
        let pre = &run.plan.phases.get(*threshold_phase)?.name;
        run.stuck_in(pre).map(|_| "stuck before the change".to_string())
    }

    /// Whether the multi-task baseline `run` is compared with ended stuck.
    pub fn baseline_stuck(&self, run: &RunData) -> bool {
        matches!(run.plan.role, Role::Transfer { .. })
            && self.reference_of(run).is_some_and(|b| b.stuck_in(b.evaluated_phase()).is_some())
    }

    /// What ended stuck for `run`: its own phases, and `baseline` when its multi-task
    /// baseline did.
    pub fn stuck_labels(&self, run: &RunData) -> Vec<String> {
        let mut v: Vec<String> = run.stuck.iter().map(|(p, _)| p.clone()).collect();
        if self.baseline_stuck(run) {
            v.push("baseline".into());
        }
        v
    }

    /// Every metric of every run.
    pub fn metric_rows(&self) -> Vec<MetricRow> {
        let mut out = Vec::new();
        for run in &self.runs {
            let p = &run.plan;
            let stuck = self.stuck_labels(run).join(";");
            let excluded = self.exclusion(run).unwrap_or_default();
            // A stuck baseline's threshold (0.9 of a broken policy's return) is no threshold;
            // the differences to the baseline stay (a from-scratch run that fails is a result).
            let baseline_stuck = self.baseline_stuck(run);
            let diverged = run.status == Status::Diverged;
            let mut values = detection_values(run);
            values.extend(self.role_values(run));
            for (convention, metric, value) in values {
                let thresholded = matches!(
                    metric,
                    "threshold" | "time_to_threshold" | "reference_time_to_threshold"
                );
                let excluded = if excluded.is_empty() && baseline_stuck && thresholded {
                    "baseline stuck, so no threshold".to_string()
                } else {
                    excluded.clone()
                };
                out.push(MetricRow {
                    experiment: p.experiment.clone(),
                    condition: p.condition.clone(),
                    algorithm: p.algo.clone(),
                    seed: p.seed,
                    convention,
                    metric: metric.into(),
                    value,
                    stuck: stuck.clone(),
                    excluded,
                    diverged,
                });
            }
        }
        out
    }

    /// The metrics of `run`'s role: weak and strong against its reference, or its final
    /// curve's for a run without one.
    fn role_values(&self, run: &RunData) -> Vec<MetricValue> {
        let (p, cfg) = (&run.plan, &self.metrics_config);
        let mut out = Vec::new();
        match &p.role {
            Role::Transfer { phase, strong_offset, .. } => {
                if let Some(b) = self.reference_of(run) {
                    let target = run.curve(&p.phases[*phase].name);
                    let base = b.curve(b.evaluated_phase());
                    let s = *strong_offset as f64;
                    if !target.is_empty() && !base.is_empty() {
                        out.extend(values(
                            Convention::Weak,
                            &multi_task(&target, &base, s, false, cfg),
                        ));
                        out.extend(values(
                            Convention::Strong,
                            &multi_task(&target, &base, s, true, cfg),
                        ));
                    }
                }
            }
            Role::Change { phase, threshold_phase, threshold_k, strong_offset, .. } => {
                let pre = run.curve(&p.phases[*threshold_phase].name);
                let post = run.curve(&p.phases[*phase].name);
                if let (Some(th), false) = (pre.last_mean(*threshold_k), post.is_empty()) {
                    let scratch = self.reference_of(run).map(|s| s.curve(s.evaluated_phase()));
                    let s = *strong_offset as f64;
                    for (conv, strong) in [(Convention::Weak, false), (Convention::Strong, true)] {
                        let m = dynamics_change(&post, th, scratch.as_ref(), s, strong, cfg);
                        out.extend(values(conv, &m));
                    }
                    // The paper's threshold: the last evaluation before the change.
                    if let Some(paper) = pre.last_mean(1) {
                        for (conv, strong) in
                            [(Convention::Weak, false), (Convention::Strong, true)]
                        {
                            let m = dynamics_change(&post, paper, None, s, strong, cfg);
                            out.extend([
                                (conv, "threshold_paper", m.threshold),
                                (conv, "jumpstart_paper", m.jumpstart),
                                (conv, "asymptotic_paper", m.asymptotic),
                                (conv, "time_to_threshold_paper", m.time_to_threshold),
                            ]);
                        }
                    }
                }
            }
            _ => {
                let last = run.curve(run.evaluated_phase());
                // A run not evaluated yet has no metrics, as a transfer run without curves
                // has none: it is not counted, and the report lists it as not done.
                if last.is_empty() {
                    return out;
                }
                let m = RunMetrics {
                    asymptotic: last.last_mean(cfg.asymptote_k),
                    jumpstart: last.first(),
                    area: last
                        .points
                        .last()
                        .and_then(|l| crate::metrics::area(&last, 0.0, l.phase_step, 0.0, false)),
                    ..Default::default()
                };
                out.extend(values(Convention::Final, &m));
            }
        }
        out
    }
}

/// One metric of a run: its convention, name and value.
type MetricValue = (Convention, &'static str, Option<f64>);

/// A `detect_change` run's detection outcome as metrics (none for other runs).
fn detection_values(run: &RunData) -> Vec<MetricValue> {
    let Some((d, _)) = run.detection_outcome() else { return Vec::new() };
    let c = Convention::Detection;
    let mut v = vec![
        (c, "delay", d.delay.map(|x| x as f64)),
        (c, "false_alarms", Some(d.false_alarms as f64)),
        (c, "steps_before_change", Some(d.steps_before_change as f64)),
        (c, "steps_to_first_false_alarm", Some(d.steps_to_first_false_alarm as f64)),
    ];
    if run.plan.detection.as_ref().is_some_and(|d| d.change_step.is_some()) {
        v.push((c, "missed", Some(if d.missed { 1.0 } else { 0.0 })));
        v.push((c, "later_alarms", Some(d.later_alarms as f64)));
    }
    v
}

/// The transfer metrics of `m`, in the order metrics.csv lists them.
fn values(convention: Convention, m: &RunMetrics) -> [MetricValue; 8] {
    [
        (convention, "jumpstart", m.jumpstart),
        (convention, "asymptotic", m.asymptotic),
        (convention, "time_to_threshold", m.time_to_threshold),
        (convention, "reference_time_to_threshold", m.reference_time_to_threshold),
        (convention, "threshold", m.threshold),
        (convention, "area", m.area),
        (convention, "reference_area", m.reference_area),
        (convention, "transfer_ratio", m.transfer_ratio),
    ]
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
    pub convention: Convention,
    /// Metric.
    pub metric: String,
    /// Runs counted (those not excluded).
    pub n: usize,
    /// Runs left out, by reason (`stuck before the change`: 3), in name order.
    pub excluded: Vec<(String, usize)>,
    /// Runs where the metric is defined.
    pub defined: usize,
    /// Mean, standard deviation, IQM of the defined values.
    pub mean: f64,
    /// Sample standard deviation.
    pub std: f64,
    /// Interquartile mean.
    pub iqm: f64,
    /// 95% Student-t interval of the mean over seeds (NaN with fewer than two values).
    pub ci: (f64, f64),
    /// Runs with something stuck, counted or not, by what (`pre`: 1, `baseline`: 2).
    pub stuck: Vec<(String, usize)>,
    /// Diverged runs.
    pub diverged: usize,
}

/// Groups metric rows and summarises each group across seeds.
pub fn summarize(rows: &[MetricRow]) -> Vec<Summary> {
    let mut groups: BTreeMap<(String, String, String, Convention, String), Vec<&MetricRow>> =
        BTreeMap::new();
    for r in rows {
        groups
            .entry((
                r.experiment.clone(),
                r.condition.clone(),
                r.algorithm.clone(),
                r.convention,
                r.metric.clone(),
            ))
            .or_default()
            .push(r);
    }
    groups
        .into_iter()
        .map(|((experiment, condition, algorithm, convention, metric), all)| {
            let labels = |f: fn(&MetricRow) -> &str| {
                crate::format::counts(all.iter().map(|r| f(r)).filter(|l| !l.is_empty()))
            };
            let (excluded, stuck) = (labels(|r| &r.excluded), labels(|r| &r.stuck));
            let rs: Vec<&MetricRow> = all.into_iter().filter(|r| r.excluded.is_empty()).collect();
            let vals: Vec<f64> =
                rs.iter().filter_map(|r| r.value).filter(|v| v.is_finite()).collect();
            let (mean, std, iqm) = if vals.is_empty() {
                (f64::NAN, f64::NAN, f64::NAN)
            } else {
                (stats::mean(&vals), stats::std_dev(&vals), stats::iqm(&vals))
            };
            // Student-t: its coverage holds at n = 3 (docs/metrics.md).
            let ci = crate::student::mean_t_interval(&vals, stats::CONFIDENCE)
                .map_or((f64::NAN, f64::NAN), |i| (i.lo, i.hi));
            Summary {
                experiment,
                condition,
                algorithm,
                convention,
                metric,
                n: rs.len(),
                excluded,
                defined: vals.len(),
                mean,
                std,
                iqm,
                ci,
                stuck,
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

/// A summary as a table cell: mean [95% Student-t interval] (i/n reached); one value has no
/// interval (the table's `n` column gives n).
pub(crate) fn cell(s: Option<&Summary>) -> String {
    let timed = s.is_some_and(|s| s.metric.contains("time_to_threshold"));
    match s {
        None => "–".into(),
        Some(s) if s.n == 0 => "not counted".into(),
        Some(s) if s.defined == 0 && timed => format!("not reached (0/{})", s.n),
        Some(s) if s.defined == 0 => "–".into(),
        Some(s) => {
            let reach = if s.defined < s.n {
                format!(" ({}/{} reached)", s.defined, s.n)
            } else {
                String::new()
            };
            if s.defined > 1 {
                let v = |x| crate::format::metric_value(&s.metric, x);
                format!("{} [{}, {}]{reach}", v(s.mean), v(s.ci.0), v(s.ci.1))
            } else {
                format!("{}{reach}", crate::format::metric_value(&s.metric, s.mean))
            }
        }
    }
}
