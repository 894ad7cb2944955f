//! What a detector achieved on one run, from its alarm steps and the true change step, and the
//! delay-versus-false-alarm curve of a threshold sweep. Pure functions; the statistics across
//! seeds (medians and rates with their intervals) are the report's.

use serde::{Deserialize, Serialize};

use crate::RuleConfig;

/// The detection outcome of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunDetection {
    /// Env steps from the change to the first alarm at or after it, if one came within the
    /// horizon (`None` for a miss and for a control run).
    pub delay: Option<u64>,
    /// Alarms before the change (all alarms on a control run).
    pub false_alarms: u64,
    /// A change with no alarm within the horizon.
    pub missed: bool,
    /// Alarms after the one that found the change. Each makes another transfer, so on a change
    /// run they cost like false alarms (0 on a control run and on a miss).
    pub later_alarms: u64,
    /// Env steps watched before the change (the whole watch on a control run): the exposure
    /// that false alarms are counted over.
    pub steps_before_change: u64,
    /// Env steps watched before the first false alarm, or all of `steps_before_change`
    /// without one: the exposure of first false alarms, which no earlier alarm's transfer
    /// has touched (later ones cluster after it, so a count of all of them is not Poisson).
    pub steps_to_first_false_alarm: u64,
}

/// The outcome of a watch from step `start` to step `end` (exclusive) with alarms at `alarms`
/// (env steps, increasing) and the change at `change` (`None` on a control run); an alarm
/// counts as a detection when it comes at most `horizon` steps after the change.
///
/// ```
/// use tb_detect::metrics::run_detection;
/// // Watching 50k..150k, the change at 70k, alarms at 60k (false) and 70.9k (found).
/// let d = run_detection(&[60_000, 70_900, 71_000], 50_000, 150_000, Some(70_000), 50_000);
/// assert_eq!((d.delay, d.false_alarms, d.missed, d.steps_before_change), (Some(900), 1, false, 20_000));
/// assert_eq!((d.later_alarms, d.steps_to_first_false_alarm), (1, 10_000));
/// ```
pub fn run_detection(
    alarms: &[u64],
    start: u64,
    end: u64,
    change: Option<u64>,
    horizon: u64,
) -> RunDetection {
    // The watch up to the change (all of it on a control run) and its first alarm.
    let until = change.unwrap_or(end);
    let first = alarms.iter().find(|&&a| a < until).map_or(until, |&a| a.max(start));
    let steps_to_first_false_alarm = first.saturating_sub(start);
    match change {
        None => RunDetection {
            delay: None,
            false_alarms: alarms.len() as u64,
            missed: false,
            later_alarms: 0,
            steps_before_change: end.saturating_sub(start),
            steps_to_first_false_alarm,
        },
        Some(c) => {
            let delay = alarms.iter().find(|&&a| a >= c).map(|a| a - c).filter(|d| *d <= horizon);
            let after = alarms.iter().filter(|&&a| a >= c).count() as u64;
            RunDetection {
                delay,
                false_alarms: alarms.iter().filter(|&&a| a < c).count() as u64,
                missed: delay.is_none(),
                later_alarms: if delay.is_some() { after - 1 } else { 0 },
                steps_before_change: c.saturating_sub(start),
                steps_to_first_false_alarm,
            }
        }
    }
}

/// False alarms per million steps watched over a set of runs.
pub fn false_alarms_per_million(runs: &[RunDetection]) -> f64 {
    let alarms: u64 = runs.iter().map(|r| r.false_alarms).sum();
    let steps: u64 = runs.iter().map(|r| r.steps_before_change).sum();
    if steps == 0 {
        0.0
    } else {
        alarms as f64 * 1e6 / steps as f64
    }
}

/// A run's recorded score stream: the env step of each score and the score, with what the
/// watch needs to judge alarms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stream {
    /// Env step at which each score was taken (increasing).
    pub steps: Vec<u64>,
    /// The scores.
    pub scores: Vec<f64>,
    /// First step watched.
    pub start: u64,
    /// Step after the last one watched.
    pub end: u64,
    /// The true change step (`None` for a control run).
    pub change: Option<u64>,
}

impl Stream {
    /// The env steps at which `rule` alarms on this stream.
    pub fn alarm_steps(&self, rule: &RuleConfig) -> Vec<u64> {
        let mut r = rule.build();
        crate::alarms(&mut r, &self.scores).into_iter().map(|i| self.steps[i]).collect()
    }

    /// The outcome of `rule` on this stream, with detection `horizon`.
    pub fn detection(&self, rule: &RuleConfig, horizon: u64) -> RunDetection {
        run_detection(&self.alarm_steps(rule), self.start, self.end, self.change, horizon)
    }
}

/// One point of a threshold sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// The threshold.
    pub threshold: f64,
    /// Median delay over the change runs, a miss counting as the horizon (`None` without
    /// change runs).
    pub median_delay: Option<f64>,
    /// Share of change runs missed.
    pub miss_rate: f64,
    /// False alarms per million steps watched, over every run (before the change, and the
    /// whole of control runs).
    pub false_alarms_per_million: f64,
}

/// The rule replayed at each of `thresholds` on the same recorded `streams` (no retraining).
/// Replay here means detection only: with `on_alarm = "transfer"` a different threshold
/// would also have changed the training that produced the later scores.
pub fn sweep(
    streams: &[Stream],
    rule: &RuleConfig,
    thresholds: &[f64],
    horizon: u64,
) -> Vec<SweepPoint> {
    thresholds
        .iter()
        .map(|&t| {
            let r = rule.with_threshold(t);
            let runs: Vec<RunDetection> =
                streams.iter().map(|s| s.detection(&r, horizon)).collect();
            let changed: Vec<&RunDetection> = streams
                .iter()
                .zip(&runs)
                .filter(|(s, _)| s.change.is_some())
                .map(|(_, r)| r)
                .collect();
            let mut delays: Vec<f64> =
                changed.iter().map(|r| r.delay.unwrap_or(horizon) as f64).collect();
            delays.sort_by(f64::total_cmp);
            SweepPoint {
                threshold: t,
                median_delay: median_sorted(&delays),
                miss_rate: if changed.is_empty() {
                    0.0
                } else {
                    changed.iter().filter(|r| r.missed).count() as f64 / changed.len() as f64
                },
                false_alarms_per_million: false_alarms_per_million(&runs),
            }
        })
        .collect()
}

fn median_sorted(x: &[f64]) -> Option<f64> {
    match x.len() {
        0 => None,
        n if n % 2 == 1 => Some(x[n / 2]),
        n => Some((x[n / 2 - 1] + x[n / 2]) / 2.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_false_alarms_and_misses_by_hand() {
        // Alarm at the change step itself: delay 0.
        let d = run_detection(&[100], 0, 1000, Some(100), 50);
        assert_eq!((d.delay, d.false_alarms, d.missed, d.later_alarms), (Some(0), 0, false, 0));
        // Found 30 steps late, then two more alarms after it (each another transfer).
        let d = run_detection(&[130, 400, 900], 0, 1000, Some(100), 50);
        assert_eq!((d.delay, d.false_alarms, d.later_alarms), (Some(30), 0, 2));
        // The only alarm after the change is 60 steps late, past a horizon of 50: a miss.
        let d = run_detection(&[20, 160], 0, 1000, Some(100), 50);
        assert_eq!(
            (d.delay, d.false_alarms, d.missed, d.steps_before_change, d.later_alarms),
            (None, 1, true, 100, 0)
        );
        // No alarm at all.
        let d = run_detection(&[], 10, 1000, Some(100), 50);
        assert_eq!((d.delay, d.missed, d.steps_before_change), (None, true, 90));
        assert_eq!(d.steps_to_first_false_alarm, 90);
        // Control run: every alarm is false, over the whole watch; the first came 40 steps in.
        let d = run_detection(&[50, 60], 10, 1010, None, 50);
        assert_eq!(
            (d.delay, d.false_alarms, d.missed, d.steps_before_change),
            (None, 2, false, 1000)
        );
        assert_eq!(d.steps_to_first_false_alarm, 40);
        // A false alarm before the change: the first-alarm exposure ends at it.
        let d = run_detection(&[20, 160], 0, 1000, Some(100), 50);
        assert_eq!(d.steps_to_first_false_alarm, 20);
    }

    #[test]
    fn false_alarm_rate_pools_runs() {
        // 3 false alarms over 500k + 1M watched steps: 2 per million.
        let runs = [
            run_detection(&[1, 2], 0, 1_000_000, None, 0),
            run_detection(&[3, 600_000], 0, 1_000_000, Some(500_000), 200_000),
        ];
        assert_eq!(false_alarms_per_million(&runs), 2.0);
    }

    #[test]
    fn sweep_replays_thresholds_on_recorded_streams() {
        // One change run: scores 0 until step 100 (the change), 1 after; one control run of 0s.
        let steps: Vec<u64> = (0..200).collect();
        let change = Stream {
            steps: steps.clone(),
            scores: steps.iter().map(|&s| if s < 100 { 0.0 } else { 1.0 }).collect(),
            start: 0,
            end: 200,
            change: Some(100),
        };
        let control = Stream { steps, scores: vec![0.0; 200], start: 0, end: 200, change: None };
        let rule = RuleConfig::Cusum { k: 0.0, h: 1.0 };
        let points = sweep(&[change, control], &rule, &[2.5, 10.0, 500.0], 50);
        // h = 2.5: g = 1, 2, 3 > 2.5 at step 102, delay 2; h = 10: step 110, delay 10;
        // h = 500: never, a miss counted as the horizon (50).
        let delays: Vec<Option<f64>> = points.iter().map(|p| p.median_delay).collect();
        assert_eq!(delays, [Some(2.0), Some(10.0), Some(50.0)]);
        assert_eq!(points.iter().map(|p| p.miss_rate).collect::<Vec<_>>(), [0.0, 0.0, 1.0]);
        assert!(points.iter().all(|p| p.false_alarms_per_million == 0.0));
    }
}
