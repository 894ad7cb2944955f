//! Bitwise parity with Gymnasium 1.2.2 + MuJoCo 3.17.0: replays the trajectories that
//! tools/gym_reference.py recorded (tests/parity/*.json) and requires every observation,
//! reward and flag to be exactly equal.

use serde::Deserialize;
use tb_envs::{make, Change};

#[derive(Deserialize)]
struct StepRec {
    obs: Vec<f64>,
    reward: f64,
    terminated: bool,
    truncated: bool,
}

#[derive(Deserialize)]
struct Case {
    env: String,
    case: String,
    changes: Vec<String>,
    qpos: Vec<f64>,
    qvel: Vec<f64>,
    actions: Vec<Vec<f64>>,
    obs0: Vec<f64>,
    steps: Vec<StepRec>,
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn replay(case: &Case) -> Result<(), String> {
    let changes: Vec<Change> = case.changes.iter().map(|c| c.parse().unwrap()).collect();
    let mut env = make(&case.env, &changes).map_err(|e| e.to_string())?;
    env.reset(Some(0)).unwrap();
    let obs0 =
        env.joints().unwrap().set_qpos_qvel(&case.qpos, &case.qvel).map_err(|e| e.to_string())?;
    if bits(&obs0) != bits(&case.obs0) {
        return Err(format!("obs0: {obs0:?} != {:?}", case.obs0));
    }
    for (t, (action, want)) in case.actions.iter().zip(&case.steps).enumerate() {
        let got = env.step(action).unwrap();
        if bits(&got.obs) != bits(&want.obs) {
            return Err(format!("step {t}: obs {:?} != {:?}", got.obs, want.obs));
        }
        if got.reward.to_bits() != want.reward.to_bits() {
            return Err(format!("step {t}: reward {} != {}", got.reward, want.reward));
        }
        if (got.terminated, got.truncated) != (want.terminated, want.truncated) {
            return Err(format!(
                "step {t}: terminated/truncated {:?} != {:?}",
                (got.terminated, got.truncated),
                (want.terminated, want.truncated)
            ));
        }
    }
    Ok(())
}

#[test]
fn trajectories_match_gymnasium_bit_for_bit() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/parity");
    let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let mut failures = Vec::new();
    let mut envs_seen = std::collections::BTreeSet::new();
    let mut with_changes = 0;
    let mut changes_per_env: std::collections::BTreeMap<String, usize> = Default::default();
    for path in &files {
        let case: Case = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        envs_seen.insert(case.env.clone());
        with_changes += usize::from(!case.changes.is_empty());
        *changes_per_env.entry(case.env.clone()).or_default() +=
            usize::from(!case.changes.is_empty());
        if let Err(e) = replay(&case) {
            failures.push(format!("{} {} {:?}: {e}", case.env, case.case, case.changes));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases differ:\n{}",
        failures.len(),
        files.len(),
        failures.join("\n")
    );
    assert_eq!(envs_seen.len(), tb_envs::env_ids().len(), "cases for every env");
    assert!(with_changes >= 10, "cases with dynamics changes: {with_changes}");
    for (env, n) in changes_per_env {
        assert!(n >= 2, "{env}: {n} case(s) with dynamics changes, want 2 or more");
    }
}
