//! `transfer-bench envs`: every env with its dimensions and changeable parameters.

use tb_envs::changes::ATTRIBUTES;
use tb_envs::{env_ids, make, parameters, Env};

/// List every env with observation and action sizes and its changeable parameters.
#[derive(clap::Args)]
#[command(after_help = "Example:\n  transfer-bench envs\n  transfer-bench envs Hopper-v5")]
pub struct Args {
    /// Only this env.
    env: Option<String>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let ids: Vec<&str> = match &args.env {
        Some(id) => vec![id.as_str()],
        None => env_ids(),
    };
    for &id in &ids {
        let env = make(id, &[])?;
        print_env(env.as_ref())?;
        if args.env.is_some() {
            print_arguments(id);
        }
    }
    if args.env.is_none() {
        println!(
            "Any Gymnasium env: gym:ID (gym:MODULE:ID imports MODULE first), e.g. \
             `transfer-bench envs gym:HopperBulletEnv-v0` (PyBullet's, after `make pybullet`)\n"
        );
    }
    if ids.iter().all(|id| tb_envs::gym::is_gym(id)) {
        return Ok(());
    }
    println!("Generic form (any MuJoCo env): KIND:NAME.ATTR[I] OP VALUE or option.ATTR[I] OP VALUE, OP one of =, *=, +=");
    let mut kinds: Vec<&str> = Vec::new();
    for a in ATTRIBUTES {
        let k = a.kind.map_or("option", |k| k.as_str());
        if !kinds.contains(&k) {
            kinds.push(k);
        }
    }
    for k in kinds {
        let attrs: Vec<String> = ATTRIBUTES
            .iter()
            .filter(|a| a.kind.map_or("option", |k| k.as_str()) == k)
            .map(|a| if a.len > 1 { format!("{}[{}]", a.name, a.len) } else { a.name.to_string() })
            .collect();
        println!("  {k}: {}", attrs.join(", "));
    }
    Ok(())
}

fn print_env(env: &dyn Env) -> anyhow::Result<()> {
    let id = env.id();
    let a = env.action_space();
    println!(
        "{id}: observation {}, action {} in [{}, {}], episode limit {} steps",
        env.observation_space().dim(),
        a.dim(),
        a.low[0],
        a.high[0],
        env.max_episode_steps()
    );
    for (p, value) in parameters(id, &[])? {
        let unit = if p.unit().is_empty() { String::new() } else { format!(" {}", p.unit()) };
        println!("  {:<20} {:>10}{unit:<10}  {}", p.name, fmt_value(value), p.doc);
    }
    println!();
    Ok(())
}

/// The constructor arguments of a registered (MuJoCo) env, as a spec's `[experiment.env]`
/// table sets them.
fn print_arguments(id: &str) {
    let Ok(entry) = tb_envs::registry::find(id) else { return };
    println!("constructor arguments (default: meaning):");
    for (name, default, doc) in entry.argument_docs() {
        println!("  {name} = {default}: {doc}");
    }
    println!();
}

/// Six significant digits, enough to read; the exact value is in the model.
pub fn fmt_value(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() || s == "-" {
        "0".into()
    } else {
        s.to_string()
    }
}
