//! `tb_bench::stats` against rliable 1.2.0 (numpy 2.4.6, scipy 1.17.1, arch 7.2.0), from
//! `tests/data/rliable_reference.json`, written by `tools/rliable_reference.py`.
//!
//! Tolerances:
//! - point estimates: IQM, mean and median to 1e-12 relative (numpy sums 8 or more values
//!   pairwise, and scipy's `trim_mean` sums the kept values in `np.partition` order, so the
//!   last bits may differ); probability of improvement bit for bit (U is a count of half pairs).
//! - replaying rliable's recorded bootstrap indices: the same (intervals of IQM, mean and median
//!   to 1e-12 relative, of probability of improvement bit for bit).
//! - our own generator, 2000 repetitions on both sides: each bound within 0.15 of rliable's
//!   interval width, and the root mean square of all 28 deviations (in widths) at most 0.05.
//!   Over 30 other numpy seeds rliable's own bounds moved by at most 0.107 widths (RMS per seed
//!   at most 0.036); the `noise` entries of the JSON file hold these measurements. The test
//!   checks that a 90 % interval and an unstratified bootstrap fail these tolerances.

use std::path::Path;

use serde::Deserialize;
use tb_report::stats::{
    aggregate_iqm, aggregate_mean, aggregate_median, independent_bootstrap_replicates_with,
    percentile_interval, probability_of_improvement, probability_of_improvement_ci,
    probability_of_improvement_tasks, stratified_bootstrap_ci,
    stratified_bootstrap_replicates_with,
};
use tb_util::rng;

#[derive(Deserialize)]
struct Reference {
    versions: std::collections::BTreeMap<String, String>,
    seed: u64,
    reps: usize,
    confidence: f64,
    datasets: Vec<Dataset>,
}

#[derive(Deserialize)]
struct Dataset {
    name: String,
    x: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
    point: Point,
    ci: Cis,
    replay: Replay,
}

#[derive(Deserialize)]
struct Aggs {
    iqm: f64,
    mean: f64,
    median: f64,
}

#[derive(Deserialize)]
struct AggCis {
    iqm: [f64; 2],
    mean: [f64; 2],
    median: [f64; 2],
}

#[derive(Deserialize)]
struct Point {
    x: Aggs,
    y: Aggs,
    poi: f64,
    poi_tasks: Vec<f64>,
}

#[derive(Deserialize)]
struct Cis {
    x: AggCis,
    y: AggCis,
    poi: [f64; 2],
}

#[derive(Deserialize)]
struct Replay {
    reps: usize,
    x: ReplayAlgo,
    y: ReplayAlgo,
    poi: ReplayPoi,
}

#[derive(Deserialize)]
struct ReplayAlgo {
    indices: Vec<Vec<usize>>,
    ci: AggCis,
}

#[derive(Deserialize)]
struct ReplayPoi {
    indices: Vec<Vec<usize>>,
    ci: [f64; 2],
}

type Stat = fn(&[Vec<f64>]) -> f64;

/// One aggregate statistic with its name and accessors into the reference.
struct StatCase {
    name: &'static str,
    stat: Stat,
    point: fn(&Aggs) -> f64,
    ci: fn(&AggCis) -> [f64; 2],
}

const STATS: [StatCase; 3] = [
    StatCase { name: "iqm", stat: aggregate_iqm, point: |a| a.iqm, ci: |c| c.iqm },
    StatCase { name: "mean", stat: aggregate_mean, point: |a| a.mean, ci: |c| c.mean },
    StatCase { name: "median", stat: aggregate_median, point: |a| a.median, ci: |c| c.median },
];

/// One algorithm of a dataset with its reference values.
struct Algo<'a> {
    name: &'static str,
    scores: &'a [Vec<f64>],
    point: &'a Aggs,
    ci: &'a AggCis,
    replay: &'a ReplayAlgo,
}

const REL: f64 = 1e-12;
const PER_BOUND: f64 = 0.15;
const RMS: f64 = 0.05;

fn reference() -> Reference {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/rliable_reference.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let r: Reference = serde_json::from_str(&text).unwrap();
    assert_eq!(r.versions["rliable"], "1.2.0");
    assert_eq!(r.reps, 2000);
    assert_eq!(r.confidence, 0.95);
    assert_eq!(r.datasets.len(), 2);
    r
}

fn algos(d: &Dataset) -> [Algo<'_>; 2] {
    [
        Algo { name: "x", scores: &d.x, point: &d.point.x, ci: &d.ci.x, replay: &d.replay.x },
        Algo { name: "y", scores: &d.y, point: &d.point.y, ci: &d.ci.y, replay: &d.replay.y },
    ]
}

fn assert_close(ours: f64, theirs: f64, what: &str) {
    assert!(
        (ours - theirs).abs() <= REL * ours.abs().max(theirs.abs()),
        "{what}: ours {ours:e}, rliable {theirs:e}"
    );
}

#[test]
fn point_estimates_match_rliable() {
    let r = reference();
    let (mut checked, mut bitwise) = (0, 0);
    for d in &r.datasets {
        for a in algos(d) {
            for c in STATS {
                let (ours, theirs) = ((c.stat)(a.scores), (c.point)(a.point));
                assert_close(ours, theirs, &format!("{} {} {}", d.name, a.name, c.name));
                checked += 1;
                bitwise += usize::from(ours == theirs);
            }
        }
        for (t, (x, y)) in d.x.iter().zip(&d.y).enumerate() {
            assert_eq!(
                probability_of_improvement(x, y),
                d.point.poi_tasks[t],
                "{} task {t}",
                d.name
            );
        }
        assert_eq!(probability_of_improvement_tasks(&d.x, &d.y), d.point.poi, "{}", d.name);
    }
    eprintln!("IQM/mean/median: {bitwise} of {checked} bit for bit, all within {REL:e}");
}

/// A draw function that hands out rliable's recorded indices in order, counting them.
fn replay<'a>(indices: &'a [Vec<usize>], calls: &'a mut usize) -> impl FnMut(usize) -> usize + 'a {
    let mut it = indices.iter().flatten().copied();
    move |n| {
        *calls += 1;
        let i = it.next().expect("ran out of recorded indices");
        assert!(i < n, "recorded index {i} for {n} runs");
        i
    }
}

#[test]
fn replayed_bootstrap_matches_rliable() {
    let r = reference();
    for d in &r.datasets {
        let reps = d.replay.reps;
        for a in algos(d) {
            let rep = a.replay;
            assert_eq!(rep.indices.len(), reps);
            let total: usize = rep.indices.iter().map(Vec::len).sum();
            for c in STATS {
                let mut calls = 0;
                let replicates = stratified_bootstrap_replicates_with(
                    a.scores,
                    c.stat,
                    reps,
                    replay(&rep.indices, &mut calls),
                );
                assert_eq!(calls, total, "{} {}: indices used", d.name, a.name);
                let (lo, hi) = percentile_interval(&replicates, r.confidence);
                let [tlo, thi] = (c.ci)(&rep.ci);
                let what = format!("{} {} {} replayed CI", d.name, a.name, c.name);
                assert_close(lo, tlo, &what);
                assert_close(hi, thi, &what);
            }
        }
        let rep = &d.replay.poi;
        let mut calls = 0;
        let replicates = independent_bootstrap_replicates_with(
            &d.x,
            &d.y,
            probability_of_improvement_tasks,
            reps,
            replay(&rep.indices, &mut calls),
        );
        assert_eq!(calls, rep.indices.iter().map(Vec::len).sum::<usize>());
        let (lo, hi) = percentile_interval(&replicates, r.confidence);
        assert_eq!([lo, hi], rep.ci, "{} PoI replayed CI", d.name);
    }
}

/// How a bootstrap interval is computed: ours, or a deliberately wrong one.
#[derive(Clone, Copy, Debug)]
enum Method {
    Ours,
    Level90,
    Unstratified,
}

/// Resamples every score from all of that algorithm's scores, ignoring tasks (wrong on purpose).
fn pooled_replicates(
    scores: &[Vec<f64>],
    reps: usize,
    g: &mut rng::Rng,
    mut statistic: impl FnMut(&[Vec<f64>]) -> f64,
) -> Vec<f64> {
    let pool = scores.concat();
    (0..reps)
        .map(|_| {
            let sample: Vec<Vec<f64>> = scores
                .iter()
                .map(|t| t.iter().map(|_| pool[rng::below(g, pool.len())]).collect())
                .collect();
            statistic(&sample)
        })
        .collect()
}

fn interval(r: &Reference, scores: &[Vec<f64>], stat: Stat, method: Method) -> (f64, f64) {
    match method {
        Method::Ours => stratified_bootstrap_ci(scores, stat, r.reps, r.seed, r.confidence),
        Method::Level90 => stratified_bootstrap_ci(scores, stat, r.reps, r.seed, 0.90),
        Method::Unstratified => {
            let mut g = rng::seeded(r.seed);
            percentile_interval(&pooled_replicates(scores, r.reps, &mut g, stat), r.confidence)
        }
    }
}

fn poi_interval(r: &Reference, d: &Dataset, method: Method) -> (f64, f64) {
    match method {
        Method::Ours => probability_of_improvement_ci(&d.x, &d.y, r.reps, r.seed, r.confidence),
        Method::Level90 => probability_of_improvement_ci(&d.x, &d.y, r.reps, r.seed, 0.90),
        Method::Unstratified => {
            let (mut g, mut gy) = (rng::seeded(r.seed), rng::seeded(r.seed ^ 1));
            let pool_y = d.y.concat();
            let replicates = pooled_replicates(&d.x, r.reps, &mut g, |sx| {
                let sy: Vec<Vec<f64>> = d
                    .y
                    .iter()
                    .map(|t| t.iter().map(|_| pool_y[rng::below(&mut gy, pool_y.len())]).collect())
                    .collect();
                probability_of_improvement_tasks(sx, &sy)
            });
            percentile_interval(&replicates, r.confidence)
        }
    }
}

/// Deviations of every bound from rliable's, in units of rliable's interval width.
fn deviations(r: &Reference, method: Method) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    let mut push = |what: String, ours: (f64, f64), theirs: [f64; 2]| {
        let width = (theirs[1] - theirs[0]).max(1e-12);
        out.push((format!("{what} lo"), (ours.0 - theirs[0]) / width));
        out.push((format!("{what} hi"), (ours.1 - theirs[1]) / width));
    };
    for d in &r.datasets {
        for a in algos(d) {
            for c in STATS {
                push(
                    format!("{} {} {}", d.name, a.name, c.name),
                    interval(r, a.scores, c.stat, method),
                    (c.ci)(a.ci),
                );
            }
        }
        push(format!("{} poi", d.name), poi_interval(r, d, method), d.ci.poi);
    }
    out
}

/// Ok when every bound is within `PER_BOUND` widths and the RMS within `RMS`.
fn within_noise(devs: &[(String, f64)]) -> Result<f64, String> {
    let rms = (devs.iter().map(|(_, v)| v * v).sum::<f64>() / devs.len() as f64).sqrt();
    let far: Vec<_> = devs.iter().filter(|(_, v)| v.abs() > PER_BOUND).collect();
    if !far.is_empty() || rms > RMS {
        return Err(format!("rms {rms:.4}, beyond {PER_BOUND}: {far:?}"));
    }
    Ok(rms)
}

#[test]
fn bootstrap_intervals_within_noise_of_rliable() {
    let r = reference();
    let ours = deviations(&r, Method::Ours);
    assert_eq!(ours.len(), 28);
    let max = ours.iter().map(|(_, v)| v.abs()).fold(0.0, f64::max);
    match within_noise(&ours) {
        Ok(rms) => eprintln!("ours vs rliable: rms {rms:.4} widths, max {max:.4}"),
        Err(e) => panic!("ours vs rliable: {e}\nall: {ours:?}"),
    }
    // The tolerances can fail: wrong methods fall outside them.
    for method in [Method::Level90, Method::Unstratified] {
        let devs = deviations(&r, method);
        let verdict = within_noise(&devs);
        eprintln!("{method:?}: {verdict:?}");
        assert!(verdict.is_err(), "{method:?} passed the tolerance: {devs:?}");
    }
}
