//! Each algorithm's final returns across conditions as rliable shows them: the interquartile
//! mean with its stratified bootstrap interval, and the performance profile (the share of runs
//! scoring above τ, for every τ). Only runs counted are used (docs/metrics.md).

use crate::data::ReportData;
use crate::format::number as num;
use crate::plot::{color, Figure, Panel, Series};
use crate::stats;

/// An algorithm's final returns (mean of the last k evaluations of the evaluated phase) per
/// condition of `exp` (the tasks, in plan order, the same for every algorithm), counted runs
/// only; a condition without such runs is empty.
pub type Finals = (String, Vec<Vec<f64>>);

/// The final returns of every algorithm of `exp`, in plan order, per condition.
pub fn finals(data: &ReportData, exp: &str) -> Vec<Finals> {
    let mut algos: Vec<&str> = Vec::new();
    let mut conds: Vec<&str> = Vec::new();
    for r in data.experiment_runs(exp).filter(|r| !data.is_reference(r)) {
        if !algos.contains(&r.plan.algo.as_str()) {
            algos.push(&r.plan.algo);
        }
        if !conds.contains(&r.plan.condition.as_str()) {
            conds.push(&r.plan.condition);
        }
    }
    let k = data.metrics_config.asymptote_k;
    algos
        .iter()
        .map(|a| {
            let tasks = conds
                .iter()
                .map(|c| {
                    data.experiment_runs(exp)
                        .filter(|r| r.plan.condition == *c && r.plan.algo == *a)
                        .filter(|r| data.exclusion(r).is_none())
                        .filter_map(|r| r.curve(r.evaluated_phase()).last_mean(k))
                        .collect::<Vec<f64>>()
                })
                .collect();
            (a.to_string(), tasks)
        })
        .collect()
}

/// One sentence per algorithm: its IQM over every counted run with rliable's stratified
/// bootstrap interval (none with fewer than 2 runs).
pub fn iqm_lines(data: &ReportData, exp: &str) -> Vec<String> {
    let k = data.metrics_config.asymptote_k;
    finals(data, exp)
        .into_iter()
        .map(|(algo, tasks)| (algo, tasks.into_iter().filter(|t| !t.is_empty()).collect::<Vec<_>>()))
        .filter(|(_, t)| !t.is_empty())
        .map(|(algo, tasks)| {
            let n: usize = tasks.iter().map(Vec::len).sum();
            let what = format!(
                "{}: final return (mean of the last {k} evaluations) over {} condition(s), n = {n} runs:",
                algo.to_uppercase(),
                tasks.len()
            );
            if n < 2 {
                return format!("{what} {} (one run: no IQM interval)", num(tasks[0][0]));
            }
            let iv = stats::aggregate(
                &tasks,
                stats::aggregate_iqm,
                data.metrics_config.bootstrap_reps,
                data.metrics_config.bootstrap_seed,
            );
            format!(
                "{what} IQM {} [{}, {}] (rliable's stratified bootstrap, whose coverage is below 95% at small n)",
                num(iv.point),
                num(iv.lo),
                num(iv.hi)
            )
        })
        .collect()
}

/// The share of runs above `tau`, averaged over tasks (rliable's score distribution).
fn above(tasks: &[Vec<f64>], tau: f64) -> f64 {
    let per: Vec<f64> = tasks
        .iter()
        .map(|t| t.iter().filter(|v| **v > tau).count() as f64 / t.len() as f64)
        .collect();
    stats::mean(&per)
}

/// The performance profile of `exp`: for each algorithm the share of counted runs whose final
/// return is above τ, over a grid of τ from the lowest to the highest; `None` with fewer than
/// two runs in all.
pub fn figure(data: &ReportData, exp: &str) -> Option<Figure> {
    let all: Vec<Finals> = finals(data, exp)
        .into_iter()
        .map(|(a, t)| (a, t.into_iter().filter(|t| !t.is_empty()).collect()))
        .collect();
    let values: Vec<f64> = all.iter().flat_map(|(_, t)| t.iter().flatten().copied()).collect();
    if values.len() < 2 {
        return None;
    }
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let grid: Vec<f64> = if hi > lo {
        (0..=200).map(|i| lo + (hi - lo) * f64::from(i) / 200.0).collect()
    } else {
        vec![lo - 1.0, lo, lo + 1.0]
    };
    let series = all
        .iter()
        .enumerate()
        .filter(|(_, (_, t))| !t.is_empty())
        .map(|(i, (algo, tasks))| {
            // Include each run's own value and just below it, so the steps are drawn sharp.
            let mut xs = grid.clone();
            for v in tasks.iter().flatten() {
                xs.push(*v);
                xs.push(v - (hi - lo).max(1.0) * 1e-9);
            }
            xs.sort_by(f64::total_cmp);
            xs.dedup();
            Series {
                label: algo.to_uppercase(),
                color: color(i),
                width: 2.0,
                points: xs.iter().map(|&x| (x, above(tasks, x))).collect(),
                ..Default::default()
            }
        })
        .collect();
    Some(Figure {
        title: format!("{}: {exp}, performance profile", data.plan.name),
        panels: vec![Panel {
            title: "runs with final return above τ".into(),
            x_label: "τ (final return: mean of the last k evaluations)".into(),
            y_label: "share of runs above τ".into(),
            series,
            ..Default::default()
        }],
    })
}
