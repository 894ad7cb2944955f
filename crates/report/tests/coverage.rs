//! Whether a 95 % interval of the mean across seeds covers the true mean as often as it says,
//! at the seed counts RL papers run: 2,000 samples of n = 3, 5 and 10 from a normal and from a
//! skewed distribution (gamma, shape 4) with a known mean. The percentile bootstrap (rliable's
//! method) is printed beside the Student-t interval the report uses; docs/metrics.md quotes
//! the table (`cargo test --release -p tb-report --test coverage -- --nocapture`). The
//! detection table's intervals (`tb_report::exact`) are measured likewise.

use tb_report::exact::{median_interval, poisson_rate};
use tb_report::stats::{aggregate_mean, aggregate_median, stratified_bootstrap_ci};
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

/// A Poisson count of mean `mu`: the arrivals of a unit-rate process before time `mu`.
fn poisson(g: &mut Rng, mu: f64) -> u64 {
    let (mut t, mut k) = (0.0, 0);
    loop {
        t -= (1.0 - rng::uniform01(g)).ln();
        if t > mu {
            return k;
        }
        k += 1;
    }
}

#[test]
fn the_detection_tables_intervals_cover_what_they_say() {
    // The median of a standard exponential is ln 2. The order-statistic interval covers it
    // as often as its stated coverage (exactly, for a continuous distribution); the percentile
    // bootstrap of the median, which the detection table used, less.
    let truth = std::f64::consts::LN_2;
    let mut g = rng::seeded(2024);
    println!("| median, n | order statistics (stated) | order statistics | percentile bootstrap |");
    println!("|---|---|---|---|");
    for n in [5usize, 10, 15] {
        let (mut hits, mut boot_hits, mut stated) = (0, 0, 0.0);
        for k in 0..DRAWS {
            let x: Vec<f64> = (0..n).map(|_| -(1.0 - rng::uniform01(&mut g)).ln()).collect();
            let (i, cover) = median_interval(&x, 0.95).unwrap();
            stated = cover;
            hits += usize::from(i.lo <= truth && truth <= i.hi);
            let (lo, hi) = stratified_bootstrap_ci(&[x], aggregate_median, REPS, k as u64, 0.95);
            boot_hits += usize::from(lo <= truth && truth <= hi);
        }
        let (got, boot) = (hits as f64 / DRAWS as f64, boot_hits as f64 / DRAWS as f64);
        println!("| {n} | {:.1}% | {:.1}% | {:.1}% |", 100.0 * stated, 100.0 * got, 100.0 * boot);
        // One standard error of 2,000 draws is about 0.5% here.
        assert!((got - stated).abs() < 0.025, "n = {n}: covers {got}, says {stated}");
        assert!(boot < got, "n = {n}: the bootstrap covers {boot}, order statistics {got}");
    }
    // The exact Poisson interval covers the true rate at least 95% of the time, at the small
    // counts of the control runs' false alarms.
    println!("| Poisson mean | exact interval |");
    println!("|---|---|");
    for mu in [1.0, 3.0, 10.0, 30.0] {
        let hits = (0..DRAWS)
            .filter(|_| {
                let i = poisson_rate(poisson(&mut g, mu), 0.4, 0.95).unwrap();
                i.lo <= mu / 0.4 && mu / 0.4 <= i.hi
            })
            .count();
        let got = hits as f64 / DRAWS as f64;
        println!("| {mu} | {:.1}% |", 100.0 * got);
        assert!(got >= 0.94, "mean {mu}: the exact interval covers {got}");
    }
    // First false alarms: 5 control runs of 80k watched steps, each alarming first after an
    // exponential time (a constant hazard) or not at all; at most one event per run, over the
    // steps until it. The same interval covers the hazard.
    println!("| hazard per 1M steps | first alarms' interval |");
    println!("|---|---|");
    for per_million in [1.0, 10.0, 30.0, 100.0] {
        let hazard = per_million / 1e6;
        let hits = (0..DRAWS)
            .filter(|_| {
                let (mut events, mut exposure) = (0, 0.0);
                for _ in 0..5 {
                    let t = -(1.0 - rng::uniform01(&mut g)).ln() / hazard;
                    events += u64::from(t < 80_000.0);
                    exposure += t.min(80_000.0);
                }
                let i = poisson_rate(events, exposure / 1e6, 0.95).unwrap();
                i.lo <= per_million && per_million <= i.hi
            })
            .count();
        let got = hits as f64 / DRAWS as f64;
        println!("| {per_million} | {:.1}% |", 100.0 * got);
        assert!(got >= 0.94, "hazard {per_million} per 1M: the interval covers {got}");
    }
}
