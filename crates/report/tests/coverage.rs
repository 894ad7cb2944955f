//! Whether a 95 % interval of the mean across seeds covers the true mean as often as it says,
//! at the seed counts RL papers run: 2,000 samples of n = 3, 5 and 10 from a normal and from a
//! skewed distribution (gamma, shape 4) with a known mean. The percentile bootstrap (rliable's
//! method) is printed beside the Student-t interval the report uses; docs/metrics.md quotes
//! the table (`cargo test --release -p tb-report --test coverage -- --nocapture`).

use tb_report::stats::{aggregate_mean, stratified_bootstrap_ci};
use tb_report::student::mean_t_interval;
use tb_util::rng::{self, Rng};

const DRAWS: usize = 2000;
const REPS: usize = 1000;

/// A gamma(4, 1) variate: the sum of four standard exponentials. Mean 4, skewness 1.
fn gamma4(g: &mut Rng) -> f64 {
    (0..4).map(|_| -(1.0 - rng::uniform01(g)).ln()).sum()
}

/// A sampler of one distribution.
type Draw<'a> = &'a dyn Fn(&mut Rng) -> f64;

/// Fraction of `DRAWS` samples of `n` whose interval covers `truth`, for (t, bootstrap).
fn coverage(n: usize, truth: f64, draw: Draw, seed: u64) -> (f64, f64) {
    let mut g = rng::seeded(seed);
    let (mut t_hits, mut boot_hits) = (0, 0);
    for k in 0..DRAWS {
        let x: Vec<f64> = (0..n).map(|_| draw(&mut g)).collect();
        let t = mean_t_interval(&x, 0.95).unwrap();
        t_hits += usize::from(t.lo <= truth && truth <= t.hi);
        let (lo, hi) = stratified_bootstrap_ci(&[x], aggregate_mean, REPS, seed ^ k as u64, 0.95);
        boot_hits += usize::from(lo <= truth && truth <= hi);
    }
    (t_hits as f64 / DRAWS as f64, boot_hits as f64 / DRAWS as f64)
}

#[test]
fn the_t_interval_covers_at_small_n_where_the_percentile_bootstrap_does_not() {
    let normal = |g: &mut Rng| 10.0 + 2.0 * rng::standard_normal(g);
    let cases: [(&str, f64, Draw); 2] =
        [("normal(10, 2)", 10.0, &normal), ("gamma(4, 1)", 4.0, &gamma4)];
    println!("| distribution | n | Student-t | percentile bootstrap |");
    println!("|---|---|---|---|");
    for (i, (name, truth, draw)) in cases.iter().enumerate() {
        for (j, n) in [3usize, 5, 10].into_iter().enumerate() {
            let (t, boot) = coverage(n, *truth, *draw, 1000 + 10 * i as u64 + j as u64);
            println!("| {name} | {n} | {:.1}% | {:.1}% |", 100.0 * t, 100.0 * boot);
            // 2,000 draws: a coverage of 95 % reads within about ±1 % (one standard error 0.5 %).
            if n >= 5 {
                assert!(t >= 0.92, "{name}, n = {n}: the t interval covers {t}");
            }
            if n == 3 {
                assert!(boot < 0.85, "{name}, n = 3: the percentile bootstrap covers {boot}");
            }
        }
    }
}
