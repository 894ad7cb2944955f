//! `transfer-bench train`: one agent on one env, as a one-experiment spec.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::Context;
use serde_json::Value;
use tb_bench::kinds::Baseline;
use tb_bench::plan;
use tb_bench::settings::Settings;
use tb_bench::spec::{EnvRef, Experiment, Spec};
use tb_results::{Plan, Store};

use super::experiment::{execute, Execution};
use super::rollout::parse_changes;

/// Train one agent (any registered algorithm, see `transfer-bench algos`) on one env, with a progress bar; writes DIR/evals.csv and checkpoints.
#[derive(clap::Args)]
#[command(after_help = "Examples:
  transfer-bench train --env InvertedPendulum-v5 --algo td3 --steps 30000 --out results/ip-td3
  transfer-bench train --env Hopper-v5 --change 'foot.length*=0.75' --algo ddpg --steps 100000 \\
      --set batch_size=256 --set loop.eval_every=2000 --out results/hopper-ddpg
--config FILE is TOML with an [agent] table (fields of the algorithm's config) and a [loop] table
(eval_every, eval_episodes, updates = per_step | episode_end, checkpoint_every). --set KEY=VALUE
overrides one field (loop.FIELD for loop options). Rerunning the same command resumes.")]
pub struct Args {
    /// Env id (see `transfer-bench envs`).
    #[arg(long)]
    env: String,
    /// A dynamics change (repeatable).
    #[arg(long = "change", value_name = "C")]
    changes: Vec<String>,
    /// Algorithm (`transfer-bench algos` lists them).
    #[arg(long, default_value = "td3")]
    algo: String,
    /// Env steps.
    #[arg(long)]
    steps: u64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// TOML file with [agent] and [loop] tables.
    #[arg(long)]
    config: Option<PathBuf>,
    /// KEY=VALUE override (repeatable), e.g. actor_lr=3e-4, loop.eval_every=1000.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Results folder.
    #[arg(long)]
    out: PathBuf,
    /// Overwrite results of different settings in --out.
    #[arg(long)]
    force: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

fn spec_text(a: &Args, settings: &Settings) -> String {
    let mut t = toml::Table::new();
    t.insert("name".into(), "train".into());
    t.insert("algorithms".into(), toml::Value::Array(vec![a.algo.clone().into()]));
    t.insert("seeds".into(), toml::Value::Array(vec![(a.seed as i64).into()]));
    let agent: toml::Table =
        serde_json::from_value(serde_json::Value::Object(settings.agent.clone()))
            .unwrap_or_default();
    t.insert("agent".into(), toml::Value::Table(agent));
    t.insert(
        "loop".into(),
        toml::Value::try_from(&settings.loop_config).expect("loop config is TOML"),
    );
    let mut e = toml::Table::new();
    e.insert("name".into(), "train".into());
    e.insert("kind".into(), "baseline".into());
    e.insert("env".into(), a.env.clone().into());
    e.insert(
        "changes".into(),
        toml::Value::Array(a.changes.iter().map(|c| c.clone().into()).collect()),
    );
    e.insert("steps".into(), (a.steps as i64).into());
    t.insert("experiment".into(), toml::Value::Array(vec![toml::Value::Table(e)]));
    format!(
        "# written by `transfer-bench train`; `transfer-bench run` reads it too\n{}",
        toml::to_string(&t).expect("TOML")
    )
}

/// A `train` folder's settings, flat: `algo`, `env`, `steps`, `batch_size`, `loop.eval_every`...
fn settings_of(plan: &Plan) -> BTreeMap<String, Value> {
    let mut m = BTreeMap::new();
    if let Some(n) = plan.nodes.first() {
        m.insert("algo".into(), Value::from(n.algo.clone()));
        m.insert("seed".into(), Value::from(n.seed));
        m.insert("env".into(), Value::from(n.env.label()));
        m.insert("steps".into(), Value::from(n.steps));
        for (k, v) in n.agent.as_object().into_iter().flatten() {
            m.insert(k.clone(), v.clone());
        }
    }
    if let Ok(Value::Object(o)) = serde_json::to_value(&plan.loop_config) {
        m.extend(o.into_iter().map(|(k, v)| (format!("loop.{k}"), v)));
    }
    m
}

/// Refuses to train into a folder of another `train` command, naming the settings that
/// differ (the user wrote no spec, so "a different spec" would not say which).
fn refuse_other_settings(store: &Store, plan: &Plan) -> anyhow::Result<()> {
    let Some(old) = store.read_plan()? else { return Ok(()) };
    if old.hash == plan.hash || old.name != plan.name {
        return Ok(()); // the same run, or not a `train` folder (the runner says which)
    }
    let (was, now) = (settings_of(&old), settings_of(plan));
    let keys: std::collections::BTreeSet<&String> = was.keys().chain(now.keys()).collect();
    let show = |v: Option<&Value>| v.map_or("unset".to_string(), ToString::to_string);
    let diffs: Vec<String> = keys
        .into_iter()
        .filter(|k| was.get(*k) != now.get(*k))
        .map(|k| format!("{k} {} there, {} now", show(was.get(k)), show(now.get(k))))
        .collect();
    if diffs.is_empty() {
        return Ok(());
    }
    anyhow::bail!(
        "{} holds a `train` run with other settings ({}); use another --out, or --force to train with these settings there (finished phases that are unchanged are kept)",
        store.dir.display(),
        diffs.join("; ")
    )
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if a.steps == 0 {
        anyhow::bail!("--steps 0: a phase needs at least one env step");
    }
    let changes = parse_changes(&a.changes)?;
    tb_envs::validate(&a.env, &changes)?;
    let mut settings = match &a.config {
        Some(p) => Settings::from_file(p)?,
        None => Settings::default(),
    };
    for s in &a.set {
        settings.set(s)?;
    }
    let agent = settings.agent_config(&a.algo)?;
    let spec = Spec {
        name: "train".into(),
        agents: vec![agent],
        external: vec![],
        seeds: vec![a.seed],
        loop_config: settings.loop_config.clone(),
        experiments: vec![Experiment {
            name: "train".into(),
            kind: Box::new(Baseline {
                env: EnvRef {
                    id: a.env.clone(),
                    changes: changes.iter().map(ToString::to_string).collect(),
                },
                steps: a.steps,
            }),
        }],
        report: Default::default(),
        claims: Vec::new(),
    };
    let compiled = plan::compile(&spec, 1.0)?;
    for w in compiled.warnings() {
        eprintln!("warning: {w}");
    }
    if !a.force {
        refuse_other_settings(&Store::new(&a.out), &compiled.plan)?;
    }
    let how = Execution { jobs: 1, force: a.force, progress: !a.quiet, shard: None, wandb: None };
    execute(&compiled, &spec_text(&a, &settings), &a.out, &how)?;
    let store = Store::new(&a.out);
    let run = &compiled.plan.runs[0];
    let rows = store.run_rows(run)?;
    tb_results::evals::write(&a.out.join("evals.csv"), &rows)?;
    let last = rows.iter().map(|r| r.phase_step).max().context("no evaluation was recorded")?;
    let rets: Vec<f64> = rows.iter().filter(|r| r.phase_step == last).map(|r| r.ret).collect();
    let mean = rets.iter().sum::<f64>() / rets.len() as f64;
    // The sample standard deviation, as everywhere in the report.
    let sd = if rets.len() > 1 { tb_report::stats::std_dev(&rets) } else { 0.0 };
    let (status, error) = store.run_status(run)?;
    println!("{} {} seed {}: final evaluation at step {last}: mean return {mean:.2} ± {sd:.2} over {} episodes ({status})", a.algo, a.env, a.seed, rets.len());
    if let Some(e) = error {
        println!("  {e}");
    }
    println!(
        "evaluations: {}; checkpoint: {}",
        a.out.join("evals.csv").display(),
        store.run_dir(&run.id).join("checkpoints/train").display()
    );
    Ok(())
}
