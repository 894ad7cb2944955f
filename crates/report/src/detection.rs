//! The detection section of a `detect_change` experiment: per detector, algorithm and change,
//! the delay from the change to the first alarm after it (median with its distribution-free
//! order-statistic interval, none for one run, and the 90th percentile, a miss counting as the
//! whole horizon), the misses, the false alarms per million steps watched (with the exact
//! Poisson interval), and the alarms after a detection (each a further transfer); the cost
//! against the oracle (Student-t intervals of the mean, as the metrics table's); the
//! delay-versus-false-alarm curve of each detector from its threshold replayed on the recorded
//! scores; and the score streams. The median's and the rates' intervals hold their coverage at
//! the few seeds a benchmark runs, or say what they cover (a median over 5 runs cannot reach
//! 95%); the t intervals assume a roughly normal cost across seeds.

use tb_detect::metrics::sweep;
use tb_detect::RuleConfig;

use crate::curve::Curve;
use crate::data::{ReportData, RunData};
use crate::exact::{median_interval, poisson_rate};
use crate::format::number as num;
use crate::plot::{color, Figure, Panel, Rule, Series};
use crate::stats;
use crate::student::mean_t_interval;

/// One row of the detection table.
#[derive(Debug, Clone)]
pub struct DetectionRow {
    /// Detector.
    pub detector: String,
    /// Algorithm.
    pub algorithm: String,
    /// The change, or `control`.
    pub change: String,
    /// Runs.
    pub runs: usize,
    /// Median delay with its order-statistic interval and that interval's coverage (change
    /// runs): at least 95%, or less where there are too few runs to reach it.
    pub median: Option<(stats::Interval, f64)>,
    /// 90th percentile delay.
    pub p90: Option<f64>,
    /// Change runs with no alarm within the horizon.
    pub missed: usize,
    /// False alarms (before the change, or anywhere on a control run).
    pub false_alarms: u64,
    /// False alarms per million steps watched, with the exact Poisson 95% interval of the
    /// rate (`None` when no step was watched before a change).
    pub per_million: Option<stats::Interval>,
    /// First false alarms per million steps watched until them: each run's first, over the
    /// steps before it, with the exact Poisson interval. Later alarms cluster after a first
    /// one's transfer, so only this rate has independent events behind its interval.
    pub first_per_million: Option<stats::Interval>,
    /// Alarms after the detection, summed over the change runs (each one another transfer).
    pub later_alarms: u64,
    /// The return of the last evaluation after the change minus the oracle's on the same
    /// seed: mean over seeds with its 95% Student-t interval (change runs of other detectors).
    pub final_vs_oracle: Option<stats::Interval>,
    /// The mean evaluation return after the change (the area under the curve per
    /// evaluation, the evaluation at the change step left out) minus the oracle's, likewise.
    pub area_vs_oracle: Option<stats::Interval>,
    /// Change runs compared with the oracle's on their seed (the n of the two above).
    pub compared: usize,
}

/// The return of the last evaluation of `run`'s last phase, and its [`area_after_change`].
fn end_and_area(run: &RunData) -> Option<(f64, f64)> {
    let c = run.curve(run.evaluated_phase());
    Some((c.last_mean(1)?, area_after_change(&c)?))
}

/// The mean of a post-change curve's evaluations after the change step. The one at the change
/// step is left out: it sees the oracle's agent just transferred and every other detector's
/// not yet, and it stands for a whole evaluation interval, so a delay of tens of steps would
/// be credited thousands of steps of the old policy.
fn area_after_change(c: &Curve) -> Option<f64> {
    let after: Vec<f64> = c.points.iter().filter(|p| p.phase_step > 0.0).map(|p| p.value).collect();
    (!after.is_empty()).then(|| stats::mean(&after))
}

/// Per seed, `run`'s (final, area) minus the oracle's on the same algorithm, change and seed.
fn against_oracle(data: &ReportData, exp: &str, run: &RunData) -> Option<(f64, f64)> {
    let d = run.plan.detection.as_ref()?;
    d.change_step?;
    let oracle = data.experiment_runs(exp).find(|o| {
        o.plan.algo == run.plan.algo
            && o.plan.seed == run.plan.seed
            && o.plan
                .detection
                .as_ref()
                .is_some_and(|od| od.detector == "oracle" && od.change == d.change)
    })?;
    let ((f, a), (of, oa)) = (end_and_area(run)?, end_and_area(oracle)?);
    Some((f - of, a - oa))
}

/// The mean of `x` with its Student-t interval (the value alone, as a point, for one).
fn mean_interval(x: &[f64]) -> Option<stats::Interval> {
    match x {
        [] => None,
        [v] => Some(stats::Interval { point: *v, lo: *v, hi: *v }),
        _ => mean_t_interval(x, stats::CONFIDENCE),
    }
}

fn groups(data: &ReportData, exp: &str) -> Vec<(String, String, String)> {
    let mut keys = Vec::new();
    for r in data.experiment_runs(exp) {
        if let Some(d) = &r.plan.detection {
            let change = if d.change_step.is_some() { d.change.clone() } else { "control".into() };
            let k = (d.detector.clone(), r.plan.algo.clone(), change);
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
    }
    keys
}

fn in_group<'a>(
    data: &'a ReportData,
    exp: &'a str,
    key: &'a (String, String, String),
) -> impl Iterator<Item = &'a RunData> {
    data.experiment_runs(exp).filter(move |r| {
        r.plan.algo == key.1
            && r.plan.detection.as_ref().is_some_and(|d| {
                d.detector == key.0
                    && (if d.change_step.is_some() {
                        d.change == key.2
                    } else {
                        key.2 == "control"
                    })
            })
    })
}

/// The detection table of experiment `exp` (empty when it is not a `detect_change`).
pub fn rows(data: &ReportData, exp: &str) -> Vec<DetectionRow> {
    groups(data, exp)
        .iter()
        .map(|key| {
            let mut outcomes = Vec::new();
            let mut horizon = 0;
            let (mut finals, mut areas) = (Vec::new(), Vec::new());
            for r in in_group(data, exp, key) {
                if let Some((d, _)) = r.detection_outcome() {
                    horizon = r.plan.detection.as_ref().map_or(0, |p| p.horizon);
                    outcomes.push(d);
                }
                if key.0 != "oracle" {
                    if let Some((f, a)) = against_oracle(data, exp, r) {
                        finals.push(f);
                        areas.push(a);
                    }
                }
            }
            let control = key.2 == "control";
            let delays: Vec<f64> =
                outcomes.iter().map(|o| o.delay.unwrap_or(horizon) as f64).collect();
            let (median, p90) = if control || delays.is_empty() {
                (None, None)
            } else {
                (median_interval(&delays, stats::CONFIDENCE), Some(stats::quantile(&delays, 0.9)))
            };
            let watched: u64 = outcomes.iter().map(|o| o.steps_before_change).sum();
            let until_first: u64 = outcomes.iter().map(|o| o.steps_to_first_false_alarm).sum();
            let firsts = outcomes.iter().filter(|o| o.false_alarms > 0).count() as u64;
            DetectionRow {
                detector: key.0.clone(),
                algorithm: key.1.clone(),
                change: key.2.clone(),
                runs: outcomes.len(),
                median,
                p90,
                missed: outcomes.iter().filter(|o| o.missed).count(),
                false_alarms: outcomes.iter().map(|o| o.false_alarms).sum(),
                per_million: poisson_rate(
                    outcomes.iter().map(|o| o.false_alarms).sum(),
                    watched as f64 / 1e6,
                    stats::CONFIDENCE,
                ),
                first_per_million: poisson_rate(
                    firsts,
                    until_first as f64 / 1e6,
                    stats::CONFIDENCE,
                ),
                later_alarms: outcomes.iter().map(|o| o.later_alarms).sum(),
                final_vs_oracle: mean_interval(&finals),
                area_vs_oracle: mean_interval(&areas),
                compared: finals.len(),
            }
        })
        .collect()
}

/// The table's header and cells.
pub fn table(rows: &[DetectionRow]) -> (Vec<String>, Vec<Vec<String>>) {
    let header = [
        "detector",
        "algorithm",
        "change",
        "runs",
        "median delay (steps) [95% CI, or its coverage]",
        "90th pct delay",
        "missed",
        "false alarms",
        "false alarms / 1M steps [95% CI]",
        "first false alarms / 1M steps [95% CI]",
        "alarms after detection",
        "final return − oracle's [95% CI]",
        "area after change − oracle's [95% CI]",
    ]
    .map(String::from)
    .to_vec();
    let cells = rows
        .iter()
        .map(|r| {
            // One value has no interval.
            let interval = |i: &Option<stats::Interval>, n: usize| {
                i.as_ref().map_or("–".into(), |m| {
                    if n < 2 {
                        num(m.point)
                    } else {
                        format!("{} [{}, {}]", num(m.point), num(m.lo), num(m.hi))
                    }
                })
            };
            // The oracle alarms at the change by construction: its values have no spread.
            let oracle = r.detector == "oracle";
            let median = r.median.as_ref().map_or("–".into(), |(m, cover)| {
                if r.runs < 2 || oracle {
                    num(m.point)
                } else if *cover < stats::CONFIDENCE {
                    // Too few runs for 95%: the sample's range, with what it covers.
                    format!(
                        "{} [{}, {}] ({:.1}%)",
                        num(m.point),
                        num(m.lo),
                        num(m.hi),
                        100.0 * cover
                    )
                } else {
                    format!("{} [{}, {}]", num(m.point), num(m.lo), num(m.hi))
                }
            });
            let rate = |i: &Option<stats::Interval>| match i {
                Some(i) if !oracle => format!("{} [{}, {}]", num(i.point), num(i.lo), num(i.hi)),
                _ => "–".into(),
            };
            let control = r.change == "control";
            vec![
                r.detector.clone(),
                r.algorithm.clone(),
                r.change.clone(),
                r.runs.to_string(),
                median,
                r.p90.map_or("–".into(), num),
                if control { "–".into() } else { format!("{}/{}", r.missed, r.runs) },
                r.false_alarms.to_string(),
                rate(&r.per_million),
                rate(&r.first_per_million),
                if control { "–".into() } else { r.later_alarms.to_string() },
                interval(&r.final_vs_oracle, r.compared),
                interval(&r.area_vs_oracle, r.compared),
            ]
        })
        .collect();
    (header, cells)
}

/// Thresholds to replay a rule at: multiples of its own (the probability of BOCPD across its
/// range).
fn thresholds(rule: &RuleConfig) -> Vec<f64> {
    match rule {
        RuleConfig::Bocpd { .. } => vec![0.1, 0.3, 0.5, 0.7, 0.9, 0.99],
        _ => [0.25, 0.5, 1.0, 2.0, 4.0, 8.0].iter().map(|f| f * rule.threshold()).collect(),
    }
}

/// The rule each detector of `exp` ran with (from its watched nodes).
fn rules(data: &ReportData, exp: &str) -> Vec<(String, RuleConfig)> {
    let mut out: Vec<(String, RuleConfig)> = Vec::new();
    for r in data.experiment_runs(exp) {
        for p in &r.plan.phases {
            let Some(w) = data.plan.node(&p.node).and_then(|n| n.watch.as_ref()) else { continue };
            if let Some(rule) = &w.rule {
                if !out.iter().any(|(d, _)| d == &w.detector) {
                    out.push((w.detector.clone(), rule.clone()));
                }
            }
        }
    }
    out
}

/// Keeps at most `n` points, the largest of each bucket (spikes stay visible).
fn thin(points: &[(f64, f64)], n: usize) -> Vec<(f64, f64)> {
    let size = points.len().div_ceil(n.max(1)).max(1);
    points
        .chunks(size)
        .map(|c| *c.iter().max_by(|a, b| a.1.total_cmp(&b.1)).expect("chunks are not empty"))
        .collect()
}

/// The detection figures of `exp`: the threshold sweep, and each detector's scores on one run
/// per change and on a control run.
pub fn figures(data: &ReportData, exp: &str) -> Vec<(String, String, Figure)> {
    let rules = rules(data, exp);
    if rules.is_empty() {
        return Vec::new();
    }
    let mut out = Vec::new();
    let sweep_panels: Vec<Panel> =
        rules.iter().map(|(detector, rule)| sweep_panel(data, exp, detector, rule)).collect();
    out.push((
        format!("{exp}_detection_sweep"),
        format!("Detection of `{exp}`: each detector's threshold replayed on the recorded scores (multiples of the spec's; BOCPD's probability from 0.1 to 0.99), median delay over the change runs (a miss counts as the horizon) against false alarms per million steps watched. A replay is detection only: with on_alarm = \"transfer\" another threshold would also have changed the later training."),
        Figure { title: format!("{}: {exp}, delay against false alarms", data.plan.name), panels: sweep_panels },
    ));
    let panels: Vec<Panel> =
        rules.iter().flat_map(|(detector, _)| score_panels(data, exp, detector)).collect();
    if !panels.is_empty() {
        out.push((
            format!("{exp}_detection_scores"),
            format!("Scores of `{exp}`'s detectors, one run per change and one control run (the first seed and algorithm that has it): what each rule read (CUSUM: every transition's standardised NLL under the dynamics models; BOCPD: its mean per episode; Page-Hinkley: standardised episode returns; the largest of each bucket when thinned), with the true change and the alarms."),
            Figure { title: format!("{}: {exp}, detector scores", data.plan.name), panels },
        ));
    }
    out
}

/// `detector`'s threshold sweep: median delay against false alarms, one series per algorithm.
fn sweep_panel(data: &ReportData, exp: &str, detector: &str, rule: &RuleConfig) -> Panel {
    let mut p = Panel {
        title: format!("{detector}: threshold sweep"),
        x_label: "false alarms per 1M steps".into(),
        y_label: "median delay (env steps)".into(),
        ..Default::default()
    };
    let mut algos: Vec<String> = Vec::new();
    for r in data.experiment_runs(exp) {
        if !algos.contains(&r.plan.algo) {
            algos.push(r.plan.algo.clone());
        }
    }
    for (ai, algo) in algos.iter().enumerate() {
        let mut streams = Vec::new();
        let mut horizon = 0;
        for r in data.experiment_runs(exp).filter(|r| &r.plan.algo == algo) {
            let Some(d) = &r.plan.detection else { continue };
            if d.detector != detector {
                continue;
            }
            if let Some((_, s)) = r.detection_outcome() {
                horizon = d.horizon;
                streams.push(s);
            }
        }
        if streams.is_empty() {
            continue;
        }
        let ts = thresholds(rule);
        let pts = sweep(&streams, rule, &ts, horizon);
        p.series.push(Series {
            label: algo.clone(),
            color: color(ai),
            width: 2.0,
            points: pts
                .iter()
                .filter_map(|s| Some((s.false_alarms_per_million, s.median_delay?)))
                .collect(),
            dots: true,
            titles: pts
                .iter()
                .filter(|s| s.median_delay.is_some())
                .map(|s| {
                    format!(
                        "threshold {}: median delay {}, miss rate {}, {} false alarms / 1M",
                        num(s.threshold),
                        num(s.median_delay.unwrap_or(0.0)),
                        num(s.miss_rate),
                        num(s.false_alarms_per_million)
                    )
                })
                .collect(),
            ..Default::default()
        });
    }
    p
}

/// `detector`'s scores: one panel per change (and the control), each from the first run that
/// has it.
fn score_panels(data: &ReportData, exp: &str, detector: &str) -> Vec<Panel> {
    let mut panels = Vec::new();
    let mut shown: Vec<String> = Vec::new();
    for run in data.experiment_runs(exp) {
        let (Some(rec), Some(plan)) = (&run.detection, &run.plan.detection) else { continue };
        let label = if plan.change_step.is_some() { plan.change.clone() } else { "control".into() };
        if plan.detector != detector || shown.contains(&label) {
            continue;
        }
        shown.push(label.clone());
        let pts: Vec<(f64, f64)> =
            rec.steps.iter().zip(&rec.scores).map(|(s, v)| (*s as f64, *v)).collect();
        let mut p = Panel {
            title: format!("{detector}, {label} ({}, seed {})", run.plan.algo, run.plan.seed),
            x_label: "env steps".into(),
            y_label: "score".into(),
            ..Default::default()
        };
        p.series.push(Series {
            label: "score".into(),
            color: color(0),
            width: 1.0,
            points: thin(&pts, 1500),
            ..Default::default()
        });
        if let Some(c) = plan.change_step {
            p.vlines.push(Rule { at: c as f64, label: "change".into(), color: "#000".into() });
        }
        for a in &rec.alarms {
            p.vlines.push(Rule { at: *a as f64, label: "alarm".into(), color: "#D55E00".into() });
        }
        panels.push(p);
    }
    panels
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::Point;

    fn curve(points: &[(f64, f64)]) -> Curve {
        let points = points
            .iter()
            .map(|&(s, v)| Point { phase_step: s, global_step: 90_000.0 + s, value: v })
            .collect();
        Curve { points }
    }

    #[test]
    fn the_area_leaves_out_the_evaluation_at_the_change_step() {
        // The old policy's 1000 at the change step is not counted: (100 + 400 + 700) / 3.
        let c = curve(&[(0.0, 1000.0), (5000.0, 100.0), (10_000.0, 400.0), (15_000.0, 700.0)]);
        assert_eq!(area_after_change(&c), Some(400.0));
        assert_eq!(area_after_change(&curve(&[(0.0, 1000.0)])), None);
    }

    #[test]
    fn a_row_of_one_run_gives_its_value_without_an_interval() {
        let iv = |point| Some(stats::Interval { point, lo: point, hi: point });
        let row = |runs, compared| DetectionRow {
            median: iv(25.0).map(|i| (i, 0.96)),
            ..row(runs, compared)
        };
        let (header, cells) = table(&[row(1, 1), row(2, 2), row(2, 1)]);
        let (delay, area) = (col(&header, "median delay"), col(&header, "area after change"));
        assert_eq!(cells[0][delay], "25.0");
        assert_eq!(cells[0][area], "26.0");
        assert_eq!(cells[1][delay], "25.0 [25.0, 25.0]");
        assert_eq!(cells[1][area], "26.0 [26.0, 26.0]");
        // Two change runs, only one with an oracle run on its seed.
        assert_eq!(cells[2][delay], "25.0 [25.0, 25.0]");
        assert_eq!(cells[2][area], "26.0");
    }

    fn row(runs: usize, compared: usize) -> DetectionRow {
        let iv = |point| Some(stats::Interval { point, lo: point, hi: point });
        DetectionRow {
            detector: "mbcd".into(),
            algorithm: "td3".into(),
            change: "pole.mass*=3".into(),
            runs,
            median: None,
            p90: Some(25.0),
            missed: 0,
            false_alarms: 0,
            per_million: None,
            first_per_million: None,
            later_alarms: 0,
            final_vs_oracle: iv(-929.6),
            area_vs_oracle: iv(26.0),
            compared,
        }
    }

    fn col(header: &[String], name: &str) -> usize {
        header.iter().position(|h| h.starts_with(name)).unwrap()
    }

    #[test]
    fn a_median_over_too_few_runs_for_95_percent_shows_its_coverage() {
        // 5 delays: the order-statistic interval is the range, which covers 93.75%; 6 reach
        // 96.9%, and show no coverage.
        let five = DetectionRow {
            median: median_interval(&[42.0, 25.0, 29.0, 28.0, 30.0], stats::CONFIDENCE),
            ..row(5, 5)
        };
        let six = DetectionRow {
            median: median_interval(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], stats::CONFIDENCE),
            ..row(6, 6)
        };
        let (header, cells) = table(&[five, six]);
        assert_eq!(cells[0][col(&header, "median delay")], "29.0 [25.0, 42.0] (93.8%)");
        assert_eq!(cells[1][col(&header, "median delay")], "3.500 [1.000, 6.000]");
    }

    #[test]
    fn rates_carry_their_poisson_interval_and_the_oracle_has_none() {
        let rates = DetectionRow {
            per_million: poisson_rate(3, 0.4, stats::CONFIDENCE),
            first_per_million: poisson_rate(1, 0.36, stats::CONFIDENCE),
            ..row(5, 5)
        };
        let oracle = DetectionRow {
            detector: "oracle".into(),
            median: median_interval(&[0.0; 5], stats::CONFIDENCE),
            per_million: poisson_rate(0, 0.4, stats::CONFIDENCE),
            ..row(5, 0)
        };
        let (header, cells) = table(&[rates, row(5, 5), oracle]);
        // 3 alarms in 400k steps: 7.5 per 1M, [0.6187, 8.767] / 0.4; 1 first in 360k steps,
        // [0.02532, 5.572] / 0.36.
        assert_eq!(cells[0][col(&header, "false alarms / 1M")], "7.500 [1.547, 21.9]");
        assert_eq!(cells[0][col(&header, "first false alarms / 1M")], "2.778 [0.070, 15.5]");
        // No steps watched before a change: no rate.
        assert_eq!(cells[1][col(&header, "false alarms / 1M")], "–");
        // The oracle alarms at the change by construction: its delay alone, no rate.
        assert_eq!(cells[2][col(&header, "median delay")], "0.000");
        assert_eq!(cells[2][col(&header, "false alarms / 1M")], "–");
    }
}
