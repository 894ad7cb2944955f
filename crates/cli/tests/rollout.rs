//! `transfer-bench rollout --json` reproduces Gymnasium's recorded trajectories exactly, and
//! bad input gets a clear error, not a panic.

mod common;

use std::path::{Path, PathBuf};

use common::bin;
use serde_json::Value;

fn parity_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../envs/tests/parity")
}

fn join(v: &Value) -> String {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| format!("{:?}", x.as_f64().unwrap()))
        .collect::<Vec<_>>()
        .join(",")
}

fn bits(v: &Value) -> Vec<u64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap().to_bits()).collect()
}

#[test]
fn rollout_json_reproduces_gymnasium_for_every_recorded_case() {
    let tmp = std::env::temp_dir().join(format!("tb-rollout-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let mut checked = 0;
    for entry in std::fs::read_dir(parity_dir()).unwrap() {
        let path = entry.unwrap().path();
        let case: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let actions = tmp.join("actions.json");
        std::fs::write(&actions, case["actions"].to_string()).unwrap();
        let mut cmd = bin();
        cmd.args(["rollout", case["env"].as_str().unwrap(), "--json", "--seed", "0"]);
        for c in case["changes"].as_array().unwrap() {
            cmd.args(["--change", c.as_str().unwrap()]);
        }
        cmd.args(["--qpos", &join(&case["qpos"]), "--qvel", &join(&case["qvel"])]);
        cmd.arg("--actions").arg(&actions);
        let out = cmd.output().unwrap();
        assert!(
            out.status.success(),
            "{}: {}",
            path.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let lines: Vec<Value> = String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        let steps = case["steps"].as_array().unwrap();
        assert_eq!(lines.len(), steps.len() + 1, "{}", path.display());
        assert_eq!(bits(&lines[0]["obs"]), bits(&case["obs0"]), "{}", path.display());
        for (got, want) in lines[1..].iter().zip(steps) {
            assert_eq!(bits(&got["obs"]), bits(&want["obs"]), "{}", path.display());
            assert_eq!(
                got["reward"].as_f64().unwrap().to_bits(),
                want["reward"].as_f64().unwrap().to_bits()
            );
            assert_eq!(got["terminated"], want["terminated"]);
            assert_eq!(got["truncated"], want["truncated"]);
        }
        checked += 1;
    }
    assert!(checked >= 30);
}

fn fails_with(args: &[&str], needle: &str) {
    let out = bin().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: expected `{needle}` in:\n{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_rollout_input_gets_clear_errors() {
    let actions = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hopper_actions.json");
    let a = actions.to_str().unwrap();
    fails_with(
        &["rollout", "Hoper-v5", "--actions", a],
        "unknown env `Hoper-v5`; valid envs: InvertedPendulum-v5",
    );
    fails_with(
        &["rollout", "Hopper-v5", "--change", "foot.lenth*=2", "--actions", a],
        "unknown parameter `foot.lenth`",
    );
    fails_with(
        &["rollout", "Hopper-v5", "--change", "foot.length%=2", "--actions", a],
        "unknown operator `%=`",
    );
    fails_with(&["rollout", "Hopper-v5", "--qpos", "1,2", "--actions", a], "wrong shape");
    fails_with(
        &["rollout", "Hopper-v5", "--qpos", "1,x", "--actions", a],
        "--qpos: `x` is not a number",
    );
    fails_with(
        &["rollout", "InvertedPendulum-v5", "--actions", a],
        "action 0 has 3 values; the action space has 1",
    );
    fails_with(
        &["rollout", "Hopper-v5", "--actions", "/nonexistent.json"],
        "cannot read --actions /nonexistent.json",
    );
}

#[test]
fn envs_lists_dimensions_and_parameters() {
    let out = bin().arg("envs").output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "InvertedPendulum-v5: observation 4, action 1",
        "Walker2d-v5: observation 17, action 6",
        "foot.length",
        "0.39",
        "pole.mass",
        "gravity",
    ] {
        assert!(text.contains(needle), "{needle}");
    }
}
