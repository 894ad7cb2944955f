//! Wall-time estimates for a plan, from measured training-loop speed (docs/benchmarks.md),
//! scaled to this machine by a short measurement ([`calibrate`]): machines of one kind differ
//! up to ~6x.

use std::time::Instant;

use tb_agents::AgentConfig;
use tb_results::Plan;

use crate::train::{max_action, LoopConfig, Silent, Trainer};
use crate::BenchError;

pub use tb_report::format::duration as fmt_duration;

/// Measured full-loop env steps per second (env step + one train iteration) of one run on one
/// core of this project's machine, TD3 at 400-300 networks, batch 100: `transfer-bench
/// bench-loop --steps 3000 --env ENV` on 2026-12-13 (docs/benchmarks.md). Two runs at once
/// scale 1.98-2.00x on 2 cores, so the runner's jobs each go about this fast.
pub fn steps_per_s(algo: &str, env: &str) -> f64 {
    let base = match env {
        "InvertedPendulum-v5" => 651.0,
        "InvertedDoublePendulum-v5" => 638.0,
        "Hopper-v5" => 623.0,
        "Walker2d-v5" => 594.0,
        "HalfCheetah-v5" => 613.0,
        "Ant-v5" => 471.0,
        "Swimmer-v5" => 629.0,
        "Reacher-v5" => 644.0,
        _ => 600.0,
    };
    // DDPG trains one critic and updates the actor every step: measured 1.14-1.17x TD3's
    // speed on every env. Other algorithms (SAC, plug-ins) are assumed as costly as TD3.
    match algo {
        "ddpg" => base * 1.15,
        _ => base,
    }
}

/// An evaluation step (one forward pass of the actor and an env step) against a training step
/// (a batch's forward and backward passes through actor and critics): an assumed ratio, on
/// the side of caution, so that an evaluation-heavy spec is not estimated as free.
const EVAL_STEP_COST: f64 = 1.0 / 30.0;

/// Estimated seconds of a node's evaluations, with every episode at the env's step limit.
fn eval_seconds(plan: &Plan, n: &tb_results::Node) -> f64 {
    let limit = tb_envs::registry::find(&n.env.id).map_or(1000, |e| e.max_episode_steps());
    let evals = tb_results::complete::eval_count(n.steps, plan.loop_config.eval_every);
    let steps = evals as f64 * plan.loop_config.eval_episodes as f64 * f64::from(limit);
    steps * EVAL_STEP_COST / steps_per_s(&n.algo, &n.env.id)
}

/// Estimated wall seconds for the whole plan with `jobs` parallel jobs, evaluations included
/// (a lower bound that ignores waiting on parents), on a machine `speed` times as fast as the
/// reference table's (1 for the table; [`calibrate`] measures it).
pub fn wall_seconds(plan: &Plan, jobs: usize, speed: f64) -> f64 {
    let total: f64 = plan
        .nodes
        .iter()
        .map(|n| n.steps as f64 / steps_per_s(&n.algo, &n.env.id) + eval_seconds(plan, n))
        .sum();
    total / jobs.max(1) as f64 / speed
}

/// Full-loop env steps per second (env step + one training iteration) of `algo` at its default
/// config on `env`, measured over `steps` steps after 1000 random start steps (not timed).
pub fn measure_loop(algo: &str, env: &str, steps: u64, seed: u64) -> Result<f64, BenchError> {
    let e = tb_envs::make(env, &[])?;
    let max = max_action(e.as_ref())?;
    let agent = AgentConfig::parse(algo, &Default::default())?.build(
        e.observation_space().dim(),
        &max,
        seed,
    )?;
    let lc = LoopConfig {
        eval_every: u64::MAX,
        eval_episodes: 1,
        checkpoint_every: u64::MAX,
        ..LoopConfig::default()
    };
    let mut t = Trainer::new(e, tb_envs::make(env, &[])?, agent, seed, lc)?;
    t.run(1000, &mut Silent)?;
    let start = Instant::now();
    t.run(1000 + steps, &mut Silent)?;
    Ok(steps as f64 / start.elapsed().as_secs_f64())
}

/// The env and step count [`calibrate`] measures.
pub const CALIBRATION: (&str, u64) = ("Hopper-v5", 300);

/// This machine's speed against the reference table of [`steps_per_s`]: TD3 on Hopper-v5 over
/// 300 steps (1-3 s) as (measured steps/s, factor to multiply the table's speeds by).
pub fn calibrate() -> Result<(f64, f64), BenchError> {
    let (env, steps) = CALIBRATION;
    let measured = measure_loop("td3", env, steps, 0)?;
    Ok((measured, measured / steps_per_s("td3", env)))
}
