//! The runner as a user drives it: kill -9 mid-phase and rerun gives bitwise the results of an
//! uninterrupted run; a second runner on the same folder is refused; divergence of one run
//! does not stop the others; a changed spec is refused.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{bin, root};

fn tmp(name: &str) -> PathBuf {
    common::tmp_dir("runner", name)
}

const TINY: &str = r#"
name = "tiny"
algorithms = ["td3"]
seeds = [0]

[agent]
hidden = [32, 32]
batch_size = 16
start_steps = 200

[loop]
eval_every = 500
eval_episodes = 2
checkpoint_every = 300

[[experiment]]
name = "mt"
kind = "multi_task"
source = "InvertedPendulum-v5"
target = "InvertedDoublePendulum-v5"
source_steps = 2000
target_steps = 2000
baseline_steps = 3000
"#;

fn write_spec(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("spec.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn run(spec: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    bin()
        .arg("run")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(["--quiet", "--jobs", "2"])
        .args(extra)
        .output()
        .unwrap()
}

/// Every runs/*/evals.csv, by run id.
fn results(out: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(p.join("evals.csv")).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn killed_runner_resumes_to_bitwise_identical_results() {
    let dir = tmp("kill");
    let spec = write_spec(&dir, TINY);
    let (a, b) = (dir.join("a"), dir.join("b"));
    let out = run(&spec, &a, &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let mut kills = 0;
    for _ in 0..2 {
        kills += usize::from(common::run_and_kill_mid_phase(&spec, &b, 300));
    }
    assert!(kills >= 1, "the runner finished before it could be killed");
    // Ctrl-C (SIGINT): the jobs write a checkpoint and the runner exits with 75 (rerun to
    // resume) when something is left.
    let mut child = bin()
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(&b)
        .args(["--quiet", "--jobs", "2"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(400));
    let interrupted = child.try_wait().unwrap().is_none();
    if interrupted {
        Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    }
    let out = child.wait_with_output().unwrap();
    if interrupted {
        let err = String::from_utf8_lossy(&out.stderr);
        let code = out.status.code();
        assert!(
            code == Some(75) || code == Some(0),
            "Ctrl-C exits 75 (or 0 if all was done): {err}"
        );
        assert!(err.contains("stopping") || err.contains("phases done"), "{err}");
    }
    let out = run(&spec, &b, &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(results(&a), results(&b), "resumed results differ from the uninterrupted run");
    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(b.join("runs/mt.transfer.td3.s0/manifest.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(manifest["status"], "done");
    assert_eq!(manifest["phases"][1]["step_offset"], 2000);
}

#[test]
fn a_second_runner_on_the_same_folder_is_refused() {
    let dir = tmp("lock");
    let spec = write_spec(&dir, TINY);
    let out_dir = dir.join("out");
    let mut first =
        bin().arg("run").arg(&spec).arg("--out").arg(&out_dir).args(["--quiet"]).spawn().unwrap();
    let start = Instant::now();
    while !out_dir.join("plan.json").exists() && start.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(10));
    }
    let second = run(&spec, &out_dir, &[]);
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(!second.status.success());
    assert!(err.contains("is in use by another transfer-bench process"), "{err}");
    assert!(first.wait().unwrap().success());
    let again = run(&spec, &out_dir, &[]);
    assert!(again.status.success(), "after the first one ends the folder is free");
}

#[test]
fn divergence_stops_only_its_own_run() {
    let dir = tmp("diverge");
    let text = TINY.replace("algorithms = [\"td3\"]", "algorithms = [\"td3\", \"ddpg\"]")
        + "\n[agent.td3]\nactor_lr = 1e30\ncritic_lr = 1e30\n";
    let spec = write_spec(&dir, &text);
    let out_dir = dir.join("out");
    let out = run(&spec, &out_dir, &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let manifest = |run: &str| -> serde_json::Value {
        serde_json::from_str(
            &std::fs::read_to_string(out_dir.join("runs").join(run).join("manifest.json")).unwrap(),
        )
        .unwrap()
    };
    let td3 = manifest("mt.baseline.td3.s0");
    assert_eq!(td3["status"], "diverged", "{td3}");
    assert!(td3["error"].as_str().unwrap().contains("diverged at step"));
    assert_eq!(manifest("mt.transfer.td3.s0")["status"], "diverged");
    assert_eq!(manifest("mt.baseline.ddpg.s0")["status"], "done");
    assert_eq!(manifest("mt.transfer.ddpg.s0")["status"], "done");
    let evals = std::fs::read_to_string(out_dir.join("runs/mt.baseline.td3.s0/evals.csv")).unwrap();
    assert!(evals.lines().count() >= 3, "evaluations before the divergence are kept:\n{evals}");
    // The report reads the step from the node's status, not from the error's words.
    let step = serde_json::from_str::<serde_json::Value>(
        &std::fs::read_to_string(out_dir.join("runs/mt.baseline.td3.s0/manifest.json")).unwrap(),
    )
    .unwrap()["phases"][0]["phase_step"]
        .as_u64()
        .unwrap();
    let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    let row = md.lines().find(|l| l.starts_with("| `mt.baseline.td3.s0` |")).unwrap();
    assert!(row.contains(&format!("| diverged in baseline at step {step} |")), "{row}");
}

#[test]
fn a_changed_spec_is_refused_unless_forced() {
    let dir = tmp("changed");
    let small = TINY
        .replace("source_steps = 2000", "source_steps = 300")
        .replace("target_steps = 2000", "target_steps = 300")
        .replace("baseline_steps = 3000", "baseline_steps = 300");
    let spec = write_spec(&dir, &small);
    let out_dir = dir.join("out");
    assert!(run(&spec, &out_dir, &[]).status.success());
    let spec2 = write_spec(&dir, &small.replace("baseline_steps = 300", "baseline_steps = 400"));
    let out = run(&spec2, &out_dir, &[]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("holds results of a different spec"));
    let out = run(&spec2, &out_dir, &["--force"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn train_writes_evals_and_checkpoints_and_report_redraws() {
    let dir = tmp("train");
    let out_dir = dir.join("out");
    let args = [
        "train",
        "--env",
        "InvertedPendulum-v5",
        "--change",
        "pole.mass*=2",
        "--algo",
        "ddpg",
        "--steps",
        "600",
        "--seed",
        "3",
        "--set",
        "hidden=[32, 32]",
        "--set",
        "start_steps=100",
        "--set",
        "loop.eval_every=200",
        "--set",
        "loop.eval_episodes=2",
        "--quiet",
        "--out",
    ];
    let out = bin().args(args).arg(&out_dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("final evaluation at step 600"), "{text}");
    assert!(text.contains("over 2 episodes (done)"), "the status in words: {text}");
    assert!(!String::from_utf8_lossy(&out.stderr).contains("warning:"), "600 > 100 start steps");
    let evals = std::fs::read_to_string(out_dir.join("evals.csv")).unwrap();
    assert!(evals.starts_with("run,algorithm,seed,experiment,condition,phase,env,changes,phase_step,global_step,episode,return,length"));
    assert_eq!(
        evals.lines().count(),
        1 + 4 * 2,
        "evaluations at 0, 200, 400, 600, two episodes each"
    );
    assert!(evals.contains("pole.mass*=2"));
    assert!(out_dir
        .join("runs/train.baseline.ddpg.s3/checkpoints/train/agent/agent.json")
        .exists());
    // The same command again finds everything done and gives the same numbers.
    let again = bin().args(args).arg(&out_dir).output().unwrap();
    assert!(again.status.success());
    assert_eq!(std::fs::read_to_string(out_dir.join("evals.csv")).unwrap(), evals);
    // `evaluate` rebuilds the agent from its final checkpoint alone and, with the run's own
    // evaluation seed (3 + 100) and its 2 episodes, gives the last recorded evaluation back.
    let ev = bin().arg("evaluate").arg(&out_dir).args(["--episodes", "2", "--json"]).output();
    let ev = ev.unwrap();
    assert!(ev.status.success(), "{}", String::from_utf8_lossy(&ev.stderr));
    let v: serde_json::Value = serde_json::from_slice(&ev.stdout).unwrap();
    let recorded: Vec<f64> = evals
        .lines()
        .filter(|l| l.contains(",pole.mass*=2,600,600,"))
        .map(|l| l.split(',').nth(11).unwrap().parse().unwrap())
        .collect();
    let got: Vec<f64> =
        v["episodes"].as_array().unwrap().iter().map(|e| e["return"].as_f64().unwrap()).collect();
    assert_eq!((got, v["seed"].as_u64()), (recorded, Some(103)), "{v}");
    assert_eq!(v["changes"], serde_json::json!(["pole.mass*=2"]), "the phase's own changes");
    // Any other changes, one CSV row per episode.
    let csv = dir.join("ev.csv");
    let ev = bin()
        .arg("evaluate")
        .arg(&out_dir)
        .args(["--episodes", "3", "--change", "pole.mass*=4", "--csv"])
        .arg(&csv)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&ev.stdout);
    assert!(text.contains("on InvertedPendulum-v5[pole.mass*=4], seed 103"), "{text}");
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert!(rows.starts_with("episode,return,length\n") && rows.lines().count() == 4, "{rows}");
    // An env of other sizes, and a folder without checkpoints, are clear errors.
    let ev = bin().arg("evaluate").arg(&out_dir).args(["--env", "Hopper-v5"]).output().unwrap();
    let err = String::from_utf8_lossy(&ev.stderr);
    assert!(
        err.contains("acts on observations of 4 and 1 action(s); Hopper-v5 has 11 and 3"),
        "{err}"
    );
    let ev = bin()
        .arg("evaluate")
        .arg(root().join("reproduction/fig4a"))
        .args(["--run", "pole_mass.pole.mass_x2.5.td3.s0", "--phase", "pre"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&ev.stderr);
    assert!(!ev.status.success() && err.contains("has no checkpoint"), "{err}");
    // Other settings into the same folder: refused, naming what differs.
    let mut other: Vec<&str> = args.to_vec();
    other[12] = "hidden=[16, 16]";
    let refused = bin().args(&other).arg(&out_dir).output().unwrap();
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success()
            && err.contains(
                "holds a `train` run with other settings (hidden [32,32] there, [16,16] now)"
            ),
        "{err}"
    );
    // A phase no longer than start_steps trains nothing: said before training.
    let short = bin()
        .args(["train", "--env", "InvertedPendulum-v5", "--algo", "sac", "--steps", "300"])
        .args(["--set", "loop.eval_every=300", "--set", "loop.eval_episodes=1", "--quiet", "--out"])
        .arg(dir.join("short"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&short.stderr);
    assert!(
        short.status.success() && err.contains("warning: a sac phase of 300 steps on InvertedPendulum-v5 is no longer than its start_steps (5000): it acts at random throughout and trains nothing"),
        "{err}"
    );
    // Bad input is refused before training.
    let bad = bin()
        .args(["train", "--env", "InvertedPendulum-v5", "--algo", "ppo", "--steps", "10", "--out"])
        .arg(dir.join("bad"))
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&bad.stderr)
        .contains("unknown algorithm `ppo`; valid: td3, ddpg, sac"));
    let bad = bin()
        .args([
            "train",
            "--env",
            "InvertedPendulum-v5",
            "--set",
            "batch_sise=3",
            "--steps",
            "10",
            "--out",
        ])
        .arg(dir.join("bad"))
        .output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("td3 config: unknown field(s) `batch_sise`")
    );
    assert!(!dir.join("bad").join("runs").exists(), "nothing written for bad input");
    // The report reads the folder alone.
    let rep = bin().arg("report").arg(&out_dir).output().unwrap();
    assert!(rep.status.success(), "{}", String::from_utf8_lossy(&rep.stderr));
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    assert!(
        html.contains("<svg")
            && html.contains("<h2>Settings</h2>")
            && html.contains("<h2>Runs</h2>")
    );
    assert!(
        out_dir.join("metrics.csv").exists() && out_dir.join("plots/train_curves.svg").exists()
    );
}
