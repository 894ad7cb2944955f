//! Transfer metrics (Taylor & Stone 2009) of one run against its reference; formulas in
//! docs/metrics.md. Every metric is a pure function of curves, so reports can be redrawn
//! from stored results.

use serde::{Deserialize, Serialize};

use crate::curve::{Curve, Point};

pub use tb_results::MetricsConfig;

/// Trapezoid area under `points` between `lo` and `hi` (x: global or phase steps), with the
/// values shifted by `floor` (area of `value - floor`). Points outside are clipped by
/// interpolation; `None` if the curve does not cover any of the window.
pub fn area(curve: &Curve, lo: f64, hi: f64, floor: f64, global: bool) -> Option<f64> {
    let x = |p: &Point| if global { p.global_step } else { p.phase_step };
    let (first, last) = (curve.points.first()?, curve.points.last()?);
    let (lo, hi) = (lo.max(x(first)), hi.min(x(last)));
    if hi <= lo {
        return None;
    }
    let mut xs: Vec<f64> = vec![lo];
    xs.extend(curve.points.iter().map(x).filter(|v| *v > lo && *v < hi));
    xs.push(hi);
    let mut total = 0.0;
    for w in xs.windows(2) {
        let (a, b) = (curve.value_at(w[0], global)? - floor, curve.value_at(w[1], global)? - floor);
        total += 0.5 * (a + b) * (w[1] - w[0]);
    }
    Some(total)
}

/// First step (phase or global) at which the smoothed curve reaches `threshold`;
/// `None`: not reached.
pub fn time_to_threshold(
    curve: &Curve,
    threshold: f64,
    smoothing: usize,
    global: bool,
) -> Option<f64> {
    curve.smoothed(smoothing).points.iter().find(|p| p.value >= threshold).map(|p| {
        if global {
            p.global_step
        } else {
            p.phase_step
        }
    })
}

/// `(area_t - area_b) / area_b` with both areas measured above the same floor (the lowest
/// value of either curve in the window), so that it is defined for negative returns; `None`
/// when the baseline's area above that floor is zero.
pub fn transfer_ratio(
    transfer: &Curve,
    baseline: &Curve,
    lo: f64,
    hi: f64,
    global: bool,
) -> Option<f64> {
    let in_window = |c: &Curve| {
        c.points
            .iter()
            .filter(|p| {
                let x = if global { p.global_step } else { p.phase_step };
                x >= lo && x <= hi
            })
            .map(|p| p.value)
            .collect::<Vec<_>>()
    };
    let floor =
        in_window(transfer).into_iter().chain(in_window(baseline)).fold(f64::INFINITY, f64::min);
    if !floor.is_finite() {
        return None;
    }
    let (at, ab) = (area(transfer, lo, hi, floor, global)?, area(baseline, lo, hi, floor, global)?);
    (ab > 0.0).then(|| (at - ab) / ab)
}

/// The metrics of one run, under one convention (weak or strong transfer).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct RunMetrics {
    /// First evaluation after the transfer minus the reference's first (or the threshold).
    pub jumpstart: Option<f64>,
    /// Mean of the last k evaluations minus the reference's.
    pub asymptotic: Option<f64>,
    /// Steps to reach the threshold with transfer.
    pub time_to_threshold: Option<f64>,
    /// Steps for the reference to reach it.
    pub reference_time_to_threshold: Option<f64>,
    /// The threshold used.
    pub threshold: Option<f64>,
    /// Area under the transfer curve (above 0) over the compared window.
    pub area: Option<f64>,
    /// Area under the reference curve over the same window.
    pub reference_area: Option<f64>,
    /// `(area - reference_area) / reference_area`, above the common floor.
    pub transfer_ratio: Option<f64>,
}

/// Multi-task transfer: `target` is the transfer run's target phase, `baseline` the
/// from-scratch run; `source_steps` is the target phase's global offset.
/// Weak: both on phase steps over [0, T]. Strong: both on global steps over [S, S + T], the
/// baseline compared at equal total steps.
pub fn multi_task(
    target: &Curve,
    baseline: &Curve,
    source_steps: f64,
    strong: bool,
    cfg: &MetricsConfig,
) -> RunMetrics {
    let global = strong;
    let x_of = |p: &Point| if global { p.global_step } else { p.phase_step };
    let t_len = target.points.last().map_or(0.0, |p| p.phase_step);
    let (lo, hi) = if strong { (source_steps, source_steps + t_len) } else { (0.0, t_len) };
    let k = cfg.asymptote_k.max(1);
    // A baseline has one phase, so its phase and global steps agree.
    let tail: Vec<f64> = target
        .points
        .iter()
        .rev()
        .take(k)
        .filter_map(|p| baseline.value_at(x_of(p), false))
        .collect();
    let baseline_final = (!tail.is_empty()).then(|| tail.iter().sum::<f64>() / tail.len() as f64);
    let threshold =
        cfg.threshold.or_else(|| baseline.last_mean(k).map(|b| cfg.threshold_fraction * b));
    RunMetrics {
        jumpstart: target.first().zip(baseline.value_at(lo, false)).map(|(t, b)| t - b),
        asymptotic: target.last_mean(k).zip(baseline_final).map(|(t, b)| t - b),
        time_to_threshold: threshold
            .and_then(|th| time_to_threshold(target, th, cfg.smoothing, global)),
        reference_time_to_threshold: threshold
            .and_then(|th| time_to_threshold(baseline, th, cfg.smoothing, false)),
        threshold,
        area: area(target, lo, hi, 0.0, global),
        reference_area: area(baseline, lo, hi, 0.0, false),
        transfer_ratio: transfer_ratio(target, baseline, lo, hi, global),
    }
}

/// Dynamics change: `post` is the phase after the change, `threshold` the pre-change
/// performance (mean of the last k evaluations before the change). Metrics are relative to it;
/// `scratch` (optional) is a from-scratch run on the changed env for the area and ratio.
pub fn dynamics_change(
    post: &Curve,
    threshold: f64,
    scratch: Option<&Curve>,
    pre_steps: f64,
    strong: bool,
    cfg: &MetricsConfig,
) -> RunMetrics {
    let global = strong;
    let t_len = post.points.last().map_or(0.0, |p| p.phase_step);
    let (lo, hi) = if strong { (pre_steps, pre_steps + t_len) } else { (0.0, t_len) };
    RunMetrics {
        jumpstart: post.first().map(|f| f - threshold),
        asymptotic: post.last_mean(cfg.asymptote_k).map(|a| a - threshold),
        time_to_threshold: time_to_threshold(post, threshold, cfg.smoothing, global),
        reference_time_to_threshold: scratch
            .and_then(|s| time_to_threshold(s, threshold, cfg.smoothing, false)),
        threshold: Some(threshold),
        area: area(post, lo, hi, threshold, global),
        reference_area: scratch.and_then(|s| area(s, 0.0, t_len, threshold, false)),
        transfer_ratio: scratch
            .and_then(|s| transfer_ratio(&shift(post, lo, global), s, 0.0, t_len, false)),
    }
}

/// `c` with its x moved so that `lo` becomes phase step 0 (to compare with a scratch run).
fn shift(c: &Curve, lo: f64, global: bool) -> Curve {
    Curve {
        points: c
            .points
            .iter()
            .map(|p| Point {
                phase_step: if global { p.global_step - lo } else { p.phase_step },
                ..*p
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(xs: &[f64], ys: &[f64], offset: f64) -> Curve {
        Curve {
            points: xs
                .iter()
                .zip(ys)
                .map(|(x, y)| Point { phase_step: *x, global_step: x + offset, value: *y })
                .collect(),
        }
    }

    #[test]
    fn area_is_the_trapezoid_rule() {
        let c = curve(&[0.0, 10.0, 20.0], &[0.0, 10.0, 10.0], 0.0);
        assert_eq!(area(&c, 0.0, 20.0, 0.0, false), Some(50.0 + 100.0));
        assert_eq!(area(&c, 0.0, 10.0, 5.0, false), Some(0.0));
        // Clipped at 5: from (5, 5) to (10, 10) is 37.5, then 100.
        assert_eq!(area(&c, 5.0, 20.0, 0.0, false), Some(137.5));
        assert_eq!(area(&c, 30.0, 40.0, 0.0, false), None);
    }

    #[test]
    fn time_to_threshold_finds_the_first_crossing_and_smooths() {
        let c = curve(&[0.0, 10.0, 20.0], &[0.0, 5.0, 10.0], 100.0);
        assert_eq!(time_to_threshold(&c, 5.0, 1, false), Some(10.0));
        assert_eq!(time_to_threshold(&c, 5.0, 1, true), Some(110.0));
        // Moving average over 2: 0, 2.5, 7.5.
        assert_eq!(time_to_threshold(&c, 5.0, 2, false), Some(20.0));
        assert_eq!(time_to_threshold(&c, 11.0, 1, false), None);
    }

    #[test]
    fn transfer_ratio_uses_a_common_floor() {
        let xs = [0.0, 10.0, 20.0];
        let (t, b) = (curve(&xs, &[2.0, 4.0, 6.0], 0.0), curve(&xs, &[1.0, 2.0, 3.0], 0.0));
        // Floor 1: transfer area 20 + 40 = 60, baseline 5 + 15 = 20; (60 - 20) / 20.
        assert_eq!(transfer_ratio(&t, &b, 0.0, 20.0, false), Some(2.0));
        let (t, b) =
            (curve(&[0.0, 10.0], &[-10.0, -5.0], 0.0), curve(&[0.0, 10.0], &[-20.0, -10.0], 0.0));
        // Floor -20: 125 and 50.
        assert_eq!(transfer_ratio(&t, &b, 0.0, 10.0, false), Some(1.5));
        let flat = curve(&[0.0, 10.0], &[3.0, 3.0], 0.0);
        assert_eq!(transfer_ratio(&flat, &flat, 0.0, 10.0, false), None, "zero baseline area");
    }

    #[test]
    fn multi_task_weak_and_strong() {
        let cfg = MetricsConfig { asymptote_k: 1, threshold: Some(50.0), ..Default::default() };
        // Target phase after 100 source steps: 40, 60, 80 at phase steps 0, 10, 20.
        let target = curve(&[0.0, 10.0, 20.0], &[40.0, 60.0, 80.0], 100.0);
        // Baseline from scratch: 0 at 0, 100 at 100, 120 at 120.
        let baseline =
            curve(&[0.0, 10.0, 20.0, 100.0, 120.0], &[0.0, 10.0, 20.0, 100.0, 120.0], 0.0);
        let weak = multi_task(&target, &baseline, 100.0, false, &cfg);
        assert_eq!(weak.jumpstart, Some(40.0));
        assert_eq!(weak.asymptotic, Some(80.0 - 20.0));
        assert_eq!(weak.time_to_threshold, Some(10.0));
        assert_eq!(weak.reference_time_to_threshold, Some(100.0));
        let strong = multi_task(&target, &baseline, 100.0, true, &cfg);
        assert_eq!(strong.jumpstart, Some(40.0 - 100.0));
        assert_eq!(strong.asymptotic, Some(80.0 - 120.0));
        assert_eq!(strong.time_to_threshold, Some(110.0));
        // Window [100, 120]: target 50*10 + 70*10 = 1200; baseline 100..120 linear: 2200.
        assert_eq!(strong.area, Some(1200.0));
        assert_eq!(strong.reference_area, Some(2200.0));
        let fraction = MetricsConfig { asymptote_k: 1, ..Default::default() };
        assert_eq!(
            multi_task(&target, &baseline, 100.0, false, &fraction).threshold,
            Some(0.9 * 120.0)
        );
    }

    #[test]
    fn dynamics_change_is_relative_to_the_pre_change_performance() {
        let cfg = MetricsConfig { asymptote_k: 2, ..Default::default() };
        let post = curve(&[0.0, 10.0, 20.0, 30.0], &[500.0, 800.0, 1000.0, 1000.0], 50.0);
        let m = dynamics_change(&post, 900.0, None, 50.0, false, &cfg);
        assert_eq!(m.jumpstart, Some(-400.0));
        assert_eq!(m.asymptotic, Some(100.0));
        assert_eq!(m.time_to_threshold, Some(20.0));
        assert_eq!(
            dynamics_change(&post, 900.0, None, 50.0, true, &cfg).time_to_threshold,
            Some(70.0)
        );
        assert_eq!(dynamics_change(&post, 2000.0, None, 50.0, false, &cfg).time_to_threshold, None);
    }
}
