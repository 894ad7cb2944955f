//! `transfer-bench bench-envs`: env steps/s under a random policy, against Python Gymnasium.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use anyhow::Context;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tb_envs::{env_ids, make};

/// Env steps per second under a uniform random policy (resets at episode end), and the same
/// for Python Gymnasium when tools/.venv exists, with the ratio.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  transfer-bench bench-envs --steps 100000\n(make bench runs it; tools/make_venv.sh creates the Python venv for the reference)"
)]
pub struct Args {
    /// Steps per env.
    #[arg(long, default_value_t = 100_000)]
    steps: u64,
    /// Python interpreter with gymnasium[mujoco]==1.2.2 (skipped when missing).
    #[arg(long, default_value = "tools/.venv/bin/python")]
    python: String,
}

/// Rust steps/s for env `id`.
fn rust_steps_per_s(id: &str, steps: u64) -> anyhow::Result<f64> {
    let mut env = make(id, &[])?;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let (low, high) = (env.action_space().low.clone(), env.action_space().high.clone());
    let mut action = vec![0.0; low.len()];
    env.reset(Some(0))?;
    let start = Instant::now();
    for _ in 0..steps {
        for (a, (l, h)) in action.iter_mut().zip(low.iter().zip(&high)) {
            *a = rng.random_range(*l..*h);
        }
        let s = env.step(&action)?;
        if s.terminated || s.truncated {
            env.reset(None)?;
        }
    }
    Ok(steps as f64 / start.elapsed().as_secs_f64())
}

fn python_steps_per_s(python: &str, steps: u64) -> anyhow::Result<Option<Vec<(String, f64)>>> {
    if !Path::new(python).exists() {
        return Ok(None);
    }
    let out = Command::new(python)
        .args(["tools/bench_gym.py", "--steps", &steps.to_string()])
        .output()
        .with_context(|| format!("running {python} tools/bench_gym.py"))?;
    anyhow::ensure!(
        out.status.success(),
        "tools/bench_gym.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let parsed: Vec<(String, f64)> =
        serde_json::from_slice(&out.stdout).context("tools/bench_gym.py output")?;
    Ok(Some(parsed))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let rust: Vec<(String, f64)> = env_ids()
        .iter()
        .map(|id| Ok((id.to_string(), rust_steps_per_s(id, args.steps)?)))
        .collect::<anyhow::Result<_>>()?;
    let python = python_steps_per_s(&args.python, args.steps)?;
    println!("env steps/s, random policy, {} steps per env, one thread", args.steps);
    println!("| env | transfer-bench (Rust) | Gymnasium 1.2.2 (Python) | ratio |");
    println!("|---|---|---|---|");
    for (id, r) in &rust {
        let p = python.as_ref().and_then(|p| p.iter().find(|(i, _)| i == id).map(|(_, v)| *v));
        match p {
            Some(p) => println!("| {id} | {r:.0} | {p:.0} | {:.2}x |", r / p),
            None => println!("| {id} | {r:.0} | (no venv: tools/make_venv.sh) | |"),
        }
    }
    Ok(())
}
