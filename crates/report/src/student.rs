//! Student's t distribution and the t interval of a mean: the interval whose coverage holds at
//! the small numbers of seeds RL papers run (tests/coverage.rs measures it against the
//! percentile bootstrap; docs/metrics.md has the table). Also Welch's interval of a difference
//! of two means and the Clopper-Pearson interval of a share, which judge claims.

use tb_detect::special::ln_gamma;

use crate::stats::{mean, std_dev, Interval};

/// The regularized incomplete beta function `I_x(a, b)`, by its continued fraction (modified
/// Lentz), accurate to about 1e-14 for the `a, b` a t distribution needs.
fn incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    // The fraction converges fast for x < (a + 1) / (a + b + 2); use the symmetry otherwise.
    if x > (a + 1.0) / (a + b + 2.0) {
        return 1.0 - incomplete_beta(b, a, 1.0 - x);
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp() / a;
    const TINY: f64 = 1e-300;
    let (mut c, mut d) = (1.0, 1.0 - (a + b) * x / (a + 1.0));
    d = 1.0 / if d.abs() < TINY { TINY } else { d };
    let mut f = d;
    for m in 1..300 {
        let m = f64::from(m);
        for numerator in [
            m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0)),
        ] {
            d = 1.0 + numerator * d;
            d = 1.0 / if d.abs() < TINY { TINY } else { d };
            c = 1.0 + numerator / c;
            if c.abs() < TINY {
                c = TINY;
            }
            f *= c * d;
        }
        if (c * d - 1.0).abs() < 1e-15 {
            break;
        }
    }
    front * f
}

/// `P(T <= t)` for Student's t with `df` degrees of freedom.
pub fn t_cdf(t: f64, df: f64) -> f64 {
    let tail = 0.5 * incomplete_beta(df / 2.0, 0.5, df / (df + t * t));
    if t >= 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

/// The `p` quantile of Student's t with `df` degrees of freedom (`0 < p < 1`), by bisection on
/// [`t_cdf`] to 1e-12.
pub fn t_quantile(p: f64, df: f64) -> f64 {
    assert!(p > 0.0 && p < 1.0 && df > 0.0, "t_quantile({p}, {df})");
    if p < 0.5 {
        return -t_quantile(1.0 - p, df);
    }
    let mut hi = 1.0;
    while t_cdf(hi, df) < p {
        hi *= 2.0;
    }
    let mut lo = 0.0;
    while hi - lo > 1e-12 * hi.max(1.0) {
        let mid = 0.5 * (lo + hi);
        if t_cdf(mid, df) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The mean of `x` with its two-sided Student-t interval at level `confidence`:
/// `mean ± t(1 - α/2, n - 1) · s / √n`. `None` for fewer than two values, where no interval
/// exists.
pub fn mean_t_interval(x: &[f64], confidence: f64) -> Option<Interval> {
    if x.len() < 2 {
        return None;
    }
    let n = x.len() as f64;
    let m = mean(x);
    let half = t_quantile(0.5 + confidence / 2.0, n - 1.0) * std_dev(x) / n.sqrt();
    Some(Interval { point: m, lo: m - half, hi: m + half })
}

/// Welch's interval of `mean(x) - mean(y)` at level `confidence` (unequal variances,
/// Welch-Satterthwaite degrees of freedom); `None` unless both have two or more values. Two
/// constant samples give a point.
pub fn welch_interval(x: &[f64], y: &[f64], confidence: f64) -> Option<Interval> {
    if x.len() < 2 || y.len() < 2 {
        return None;
    }
    let (nx, ny) = (x.len() as f64, y.len() as f64);
    let d = mean(x) - mean(y);
    let (vx, vy) = (std_dev(x).powi(2) / nx, std_dev(y).powi(2) / ny);
    let se2 = vx + vy;
    if se2 == 0.0 {
        return Some(Interval { point: d, lo: d, hi: d });
    }
    let df = se2 * se2 / (vx * vx / (nx - 1.0) + vy * vy / (ny - 1.0));
    let half = t_quantile(0.5 + confidence / 2.0, df) * se2.sqrt();
    Some(Interval { point: d, lo: d - half, hi: d + half })
}

/// The `p` quantile of the Beta(a, b) distribution, by bisection on [`incomplete_beta`].
fn beta_quantile(p: f64, a: f64, b: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if incomplete_beta(a, b, mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The Clopper-Pearson ("exact") interval of a share: `k` successes in `n` trials, at level
/// `confidence`; its coverage is at least the level for every n and share. `None` for n = 0.
pub fn clopper_pearson(k: usize, n: usize, confidence: f64) -> Option<Interval> {
    if n == 0 || k > n {
        return None;
    }
    let alpha = 1.0 - confidence;
    let (kf, nf) = (k as f64, n as f64);
    let lo = if k == 0 { 0.0 } else { beta_quantile(alpha / 2.0, kf, nf - kf + 1.0) };
    let hi = if k == n { 1.0 } else { beta_quantile(1.0 - alpha / 2.0, kf + 1.0, nf - kf) };
    Some(Interval { point: kf / nf, lo, hi })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_the_tables() {
        // scipy.stats.t.ppf(0.975, df) (and R's qt): df 1, 2, 4, 9, 29, and 0.95 at df 4.
        for (p, df, want) in [
            (0.975, 1.0, 12.706_204_736_174_7),
            (0.975, 2.0, 4.302_652_729_749_46),
            (0.975, 4.0, 2.776_445_105_197_79),
            (0.975, 9.0, 2.262_157_162_798_2),
            (0.975, 29.0, 2.045_229_642_132_7),
            (0.95, 4.0, 2.131_846_786_326_65),
        ] {
            let got = t_quantile(p, df);
            assert!((got - want).abs() < 1e-9 * want, "t({p}, {df}) = {got}, want {want}");
        }
        assert!((t_cdf(0.0, 3.0) - 0.5).abs() < 1e-15);
        assert!((t_quantile(0.025, 4.0) + 2.776_445_105_197_79).abs() < 1e-9);
    }

    #[test]
    fn the_interval_by_hand() {
        // x = 1, 2, 3: mean 2, s = 1, half width 4.302652729749 / sqrt(3) = 2.484138...
        let i = mean_t_interval(&[1.0, 2.0, 3.0], 0.95).unwrap();
        assert!((i.hi - 2.0 - 4.302_652_729_749_46 / 3f64.sqrt()).abs() < 1e-9, "{i:?}");
        assert_eq!(mean_t_interval(&[5.0], 0.95), None);
    }

    #[test]
    fn welch_by_hand() {
        // x = 1, 2, 3 (var 1), y = 2, 4, 6, 8 (var 20/3): se^2 = 1/3 + 5/3 = 2,
        // df = 4 / ((1/9)/2 + (25/9)/3) = 4 / (1/18 + 25/27) = 4.0755...; d = 2 - 5 = -3.
        let i = welch_interval(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0, 8.0], 0.95).unwrap();
        let df = 4.0 / (1.0 / 18.0 + 25.0 / 27.0);
        let half = t_quantile(0.975, df) * 2f64.sqrt();
        assert!((i.point + 3.0).abs() < 1e-12 && (i.hi - (-3.0 + half)).abs() < 1e-9, "{i:?}");
        assert_eq!(welch_interval(&[1.0], &[2.0, 3.0], 0.95), None);
        let flat = welch_interval(&[1.0, 1.0], &[0.0, 0.0], 0.95).unwrap();
        assert_eq!((flat.lo, flat.hi), (1.0, 1.0));
    }

    #[test]
    fn clopper_pearson_matches_the_tables() {
        // The p where the binomial tail P(X >= k) (or P(X <= k)) is 2.5%, by bisection on the
        // exact sums in Python (what scipy's binomtest(k, n).proportion_ci("exact") solves).
        for (k, n, lo, hi) in [
            (10, 10, 0.691_502_892_181_239_2, 1.0),
            (8, 10, 0.443_904_537_692_358_5, 0.974_789_273_673_166_7),
            (0, 5, 0.0, 0.521_823_750_104_981_6),
            (1, 3, 0.008_403_758_659_612_636, 0.905_700_675_949_753_9),
        ] {
            let i = clopper_pearson(k, n, 0.95).unwrap();
            assert!((i.lo - lo).abs() < 1e-9 && (i.hi - hi).abs() < 1e-9, "{k}/{n}: {i:?}");
        }
        assert_eq!(clopper_pearson(0, 0, 0.95), None);
    }
}
