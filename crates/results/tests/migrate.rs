//! Results folders written before plan.json held roles (commit f0784bc; the two plans here are
//! its fig2a and fig4a at --scale 0.01) still read: each run gets the role the report used to
//! derive from its kind and condition.

use std::path::Path;

use tb_results::{Role, Store};

fn store_with(plan: &str) -> (tempfile::TempDir, Store) {
    let d = tempfile::tempdir().unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(plan);
    std::fs::copy(src, d.path().join("plan.json")).unwrap();
    let store = Store::new(d.path());
    (d, store)
}

#[test]
fn a_multi_task_plan_from_before_roles_pairs_transfer_with_baseline() {
    let (_d, store) = store_with("plan_f0784bc_fig2a.json");
    let plan = store.plan().unwrap();
    let t = plan.runs.iter().find(|r| r.condition == "transfer" && r.algo == "td3").unwrap();
    let Role::Transfer { phase, reference, strong_offset } = &t.role else {
        panic!("{:?}", t.role)
    };
    let b = plan.run(reference.as_deref().unwrap()).unwrap();
    assert_eq!((b.condition.as_str(), b.algo.as_str(), b.seed), ("baseline", "td3", t.seed));
    assert_eq!((*phase, *strong_offset), (1, t.phases[1].step_offset));
    assert_eq!(b.role, Role::Reference);
    assert_eq!(plan.report, Default::default());
}

#[test]
fn a_dynamics_plan_from_before_roles_gets_its_threshold_k() {
    let (_d, store) = store_with("plan_f0784bc_fig4a.json");
    let plan = store.plan().unwrap();
    assert_eq!(plan.runs.len(), 6);
    for r in &plan.runs {
        assert!(
            matches!(
                r.role,
                Role::Change { phase: 1, threshold_phase: 0, threshold_k: 3, reference: None, .. }
            ),
            "{}: {:?}",
            r.id,
            r.role
        );
    }
}

#[test]
fn an_inconsistent_plan_is_an_error_naming_the_problem() {
    let (d, store) = store_with("plan_f0784bc_fig4a.json");
    let mut v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.path().join("plan.json")).unwrap()).unwrap();
    v["runs"][0]["phases"] = serde_json::json!([]);
    std::fs::write(d.path().join("plan.json"), v.to_string()).unwrap();
    let e = store.plan().unwrap_err().to_string();
    assert!(e.contains("plan.json") && e.contains("has no phases"), "{e}");
}
