//! Wall-time estimates for a plan, from measured training-loop speed (docs/benchmarks.md),
//! scaled to this machine by a short measurement ([`calibrate`]): machines of one kind differ
//! up to ~6x.

use std::time::Instant;

use tb_agents::AgentConfig;
use tb_results::plan::Watch;
use tb_results::Plan;

use crate::train::{max_action, LoopConfig, Silent, Trainer};
use crate::watch::Watcher;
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
    // Each algorithm declares its speed relative to TD3 (DDPG 1.15x); an unknown one counts as
    // TD3.
    base * tb_agents::registry::find(algo).map_or(1.0, |e| e.relative_speed())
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

/// Multiply-adds per second of the dynamics models' Adam iterations (forward and backward,
/// batch 256) on the machine of [`steps_per_s`]'s table: from `transfer-bench bench-detect`'s
/// first fit (5 members of 200-200, 2000 iterations, on InvertedPendulum-v5) on this
/// project's AVX2 machine, over its [`calibrate`] factor (docs/benchmarks.md).
const MODEL_MACS_PER_S: f64 = 1.0e11;
/// A transition scored alone (batch 1) runs this many times slower per multiply-add.
const SCORE_SLOWDOWN: f64 = 8.0;

/// Observation and action widths of `env` (MuJoCo envs are built once to read them; others
/// are assumed as wide as Ant's).
fn dims(env: &str) -> (usize, usize) {
    static SEEN: std::sync::Mutex<Vec<(String, (usize, usize))>> =
        std::sync::Mutex::new(Vec::new());
    let mut seen = SEEN.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, d)) = seen.iter().find(|(id, _)| id == env) {
        return *d;
    }
    let d = tb_envs::registry::find(env)
        .ok()
        .and_then(|_| tb_envs::make(env, &[]).ok())
        .map_or((27, 8), |e| (e.observation_space().dim(), e.action_space().low.len()));
    seen.push((env.to_string(), d));
    d
}

/// Estimated seconds of a watched node's detector beyond its training: its models' fit where
/// the watch starts (and a refit after the alarm of a change, for models that refit), their
/// scores of every transition, and the rounds of tracking models.
fn detector_seconds(plan: &Plan, n: &tb_results::Node) -> f64 {
    let Some(w) = &n.watch else { return 0.0 };
    let Ok(Some(model)) = crate::watch::dynamics_config(w) else {
        return 0.0;
    };
    let (obs, act) = dims(&n.env.id);
    let mut sizes = vec![obs + act];
    sizes.extend(&model.hidden);
    sizes.push(2 * (obs + 1));
    let macs: f64 = sizes.windows(2).map(|p| (p[0] * p[1]) as f64).sum();
    let iteration = 3.0 * macs * model.batch as f64 / MODEL_MACS_PER_S;
    let members = model.members as f64;
    let parent_watched =
        n.parent.as_ref().and_then(|p| plan.node(p)).is_some_and(|p| p.watch.is_some());
    let mut fits = if parent_watched { 0.0 } else { 1.0 };
    if w.change_here && w.track.is_none() && w.refit_after > 0 {
        fits += 1.0;
    }
    let mut seconds = fits * members * model.iterations as f64 * iteration;
    let scorers = if w.fresh_models() { 2.0 } else { 1.0 };
    seconds += n.steps as f64 * scorers * members * macs * SCORE_SLOWDOWN / MODEL_MACS_PER_S;
    if let Some(t) = &w.track {
        let rounds = n.steps as f64 / t.window.max(1) as f64;
        seconds += rounds * members * (t.iterations + t.fresh_iterations) as f64 * iteration;
    }
    seconds
}

/// Estimated seconds of one node on the reference machine: its training, its evaluations and
/// its detector.
pub fn node_seconds(plan: &Plan, n: &tb_results::Node) -> f64 {
    n.steps as f64 / steps_per_s(&n.algo, &n.env.id)
        + eval_seconds(plan, n)
        + detector_seconds(plan, n)
}

/// Estimated wall seconds for the whole plan with `jobs` parallel jobs, evaluations and
/// detectors included (a lower bound that ignores waiting on parents), on a machine `speed`
/// times as fast as the reference table's (1 for the table; [`calibrate`] measures it).
pub fn wall_seconds(plan: &Plan, jobs: usize, speed: f64) -> f64 {
    let total: f64 = plan.nodes.iter().map(|n| node_seconds(plan, n)).sum();
    total / jobs.max(1) as f64 / speed
}

/// Full-loop env steps per second (env step + one training iteration) of `algo` at its default
/// config on `env`, measured over `steps` steps after 1000 random start steps (not timed).
pub fn measure_loop(algo: &str, env: &str, steps: u64, seed: u64) -> Result<f64, BenchError> {
    let mut t = bench_trainer(algo, env, seed)?;
    t.run(1000, &mut Silent)?;
    let start = Instant::now();
    t.run(1000 + steps, &mut Silent)?;
    Ok(steps as f64 / start.elapsed().as_secs_f64())
}

/// What a detector costs while it watches training ([`measure_watched_loop`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WatchCost {
    /// Seconds of the models' first fit (what every refit costs).
    pub fit_seconds: f64,
    /// Full-loop env steps per second while it watches.
    pub steps_per_s: f64,
    /// Rounds of tracking models ended while it watched.
    pub rounds: u64,
    /// Alarms raised while it watched (detection only: no transfer).
    pub alarms: usize,
}

fn bench_trainer(algo: &str, env: &str, seed: u64) -> Result<Trainer, BenchError> {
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
    Trainer::new(e, tb_envs::make(env, &[])?, agent, seed, lc)
}

/// `algo` at its default config trains `pre` steps on `env`; then `watch` starts (its models
/// fitted on those `pre` transitions, timed) and watches `steps` more steps (timed).
pub fn measure_watched_loop(
    algo: &str,
    env: &str,
    pre: u64,
    steps: u64,
    watch: Watch,
    seed: u64,
) -> Result<WatchCost, BenchError> {
    let mut t = bench_trainer(algo, env, seed)?;
    t.run(pre, &mut Silent)?;
    let start = Instant::now();
    let watcher = Watcher::start(Watch { run_step: pre, ..watch }, &t.buffer, seed)?;
    let fit_seconds = start.elapsed().as_secs_f64();
    t.watcher = Some(watcher);
    let start = Instant::now();
    t.run(pre + steps, &mut Silent)?;
    let steps_per_s = steps as f64 / start.elapsed().as_secs_f64();
    let w = t.watcher.as_ref().expect("watching");
    Ok(WatchCost {
        fit_seconds,
        steps_per_s,
        rounds: w.state.round.1,
        alarms: w.state.record.alarms.len(),
    })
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::compile;
    use crate::spec::Spec;

    #[test]
    fn a_detector_costs_its_fit_scores_and_rounds() {
        let text = r#"
name = "d"
algorithms = ["td3"]
seeds = [0]
[[experiment]]
name = "e"
kind = "detect_change"
env = "InvertedPendulum-v5"
changes = ["pole.mass*=2"]
pre_steps = 1000
post_steps = 2000
detectors = ["cusum", "mbcd"]
controls = false
"#;
        let plan = compile(&Spec::parse(text).unwrap(), 1.0).unwrap().plan;
        let post = |d: &str| {
            plan.nodes.iter().find(|n| n.watch.as_ref().is_some_and(|w| w.detector == d)).unwrap()
        };
        // InvertedPendulum: 4 observations, 1 action, so members of 5-200-200-10: 43,000
        // multiply-adds a row. An Adam iteration is 3 x 43,000 x 256 of them.
        let iteration = 3.0 * 43_000.0 * 256.0 / MODEL_MACS_PER_S;
        let score = 5.0 * 43_000.0 * SCORE_SLOWDOWN / MODEL_MACS_PER_S;
        // cusum: a fit where the watch starts (the parent is plain training), a refit after
        // the change's alarm, and 2000 scores.
        let fits = 2.0 * 5.0 * 2000.0 * iteration;
        let want = fits + 2000.0 * score;
        let got = detector_seconds(&plan, post("cusum"));
        assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
        // mbcd: one fit, two ensembles scoring, two rounds of 100 + 50 iterations a member.
        let want = fits / 2.0 + 2000.0 * 2.0 * score + 2.0 * 5.0 * 150.0 * iteration;
        let got = detector_seconds(&plan, post("mbcd"));
        assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
        let pre = plan.nodes.iter().find(|n| n.watch.is_none()).unwrap();
        assert_eq!(detector_seconds(&plan, pre), 0.0);
        assert!(node_seconds(&plan, post("mbcd")) > node_seconds(&plan, pre) * 2.0);
    }
}
