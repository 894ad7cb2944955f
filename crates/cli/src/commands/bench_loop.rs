//! `transfer-bench bench-loop`: full training-loop speed (env step + one update) on Hopper-v5,
//! one run on one core and two runs on two cores at once.

use tb_bench::estimate::measure_loop;

/// Full-loop env steps/s (env step + one training iteration) on Hopper-v5, TD3 and DDPG at the
/// TD3 paper's sizes, one run alone and two runs in parallel.
#[derive(clap::Args)]
#[command(after_help = "Example:\n  transfer-bench bench-loop --steps 3000")]
pub struct Args {
    /// Timed steps per run (after 1000 random start steps, which are not timed).
    #[arg(long, default_value_t = 3000)]
    steps: u64,
    /// Env.
    #[arg(long, default_value = "Hopper-v5")]
    env: String,
    /// Python with torch and gymnasium for the PyTorch reference (skipped when missing).
    #[arg(long, default_value = "crates/agents/tools/.venv-torch/bin/python")]
    python: String,
}

/// sfujim's loop in PyTorch on the same env, steps/s, when the venv has torch and gymnasium.
fn torch_loop(python: &str, algo: &str, env: &str, steps: u64) -> Option<f64> {
    if !std::path::Path::new(python).exists() {
        return None;
    }
    let out = std::process::Command::new(python)
        .args([
            "crates/agents/tools/torch_loop_bench.py",
            "--algo",
            algo,
            "--env",
            env,
            "--steps",
            &steps.to_string(),
        ])
        .output()
        .ok()?;
    String::from_utf8_lossy(&out.stdout).trim().parse().ok()
}

pub fn run(a: Args) -> anyhow::Result<()> {
    println!(
        "full-loop env steps/s on {} (env step + one update), 400-300, batch 100, {} timed steps",
        a.env, a.steps
    );
    println!("| algorithm | one run, one core | two runs at once (total) | scaling | PyTorch (sfujim loop, 1 thread) | ratio |");
    println!("|---|---|---|---|---|---|");
    for algo in ["td3", "ddpg"] {
        let one = measure_loop(algo, &a.env, a.steps, 0)?;
        let (env, steps) = (a.env.clone(), a.steps);
        let handles: Vec<_> = (0..2u64)
            .map(|s| {
                let env = env.clone();
                std::thread::spawn(move || {
                    measure_loop(algo, &env, steps, s).map_err(|e| e.to_string())
                })
            })
            .collect();
        let mut total = 0.0;
        for h in handles {
            total += h.join().expect("thread").map_err(anyhow::Error::msg)?;
        }
        let (torch, ratio) = match torch_loop(&a.python, algo, &a.env, a.steps) {
            Some(t) => (format!("{t:.0}"), format!("{:.2}x", one / t)),
            None => ("(no torch+gymnasium venv)".into(), String::new()),
        };
        println!("| {} | {one:.0} | {total:.0} | {:.2}x | {torch} | {ratio} |", algo, total / one);
    }
    Ok(())
}
