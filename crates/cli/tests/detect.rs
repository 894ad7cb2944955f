//! `detect_change` end to end on InvertedPendulum with a large change (pole mass x4): the
//! oracle alarms at the change, CUSUM on the dynamics models' scores and MBCD's likelihood
//! ratio (models that keep learning) fire soon after it and never before nor on the control
//! run, Page-Hinkley runs, the report has its detection table, and a killed run resumes to
//! the same alarms and scores.

mod common;

use std::path::Path;

use common::bin;
use serde_json::Value;

/// A random policy throughout (start_steps above every phase), so that the data before the
/// change is stationary and a false alarm is the detector's own.
const SPEC: &str = r#"
name = "detect"
algorithms = ["td3"]
seeds = 1
[agent]
start_steps = 100000
[loop]
eval_every = 1000
eval_episodes = 2
checkpoint_every = 500
[[experiment]]
name = "pm"
kind = "detect_change"
env = "InvertedPendulum-v5"
changes = ["pole.mass*=4"]
pre_steps = [3000, 4000]
post_steps = 2000
detectors = ["oracle", "cusum", "mbcd", "page_hinkley"]
model = { members = 3, hidden = [64, 64], iterations = 500, refit_after = 500, window = 200, track_iterations = 20, fresh_iterations = 20, refractory = 600 }
"#;

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// (detector, change step or none, alarms) of every run.
fn alarms(out: &Path) -> Vec<(String, Option<u64>, Vec<u64>)> {
    let plan = json(&out.join("plan.json"));
    let mut v = Vec::new();
    for r in plan["runs"].as_array().unwrap() {
        let d = &r["detection"];
        let mut alarms = Vec::new();
        for ph in r["phases"].as_array().unwrap() {
            let f = out.join("nodes").join(ph["node"].as_str().unwrap()).join("detection.json");
            if f.exists() {
                alarms.extend(
                    json(&f)["alarms"].as_array().unwrap().iter().map(|a| a.as_u64().unwrap()),
                );
            }
        }
        v.push((d["detector"].as_str().unwrap().to_string(), d["change_step"].as_u64(), alarms));
    }
    v
}

/// Every node's detection.json and every run's evals.csv.
fn records(out: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    for dir in ["nodes", "runs"] {
        for e in std::fs::read_dir(out.join(dir)).unwrap() {
            let p = e.unwrap().path();
            for f in ["detection.json", "evals.csv"] {
                if let Ok(bytes) = std::fs::read(p.join(f)) {
                    v.push((
                        format!("{}/{f}", p.display()).replace(&out.display().to_string(), ""),
                        bytes,
                    ));
                }
            }
        }
    }
    v.sort();
    v
}

#[test]
fn detectors_find_a_large_change_and_a_killed_run_resumes_the_same() {
    let dir = common::tmp_dir("detect", "e2e");
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let a = dir.join("a");
    let out = bin()
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(&a)
        .args(["--quiet", "--jobs", "2"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let runs = alarms(&a);
    assert_eq!(
        runs.len(),
        7,
        "oracle, cusum, mbcd and page_hinkley on the change; all but the oracle on a control"
    );
    for (detector, change, alarms) in &runs {
        match (detector.as_str(), change) {
            ("oracle", Some(c)) => assert_eq!(alarms, &vec![*c], "the oracle alarms at the change"),
            ("cusum" | "mbcd", Some(c)) => {
                assert!(
                    alarms.iter().all(|a| a >= c),
                    "{detector} alarmed before the change at {c}: {alarms:?}"
                );
                let first = alarms.first().copied();
                assert!(
                    first.is_some_and(|f| f - c <= 200),
                    "{detector} found the change at {c} late or never: {alarms:?}"
                );
            }
            ("cusum" | "mbcd", None) => {
                assert!(alarms.is_empty(), "{detector} false alarms on the control run: {alarms:?}")
            }
            ("page_hinkley", _) => {}
            other => panic!("unexpected run {other:?}"),
        }
    }
    // The manifest records the change step; the report has its detection table.
    let plan = json(&a.join("plan.json"));
    let cusum = plan["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["detection"]["detector"] == "cusum")
        .unwrap();
    let manifest = json(&a.join("runs").join(cusum["id"].as_str().unwrap()).join("manifest.json"));
    assert_eq!(manifest["detection"]["change_step"], cusum["detection"]["change_step"]);
    let report = std::fs::read_to_string(a.join("report.md")).unwrap();
    assert!(
        report.contains("### Detection")
            && report.contains("| cusum | td3 | pole.mass*=4 | 1 |")
            && report.contains("| alarms after detection |"),
        "{report}"
    );
    assert!(
        a.join("plots/pm_detection_sweep.png").exists()
            && a.join("plots/pm_detection_scores.svg").exists()
    );
    let metrics = std::fs::read_to_string(a.join("metrics.csv")).unwrap();
    for metric in ["delay", "false_alarms", "steps_to_first_false_alarm", "missed", "later_alarms"]
    {
        assert!(metrics.contains(&format!(",detection,{metric},")), "no {metric} in {metrics}");
    }

    // Killed twice mid-phase, then rerun: the same alarms, scores and evaluations.
    let b = dir.join("b");
    let mut kills = 0;
    for _ in 0..2 {
        kills += usize::from(common::run_and_kill_mid_phase(&spec, &b, 200));
    }
    assert!(kills >= 1, "the runner finished before it could be killed");
    let out = bin()
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(&b)
        .args(["--quiet", "--jobs", "2"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(
        records(&a),
        records(&b),
        "a resumed detect_change run differs from the uninterrupted one"
    );
}

#[test]
fn bad_detect_settings_name_the_field_and_the_choices() {
    let dir = common::tmp_dir("detect", "bad");
    let spec = dir.join("spec.toml");
    let bad = SPEC
        .replace(
            r#"detectors = ["oracle", "cusum", "mbcd", "page_hinkley"]"#,
            r#"detectors = ["oracle", "cusm"]
cusum = { h = -1, kk = 2 }
on_alarm = "panic""#,
        )
        .replace("window = 200", r#"window = 5, outputs = "sum""#)
        .replace("pre_steps = [3000, 4000]", "pre_steps = [4000, 3000]");
    std::fs::write(&spec, bad).unwrap();
    let out = bin().arg("plan").arg(&spec).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    for want in [
        "`experiment[0].detectors[1]`: `\"cusm\"`; valid: oracle, cusum, mbcd, bocpd, page_hinkley",
        "`experiment[0].model.outputs`: `sum`; valid: mean, max, reward",
        "`experiment[0].model.window`: must be at least 10 env steps, not 5",
        "`experiment[0].cusum.kk`: unknown setting; valid: k, h",
        "`experiment[0].cusum`: `h` must be a positive number, not -1",
        "`experiment[0].on_alarm`: `panic`; valid: transfer, none",
        "`experiment[0].pre_steps`: expected a positive integer or a range [lo, hi]",
    ] {
        assert!(err.contains(want), "missing `{want}` in:\n{err}");
    }
}

#[test]
fn a_frozen_policy_stops_learning_at_the_watch_and_detection_only_keeps_it() {
    // A learning agent (start_steps 200) frozen from the watch on; alarms make no transfer.
    let dir = common::tmp_dir("detect", "frozen");
    let spec = dir.join("spec.toml");
    let text = SPEC
        .replace("start_steps = 100000", "start_steps = 200")
        .replace(
            r#"detectors = ["oracle", "cusum", "mbcd", "page_hinkley"]"#,
            r#"detectors = ["cusum"]
training = "frozen"
on_alarm = "none""#,
        )
        .replace("eval_every = 1000", "eval_every = 250");
    std::fs::write(&spec, text).unwrap();
    let out = dir.join("out");
    let run = bin()
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--quiet", "--jobs", "2"])
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    // The evaluation env is reseeded at each evaluation, so an unchanged deterministic policy
    // scores the same every time: on the control run, every evaluation of the watch equals
    // the first. Before the watch the policy was learning, so its evaluations differ.
    let plan = json(&out.join("plan.json"));
    let control = plan["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["condition"] == "cusum:control")
        .unwrap();
    let evals = |phase: usize| -> Vec<Value> {
        let node = control["phases"][phase]["node"].as_str().unwrap();
        json(&out.join("nodes").join(node).join("evals.json"))
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["returns"].clone())
            .collect()
    };
    let pre = evals(0);
    assert!(pre.windows(2).any(|w| w[0] != w[1]), "the policy learned before the watch");
    let watched: Vec<Value> = [evals(1), evals(2)].concat();
    assert!(watched.len() >= 8);
    assert!(watched.iter().all(|e| e == &watched[0]), "a frozen policy changed: {watched:?}");
}
