//! Learning curves from evaluation rows: one point per evaluation, the mean return over its
//! episodes, at the phase step and at the run's global step.

use tb_results::EvalRow;

/// One evaluation of a curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Env steps of the phase before the evaluation (weak-transfer x).
    pub phase_step: f64,
    /// Env steps of the run before the evaluation, earlier phases included (strong-transfer x).
    pub global_step: f64,
    /// Mean return over the evaluation's episodes.
    pub value: f64,
}

/// The evaluations of one phase of one run, in step order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Curve {
    /// Points in step order.
    pub points: Vec<Point>,
}

impl Curve {
    /// The curve of `phase` in `rows` (rows of one run).
    pub fn from_rows<'a>(rows: impl IntoIterator<Item = &'a EvalRow>, phase: &str) -> Self {
        let mut by_step: std::collections::BTreeMap<u64, (u64, f64, usize)> = Default::default();
        for r in rows.into_iter().filter(|r| r.phase == phase) {
            let e = by_step.entry(r.phase_step).or_insert((r.global_step, 0.0, 0));
            e.1 += r.ret;
            e.2 += 1;
        }
        let points = by_step
            .into_iter()
            .map(|(s, (g, sum, n))| Point {
                phase_step: s as f64,
                global_step: g as f64,
                value: sum / n as f64,
            })
            .collect();
        Curve { points }
    }

    /// Whether the curve has no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// First value.
    pub fn first(&self) -> Option<f64> {
        self.points.first().map(|p| p.value)
    }

    /// Mean of the last `k` values.
    pub fn last_mean(&self, k: usize) -> Option<f64> {
        let n = self.points.len();
        if n == 0 {
            return None;
        }
        let tail = &self.points[n.saturating_sub(k.max(1))..];
        Some(tail.iter().map(|p| p.value).sum::<f64>() / tail.len() as f64)
    }

    /// The curve smoothed with a trailing moving average over `window` points (1: unchanged).
    pub fn smoothed(&self, window: usize) -> Curve {
        let w = window.max(1);
        let points = (0..self.points.len())
            .map(|i| {
                let lo = (i + 1).saturating_sub(w);
                let slice = &self.points[lo..=i];
                Point {
                    value: slice.iter().map(|p| p.value).sum::<f64>() / slice.len() as f64,
                    ..self.points[i]
                }
            })
            .collect();
        Curve { points }
    }

    /// Linear interpolation of the value at `x` (global steps if `global`), clamped to the ends.
    pub fn value_at(&self, x: f64, global: bool) -> Option<f64> {
        let xs = |p: &Point| if global { p.global_step } else { p.phase_step };
        let first = self.points.first()?;
        if x <= xs(first) {
            return Some(first.value);
        }
        for w in self.points.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            if x <= xs(b) {
                let t = (x - xs(a)) / (xs(b) - xs(a));
                return Some(a.value + t * (b.value - a.value));
            }
        }
        self.points.last().map(|p| p.value)
    }
}
