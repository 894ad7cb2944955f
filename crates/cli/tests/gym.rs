//! PyBullet through the gym: backend, as a user runs it: the paper's figure 4a preset on
//! PyBullet (tiny) through the runner and the report; kill -9 mid-phase and rerun loses no
//! finished evaluation; a user's own Gymnasium env with its own adapter (examples/gym) runs a
//! dynamics-change spec. Needs `make pybullet` (skips without it, except under CI).

mod common;

use std::path::Path;

use common::{bin, root};

fn ready() -> bool {
    let p = tb_envs::gym::python();
    if p.exists() {
        return true;
    }
    assert!(std::env::var_os("CI").is_none(), "CI must run the gym: tests: run `make pybullet`");
    eprintln!("skipped: {} missing (run `make pybullet`)", p.display());
    false
}

fn ok(out: std::process::Output) -> String {
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "{text}\n{}", String::from_utf8_lossy(&out.stderr));
    text
}

#[test]
fn pybullet_fig4a_runs_through_the_runner_and_the_report() {
    if !ready() {
        return;
    }
    let dir = common::tmp_dir("gym", "fig4a");
    let spec = std::fs::read_to_string(root().join("experiments/pybullet/fig4a.toml"))
        .unwrap()
        .replace("seeds = 3", "seeds = 1");
    let spec_path = dir.join("fig4a.toml");
    std::fs::write(&spec_path, spec).unwrap();
    let out = dir.join("results");
    ok(bin()
        .arg("run")
        .arg(&spec_path)
        .arg("--out")
        .arg(&out)
        .args(["--scale", "0.01", "--jobs", "2", "--quiet"])
        .output()
        .unwrap());
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("gym:InvertedPendulumBulletEnv-v0"), "{report}");
    for c in ["pole.mass*=2.5", "pole.mass*=3", "pole.mass*=4"] {
        assert!(report.contains(c), "{c} missing from the report");
    }
    let evals = std::fs::read_to_string(out.join("runs/pole_mass.pole.mass_x4.td3.s0/evals.csv"));
    let evals = evals.unwrap();
    assert!(evals.lines().count() > 10, "{evals}");
    assert!(evals.contains("gym:InvertedPendulumBulletEnv-v0,pole.mass*=4"), "{evals}");
    // Every return is that of a real episode: PyBullet's pendulum pays 1 per upright step.
    for line in evals.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (ret, len): (f64, f64) = (f[11].parse().unwrap(), f[12].parse().unwrap());
        assert!(ret == len && (1.0..=1000.0).contains(&len), "{line}");
    }
    // `report` redraws the same report from the files.
    ok(bin().arg("report").arg(&out).output().unwrap());
    assert_eq!(std::fs::read_to_string(out.join("report.md")).unwrap(), report);
}

/// nodes/*/evals.json of a results folder, by node.
fn node_evals(out: &Path) -> Vec<(String, Vec<serde_json::Value>)> {
    let mut v: Vec<_> = std::fs::read_dir(out.join("nodes"))
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            let text = std::fs::read_to_string(p.join("evals.json")).ok()?;
            let evals: Vec<serde_json::Value> = serde_json::from_str(&text).ok()?;
            Some((p.file_name()?.to_string_lossy().into_owned(), evals))
        })
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

const KILL_SPEC: &str = r#"
name = "gym-kill"
algorithms = ["td3"]
seeds = [0]

[agent]
hidden = [32, 32]
batch_size = 16
start_steps = 200

[loop]
eval_every = 200
eval_episodes = 2
checkpoint_every = 1000

[[experiment]]
name = "pole"
kind = "dynamics_change"
env = "gym:InvertedPendulumBulletEnv-v0"
changes = ["pole.mass*=3"]
pre_steps = 2000
post_steps = 1000
transfer = "l1,l2"
"#;

#[test]
fn killed_run_keeps_every_finished_evaluation() {
    if !ready() {
        return;
    }
    let dir = common::tmp_dir("gym", "kill");
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, KILL_SPEC).unwrap();
    let out = dir.join("results");
    // Killed once a node is past its first checkpoint-less evaluations (checkpoint_every is
    // 1000, evaluations every 200: only the evaluation-time checkpoints keep them).
    let mut before = Vec::new();
    for _ in 0..3 {
        if common::run_and_kill_mid_phase(&spec, &out, 500) {
            before = node_evals(&out);
            break;
        }
    }
    assert!(!before.is_empty(), "the runner finished before it could be killed");
    ok(bin().arg("run").arg(&spec).arg("--out").arg(&out).arg("--quiet").output().unwrap());
    let after = node_evals(&out);
    let mut kept = 0;
    for (node, evals) in &before {
        let (_, done) = after.iter().find(|(n, _)| n == node).expect("node still there");
        assert!(done.len() >= evals.len(), "{node}: evaluations lost");
        assert_eq!(&done[..evals.len()], &evals[..], "{node}: a finished evaluation changed");
        kept += evals.len();
    }
    assert!(kept >= 2, "too few evaluations before the kill to test anything ({kept})");
}

#[test]
fn a_users_own_gymnasium_env_runs_a_dynamics_change_with_its_adapter() {
    if !ready() {
        return;
    }
    let dir = common::tmp_dir("gym", "own");
    let examples = root().join("examples/gym");
    let listing = ok(bin()
        .args(["envs", "gym:slider_env:Slider-v0"])
        .env("PYTHONPATH", &examples)
        .output()
        .unwrap());
    assert!(listing.contains("cart.mass") && listing.contains("friction"), "{listing}");
    let out = dir.join("results");
    ok(bin()
        .arg("run")
        .arg(examples.join("slider.toml"))
        .arg("--out")
        .arg(&out)
        .args(["--quiet", "--jobs", "2"])
        .env("PYTHONPATH", &examples)
        .output()
        .unwrap());
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("gym:slider_env:Slider-v0") && report.contains("cart.mass*=4"));
    // An unknown parameter is refused before anything trains.
    let bad = dir.join("bad.toml");
    let text = std::fs::read_to_string(examples.join("slider.toml")).unwrap();
    std::fs::write(&bad, text.replace("cart.mass*=4", "cart.weight*=4")).unwrap();
    let o = bin()
        .arg("run")
        .arg(&bad)
        .arg("--out")
        .arg(dir.join("bad"))
        .env("PYTHONPATH", &examples)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("`cart.weight`") && err.contains("cart.mass"),
        "{err}"
    );
    assert!(!dir.join("bad/runs").exists(), "nothing may train after a bad change");
}

#[test]
fn rollout_and_envs_show_a_pybullet_change() {
    if !ready() {
        return;
    }
    let dir = common::tmp_dir("gym", "rollout");
    let actions = dir.join("a.json");
    std::fs::write(&actions, "[[0.1, 0.1, 0.1], [0.2, 0.0, -0.1]]").unwrap();
    let text = ok(bin()
        .args(["rollout", "gym:HopperBulletEnv-v0", "--change", "foot.length*=0.75", "--actions"])
        .arg(&actions)
        .output()
        .unwrap());
    assert!(text.contains("over 2 steps") && text.contains("foot.length"), "{text}");
    assert!(text.contains("0.39") && text.contains("0.2925"), "{text}");
    let e = bin()
        .args(["rollout", "gym:HopperBulletEnv-v0", "--qpos", "0,1", "--actions"])
        .arg(&actions)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&e.stderr);
    assert!(!e.status.success() && err.contains("not a MuJoCo env"), "{err}");
    let listing = ok(bin().args(["envs", "gym:Walker2DBulletEnv-v0"]).output().unwrap());
    assert!(listing.contains("observation 22, action 6") && listing.contains("foot_left.length"));
}
