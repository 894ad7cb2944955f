//! The open architecture as a user meets it: `algos` lists the registry, `plan` refuses a
//! transfer that cannot be made before any training, every node writes train.csv and
//! TensorBoard events (read back with TensorBoard's own reader when its venv exists), the
//! report of a copied folder needs no MuJoCo model file, and a log file gets plain progress.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{bin, root};

fn tmp(name: &str) -> PathBuf {
    common::tmp_dir("open", name)
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const SPEC: &str = r#"
name = "open"
algorithms = ["td3", "ddpg"]
seeds = [0]

[agent]
hidden = [16, 16]
batch_size = 8
start_steps = 100

[loop]
eval_every = 200
eval_episodes = 2
log_every = 100

[[experiment]]
name = "mt"
kind = "multi_task"
source = "InvertedPendulum-v5"
target = "InvertedDoublePendulum-v5"
source_steps = 400
target_steps = 400
transfer = "TRANSFER"
baseline_steps = 400
"#;

fn spec(dir: &Path, transfer: &str) -> PathBuf {
    let p = dir.join("spec.toml");
    std::fs::write(&p, SPEC.replace("TRANSFER", transfer)).unwrap();
    p
}

#[test]
fn algos_lists_fields_with_defaults_and_layer_names() {
    let out = bin().args(["algos", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let td3 = v.as_array().unwrap().iter().find(|a| a["name"] == "td3").unwrap();
    let field = |n: &str| {
        td3["fields"].as_array().unwrap().iter().find(|f| f["name"] == n).unwrap().clone()
    };
    assert_eq!(field("policy_freq")["default"], 2);
    assert_eq!(field("hidden")["default"], serde_json::json!([400, 300]));
    assert!(field("tau")["doc"].as_str().unwrap().contains("Soft target update"));
    let layers: Vec<&str> =
        td3["layers"].as_array().unwrap().iter().map(|l| l.as_str().unwrap()).collect();
    assert!(layers.contains(&"critic2_target.l3") && layers.contains(&"actor.l1"), "{layers:?}");
    let text = bin().args(["algos", "ddpg"]).output().unwrap();
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.contains("ddpg:") && text.contains("layers: actor.l1") && !text.contains("td3:"),
        "{text}"
    );
    let bad = bin().args(["algos", "ppo"]).output().unwrap();
    assert!(
        !bad.status.success()
            && stderr(&bad).contains("unknown algorithm `ppo`; valid: td3, ddpg, sac")
    );
}

#[test]
fn plan_refuses_transfers_that_cannot_be_made_before_training() {
    let dir = tmp("plan");
    // l1 takes the observation: 4 wide on InvertedPendulum, 9 on InvertedDoublePendulum.
    let out = bin().arg("plan").arg(spec(&dir, "l1")).output().unwrap();
    assert!(!out.status.success());
    let e = stderr(&out);
    assert!(
        e.contains("transfer `l1` from InvertedPendulum-v5 to InvertedDoublePendulum-v5 (td3)"),
        "{e}"
    );
    assert!(e.contains("actor.l1.weight") && e.contains("[16, 4]") && e.contains("[16, 9]"), "{e}");
    // An unknown layer is refused by the spec check, with the valid names.
    let out = bin().arg("plan").arg(spec(&dir, "l9")).output().unwrap();
    let e = stderr(&out);
    assert!(
        !out.status.success()
            && e.contains("layer pattern `l9` matches no layer; valid layers are: actor.l1"),
        "{e}"
    );
    // `run` refuses the same, and trains nothing.
    let out = bin()
        .arg("run")
        .arg(spec(&dir, "l1"))
        .arg("--out")
        .arg(dir.join("out"))
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(!out.status.success() && !dir.join("out/nodes").exists(), "{}", stderr(&out));
    // l2 is 16x16 whatever the env.
    let ok = bin().arg("plan").arg(spec(&dir, "l2")).output().unwrap();
    assert!(ok.status.success(), "{}", stderr(&ok));
    // The estimate is scaled to this machine by a short measurement, unless told not to.
    let text = String::from_utf8_lossy(&ok.stdout).into_owned();
    assert!(text.contains("this machine trains TD3 on Hopper-v5 at"), "{text}");
    let fixed = bin().arg("plan").arg(spec(&dir, "l2")).arg("--no-calibrate").output().unwrap();
    let text = String::from_utf8_lossy(&fixed.stdout).into_owned();
    assert!(text.contains("at docs/benchmarks.md's reference speed (--no-calibrate)"), "{text}");
}

#[test]
fn diagnostics_tensorboard_plain_progress_and_a_report_without_models() {
    let dir = tmp("diag");
    let out_dir = dir.join("out");
    // Not --quiet: stderr is a pipe, so progress comes as plain lines.
    let out = bin()
        .arg("run")
        .arg(spec(&dir, "l2"))
        .args(["--jobs", "2", "--out"])
        .arg(&out_dir)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let e = stderr(&out);
    assert!(
        e.contains("mt.transfer.td3.s0 target InvertedDoublePendulum-v5: step 400/400")
            && e.contains("steps/s, last eval"),
        "{e}"
    );
    // train.csv for every node, and per run on the run's step axis.
    for node in std::fs::read_dir(out_dir.join("nodes")).unwrap() {
        let csv = std::fs::read_to_string(node.unwrap().path().join("train.csv")).unwrap();
        assert_eq!(csv.lines().count(), 1 + 4, "a row every 100 of 400 steps:\n{csv}");
    }
    let run_csv =
        std::fs::read_to_string(out_dir.join("runs/mt.transfer.td3.s0/train.csv")).unwrap();
    assert!(run_csv.starts_with("phase,global_step,phase_step,wall_time,episodes,episode_return,iterations,critic_loss,actor_loss,q_mean,q_max"));
    assert!(run_csv.contains("\ntarget,800,400,"), "{run_csv}");
    let last = run_csv.lines().last().unwrap();
    assert!(
        last.split(',').nth(9).is_some_and(|q| q.parse::<f64>().is_ok()),
        "q_mean recorded: {last}"
    );
    // TensorBoard's own reader, when its venv exists (CI makes it: tools/make_tb_venv.sh).
    let py = root().join("tools/.venv-tb/bin/python");
    if py.exists() {
        let read = Command::new(&py)
            .arg(root().join("tools/tensorboard_check.py"))
            .arg("read")
            .arg(out_dir.join("runs"))
            .output()
            .unwrap();
        assert!(read.status.success(), "{}", stderr(&read));
        let v: serde_json::Value = serde_json::from_slice(&read.stdout).unwrap();
        let run = &v["mt.transfer.td3.s0/tensorboard"];
        let returns = run["eval/return"].as_array().unwrap_or_else(|| panic!("{v}"));
        // Evaluations at 0, 200, 400 of both phases: the source's last and the target's first
        // are both at step 400.
        let steps: Vec<i64> = returns.iter().map(|p| p[0].as_i64().unwrap()).collect();
        assert_eq!(steps, [0, 200, 400, 400, 600, 800], "{returns:?}");
        // Rows every 100 steps; the row at 100 of each phase has no training yet (100 random
        // start steps), so Q is logged at 200, 300, 400 of each phase.
        let q: Vec<i64> = run["train/q_mean"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p[0].as_i64().unwrap())
            .collect();
        assert_eq!(q, [200, 300, 400, 600, 700, 800], "{run}");
    } else if std::env::var_os("CI").is_some() {
        panic!("CI must check the TensorBoard files with TensorBoard: run tools/make_tb_venv.sh");
    } else {
        eprintln!("skipped the TensorBoard read-back: no tools/.venv-tb (tools/make_tb_venv.sh)");
    }
    // The report of a copy, with the model files out of reach.
    let copy = dir.join("copy");
    let cp = Command::new("cp").arg("-r").arg(&out_dir).arg(&copy).status().unwrap();
    assert!(cp.success());
    std::fs::remove_file(copy.join("report.html")).unwrap();
    let rep = bin()
        .arg("report")
        .arg(&copy)
        .env("TRANSFER_BENCH_ASSETS", dir.join("no-models-here"))
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(rep.status.success(), "{}", stderr(&rep));
    let html = std::fs::read_to_string(copy.join("report.html")).unwrap();
    assert!(html.contains("mt_diagnostics") || copy.join("plots/mt_diagnostics.png").exists());
    assert!(copy.join("plots/mt_diagnostics.svg").exists());
}
