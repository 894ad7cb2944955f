//! `transfer-bench video`: a checkpoint's policy acting, drawn headless on the CPU (MuJoCo's
//! renderer in Mesa's OSMesa), as a GIF or MP4; `--beside` adds panels with other physics.

use std::path::PathBuf;

use anyhow::bail;
use tb_agents::checkpoint::load_saved_agent;
use tb_bench::video::{record, ClipOptions, Format, Panel};
use tb_envs::{make, validate};

use super::evaluate::{env_label, PolicyArgs};
use super::rollout::parse_changes;

/// Render a checkpoint's policy (no exploration noise) to a GIF or MP4, headless; side by side with other physics.
#[derive(clap::Args)]
#[command(after_help = "Examples:
  transfer-bench video results/ip-td3 --out ip.gif
  transfer-bench video results/fig4b --run foot_length.foot.length_x0.5.td3.s0 --phase pre \\
      --beside 'foot.length*=0.5' --out before_after.mp4
PATH, --run, --phase, --env and --change pick the policy and its env as in `evaluate`. Each
--beside adds a panel on the right: the same policy, the same seed, with those changes instead
(`;` between several; `none` for the env without changes). Episodes are deterministic, as
evaluations run them, and play in real time (a frame every k steps, k*dt near 1/--fps); a panel
that ends first holds its last frame. The caption shows the env, episode, step and return.
Needs Mesa's off-screen OpenGL (Debian/Ubuntu: apt-get install libosmesa6); .mp4 also needs
ffmpeg on PATH. The file is written whole or not at all.")]
pub struct Args {
    #[command(flatten)]
    policy: PolicyArgs,
    /// Another panel with these changes (`a;b`, or `none`); repeatable.
    #[arg(long, value_name = "CHANGES")]
    beside: Vec<String>,
    /// The file to write: .gif or .mp4.
    #[arg(long)]
    out: PathBuf,
    /// Episodes, one after another.
    #[arg(long, default_value_t = 1)]
    episodes: usize,
    /// Reset seed of the first episode (default: the run's evaluation seed).
    #[arg(long)]
    seed: Option<u64>,
    /// Width of one panel in pixels (at most the model's off-screen buffer, 640).
    #[arg(long, default_value_t = 480)]
    width: u32,
    /// Height in pixels (at most 480).
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Frames per second wanted.
    #[arg(long, default_value_t = 25.0)]
    fps: f64,
    /// Stop after this many seconds of the clip.
    #[arg(long)]
    seconds: Option<f64>,
    /// No caption.
    #[arg(long)]
    no_captions: bool,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    Format::of(&a.out)?;
    if a.episodes == 0 {
        bail!("--episodes 0: record at least one episode");
    }
    if a.seconds.is_some_and(|s| s.is_nan() || s <= 0.0) {
        bail!("--seconds must be positive");
    }
    let (src, env_id, changes) = a.policy.resolve()?;
    let mut sets = vec![changes];
    for text in &a.beside {
        let list: Vec<String> = match text.trim() {
            "none" => vec![],
            t => t.split(';').map(|c| c.trim().to_string()).filter(|c| !c.is_empty()).collect(),
        };
        let changes = parse_changes(&list)?;
        validate(&env_id, &changes)?;
        sets.push(changes);
    }
    let mut panels = Vec::with_capacity(sets.len());
    for changes in &sets {
        let (agent, env) = (load_saved_agent(&src.agent_dir)?, make(&env_id, changes)?);
        panels.push(Panel { agent, env, label: env_label(&env_id, changes) });
    }
    let opts = ClipOptions {
        episodes: a.episodes,
        seed: a.seed.unwrap_or(src.seed),
        width: a.width,
        height: a.height,
        fps: a.fps,
        max_seconds: a.seconds,
        captions: !a.no_captions,
    };
    let algorithm = panels[0].agent.algorithm().to_string();
    let summary = record(&mut panels, &opts, &a.out)?;
    println!(
        "{}: {} frames, {:.1} s at {:.1} fps, {} ({})",
        a.out.display(),
        summary.frames,
        summary.frames as f64 * summary.frame_seconds,
        1.0 / summary.frame_seconds,
        src.label,
        algorithm
    );
    for p in &summary.panels {
        let eps: Vec<String> =
            p.returns.iter().zip(&p.lengths).map(|(r, l)| format!("{r:.2} ({l} steps)")).collect();
        let shown = if eps.is_empty() { "no episode finished".to_string() } else { eps.join(", ") };
        println!("  {}: {shown}", p.label);
    }
    Ok(())
}
