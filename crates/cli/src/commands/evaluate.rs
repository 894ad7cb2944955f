//! `transfer-bench evaluate`: a checkpoint's policy, without exploration noise, for N episodes
//! on any env with any dynamics changes.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use serde_json::json;
use tb_agents::checkpoint::{load_saved_agent, AGENT_FILE};
use tb_bench::train::evaluate_policy;
use tb_envs::{make, validate, Change};

use super::rollout::parse_changes;

/// Evaluate a checkpoint: its policy without exploration noise, N episodes, on its own env or any other with any changes.
#[derive(clap::Args)]
#[command(after_help = "Examples:
  transfer-bench evaluate results/ip-td3                      # a `train` folder: its final policy
  transfer-bench evaluate results/fig4a --run pole_mass.pole.mass_x3.td3.s0 --phase pre --change 'pole.mass*=4'
  transfer-bench evaluate results/ip-td3/runs/train.baseline.td3.s0/checkpoints/train --env InvertedPendulum-v5 --json
PATH is a results folder (of `run` or `train`; `--run` picks a run when it has several, `--phase`
a phase, by default the last), or a checkpoint folder (one holding agent/agent.json). The env is
the phase's own, with its changes, unless --env or --change say otherwise (--change replaces
the phase's changes; --env alone has none). The first episode is reset with --seed and the
others continue its stream, as the training loop's evaluations do: by default the run's own
evaluation seed, so the defaults reproduce the run's last recorded evaluation when --episodes
is its eval_episodes. Checkpoints are kept in results folders made here; the committed
reproduction/ folders hold none (train one with `transfer-bench train`).")]
pub struct Args {
    #[command(flatten)]
    policy: PolicyArgs,
    /// Episodes.
    #[arg(long, default_value_t = 10)]
    episodes: usize,
    /// Reset seed of the first episode (default: the run's evaluation seed, its seed plus the
    /// loop's eval_seed_offset; 100 for a bare checkpoint).
    #[arg(long)]
    seed: Option<u64>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Also write one CSV row per episode (episode, return, length) to FILE.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
}

/// Which policy, and the env it acts in: what `evaluate` and `video` share.
#[derive(clap::Args)]
pub(super) struct PolicyArgs {
    /// A results folder, or a checkpoint folder.
    pub path: PathBuf,
    /// The run of a results folder (`transfer-bench status DIR` lists them).
    #[arg(long)]
    pub run: Option<String>,
    /// The phase of the run (default: its last).
    #[arg(long)]
    pub phase: Option<String>,
    /// Env id (default: the phase's env).
    #[arg(long)]
    pub env: Option<String>,
    /// A dynamics change (repeatable; replaces the phase's changes).
    #[arg(long = "change", value_name = "C")]
    pub changes: Vec<String>,
}

impl PolicyArgs {
    /// The policy's source and its env (checked).
    pub fn resolve(&self) -> anyhow::Result<(Source, String, Vec<Change>)> {
        let src = source(&self.path, self.run.as_deref(), self.phase.as_deref())?;
        let (id, changes) = env_of(&src, self.env.as_deref(), &self.changes)?;
        Ok((src, id, changes))
    }
}

/// Where the policy is, and what the phase it comes from ran on.
pub(super) struct Source {
    pub agent_dir: PathBuf,
    pub label: String,
    pub env: Option<(String, Vec<String>)>,
    pub seed: u64,
}

/// The checkpoint of a run's phase in a results folder.
fn from_results(dir: &Path, run: Option<&str>, phase: Option<&str>) -> anyhow::Result<Source> {
    let found = tb_bench::saved::find(dir, run, phase)?;
    Ok(Source {
        agent_dir: found.agent_dir,
        label: found.label,
        env: Some((found.env, found.changes)),
        seed: found.eval_seed,
    })
}

/// The policy at `path`: a results folder's run and phase, or a checkpoint folder.
pub(super) fn source(
    path: &Path,
    run: Option<&str>,
    phase: Option<&str>,
) -> anyhow::Result<Source> {
    if path.join("plan.json").exists() {
        return from_results(path, run, phase);
    }
    if run.is_some() || phase.is_some() {
        bail!(
            "{}: --run and --phase pick from a results folder (one with plan.json)",
            path.display()
        );
    }
    for dir in [path.join("agent"), path.to_path_buf()] {
        if dir.join(AGENT_FILE).exists() {
            let label = path.display().to_string();
            return Ok(Source { agent_dir: dir, label, env: None, seed: 100 });
        }
    }
    bail!(
        "{}: neither a results folder (plan.json) nor a checkpoint (agent/{AGENT_FILE})",
        path.display()
    )
}

/// The env to act in: `--env` and `--change` over the phase's own (`--change` replaces its
/// changes; `--env` alone has none), checked without training anything.
pub(super) fn env_of(
    src: &Source,
    env: Option<&str>,
    changes: &[String],
) -> anyhow::Result<(String, Vec<Change>)> {
    let (id, changes) = match (env, &src.env) {
        (Some(id), _) => (id.to_string(), parse_changes(changes)?),
        (None, Some((id, own))) if changes.is_empty() => (id.clone(), parse_changes(own)?),
        (None, Some((id, _))) => (id.clone(), parse_changes(changes)?),
        (None, None) => bail!("{}: a bare checkpoint does not say its env; give --env", src.label),
    };
    validate(&id, &changes)?;
    Ok((id, changes))
}

/// `Hopper-v5`, or `Hopper-v5[foot.length*=0.5]` with changes.
pub(super) fn env_label(id: &str, changes: &[Change]) -> String {
    let list: Vec<String> = changes.iter().map(ToString::to_string).collect();
    if list.is_empty() {
        id.to_string()
    } else {
        format!("{id}[{}]", list.join(";"))
    }
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if a.episodes == 0 {
        bail!("--episodes 0: evaluate at least one episode");
    }
    let (src, env_id, changes) = a.policy.resolve()?;
    let mut agent = load_saved_agent(&src.agent_dir)?;
    let mut env = make(&env_id, &changes)?;
    let (obs, act) = (env.observation_space().dim(), env.action_space().dim());
    if (obs, act) != (agent.obs_dim(), agent.max_action().len()) {
        bail!(
            "{} ({}) acts on observations of {} and {} action(s); {env_id} has {obs} and {act}",
            src.label,
            agent.algorithm(),
            agent.obs_dim(),
            agent.max_action().len()
        );
    }
    let seed = a.seed.unwrap_or(src.seed);
    let (returns, lengths) = evaluate_policy(agent.as_mut(), env.as_mut(), a.episodes, seed)?;
    let episodes: Vec<(f64, u32)> = returns.iter().copied().zip(lengths).collect();
    let mean = tb_report::stats::mean(&returns);
    let sd = if returns.len() > 1 { tb_report::stats::std_dev(&returns) } else { 0.0 };
    let env_label = env_label(&env_id, &changes);
    if let Some(path) = &a.csv {
        let mut text = String::from("episode,return,length\n");
        for (i, (r, l)) in episodes.iter().enumerate() {
            text.push_str(&format!("{i},{r},{l}\n"));
        }
        tb_util::fs::write_atomic(path, text.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if a.json {
        let eps: Vec<_> = episodes.iter().map(|(r, l)| json!({"return": r, "length": l})).collect();
        let out = json!({
            "checkpoint": src.label, "algorithm": agent.algorithm(), "env": env_id,
            "changes": changes.iter().map(ToString::to_string).collect::<Vec<_>>(),
            "seed": seed, "mean": mean, "std": sd, "episodes": eps,
        });
        println!("{out}");
    } else {
        println!(
            "{} ({}) on {env_label}, seed {seed}: mean return {mean:.2} ± {sd:.2} over {} episodes",
            src.label,
            agent.algorithm(),
            episodes.len()
        );
        for (i, (r, l)) in episodes.iter().enumerate() {
            println!("  episode {i}: return {r:.2}, {l} steps");
        }
    }
    Ok(())
}
