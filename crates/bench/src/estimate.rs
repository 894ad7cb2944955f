//! Wall-time estimates for a plan, from measured training-loop speed (docs/benchmarks.md).

use crate::plan::Plan;
use crate::Algo;

/// Measured full-loop env steps per second (env step + one train iteration) on one core of
/// this project's machine, 400-300 networks, batch 100. See docs/benchmarks.md.
pub fn steps_per_s(algo: Algo, env: &str) -> f64 {
    let base = match env {
        // Hopper measured (bench-loop); the others scaled by their env step cost.
        "InvertedPendulum-v5" => 235.0,
        "InvertedDoublePendulum-v5" => 230.0,
        "Hopper-v5" => 215.0,
        "Walker2d-v5" => 205.0,
        _ => 200.0,
    };
    // DDPG trains one critic and updates the actor every step (measured 1.13x TD3's speed).
    match algo {
        Algo::Td3 => base,
        Algo::Ddpg => base * 1.13,
    }
}

/// Estimated wall seconds for the whole plan with `jobs` parallel jobs (a lower bound that
/// ignores waiting on parents).
pub fn wall_seconds(plan: &Plan, jobs: usize) -> f64 {
    let total: f64 = plan
        .nodes
        .iter()
        .map(|n| n.steps as f64 / steps_per_s(n.algo, &n.env.id))
        .sum();
    total / jobs.max(1) as f64
}

/// `3h 05m`, `12m 30s`, `45s`.
pub fn fmt_duration(s: f64) -> String {
    let s = s.round() as u64;
    match s {
        0..=59 => format!("{s}s"),
        60..=3599 => format!("{}m {:02}s", s / 60, s % 60),
        _ => format!("{}h {:02}m", s / 3600, (s % 3600) / 60),
    }
}
