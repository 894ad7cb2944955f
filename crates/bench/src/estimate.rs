//! Wall-time estimates for a plan, from measured training-loop speed (docs/benchmarks.md).

use tb_results::Plan;

pub use tb_report::format::duration as fmt_duration;

/// Measured full-loop env steps per second (env step + one train iteration) on one core of
/// this project's machine, 400-300 networks, batch 100. See docs/benchmarks.md.
pub fn steps_per_s(algo: &str, env: &str) -> f64 {
    let base = match env {
        // Hopper measured (bench-loop); the others scaled by their env step cost.
        "InvertedPendulum-v5" => 235.0,
        "InvertedDoublePendulum-v5" => 230.0,
        "Hopper-v5" => 215.0,
        "Walker2d-v5" => 205.0,
        _ => 200.0,
    };
    // DDPG trains one critic and updates the actor every step (measured 1.13x TD3's speed);
    // other algorithms are assumed as costly as TD3.
    match algo {
        "ddpg" => base * 1.13,
        _ => base,
    }
}

/// Estimated wall seconds for the whole plan with `jobs` parallel jobs (a lower bound that
/// ignores waiting on parents).
pub fn wall_seconds(plan: &Plan, jobs: usize) -> f64 {
    let total: f64 =
        plan.nodes.iter().map(|n| n.steps as f64 / steps_per_s(&n.algo, &n.env.id)).sum();
    total / jobs.max(1) as f64
}
