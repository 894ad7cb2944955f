//! An experiment kind from outside the bench crate, registered by a test, goes through spec,
//! plan, run and report like the built-in kinds: its keys are checked, its claims are checked
//! against what it compares, and the report shows its transfer metrics with no report code
//! of its own.

mod common;

use std::path::Path;
use std::sync::Once;

use tb_bench::kinds::{self, ExperimentKind};
use tb_bench::plan::{self, Builder, PhaseSpec, RunSpec};
use tb_bench::spec::{Check, Spec, Table};
use tb_bench::BenchError;
use tb_results::plan::{EnvRef, Role, TransferSpec};
use tb_results::Comparison;

/// The primacy-bias experiment (Nikishin et al., 2022): train, then reset the layers not
/// listed (copy the rest into a fresh agent, keep the buffer if asked), train on; against
/// training from scratch for as many steps in all.
#[derive(Debug, Clone, PartialEq)]
struct Reset {
    env: EnvRef,
    before: u64,
    after: u64,
    keep: TransferSpec,
}

impl ExperimentKind for Reset {
    const NAME: &'static str = "reset";
    const KEYS: &'static [&'static str] =
        &["name", "kind", "env", "before", "after", "keep", "targets", "buffer", "optimizer"];
    const COMPARISON: Comparison = Comparison::Transfer;

    fn parse(c: &mut Check, t: &Table, path: &str) -> Option<Self> {
        let env = c.env(t, path, "env", "changes");
        let before = c.steps(t, path, "before", None, None);
        let after = c.steps(t, path, "after", None, None);
        let keep = c.transfer(t, path, "keep", "l1,l2");
        Some(Reset { env: env?, before: before?, after: after?, keep })
    }

    fn compile(&self, plan: &mut Builder) -> Result<(), BenchError> {
        plan.run(RunSpec {
            condition: "reset".into(),
            role: Role::Transfer { phase: 1, reference: None, strong_offset: 0 },
            reference: Some("scratch".into()),
            phases: vec![
                PhaseSpec::new("before", &self.env, self.before),
                PhaseSpec::new("after", &self.env, self.after).after(&self.keep),
            ],
            detection: None,
        })?;
        plan.run(RunSpec {
            condition: "scratch".into(),
            role: Role::Reference,
            reference: None,
            phases: vec![PhaseSpec::new("scratch", &self.env, self.before + self.after)],
            detection: None,
        })
    }
}

/// A kind that says it compares a change but gives its runs no change role.
#[derive(Debug, Clone, PartialEq)]
struct Mislabelled(EnvRef);

impl ExperimentKind for Mislabelled {
    const NAME: &'static str = "mislabelled";
    const KEYS: &'static [&'static str] = &["name", "kind", "env"];
    const COMPARISON: Comparison = Comparison::Change;

    fn parse(c: &mut Check, t: &Table, path: &str) -> Option<Self> {
        c.env(t, path, "env", "changes").map(Mislabelled)
    }

    fn compile(&self, plan: &mut Builder) -> Result<(), BenchError> {
        plan.run(RunSpec {
            condition: "solo".into(),
            role: Role::Solo,
            reference: None,
            phases: vec![PhaseSpec::new("train", &self.0, 100)],
            detection: None,
        })
    }
}

fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        kinds::register::<Reset>().unwrap();
        kinds::register::<Mislabelled>().unwrap();
    });
}

const SPEC: &str = r#"
name = "kind-plugin"
algorithms = ["td3"]
seeds = [0]

[agent]
hidden = [16, 16]
batch_size = 8
start_steps = 50

[loop]
eval_every = 200
eval_episodes = 2
log_every = 100

[[experiment]]
name = "primacy"
kind = "reset"
env = "InvertedPendulum-v5"
before = 400
after = 400
keep = "l1,l2"
buffer = "keep"

[[claim]]
text = "Resetting the head helps TD3"
experiment = "primacy"
algorithm = "td3"
kind = "positive"
metric = "METRIC"
"#;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

#[test]
fn a_registered_kind_runs_end_to_end_and_is_reported_by_its_roles() {
    register();
    std::env::set_current_dir(root()).unwrap();
    let text = SPEC.replace("METRIC", "asymptotic");
    let spec = Spec::parse(&text).unwrap();
    let reset = spec.experiments[0].get::<Reset>().expect("a reset experiment");
    assert_eq!((reset.before, reset.after, reset.keep.layers.as_str()), (400, 400, "l1,l2"));
    let compiled = plan::compile(&spec, 1.0).unwrap();
    let runs = &compiled.plan.runs;
    assert_eq!(runs.len(), 2);
    assert!(runs.iter().all(|r| r.kind.name() == "reset"));
    let scratch = runs.iter().find(|r| r.condition == "scratch").unwrap();
    assert_eq!(runs[0].role.reference(), Some(scratch.id.as_str()));
    // The reset run's training before the reset is a node of its own; the scratch run trains
    // 800 steps from scratch.
    assert_eq!(compiled.plan.nodes.len(), 3);

    let (dir, _, files) = common::run_and_report(&compiled, &text);
    let metrics = std::fs::read_to_string(dir.path().join("metrics.csv")).unwrap();
    for convention in ["weak", "strong"] {
        assert!(
            metrics.contains(&format!("primacy,reset,td3,0,{convention},transfer_ratio")),
            "the transfer metrics of a multi-task experiment:\n{metrics}"
        );
    }
    let html = std::fs::read_to_string(&files.html).unwrap();
    assert!(html.contains("Experiment <code>primacy</code> (reset)"), "its table is named");
    assert!(html.contains("transfer ratio (strong)"), "with the transfer columns");
}

#[test]
fn a_registered_kinds_keys_and_claims_are_checked_before_training() {
    register();
    std::env::set_current_dir(root()).unwrap();
    let e = Spec::parse(&SPEC.replace("before = 400", "befor = 400").replace("METRIC", "area"))
        .unwrap_err()
        .join("\n");
    assert!(
        e.contains("`experiment[0].befor`: unknown key; valid keys here: name, kind, env, before, after, keep, targets, buffer, optimizer"),
        "{e}"
    );
    assert!(e.contains("`experiment[0].before`: missing (required)"), "{e}");
    // A change metric is not one a transfer comparison has.
    let e = Spec::parse(&SPEC.replace("METRIC", "asymptotic_paper")).unwrap_err().join("\n");
    assert!(e.contains("`asymptotic_paper` is not a metric of this kind of experiment"), "{e}");
    let e = Spec::parse(&SPEC.replace("\"reset\"", "\"rest\"").replace("METRIC", "area"))
        .unwrap_err()
        .join("\n");
    assert!(
        e.contains("`rest`; valid: baseline, multi_task, dynamics_change, chain, detect_change, reset, mislabelled"),
        "{e}"
    );
    // A second kind of the same name is refused.
    let again = kinds::register::<Reset>().unwrap_err().to_string();
    assert!(again.contains("an experiment kind named `reset` is already registered"), "{again}");
}

#[test]
fn a_kind_whose_runs_contradict_its_comparison_is_refused_by_the_plan() {
    register();
    std::env::set_current_dir(root()).unwrap();
    let text = r#"
name = "mislabelled"
algorithms = ["td3"]
seeds = [0]

[[experiment]]
name = "m"
kind = "mislabelled"
env = "InvertedPendulum-v5"
"#;
    let spec = Spec::parse(text).unwrap();
    let e = plan::compile(&spec, 1.0).unwrap_err().to_string();
    assert!(
        e.contains("experiment `m`: kind `mislabelled` compares `change`, but the roles of its runs give curves"),
        "{e}"
    );
}
