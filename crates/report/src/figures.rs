//! The report's figures: learning curves per experiment like the paper's figures 2 to 4, and
//! an aggregate plot of metric estimates with intervals per algorithm.

use std::collections::BTreeMap;

use crate::data::{ReportData, RunData, Summary};
use crate::format::number as num;
use crate::plot::{color, Figure, Panel, Rule, Series};
use crate::stats;
use tb_results::{Comparison, Convention, Role, Status};

/// A line and its band.
pub(crate) type LineBand = (Vec<(f64, f64)>, Vec<(f64, f64, f64)>);

/// Mean curve across runs at each x, with a 95% Student-t interval of the mean (a single run
/// has no band).
pub(crate) fn mean_band(curves: &[Vec<(f64, f64)>]) -> LineBand {
    let mut by_x: BTreeMap<i64, Vec<f64>> = BTreeMap::new();
    for c in curves {
        for (x, y) in c {
            by_x.entry(*x as i64).or_default().push(*y);
        }
    }
    let mut line = Vec::new();
    let mut band = Vec::new();
    for (x, ys) in by_x {
        let m = stats::mean(&ys);
        line.push((x as f64, m));
        if let Some(i) = crate::student::mean_t_interval(&ys, stats::CONFIDENCE) {
            band.push((x as f64, i.lo, i.hi));
        }
    }
    (line, band)
}

/// The mean of `runs` on the phase `phase(run)` as `style` (with its band, and each point's
/// value as hover text), then each run's own line, thin, in the CSS class `seed` (hidden until
/// the page shows each seed), with its run id, step and return on hover.
fn mean_and_seeds(
    runs: &[&RunData],
    phase: impl Fn(&RunData) -> String,
    style: Series,
) -> Vec<Series> {
    let curves: Vec<Vec<(f64, f64)>> = runs.iter().map(|r| points(r, &phase(r), true)).collect();
    let (line, band) = mean_band(&curves);
    let name = style.label.clone();
    let titles = line
        .iter()
        .map(|(x, y)| {
            format!("{name}: mean of {} run(s) at step {}: {}", runs.len(), *x as u64, num(*y))
        })
        .collect();
    let mut out = vec![Series { points: line, band, titles, ..style.clone() }];
    for (r, pts) in runs.iter().zip(curves) {
        out.push(Series {
            label: String::new(),
            color: style.color.clone(),
            width: 1.0,
            titles: pts
                .iter()
                .map(|(x, y)| format!("{}, step {}: return {}", r.plan.id, *x as u64, num(*y)))
                .collect(),
            points: pts,
            class: "seed".into(),
            ..Default::default()
        });
    }
    out
}

fn points(run: &RunData, phase: &str, global: bool) -> Vec<(f64, f64)> {
    run.curve(phase)
        .points
        .iter()
        .map(|p| (if global { p.global_step } else { p.phase_step }, p.value))
        .collect()
}

/// The runs that `runs` are compared with (their roles' references), without repeats.
fn references<'a>(data: &'a ReportData, runs: &[&RunData]) -> Vec<&'a RunData> {
    let mut out: Vec<&RunData> = Vec::new();
    for r in runs.iter().filter_map(|r| data.reference_of(r)) {
        if !out.iter().any(|o| o.plan.id == r.plan.id) {
            out.push(r);
        }
    }
    out
}

/// Thin lines for the stuck and diverged runs among `runs`, on their evaluated phase.
fn flagged(series: &mut Vec<Series>, runs: &[&RunData], col: &str) {
    for r in runs {
        flagged_phase(series, std::slice::from_ref(r), r.evaluated_phase(), col);
    }
}

/// Thin lines for the stuck and diverged runs among `runs`, on phase `phase`.
fn flagged_phase(series: &mut Vec<Series>, runs: &[&RunData], phase: &str, col: &str) {
    for r in runs {
        let stuck = r.stuck_in(phase).is_some();
        let diverged = r.status == Status::Diverged;
        if stuck || diverged {
            series.push(Series {
                label: if diverged { "diverged run (x: stop)".into() } else { "stuck run".into() },
                color: col.into(),
                width: 0.8,
                dash: "1 2".into(),
                points: points(r, phase, true),
                end_marker: diverged.then_some('x'),
                ..Default::default()
            });
        }
    }
}

fn group<'a>(runs: &[&'a RunData], condition: &str, algo: &str) -> Vec<&'a RunData> {
    runs.iter().copied().filter(|r| r.plan.condition == condition && r.plan.algo == algo).collect()
}

fn algorithms(runs: &[&RunData]) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for r in runs {
        let a = r.plan.algo.clone();
        if !v.contains(&a) {
            v.push(a);
        }
    }
    v
}

/// Each condition's colour index, the same in every figure of an experiment: the changed
/// conditions in plan order, then the others; a from-scratch reference takes the colour of the
/// condition it is the reference of (its line is dashed).
pub fn condition_colors(data: &ReportData, runs: &[&RunData]) -> BTreeMap<String, usize> {
    let mut order: Vec<&str> = Vec::new();
    let changed = runs.iter().filter(|r| matches!(r.plan.role, Role::Change { .. }));
    for r in changed.chain(runs.iter().filter(|r| !data.is_reference(r))) {
        if !order.contains(&r.plan.condition.as_str()) {
            order.push(&r.plan.condition);
        }
    }
    let mut colors: BTreeMap<String, usize> =
        order.iter().enumerate().map(|(i, c)| (c.to_string(), i)).collect();
    for r in runs {
        if let Some(reference) = data.reference_of(r) {
            let i = colors[&r.plan.condition];
            colors.entry(reference.plan.condition.clone()).or_insert(i);
        }
    }
    let mut next = order.len();
    for r in runs {
        colors.entry(r.plan.condition.clone()).or_insert_with(|| {
            next += 1;
            next - 1
        });
    }
    colors
}

pub(crate) fn curves_figure(data: &ReportData, exp: &str) -> Figure {
    let runs: Vec<&RunData> = data.experiment_runs(exp).collect();
    let colors = condition_colors(data, &runs);
    let comparison = data.comparison(exp);
    let mut panels = Vec::new();
    for (ai, algo) in algorithms(&runs).iter().enumerate() {
        let mut p = Panel {
            title: format!("{exp}: {}", algo.to_uppercase()),
            x_label: "env steps (source steps counted)".into(),
            y_label: "evaluation return".into(),
            ..Default::default()
        };
        match comparison {
            Some(Comparison::Transfer) => multi_task_curves(&mut p, data, &runs, algo, ai),
            Some(Comparison::Change) => change_curves(&mut p, data, &runs, algo, &colors),
            _ => chain_curves(&mut p, &runs, algo),
        }
        panels.push(p);
    }
    Figure { title: format!("{}: {exp}", data.plan.name), panels }
}

/// A multi-task panel: the source task, the target task after the transfer, the baseline.
fn multi_task_curves(p: &mut Panel, data: &ReportData, runs: &[&RunData], algo: &str, ai: usize) {
    let tr: Vec<&RunData> = runs
        .iter()
        .copied()
        .filter(|r| r.plan.algo == *algo && matches!(r.plan.role, Role::Transfer { .. }))
        .collect();
    let bl = references(data, &tr);
    let col = color(ai);
    if let Some(r) = tr.first() {
        let env = &r.plan.phases[1].env;
        p.title = format!(
            "{} -> {} ({})",
            r.plan.phases[0].env.label(),
            env.label(),
            algo.to_uppercase()
        );
        p.vlines.push(Rule {
            at: r.plan.phases[1].step_offset as f64,
            label: format!(
                "transfer ({})",
                r.plan.phases[1].transfer_in.as_ref().map_or("", |t| t.layers.as_str())
            ),
            color: "#555".into(),
        });
    }
    p.series.extend(mean_and_seeds(
        &tr,
        |r| r.plan.phases[0].name.clone(),
        Series {
            label: "source task (with transfer)".into(),
            color: "#999999".into(),
            width: 1.2,
            dash: "4 3".into(),
            ..Default::default()
        },
    ));
    p.series.extend(mean_and_seeds(
        &tr,
        |r| r.evaluated_phase().to_string(),
        Series {
            label: format!("{algo} transfer (n={})", tr.len()),
            color: col.clone(),
            width: 2.2,
            ..Default::default()
        },
    ));
    p.series.extend(mean_and_seeds(
        &bl,
        |r| r.evaluated_phase().to_string(),
        Series {
            label: format!("{algo} baseline, from scratch (n={})", bl.len()),
            color: "#444444".into(),
            width: 1.8,
            dash: "7 4".into(),
            ..Default::default()
        },
    ));
    flagged(&mut p.series, &tr, &col);
    flagged(&mut p.series, &bl, "#444444");
}

/// A dynamics-change panel: the performance before the change and its threshold, then each
/// changed condition after the transfer, beside its from-scratch reference.
fn change_curves(
    p: &mut Panel,
    data: &ReportData,
    runs: &[&RunData],
    algo: &str,
    colors: &BTreeMap<String, usize>,
) {
    let conds: Vec<String> = {
        let mut v: Vec<String> = Vec::new();
        for r in runs
            .iter()
            .filter(|r| r.plan.algo == *algo && matches!(r.plan.role, Role::Change { .. }))
        {
            if !v.contains(&r.plan.condition) {
                v.push(r.plan.condition.clone());
            }
        }
        v
    };
    p.x_label = "env steps (before and after the change)".into();
    if let Some(first) = conds.first().and_then(|c| group(runs, c, algo).first().copied()) {
        before_the_change(p, runs, first, algo);
    }
    for c in &conds {
        let g = group(runs, c, algo);
        let (line, band) =
            mean_band(&g.iter().map(|r| points(r, r.evaluated_phase(), true)).collect::<Vec<_>>());
        let col = color(colors[c]);
        p.series.push(Series {
            label: format!("{c} (n={})", g.len()),
            color: col.clone(),
            width: 2.0,
            points: line,
            band,
            ..Default::default()
        });
        flagged(&mut p.series, &g, &col);
        let sc = references(data, &g);
        if !sc.is_empty() {
            p.series.extend(mean_and_seeds(
                &sc,
                |r| r.evaluated_phase().to_string(),
                Series {
                    label: format!("{c} from scratch"),
                    color: col,
                    width: 1.2,
                    dash: "7 4".into(),
                    ..Default::default()
                },
            ));
        }
    }
}

/// The curve before the change, its threshold (and the paper's, when it differs) and the
/// change's step, from `first`'s condition.
fn before_the_change(p: &mut Panel, runs: &[&RunData], first: &RunData, algo: &str) {
    let (pre_phase, k) = match &first.plan.role {
        Role::Change { threshold_phase, threshold_k, .. } => {
            (first.plan.phases[*threshold_phase].name.clone(), *threshold_k)
        }
        _ => unreachable!("conditions of Change runs"),
    };
    let pre_runs = group(runs, first.plan.condition.as_str(), algo);
    p.series.extend(mean_and_seeds(
        &pre_runs,
        |_| pre_phase.clone(),
        Series {
            label: "before the change".into(),
            color: "#444444".into(),
            width: 2.0,
            ..Default::default()
        },
    ));
    flagged_phase(&mut p.series, &pre_runs, &pre_phase, "#444444");
    let th: Vec<f64> = pre_runs.iter().filter_map(|r| r.curve(&pre_phase).last_mean(k)).collect();
    if !th.is_empty() {
        p.hlines.push(Rule {
            at: stats::mean(&th),
            label: format!("threshold (last {k} evals)"),
            color: "#444444".into(),
        });
    }
    // The paper's definition, when it differs: the last pre-change evaluation.
    let paper: Vec<f64> =
        pre_runs.iter().filter_map(|r| r.curve(&pre_phase).last_mean(1)).collect();
    if k != 1 && !paper.is_empty() {
        p.hlines.push(Rule {
            at: stats::mean(&paper),
            label: "paper's threshold (last eval)".into(),
            color: "#8a5a00".into(),
        });
    }
    p.vlines.push(Rule {
        at: first.plan.evaluated_phase().step_offset as f64,
        label: "change".into(),
        color: "#555".into(),
    });
}

/// A chain panel: every phase of every condition.
fn chain_curves(p: &mut Panel, runs: &[&RunData], algo: &str) {
    let mut conds: Vec<String> = Vec::new();
    for r in runs.iter().filter(|r| r.plan.algo == *algo) {
        if !conds.contains(&r.plan.condition) {
            conds.push(r.plan.condition.clone());
        }
    }
    for (ci, c) in conds.iter().enumerate() {
        let g = group(runs, c, algo);
        for (pi, ph) in g[0].plan.phases.iter().enumerate() {
            p.series.extend(mean_and_seeds(
                &g,
                |_| ph.name.clone(),
                Series {
                    label: format!("{} {} (n={})", ph.name, ph.env.label(), g.len()),
                    color: color(ci + pi),
                    width: 2.0,
                    ..Default::default()
                },
            ));
            if pi > 0 {
                p.vlines.push(Rule {
                    at: ph.step_offset as f64,
                    label: "transfer".into(),
                    color: "#555".into(),
                });
            }
            flagged_phase(&mut p.series, &g, &ph.name, &color(ci + pi));
        }
    }
}

/// Metric estimates with 95% intervals: one row per condition and algorithm, one panel per
/// metric (a forest plot).
pub(crate) fn aggregate_figure(
    data: &ReportData,
    summaries: &[Summary],
    exp: &str,
) -> Option<Figure> {
    let wanted: &[(Convention, &str, &str)] = match data.comparison(exp) {
        Some(Comparison::Transfer) => &[
            (Convention::Strong, "jumpstart", "jumpstart (strong)"),
            (Convention::Strong, "asymptotic", "asymptotic (strong)"),
            (Convention::Strong, "transfer_ratio", "transfer ratio (strong)"),
        ],
        Some(Comparison::Change) => &[
            (Convention::Weak, "jumpstart", "jumpstart vs threshold"),
            (Convention::Weak, "asymptotic", "asymptotic vs threshold"),
            (Convention::Weak, "time_to_threshold", "steps to threshold"),
        ],
        _ => return None,
    };
    let algos = algorithms(&data.experiment_runs(exp).collect::<Vec<_>>());
    let mut rows: Vec<(String, String)> = Vec::new();
    for s in summaries
        .iter()
        .filter(|s| s.experiment == exp && s.metric == wanted[0].1 && s.convention == wanted[0].0)
    {
        rows.push((s.condition.clone(), s.algorithm.clone()));
    }
    if rows.is_empty() {
        return None;
    }
    let mut panels = Vec::new();
    for (conv, metric, title) in wanted {
        let mut p = Panel {
            title: title.to_string(),
            x_label: "mean across seeds and 95% Student-t interval".into(),
            y_categories: rows.iter().map(|(c, a)| format!("{c} · {}", a.to_uppercase())).collect(),
            ..Default::default()
        };
        for (i, (c, a)) in rows.iter().enumerate() {
            let Some(s) = summaries.iter().find(|s| {
                s.experiment == exp
                    && &s.condition == c
                    && &s.algorithm == a
                    && s.convention == *conv
                    && s.metric == *metric
            }) else {
                continue;
            };
            if s.defined == 0 {
                continue;
            }
            let col = color(algos.iter().position(|x| x == a).unwrap_or(0));
            let y = i as f64;
            if s.defined > 1 {
                p.series.push(Series {
                    label: String::new(),
                    color: col.clone(),
                    width: 4.0,
                    points: vec![(s.ci.0, y), (s.ci.1, y)],
                    ..Default::default()
                });
            }
            p.series.push(Series {
                label: a.to_uppercase(),
                color: col,
                width: 0.0,
                points: vec![(s.mean, y)],
                dots: true,
                ..Default::default()
            });
        }
        if *metric != "time_to_threshold" {
            p.vlines.push(Rule { at: 0.0, label: "no effect".into(), color: "#888".into() });
        }
        panels.push(p);
    }
    Some(Figure { title: format!("{}: {exp}, transfer metrics", data.plan.name), panels })
}
