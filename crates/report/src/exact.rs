//! Intervals whose coverage holds at every n, for the detection table's verdicts: the exact
//! (Garwood) interval of a Poisson rate, and the distribution-free order-statistic interval of
//! a median. A percentile bootstrap of a median over 5 seeds can never reach its nominal 95%
//! (its widest possible interval, the sample's range, covers 93.75%); these say what they
//! cover. `tests/coverage.rs` measures both.

use crate::stats::Interval;

/// `ln P(X = i)` for `X ~ Poisson(mu)`, for `i = 0..=k`, by the recurrence on `ln i!`.
fn ln_poisson_terms(k: u64, mu: f64) -> impl Iterator<Item = f64> {
    let ln_mu = mu.ln();
    let mut ln_fact = 0.0;
    (0..=k).map(move |i| {
        if i > 0 {
            ln_fact += (i as f64).ln();
        }
        -mu + i as f64 * ln_mu - ln_fact
    })
}

/// `P(X <= k)` for `X ~ Poisson(mu)`, summed in log space so that large `mu` does not
/// underflow `exp(-mu)`.
fn poisson_cdf(k: u64, mu: f64) -> f64 {
    if mu <= 0.0 {
        return 1.0;
    }
    let terms: Vec<f64> = ln_poisson_terms(k, mu).collect();
    let top = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (top + terms.iter().map(|t| (t - top).exp()).sum::<f64>().ln()).exp().min(1.0)
}

/// The `mu` in `[lo, hi]` at which the decreasing function `f` crosses `target`, by bisection;
/// `hi` is doubled first until `f` is below `target` there.
fn solve_decreasing(f: impl Fn(f64) -> f64, target: f64, mut lo: f64, mut hi: f64) -> f64 {
    while f(hi) > target {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The exact (Garwood) interval of a Poisson rate: `events` counted over `exposure` units,
/// the rate per unit with its interval at level `confidence`. The bounds are the means at
/// which `P(X >= events)` and `P(X <= events)` are each `(1 - confidence) / 2`, so the
/// coverage is at least the level at every count. `None` for no exposure.
///
/// ```
/// use tb_report::exact::poisson_rate;
/// // 3 false alarms in 400k steps: 7.5 per 1M, [1.55, 21.9].
/// let i = poisson_rate(3, 0.4, 0.95).unwrap();
/// assert!((i.point - 7.5).abs() < 1e-12 && (i.lo - 1.5467).abs() < 1e-4 && (i.hi - 21.918).abs() < 1e-3);
/// ```
pub fn poisson_rate(events: u64, exposure: f64, confidence: f64) -> Option<Interval> {
    if exposure <= 0.0 {
        return None;
    }
    let tail = (1.0 - confidence) / 2.0;
    let k = events as f64;
    let top = k + 20.0 * (k + 1.0).sqrt() + 20.0;
    // P(X <= k) falls as mu grows: the upper bound leaves `tail` below k.
    let hi = solve_decreasing(|mu| poisson_cdf(events, mu), tail, 0.0, top);
    // P(X >= k) = 1 - P(X <= k - 1) rises with mu: the lower bound leaves `tail` above k.
    let lo = if events == 0 {
        0.0
    } else {
        solve_decreasing(|mu| poisson_cdf(events - 1, mu), 1.0 - tail, 0.0, k)
    };
    Some(Interval { point: k / exposure, lo: lo / exposure, hi: hi / exposure })
}

/// `P(B < j)` for `B ~ Binomial(n, 1/2)`, each term `C(n, i) / 2^n` built in log space so that
/// a large n does not overflow `2^n`.
fn binomial_half_below(j: usize, n: usize) -> f64 {
    let mut ln_c = 0.0f64; // ln C(n, i)
    let mut sum = 0.0;
    for i in 0..j {
        if i > 0 {
            ln_c += ((n - i + 1) as f64 / i as f64).ln();
        }
        sum += (ln_c - n as f64 * std::f64::consts::LN_2).exp();
    }
    sum
}

/// The median of `x` with its distribution-free interval `[x(j), x(n + 1 - j)]` (order
/// statistics, 1-based), `j` the largest whose coverage `1 - 2 P(B < j)`, `B ~ Bin(n, 1/2)`,
/// is at least `confidence`; and that coverage. Where n is too small for any `j` to reach it
/// (n <= 5 at 95%), the interval is the sample's range and the coverage the range's,
/// `1 - 2^(1 - n)`, below the level: the caller shows it. `None` for an empty sample.
///
/// ```
/// use tb_report::exact::median_interval;
/// // n = 10 at 95%: j = 2, coverage 1 - 2 * 11/1024.
/// let (i, cover) = median_interval(&[9.0, 1.0, 8.0, 2.0, 7.0, 3.0, 6.0, 4.0, 5.0, 10.0], 0.95).unwrap();
/// assert_eq!((i.point, i.lo, i.hi), (5.5, 2.0, 9.0));
/// assert!((cover - (1.0 - 22.0 / 1024.0)).abs() < 1e-15);
/// ```
pub fn median_interval(x: &[f64], confidence: f64) -> Option<(Interval, f64)> {
    if x.is_empty() {
        return None;
    }
    let mut s = x.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    let cover = |j: usize| 1.0 - 2.0 * binomial_half_below(j, n);
    let j = (1..=n.div_ceil(2)).take_while(|&j| cover(j) >= confidence).last().unwrap_or(1);
    Some((Interval { point: crate::stats::median(&s), lo: s[j - 1], hi: s[n - j] }, cover(j)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poisson_bounds_by_hand() {
        // 0 events: the upper bound solves exp(-mu) = 0.025, mu = -ln 0.025.
        let i = poisson_rate(0, 1.0, 0.95).unwrap();
        assert_eq!((i.point, i.lo), (0.0, 0.0));
        assert!((i.hi + 0.025f64.ln()).abs() < 1e-9, "{i:?}");
        // 1 event: the lower bound solves 1 - exp(-mu) = 0.025, mu = -ln 0.975; the upper,
        // exp(-mu) (1 + mu) = 0.025, is chi2(0.975, 4) / 2 = 5.571643 (R: poisson.test(1)).
        let i = poisson_rate(1, 1.0, 0.95).unwrap();
        assert!((i.lo + 0.975f64.ln()).abs() < 1e-9, "{i:?}");
        assert!((i.hi - 5.571_643).abs() < 1e-5, "{i:?}");
        // R's poisson.test(3): 0.6186721 8.7672731; for 23, the gamma quantiles (chi2 / 2) by
        // another route (the series of the incomplete gamma): 14.580027 34.511293.
        let i = poisson_rate(3, 1.0, 0.95).unwrap();
        assert!((i.lo - 0.618_672_1).abs() < 1e-6 && (i.hi - 8.767_273_1).abs() < 1e-6, "{i:?}");
        let i = poisson_rate(23, 1.0, 0.95).unwrap();
        assert!((i.lo - 14.580_027).abs() < 1e-5 && (i.hi - 34.511_293).abs() < 1e-5, "{i:?}");
        // A rate: the same bounds over the exposure.
        let i = poisson_rate(23, 0.352, 0.95).unwrap();
        assert!((i.point - 23.0 / 0.352).abs() < 1e-9 && (i.lo - 14.580_027 / 0.352).abs() < 1e-4);
        assert_eq!(poisson_rate(3, 0.0, 0.95), None);
    }

    #[test]
    fn poisson_cdf_survives_a_large_mean() {
        // exp(-1000) underflows; P(X <= 1000) at mu = 1000 is 0.5084094 (math.lgamma's terms).
        let p = poisson_cdf(1000, 1000.0);
        assert!((p - 0.508_409_4).abs() < 1e-6, "{p}");
    }

    #[test]
    fn median_intervals_by_hand() {
        // n = 5: no j reaches 95%; the range covers 1 - 2/32 = 93.75%.
        let (i, cover) = median_interval(&[42.0, 25.0, 29.0, 28.0, 30.0], 0.95).unwrap();
        assert_eq!((i.point, i.lo, i.hi, cover), (29.0, 25.0, 42.0, 0.9375));
        // n = 6: the range covers 1 - 2/64 = 96.9%.
        let (i, cover) = median_interval(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 0.95).unwrap();
        assert_eq!((i.point, i.lo, i.hi, cover), (3.5, 1.0, 6.0, 1.0 - 2.0 / 64.0));
        // n = 15: j = 4, P(B < 4) = (1 + 15 + 105 + 455) / 32768 = 576/32768.
        let x: Vec<f64> = (1..=15).map(f64::from).collect();
        let (i, cover) = median_interval(&x, 0.95).unwrap();
        assert_eq!((i.lo, i.hi), (4.0, 12.0));
        assert!((cover - (1.0 - 1152.0 / 32768.0)).abs() < 1e-15);
        // n = 2000: no overflow of 2^n; the bounds sit about 1.96 sqrt(n) / 2 = 44 from the
        // middle (j = 956, by exact binomial sums in Python).
        let x: Vec<f64> = (1..=2000).map(f64::from).collect();
        let (i, cover) = median_interval(&x, 0.95).unwrap();
        assert!(i.lo == 956.0 && i.hi == 1045.0 && (0.95..0.96).contains(&cover), "{i:?} {cover}");
        // One run: its value, covering nothing.
        let (i, cover) = median_interval(&[7.0], 0.95).unwrap();
        assert_eq!((i.point, i.lo, i.hi, cover), (7.0, 7.0, 7.0, 0.0));
        assert_eq!(median_interval(&[], 0.95), None);
    }
}
