//! `transfer-bench bench-gym`: what the gym: backend costs per step, against stepping the same
//! env in plain Python.

use std::process::Command;
use std::time::Instant;

use anyhow::Context;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tb_envs::{make, Env};

/// Env steps/s of Gymnasium envs through the gym: backend (a worker process, one pipe round
/// trip per step) and stepped in plain Python in the same interpreter, with the overhead, and
/// the protocol's bare round trip.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  transfer-bench bench-gym --steps 20000\n  transfer-bench bench-gym --env gym:HopperBulletEnv-v0\nNeeds `make pybullet` (or TRANSFER_BENCH_PYTHON). The two sides alternate, --rounds times, in one process; the best of each is kept."
)]
pub struct Args {
    /// Steps per env and round.
    #[arg(long, default_value_t = 10_000)]
    steps: u64,
    /// Rounds; each runs both sides once.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Only this env (repeatable); default: PyBullet's four envs of the paper.
    #[arg(long = "env")]
    envs: Vec<String>,
}

const PAPER: [&str; 4] = [
    "gym:InvertedPendulumBulletEnv-v0",
    "gym:InvertedDoublePendulumBulletEnv-v0",
    "gym:HopperBulletEnv-v0",
    "gym:Walker2DBulletEnv-v0",
];

/// The plain-Python side: uniform random float32 actions drawn before the clock starts, a reset
/// at each episode's end, as the backend's side does.
const PYTHON_LOOP: &str = r#"
import importlib, os, sys, time
out = os.fdopen(os.dup(1), "w"); os.dup2(2, 1)
import gymnasium, numpy as np
gym_id, steps = sys.argv[1], int(sys.argv[2])
if ":" in gym_id:
    importlib.import_module(gym_id.split(":")[0])
else:
    import pybullet_envs_gymnasium
env = gymnasium.make(gym_id)
rng = np.random.default_rng(0)
low, high = env.action_space.low, env.action_space.high
actions = [rng.uniform(low, high).astype(env.action_space.dtype) for _ in range(steps)]
env.reset(seed=0)
start = time.perf_counter()
for a in actions:
    _, _, terminated, truncated, _ = env.step(a)
    if terminated or truncated:
        env.reset()
out.write(str(steps / (time.perf_counter() - start)))
out.flush()
"#;

fn python_steps_per_s(id: &str, steps: u64) -> anyhow::Result<f64> {
    let python = tb_envs::gym::python();
    let gym_id = id.strip_prefix(tb_envs::gym::PREFIX).unwrap_or(id);
    let out = Command::new(&python)
        .args(["-c", PYTHON_LOOP, gym_id, &steps.to_string()])
        .output()
        .with_context(|| format!("running {}", python.display()))?;
    anyhow::ensure!(
        out.status.success(),
        "the Python loop failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(String::from_utf8_lossy(&out.stdout).trim().parse()?)
}

fn backend_steps_per_s(id: &str, steps: u64) -> anyhow::Result<f64> {
    let mut env = make(id, &[])?;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let (low, high) = (env.action_space().low.clone(), env.action_space().high.clone());
    let actions: Vec<Vec<f64>> = (0..steps)
        .map(|_| low.iter().zip(&high).map(|(l, h)| rng.random_range(*l..*h)).collect())
        .collect();
    env.reset(Some(0))?;
    let start = Instant::now();
    for a in &actions {
        let s = env.step(a)?;
        if s.terminated || s.truncated {
            env.reset(None)?;
        }
    }
    Ok(steps as f64 / start.elapsed().as_secs_f64())
}

/// Microseconds of one empty request and reply to a worker (best of the rounds).
fn round_trip_us(id: &str, calls: u64) -> anyhow::Result<f64> {
    let mut env = tb_envs::gym::GymEnv::new(id, &[])?;
    env.reset(Some(0))?;
    let start = Instant::now();
    for _ in 0..calls {
        env.round_trip()?;
    }
    Ok(1e6 * start.elapsed().as_secs_f64() / calls as f64)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let envs: Vec<String> =
        if args.envs.is_empty() { PAPER.map(String::from).to_vec() } else { args.envs.clone() };
    let mut best = vec![(0.0f64, 0.0f64); envs.len()];
    let mut trip = f64::INFINITY;
    for _ in 0..args.rounds.max(1) {
        for (id, b) in envs.iter().zip(&mut best) {
            b.0 = b.0.max(python_steps_per_s(id, args.steps)?);
            b.1 = b.1.max(backend_steps_per_s(id, args.steps)?);
        }
        trip = trip.min(round_trip_us(&envs[0], args.steps)?);
    }
    println!(
        "env steps/s, random policy, {} steps per env, best of {} alternating rounds",
        args.steps, args.rounds
    );
    println!("| env | plain Python | gym: backend | overhead per step |");
    println!("|---|---|---|---|");
    for (id, (py, backend)) in envs.iter().zip(&best) {
        let us = 1e6 * (1.0 / backend - 1.0 / py);
        println!(
            "| {id} | {py:.0} | {backend:.0} | {:+.1}% ({us:+.1} µs) |",
            100.0 * (py / backend - 1.0)
        );
    }
    println!(
        "bare round trip (an empty request to {}'s worker and its reply): {trip:.1} µs",
        envs[0]
    );
    Ok(())
}
