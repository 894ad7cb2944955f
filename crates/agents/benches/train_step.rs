//! Training iterations per second, one thread: TD3, DDPG and SAC at the TD3 paper's sizes
//! (400-300, batch 100) and sfujim HEAD's / CleanRL's (256-256, batch 256), for Hopper (obs 11, act 3) and Walker2d
//! (obs 17, act 6) dimensions. Run: `cargo bench --bench train_step` (add `-- --quick` for a
//! shorter run). Printed per wall second and per CPU second of this process (the latter is
//! steadier on a shared machine). When `tools/.venv-torch` exists, `tools/torch_bench.py` runs the same PyTorch
//! step (torch.set_num_threads(1); SAC: `tools/torch_sac_bench.py`, CleanRL's) and the ratio is
//! printed. Last, the cost of the saturation measurement (`tb_agents::saturation`) per
//! iteration, as a share of the iteration it runs in.

use std::path::Path;
use std::process::Command;
use std::time::Instant;
use tb_agents::nn::{gemm_replay_seconds, record_gemm};
use tb_agents::rng::{seeded, standard_normal, uniform};
use tb_agents::saturation::ActionStats;
use tb_agents::{Agent, Ddpg, DdpgConfig, ReplayBuffer, Sac, SacConfig, Td3, Td3Config};

fn buffer(obs: usize, act: usize) -> ReplayBuffer {
    let mut rng = seeded(0);
    let mut b = ReplayBuffer::new(obs, act, None);
    for _ in 0..20_000 {
        let o: Vec<f64> = (0..obs).map(|_| standard_normal(&mut rng)).collect();
        let a: Vec<f64> = (0..act).map(|_| uniform(&mut rng, -1.0, 1.0)).collect();
        let n: Vec<f64> = o.iter().map(|x| 0.95 * x).collect();
        b.add(&o, &a, -o[0].abs(), &n, false);
    }
    b
}

/// This process's CPU time in seconds (user + system, from /proc; 10 ms ticks), if readable.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// (iterations per wall second, iterations per CPU second). The second is steadier on a
/// shared machine, where the process waits for a core.
fn time(agent: &mut dyn Agent, buf: &ReplayBuffer, seconds: f64) -> (f64, Option<f64>) {
    for _ in 0..20 {
        agent.train(buf).unwrap();
    }
    let (t, c0) = (Instant::now(), cpu_seconds());
    let mut n = 0u64;
    while t.elapsed().as_secs_f64() < seconds || n % 2 == 1 {
        std::hint::black_box(agent.train(buf).unwrap());
        n += 1;
    }
    let wall = n as f64 / t.elapsed().as_secs_f64();
    let cpu = c0.zip(cpu_seconds()).map(|(a, b)| n as f64 / (b - a));
    (wall, cpu)
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let secs = if quick { 0.5 } else { 2.0 };
    let envs = [("Hopper", 11usize, 3usize), ("Walker2d", 17, 6)];
    let presets = [("400-300/b100", false), ("256-256/b256", true)];
    let torch = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/.venv-torch/bin/python");
    println!(
        "{:<6} {:<13} {:<9} {:>10} {:>12} {:>10} {:>12} {:>7}",
        "algo",
        "net/batch",
        "env",
        "rust it/s",
        "(per cpu-s)",
        "torch it/s",
        "(per cpu-s)",
        "ratio"
    );
    let mut roofline = Vec::new();
    let mut saturation = Vec::new();
    for algo in ["td3", "ddpg", "sac"] {
        for (pname, head) in presets {
            for (ename, obs, act) in envs {
                let buf = buffer(obs, act);
                let max = vec![1.0; act];
                let mut agent: Box<dyn Agent> = match (algo, head) {
                    ("td3", false) => {
                        Box::new(Td3::new(obs, &max, Td3Config::default(), 0).unwrap())
                    }
                    ("td3", true) => {
                        Box::new(Td3::new(obs, &max, Td3Config::sfujim_head(), 0).unwrap())
                    }
                    ("ddpg", false) => {
                        Box::new(Ddpg::new(obs, &max, DdpgConfig::default(), 0).unwrap())
                    }
                    ("ddpg", true) => {
                        Box::new(Ddpg::new(obs, &max, DdpgConfig::sfujim_head(), 0).unwrap())
                    }
                    // SAC: CleanRL's defaults are 256-256/b256; `paper_sizes` is 400-300/b100.
                    (_, false) => {
                        Box::new(Sac::new(obs, &max, SacConfig::paper_sizes(), 0).unwrap())
                    }
                    _ => Box::new(Sac::new(obs, &max, SacConfig::default(), 0).unwrap()),
                };
                let rust = time(agent.as_mut(), &buf, secs);
                let batch = if head { 256 } else { 100 };
                // TD3 measures on its actor updates, every other iteration.
                let per_it = if algo == "td3" { 0.5 } else { 1.0 };
                let call = measure_seconds(batch, act, secs / 4.0);
                saturation.push((algo, pname, ename, call, per_it * call * rust.0));
                // The GEMMs of two iterations (the actor's turn and the other), replayed alone
                // with the same kernel: the fp32 roofline of this code.
                let (_, calls) = record_gemm(|| {
                    agent.train(&buf).unwrap();
                    agent.train(&buf).unwrap();
                });
                let gemm_s = gemm_replay_seconds(&calls, secs) / 2.0;
                let gflop: f64 = calls.iter().map(|c| c.flops()).sum::<f64>() / 2.0 / 1e9;
                roofline.push((algo, pname, ename, rust.0, 1.0 / gemm_s, gflop / gemm_s));
                let (hidden, batch) = if head { (256, 256) } else { (400, 100) };
                let torch_its = torch
                    .exists()
                    .then(|| torch_its(&torch, algo, obs, act, hidden, batch, secs))
                    .flatten();
                let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.0}"));
                // The ratio uses CPU time where both sides have it (steadier when shared).
                let ratio = match (rust, torch_its) {
                    ((_, Some(rc)), Some((_, Some(tc)))) => format!("{:.2}", rc / tc),
                    ((rw, _), Some((tw, _))) => format!("{:.2}", rw / tw),
                    _ => "-".into(),
                };
                let (tw, tc) = torch_its.map_or((None, None), |(w, c)| (Some(w), c));
                println!(
                    "{algo:<6} {pname:<13} {ename:<9} {:>10} {:>12} {:>10} {:>12} {ratio:>7}",
                    f(Some(rust.0)),
                    f(rust.1),
                    f(tw),
                    f(tc)
                );
            }
        }
    }
    println!();
    println!(
        "{:<6} {:<13} {:<9} {:>10} {:>16} {:>9} {:>12}",
        "algo", "net/batch", "env", "it/s", "GEMMs alone it/s", "fraction", "GEMM GFLOP/s"
    );
    for (algo, pname, ename, its, roof, gflops) in roofline {
        println!(
            "{algo:<6} {pname:<13} {ename:<9} {its:>10.0} {roof:>16.0} {:>8.0}% {gflops:>12.1}",
            100.0 * its / roof
        );
    }
    println!();
    println!(
        "{:<6} {:<13} {:<9} {:>14} {:>22}",
        "algo", "net/batch", "env", "saturation ns", "share of an iteration"
    );
    for (algo, pname, ename, call, share) in saturation {
        println!("{algo:<6} {pname:<13} {ename:<9} {:>14.0} {:>21.3}%", call * 1e9, 100.0 * share);
    }
}

/// Seconds per `ActionStats::measure` call on a `batch x act` batch.
fn measure_seconds(batch: usize, act: usize, seconds: f64) -> f64 {
    let mut rng = seeded(1);
    let a: Vec<f32> = (0..batch * act).map(|_| uniform(&mut rng, -1.0, 1.0) as f32).collect();
    let g: Vec<f32> = (0..batch * act).map(|_| standard_normal(&mut rng) as f32).collect();
    let max = vec![1.0f32; act];
    let t = Instant::now();
    let mut n = 0u64;
    while t.elapsed().as_secs_f64() < seconds {
        for _ in 0..100 {
            std::hint::black_box(ActionStats::measure(
                std::hint::black_box(&a),
                &max,
                std::hint::black_box(&g),
            ));
        }
        n += 100;
    }
    t.elapsed().as_secs_f64() / n as f64
}

#[allow(clippy::too_many_arguments)]
fn torch_its(
    py: &Path,
    algo: &str,
    obs: usize,
    act: usize,
    hidden: usize,
    batch: usize,
    secs: f64,
) -> Option<(f64, Option<f64>)> {
    let tool = if algo == "sac" { "tools/torch_sac_bench.py" } else { "tools/torch_bench.py" };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join(tool);
    let mut cmd = Command::new(py);
    cmd.arg(script);
    if algo != "sac" {
        cmd.args(["--algo", algo]);
    }
    let out = cmd
        .args(["--obs", &obs.to_string(), "--act", &act.to_string()])
        .args([
            "--hidden",
            &hidden.to_string(),
            "--batch",
            &batch.to_string(),
            "--seconds",
            &secs.to_string(),
        ])
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut v = text.split_whitespace().map(|x| x.parse::<f64>().ok());
    Some((v.next()??, v.next().flatten()))
}
