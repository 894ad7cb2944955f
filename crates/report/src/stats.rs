//! Across-seed statistics, computed as rliable (Agarwal et al. 2021, `rliable` 1.2.0) computes
//! them: interquartile mean, stratified bootstrap confidence intervals (percentile method) and
//! probability of improvement.
//!
//! Score matrices are `&[Vec<f64>]` with **one `Vec` per task**, holding that task's runs
//! (`scores[task][run]`); rliable's arrays are the transpose, `(num_runs, num_tasks)`. The
//! aggregate statistics are [`aggregate_mean`], [`aggregate_iqm`] and [`aggregate_median`];
//! [`aggregate`] gives one of them with its 95 % stratified bootstrap interval, and
//! [`probability_of_improvement_interval`] does the same for the probability of improvement.
//!
//! Agreement with rliable is tested in `tests/stats_rliable.rs` against values written by
//! `tools/rliable_reference.py`: point estimates to 1e-12 relative (probability of improvement
//! bit for bit), and, replaying rliable's own bootstrap indices through
//! [`stratified_bootstrap_replicates_with`] and [`independent_bootstrap_replicates_with`], its
//! confidence intervals to the same precision. With our own generator (ChaCha8, not numpy's
//! Mersenne Twister) the bounds agree within bootstrap noise.
//!
//! Every function panics on an empty sample, a task without runs, or `reps == 0`; scores are
//! expected to be finite (a NaN propagates through means and sorts above every number, as in
//! numpy).

use tb_util::rng;

/// The confidence level of [`aggregate`] and [`probability_of_improvement_interval`]: 95 %,
/// rliable's default.
pub const CONFIDENCE: f64 = 0.95;

/// A point estimate with its confidence interval `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// The statistic on the original scores.
    pub point: f64,
    /// Lower bound of the interval.
    pub lo: f64,
    /// Upper bound of the interval.
    pub hi: f64,
}

/// Arithmetic mean, summed left to right (numpy sums arrays of 8 or more elements pairwise,
/// which can differ in the last bits).
pub fn mean(x: &[f64]) -> f64 {
    assert!(!x.is_empty(), "mean of an empty sample");
    let mut sum = 0.0;
    for &v in x {
        sum += v;
    }
    sum / x.len() as f64
}

/// Sample standard deviation, `sqrt(sum((x - mean)^2) / (n - 1))` (numpy's `std(ddof=1)`);
/// 0 for fewer than two values.
pub fn std_dev(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return 0.0;
    }
    let m = mean(x);
    let mut ss = 0.0;
    for &v in x {
        ss += (v - m) * (v - m);
    }
    (ss / (x.len() - 1) as f64).sqrt()
}

fn sorted(x: &[f64]) -> Vec<f64> {
    let mut s = x.to_vec();
    s.sort_by(f64::total_cmp);
    s
}

/// Median (`np.median`): the middle value, or the mean of the two middle values.
pub fn median(x: &[f64]) -> f64 {
    assert!(!x.is_empty(), "median of an empty sample");
    let s = sorted(x);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        (s[n / 2 - 1] + s[n / 2]) / 2.0
    }
}

/// Interquartile mean, exactly as `scipy.stats.trim_mean(x, 0.25)`: sort, drop
/// `int(0.25 * n)` values (that is `n / 4`, rounded down) from each end, mean of the rest.
/// For 10 values 2 are dropped from each end; for fewer than 4 none is.
pub fn iqm(x: &[f64]) -> f64 {
    assert!(!x.is_empty(), "iqm of an empty sample");
    let s = sorted(x);
    let cut = s.len() / 4;
    mean(&s[cut..s.len() - cut])
}

/// Quantile `q` in `[0, 1]` with numpy's default (`linear`) method: the value at virtual index
/// `(n - 1) * q` of the sorted sample, interpolated as numpy's `_lerp` does.
pub fn quantile(x: &[f64], q: f64) -> f64 {
    assert!(!x.is_empty(), "quantile of an empty sample");
    quantile_sorted(&sorted(x), q)
}

fn quantile_sorted(s: &[f64], q: f64) -> f64 {
    assert!((0.0..=1.0).contains(&q), "quantile {q} outside [0, 1]");
    let last = s.len() - 1;
    let virtual_index = last as f64 * q;
    if virtual_index >= last as f64 {
        return s[last];
    }
    let prev = virtual_index.floor();
    let gamma = virtual_index - prev;
    let (a, b) = (s[prev as usize], s[prev as usize + 1]);
    let diff = b - a;
    if gamma >= 0.5 {
        b - diff * (1.0 - gamma)
    } else {
        a + diff * gamma
    }
}

/// Two-sided percentile interval of bootstrap replicates at level `confidence` (e.g. 0.95):
/// the quantiles `(1 - confidence) / 2` and `1 - (1 - confidence) / 2`, computed as
/// `arch`'s `conf_int(method="percentile")` (which rliable calls) computes them, down to its
/// round trip through percent.
pub fn percentile_interval(replicates: &[f64], confidence: f64) -> (f64, f64) {
    assert!(!replicates.is_empty(), "no bootstrap replicates");
    assert!(
        confidence > 0.0 && confidence < 1.0,
        "confidence {confidence} not strictly between 0 and 1"
    );
    let alpha = (1.0 - confidence) / 2.0;
    let s = sorted(replicates);
    (quantile_sorted(&s, 100.0 * alpha / 100.0), quantile_sorted(&s, 100.0 * (1.0 - alpha) / 100.0))
}

fn check_scores(scores: &[Vec<f64>]) {
    assert!(!scores.is_empty(), "score matrix without tasks");
    assert!(scores.iter().all(|t| !t.is_empty()), "score matrix with a task without runs");
}

fn task_means(scores: &[Vec<f64>]) -> Vec<f64> {
    check_scores(scores);
    scores.iter().map(|t| mean(t)).collect()
}

/// Mean of the per-task means (rliable's `aggregate_mean`); when every task has the same
/// number of runs this is the mean over all scores.
pub fn aggregate_mean(scores: &[Vec<f64>]) -> f64 {
    mean(&task_means(scores))
}

/// Median of the per-task means (rliable's `aggregate_median`; not the median of all scores).
pub fn aggregate_median(scores: &[Vec<f64>]) -> f64 {
    median(&task_means(scores))
}

/// Interquartile mean of all scores, tasks and runs pooled (rliable's `aggregate_iqm`).
pub fn aggregate_iqm(scores: &[Vec<f64>]) -> f64 {
    check_scores(scores);
    iqm(&scores.concat())
}

/// Resamples runs with replacement within each task into `sample` (same shape as `scores`).
/// Draw order is run-major, `for run { for task { .. } }`, the C order of rliable's
/// `(num_runs, num_tasks)` index matrix; tasks with fewer runs are skipped past their end.
fn resample_into(
    scores: &[Vec<f64>],
    sample: &mut [Vec<f64>],
    draw: &mut impl FnMut(usize) -> usize,
) {
    let max_runs = scores.iter().map(Vec::len).max().unwrap_or(0);
    for r in 0..max_runs {
        for (task, out) in scores.iter().zip(sample.iter_mut()) {
            if r < task.len() {
                let i = draw(task.len());
                assert!(i < task.len(), "draw({}) returned {i}", task.len());
                out[r] = task[i];
            }
        }
    }
}

/// `reps` stratified bootstrap replicates of `statistic`, with run indices from `draw`
/// (`draw(n)` must return an index in `0..n`). In each repetition every task's runs are
/// resampled with replacement, keeping each task's run count (rliable's `StratifiedBootstrap`);
/// indices are drawn run-major as rliable's `np.random.choice(num_runs, (num_runs,
/// num_tasks))`, so indices recorded from rliable reproduce its replicates.
pub fn stratified_bootstrap_replicates_with(
    scores: &[Vec<f64>],
    statistic: impl Fn(&[Vec<f64>]) -> f64,
    reps: usize,
    mut draw: impl FnMut(usize) -> usize,
) -> Vec<f64> {
    check_scores(scores);
    assert!(reps > 0, "bootstrap with zero repetitions");
    let mut sample = scores.to_vec();
    (0..reps)
        .map(|_| {
            resample_into(scores, &mut sample, &mut draw);
            statistic(&sample)
        })
        .collect()
}

/// Stratified bootstrap confidence interval `(lo, hi)` of `statistic` at level `confidence`:
/// `reps` replicates from [`stratified_bootstrap_replicates_with`] with a generator seeded by
/// `seed`, then [`percentile_interval`]. Deterministic for a given seed.
pub fn stratified_bootstrap_ci(
    scores: &[Vec<f64>],
    statistic: impl Fn(&[Vec<f64>]) -> f64,
    reps: usize,
    seed: u64,
    confidence: f64,
) -> (f64, f64) {
    let mut g = rng::seeded(seed);
    let replicates =
        stratified_bootstrap_replicates_with(scores, statistic, reps, |n| rng::below(&mut g, n));
    percentile_interval(&replicates, confidence)
}

/// `statistic` on `scores` with its 95 % stratified bootstrap interval
/// ([`stratified_bootstrap_ci`] at [`CONFIDENCE`]); rliable's `get_interval_estimates` for one
/// algorithm. Use e.g. `aggregate(&scores, aggregate_iqm, 2000, seed)`.
pub fn aggregate(
    scores: &[Vec<f64>],
    statistic: impl Fn(&[Vec<f64>]) -> f64,
    reps: usize,
    seed: u64,
) -> Interval {
    let point = statistic(scores);
    let (lo, hi) = stratified_bootstrap_ci(scores, statistic, reps, seed, CONFIDENCE);
    Interval { point, lo, hi }
}

/// Probability that a run of X scores higher than a run of Y on one task, ties counting one
/// half: the Mann-Whitney U statistic of `x` divided by `n_x * n_y`, as rliable's
/// `probability_of_improvement` computes it with `scipy.stats.mannwhitneyu` (which also
/// returns 0.5 at once for identical samples). Exact: U is a count of half pairs.
pub fn probability_of_improvement(x: &[f64], y: &[f64]) -> f64 {
    assert!(!x.is_empty() && !y.is_empty(), "probability of improvement of an empty sample");
    if x == y {
        return 0.5;
    }
    let mut half_pairs: u64 = 0;
    for a in x {
        for b in y {
            if a > b {
                half_pairs += 2;
            } else if a == b {
                half_pairs += 1;
            }
        }
    }
    (half_pairs as f64 / 2.0) / (x.len() * y.len()) as f64
}

/// Probability of improvement of X over Y averaged over tasks (rliable's
/// `probability_of_improvement` on two score matrices). Both need the same number of tasks;
/// run counts may differ between X and Y.
pub fn probability_of_improvement_tasks(x: &[Vec<f64>], y: &[Vec<f64>]) -> f64 {
    check_scores(x);
    check_scores(y);
    assert_eq!(x.len(), y.len(), "X and Y have different numbers of tasks");
    let per_task: Vec<f64> =
        x.iter().zip(y).map(|(a, b)| probability_of_improvement(a, b)).collect();
    mean(&per_task)
}

/// `reps` bootstrap replicates of a two-algorithm `statistic`, resampling X's and Y's runs
/// independently, each within task (rliable's `StratifiedIndependentBootstrap`). Each
/// repetition draws all of X's indices (run-major), then all of Y's, as rliable does.
pub fn independent_bootstrap_replicates_with(
    x: &[Vec<f64>],
    y: &[Vec<f64>],
    statistic: impl Fn(&[Vec<f64>], &[Vec<f64>]) -> f64,
    reps: usize,
    mut draw: impl FnMut(usize) -> usize,
) -> Vec<f64> {
    check_scores(x);
    check_scores(y);
    assert!(reps > 0, "bootstrap with zero repetitions");
    let (mut sx, mut sy) = (x.to_vec(), y.to_vec());
    (0..reps)
        .map(|_| {
            resample_into(x, &mut sx, &mut draw);
            resample_into(y, &mut sy, &mut draw);
            statistic(&sx, &sy)
        })
        .collect()
}

/// Bootstrap confidence interval `(lo, hi)` at level `confidence` of
/// [`probability_of_improvement_tasks`], from [`independent_bootstrap_replicates_with`] with a
/// generator seeded by `seed` and [`percentile_interval`].
pub fn probability_of_improvement_ci(
    x: &[Vec<f64>],
    y: &[Vec<f64>],
    reps: usize,
    seed: u64,
    confidence: f64,
) -> (f64, f64) {
    let mut g = rng::seeded(seed);
    let replicates =
        independent_bootstrap_replicates_with(x, y, probability_of_improvement_tasks, reps, |n| {
            rng::below(&mut g, n)
        });
    percentile_interval(&replicates, confidence)
}

/// [`probability_of_improvement_tasks`] of X over Y with its 95 % bootstrap interval.
pub fn probability_of_improvement_interval(
    x: &[Vec<f64>],
    y: &[Vec<f64>],
    reps: usize,
    seed: u64,
) -> Interval {
    let point = probability_of_improvement_tasks(x, y);
    let (lo, hi) = probability_of_improvement_ci(x, y, reps, seed, CONFIDENCE);
    Interval { point, lo, hi }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
    }

    #[test]
    fn mean_std_median() {
        let x = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        assert_eq!(mean(&x), 5.0);
        // sum of squared deviations 32, n - 1 = 7
        assert!(close(std_dev(&x), (32.0f64 / 7.0).sqrt()));
        assert_eq!(std_dev(&[3.0]), 0.0);
        assert_eq!(median(&x), 4.5);
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[7.0]), 7.0);
    }

    #[test]
    fn iqm_cuts_floor_of_a_quarter() {
        let x: Vec<f64> = (1..=8).map(f64::from).rev().collect();
        // 8 values: 2 cut from each end, mean of 3, 4, 5, 6
        assert_eq!(iqm(&x), 4.5);
        // 10 values: int(2.5) = 2 cut from each end, mean of 3..=8
        let x: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(iqm(&x), 5.5);
        let x = [100.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, -50.0];
        assert_eq!(iqm(&x), (2.0 + 3.0 + 4.0 + 5.0 + 6.0 + 7.0) / 6.0);
        // 3 values: nothing cut; 4 values: one cut from each end
        assert_eq!(iqm(&[1.0, 2.0, 9.0]), 4.0);
        assert_eq!(iqm(&[1.0, 2.0, 4.0, 9.0]), 3.0);
    }

    #[test]
    fn quantile_is_numpy_linear() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&x, 0.0), 1.0);
        assert_eq!(quantile(&x, 1.0), 5.0);
        assert_eq!(quantile(&x, 0.5), 3.0);
        assert!(close(quantile(&x, 0.1), 1.4)); // index 0.4
        assert_eq!(quantile(&[10.0, 0.0], 0.75), 7.5);
        let (lo, hi) = percentile_interval(&(0..=100).map(f64::from).collect::<Vec<_>>(), 0.95);
        assert!(close(lo, 2.5) && close(hi, 97.5), "{lo} {hi}");
    }

    #[test]
    fn probability_of_improvement_by_hand() {
        assert_eq!(probability_of_improvement(&[1.0, 2.0], &[1.0, 2.0]), 0.5);
        assert_eq!(probability_of_improvement(&[3.0, 4.0], &[1.0, 2.0]), 1.0);
        assert_eq!(probability_of_improvement(&[1.0, 2.0], &[3.0, 4.0]), 0.0);
        // pairs (x, y): (2,1) win, (2,2) tie, (2,3) loss, (3,1) win, (3,2) win, (3,3) tie
        assert_eq!(probability_of_improvement(&[2.0, 3.0], &[1.0, 2.0, 3.0]), 4.0 / 6.0);
        let x = vec![vec![3.0, 4.0], vec![1.0, 2.0]];
        let y = vec![vec![1.0, 2.0], vec![1.0, 2.0]];
        assert_eq!(probability_of_improvement_tasks(&x, &y), 0.75);
    }

    #[test]
    fn aggregates_and_bootstrap() {
        let scores = vec![vec![1.0, 2.0, 3.0], vec![10.0, 20.0, 30.0]];
        assert_eq!(aggregate_mean(&scores), 11.0);
        assert_eq!(aggregate_median(&scores), 11.0);
        assert_eq!(aggregate_iqm(&scores), (2.0 + 3.0 + 10.0 + 20.0) / 4.0);
        // Replayed indices: every draw takes run 0, so every replicate is the same.
        let reps = stratified_bootstrap_replicates_with(&scores, aggregate_mean, 3, |_| 0);
        assert_eq!(reps, vec![5.5; 3]);
        // Draw order is run-major: (run 0, task 0), (run 0, task 1), (run 1, task 0), ...
        let mut calls = 0;
        let first = stratified_bootstrap_replicates_with(
            &scores,
            |s| s[1][0],
            1,
            |n| {
                calls += 1;
                if calls == 2 {
                    n - 1
                } else {
                    0
                }
            },
        );
        assert_eq!(first, vec![30.0]);
        let a = aggregate(&scores, aggregate_mean, 500, 7);
        assert_eq!(a, aggregate(&scores, aggregate_mean, 500, 7));
        assert!(a.lo <= a.point && a.point <= a.hi && a.lo < a.hi, "{a:?}");
        // Stratified: no replicate can pool tasks, so the mean stays within the task ranges.
        assert!(a.lo >= 5.5 && a.hi <= 16.5, "{a:?}");
        let p = probability_of_improvement_interval(&scores, &scores, 500, 7);
        assert_eq!(p.point, 0.5);
        assert!(p.lo < 0.5 && p.hi > 0.5, "{p:?}");
    }
}
