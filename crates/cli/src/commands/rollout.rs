//! `transfer-bench rollout`: reset, optionally set the state, apply actions from a file.

use std::path::PathBuf;

use anyhow::{bail, Context};
use serde_json::json;
use tb_envs::changes::ParamKind;
use tb_envs::{compile_model, make, parameters, validate, Change};

use super::envs::fmt_value;

/// Reset an env (with dynamics changes), optionally set its state, then apply actions from a file.
#[derive(clap::Args)]
#[command(after_help = "Examples:
  transfer-bench rollout Hopper-v5 --actions actions.json
  transfer-bench rollout InvertedPendulum-v5 --change 'pole.mass*=3' --qpos 0,0.05 --qvel 0,0 --actions a.json --json
ACTIONS is a JSON array of action arrays, e.g. [[0.1, -0.2, 0.0], [0.3, 0.0, 1.0]].
With --json: one JSON object per line, first {\"obs\": [...]}, then per step
{\"obs\": [...], \"reward\": r, \"terminated\": b, \"truncated\": b}; floats in shortest round-trip form.")]
pub struct Args {
    /// Env id, e.g. Hopper-v5 (see `transfer-bench envs`).
    env: String,
    /// A dynamics change, e.g. 'foot.length*=0.75' (repeatable; applied in order).
    #[arg(long = "change", value_name = "C")]
    changes: Vec<String>,
    /// Joint positions to set after the reset, comma-separated.
    #[arg(long, value_name = "X,Y,..", allow_hyphen_values = true)]
    qpos: Option<String>,
    /// Joint velocities to set after the reset, comma-separated.
    #[arg(long, value_name = "X,Y,..", allow_hyphen_values = true)]
    qvel: Option<String>,
    /// Seed of the reset noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// JSON file holding an array of actions.
    #[arg(long, value_name = "FILE")]
    actions: PathBuf,
    /// Print one JSON object per line instead of a summary.
    #[arg(long)]
    json: bool,
}

fn parse_floats(flag: &str, text: &str) -> anyhow::Result<Vec<f64>> {
    text.split(',')
        .map(|s| {
            let v: f64 =
                s.trim().parse().with_context(|| format!("--{flag}: `{s}` is not a number"))?;
            if !v.is_finite() {
                bail!("--{flag}: `{s}` is not finite");
            }
            Ok(v)
        })
        .collect()
}

/// Parses change strings, reporting every bad one.
pub fn parse_changes(texts: &[String]) -> anyhow::Result<Vec<Change>> {
    let (ok, bad): (Vec<_>, Vec<_>) =
        texts.iter().map(|t| t.parse::<Change>()).partition(Result::is_ok);
    if !bad.is_empty() {
        let lines: Vec<String> =
            bad.into_iter().map(|e| format!("  - {}", e.unwrap_err())).collect();
        bail!("invalid --change:\n{}", lines.join("\n"));
    }
    Ok(ok.into_iter().map(Result::unwrap).collect())
}

fn read_actions(path: &PathBuf, dim: usize) -> anyhow::Result<Vec<Vec<f64>>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read --actions {}", path.display()))?;
    let actions: Vec<Vec<f64>> = serde_json::from_str(&text).with_context(|| {
        format!("{}: expected a JSON array of arrays of numbers", path.display())
    })?;
    for (i, a) in actions.iter().enumerate() {
        if a.len() != dim {
            bail!(
                "{}: action {i} has {} values; the action space has {dim}",
                path.display(),
                a.len()
            );
        }
    }
    Ok(actions)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let changes = parse_changes(&args.changes)?;
    validate(&args.env, &changes)?;
    let qpos = args.qpos.as_deref().map(|t| parse_floats("qpos", t)).transpose()?;
    let qvel = args.qvel.as_deref().map(|t| parse_floats("qvel", t)).transpose()?;
    let mut env = make(&args.env, &changes)?;
    let actions = read_actions(&args.actions, env.action_space().dim())?;
    let mut obs = env.reset(Some(args.seed))?;
    if qpos.is_some() || qvel.is_some() {
        let id = env.id().to_string();
        let joints = env.joints().ok_or_else(|| {
            anyhow::anyhow!("--qpos/--qvel: {id} is not a MuJoCo env and has no joint state to set")
        })?;
        let (q0, v0) = joints.qpos_qvel();
        obs = joints.set_qpos_qvel(&qpos.unwrap_or(q0), &qvel.unwrap_or(v0))?;
    }
    if args.json {
        println!("{}", json!({ "obs": obs }));
    }
    let (mut ret, mut len, mut end) = (0.0, 0usize, "actions ran out");
    for a in &actions {
        let s = env.step(a)?;
        ret += s.reward;
        len += 1;
        if args.json {
            println!(
                "{}",
                json!({"obs": s.obs, "reward": s.reward, "terminated": s.terminated, "truncated": s.truncated})
            );
        }
        if s.terminated || s.truncated {
            end = if s.terminated { "terminated" } else { "truncated" };
            break;
        }
    }
    if !args.json {
        println!("{}: return {ret:.4} over {len} steps ({end})", args.env);
        if !changes.is_empty() {
            print_changed_quantities(&args.env, &changes)?;
        }
    }
    Ok(())
}

fn print_changed_quantities(id: &str, changes: &[Change]) -> anyhow::Result<()> {
    let list: Vec<String> = changes.iter().map(ToString::to_string).collect();
    println!("changes: {}", list.join(", "));
    println!("  {:<22} {:>12} {:>12}", "quantity", "before", "after");
    let params = parameters(id, &[])?;
    for ((p, a), (_, b)) in params.iter().zip(parameters(id, changes)?) {
        let a = *a;
        if a != b {
            println!("  {:<22} {:>12} {:>12}", p.name, fmt_value(a), fmt_value(b));
        }
    }
    if tb_envs::gym::is_gym(id) {
        return Ok(()); // Its adapter's parameters are all there is to show.
    }
    let (m0, m1) = (&compile_model(id, &[])?, &compile_model(id, changes)?);
    for (i, (a, b)) in m0.body_mass().iter().zip(m1.body_mass()).enumerate() {
        let name = body_name(m0, i);
        let shown = params
            .iter()
            .any(|(p, _)| matches!(&p.kind, ParamKind::Mass { body, .. } if *body == name));
        if a != b && !shown {
            println!(
                "  {:<22} {:>12} {:>12}",
                format!("body {name} mass"),
                fmt_value(*a),
                fmt_value(*b)
            );
        }
    }
    let (t0, t1) = (m0.opt().timestep, m1.opt().timestep);
    if t0 != t1 {
        println!("  {:<22} {:>12} {:>12}", "timestep", fmt_value(t0), fmt_value(t1));
    }
    Ok(())
}

fn body_name(m: &mujoco_rs::prelude::MjModel, i: usize) -> String {
    m.id_to_name(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, i).unwrap_or("?").to_string()
}
