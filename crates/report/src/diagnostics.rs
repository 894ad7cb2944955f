//! The training-diagnostics figure of an experiment: the critic's mean Q and its loss over the
//! run's steps, beside the returns, from `train.csv`. Values are drawn on a signed log scale,
//! `sign(y) log10(1 + |y|)`, so that a critic that diverges (figure 3 of the paper: Q grows by
//! orders of magnitude before the NaN) stays readable next to one that does not. Where
//! train.csv has them, three more panels show the actor's saturation: the share of its actions
//! in tanh's flat region and the mean |a| / max_action (linear, 0 to 1), and the norm of dQ/da
//! at its actions (signed log).

use std::collections::BTreeMap;

use tb_results::Status;

use crate::data::{ReportData, RunData};
use crate::figures::{condition_colors, mean_band};
use crate::plot::{color, Figure, Panel, Series};

/// `sign(y) log10(1 + |y|)`.
pub fn symlog(y: f64) -> f64 {
    y.signum() * y.abs().ln_1p() / std::f64::consts::LN_10
}

type Pick = fn(&tb_results::train_log::TrainRow) -> Option<f64>;

/// (global step, value) of one column of a run's rows, finite values only, on the signed log
/// scale when `log`.
fn column(run: &RunData, pick: Pick, log: bool) -> Vec<(f64, f64)> {
    run.train
        .iter()
        .filter_map(|r| {
            let v = pick(&r.row).filter(|v| v.is_finite())?;
            Some((r.global_step as f64, if log { symlog(v) } else { v }))
        })
        .collect()
}

/// Q and critic-loss panels per algorithm; `None` when no run has diagnostics.
pub fn figure(data: &ReportData, exp: &str) -> Option<Figure> {
    let runs: Vec<&RunData> = data.experiment_runs(exp).collect();
    if runs.iter().all(|r| r.train.iter().all(|t| t.row.iterations == 0)) {
        return None;
    }
    let mut algos: Vec<&str> = Vec::new();
    for r in &runs {
        if !algos.contains(&r.plan.algo.as_str()) {
            algos.push(&r.plan.algo);
        }
    }
    let mut columns: Vec<(&str, &str, Pick, bool)> = vec![
        ("mean Q(s, a) of the batch", "sign·log10(1 + |Q|)", |r| r.q_mean, true),
        ("critic loss", "log10(1 + loss)", |r| r.critic_loss, true),
    ];
    if runs.iter().any(|r| r.train.iter().any(|t| t.row.action_saturated.is_some())) {
        columns.extend([
            (
                "actions in tanh's flat region",
                "share with |a| / max_action > 0.999",
                (|r| r.action_saturated) as Pick,
                false,
            ),
            ("mean |a| / max_action", "mean |a| / max_action", |r| r.action_abs, false),
            ("|dQ/da| at the actor's actions", "log10(1 + |dQ/da|)", |r| r.dq_da_norm, true),
        ]);
    }
    let colors = condition_colors(data, &runs);
    let mut panels = Vec::new();
    for algo in algos {
        for &(what, axis, pick, log) in &columns {
            let mut p = Panel {
                title: format!("{exp}: {} {what}", algo.to_uppercase()),
                x_label: "env steps of the run".into(),
                y_label: axis.to_string(),
                ..Default::default()
            };
            // In colour order, so that the legend reads as the learning curves' does.
            let mut by_condition: BTreeMap<(usize, bool, &str), Vec<&RunData>> = BTreeMap::new();
            for r in runs.iter().filter(|r| r.plan.algo == algo) {
                let key = (colors[&r.plan.condition], data.is_reference(r), &*r.plan.condition);
                by_condition.entry(key).or_default().push(r);
            }
            for (&(ci, reference, cond), group) in &by_condition {
                let (line, band) =
                    mean_band(&group.iter().map(|r| column(r, pick, log)).collect::<Vec<_>>());
                p.series.push(Series {
                    label: format!("{cond} (n={})", group.len()),
                    color: color(ci),
                    dash: if reference { "7 4".into() } else { String::new() },
                    width: 1.8,
                    points: line,
                    band,
                    ..Default::default()
                });
                for r in group.iter().filter(|r| r.status == Status::Diverged) {
                    p.series.push(Series {
                        label: "diverged run (x: last row before the NaN)".into(),
                        color: color(ci),
                        width: 0.8,
                        dash: "1 2".into(),
                        points: column(r, pick, log),
                        end_marker: Some('x'),
                        ..Default::default()
                    });
                }
            }
            panels.push(p);
        }
    }
    Some(Figure { title: format!("{}: {exp}, training diagnostics", data.plan.name), panels })
}

#[cfg(test)]
mod tests {
    #[test]
    fn symlog_is_odd_and_compresses_decades() {
        assert_eq!(super::symlog(0.0), 0.0);
        assert!((super::symlog(9.0) - 1.0).abs() < 1e-12);
        assert!((super::symlog(-99.0) + 2.0).abs() < 1e-12);
    }
}
