//! The report of every experiment kind, on a hand-made results folder (plan.json, node
//! statuses and evaluations, nothing else) with metric values computed by hand. Runs are
//! paired by their roles, not by their condition labels.

use std::collections::BTreeMap;
use std::path::Path;

use tb_results::plan::{EnvRef, Kind, Node, PhasePlan, Plan, Role, RunPlan};
use tb_results::{Eval, MetricsConfig, NodeStatus, Status, Store};

fn env(id: &str) -> EnvRef {
    EnvRef { id: id.into(), changes: vec![] }
}

/// A node with its evaluations `(phase step, return)` (one episode each), done.
fn node(store: &Store, id: &str, steps: u64, evals: &[(u64, f64)]) -> Node {
    let e: Vec<Eval> = evals
        .iter()
        .map(|&(s, r)| Eval { phase_step: s, returns: vec![r], lengths: vec![1] })
        .collect();
    store.set_node_evals(id, &e).unwrap();
    store
        .set_node_status(
            id,
            &NodeStatus { status: Status::Done, phase_step: steps, ..Default::default() },
        )
        .unwrap();
    Node {
        id: id.into(),
        parent: None,
        algo: "algo_a".into(),
        seed: 0,
        agent: serde_json::json!({}),
        env: env("E-v0"),
        steps,
        transfer_in: None,
        runs: vec![],
        watch: None,
    }
}

fn phase(name: &str, node: &Node, offset: u64) -> PhasePlan {
    PhasePlan {
        name: name.into(),
        env: node.env.clone(),
        steps: node.steps,
        transfer_in: None,
        node: node.id.clone(),
        step_offset: offset,
    }
}

fn run(
    id: &str,
    experiment: &str,
    kind: Kind,
    condition: &str,
    role: Role,
    phases: Vec<PhasePlan>,
) -> RunPlan {
    RunPlan {
        id: id.into(),
        experiment: experiment.into(),
        kind,
        condition: condition.into(),
        role,
        algo: "algo_a".into(),
        seed: 0,
        agent: serde_json::json!({"hidden": [1]}),
        phases,
        detection: None,
    }
}

/// Builds the folder; returns metric value by (experiment, condition, convention, metric).
fn report(dir: &Path) -> BTreeMap<(String, String, String, String), Option<f64>> {
    let store = Store::new(dir);
    // Multi-task: source 100 steps, target 100 steps after it; baseline 200 steps.
    let src = node(&store, "src", 100, &[(0, 0.0), (50, 5.0), (100, 10.0)]);
    let tgt = node(&store, "tgt", 100, &[(0, 20.0), (50, 30.0), (100, 40.0)]);
    let base =
        node(&store, "base", 200, &[(0, 0.0), (50, 5.0), (100, 10.0), (150, 15.0), (200, 20.0)]);
    // Dynamics change: threshold = mean of the last 2 pre evaluations = (10 + 20) / 2 = 15.
    let pre = node(&store, "pre", 100, &[(0, 0.0), (50, 10.0), (100, 20.0)]);
    let post = node(&store, "post", 100, &[(0, 5.0), (50, 15.0), (100, 25.0)]);
    let scratch = node(&store, "scratch", 100, &[(0, 0.0), (50, 5.0), (100, 10.0)]);
    // Baseline and chain.
    let solo = node(&store, "solo", 10, &[(0, 1.0), (10, 3.0)]);
    let ca = node(&store, "ca", 10, &[(0, 1.0), (10, 2.0)]);
    let cb = node(&store, "cb", 10, &[(0, 4.0), (10, 6.0)]);
    let runs = vec![
        run(
            "mt.t",
            "mt",
            Kind::new("multi_task"),
            "transfer",
            Role::Transfer { phase: 1, reference: Some("mt.b".into()), strong_offset: 100 },
            vec![phase("source", &src, 0), phase("target", &tgt, 100)],
        ),
        run(
            "mt.b",
            "mt",
            Kind::new("multi_task"),
            "baseline",
            Role::Reference,
            vec![phase("baseline", &base, 0)],
        ),
        // The reference's label is not "scratch:<condition>": pairing is by role only.
        run(
            "dc.c",
            "dc",
            Kind::new("dynamics_change"),
            "heavier",
            Role::Change {
                phase: 1,
                threshold_phase: 0,
                threshold_k: 2,
                reference: Some("dc.s".into()),
                strong_offset: 100,
            },
            vec![phase("pre", &pre, 0), phase("post", &post, 100)],
        ),
        run(
            "dc.s",
            "dc",
            Kind::new("dynamics_change"),
            "from scratch",
            Role::Reference,
            vec![phase("scratch", &scratch, 0)],
        ),
        run(
            "bl.r",
            "bl",
            Kind::new("baseline"),
            "baseline",
            Role::Solo,
            vec![phase("train", &solo, 0)],
        ),
        run(
            "ch.r",
            "ch",
            Kind::new("chain"),
            "chain",
            Role::Solo,
            vec![phase("a", &ca, 0), phase("b", &cb, 10)],
        ),
    ];
    let plan = Plan {
        name: "handmade".into(),
        hash: "0".into(),
        scale: 1.0,
        // Evaluations every 50 steps of one episode, as the nodes have them; the algorithm is
        // external (nothing here wrote train.csv), so the folder is complete as it is.
        loop_config: tb_results::LoopConfig {
            eval_every: 50,
            eval_episodes: 1,
            ..Default::default()
        },
        report: MetricsConfig {
            asymptote_k: 1,
            threshold_fraction: 0.5,
            bootstrap_reps: 10,
            ..Default::default()
        },
        claims: Vec::new(),
        agent_defaults: Default::default(),
        external: vec!["algo_a".into()],
        runs,
        nodes: vec![src, tgt, base, pre, post, scratch, solo, ca, cb],
    };
    tb_results::json::write_json(&store.plan_path(), &plan).unwrap();
    let files = tb_report::write_report(dir).unwrap();
    assert_eq!((files.runs, files.unfinished), (6, 0));
    let mut rd = csv::Reader::from_path(dir.join("metrics.csv")).unwrap();
    let mut out = BTreeMap::new();
    for rec in rd.records() {
        let r = rec.unwrap();
        let value = (!r[6].is_empty()).then(|| r[6].parse::<f64>().unwrap());
        out.insert((r[0].to_string(), r[1].to_string(), r[4].to_string(), r[5].to_string()), value);
    }
    out
}

#[test]
fn every_kind_gets_its_metrics_from_the_folder_alone() {
    let dir = tempfile::tempdir().unwrap();
    let m = report(dir.path());
    let get = |e: &str, c: &str, conv: &str, metric: &str| {
        *m.get(&(e.into(), c.into(), conv.into(), metric.into()))
            .unwrap_or_else(|| panic!("{e} {c} {conv} {metric} missing from {m:?}"))
    };
    // Multi-task, weak (phase steps, [0, 100]): jumpstart 20 - baseline(0) 0 = 20; asymptotic
    // 40 - baseline(100) 10 = 30; threshold 0.5 * baseline's last 20 = 10, reached at step 0;
    // area (20 + 30) / 2 * 50 + (30 + 40) / 2 * 50 = 3000.
    assert_eq!(get("mt", "transfer", "weak", "jumpstart"), Some(20.0));
    assert_eq!(get("mt", "transfer", "weak", "asymptotic"), Some(30.0));
    assert_eq!(get("mt", "transfer", "weak", "threshold"), Some(10.0));
    assert_eq!(get("mt", "transfer", "weak", "time_to_threshold"), Some(0.0));
    assert_eq!(get("mt", "transfer", "weak", "area"), Some(3000.0));
    // Strong (source steps counted, [100, 200]): jumpstart 20 - baseline(100) 10 = 10;
    // asymptotic 40 - baseline(200) 20 = 20; the threshold is reached at global step 100.
    assert_eq!(get("mt", "transfer", "strong", "jumpstart"), Some(10.0));
    assert_eq!(get("mt", "transfer", "strong", "asymptotic"), Some(20.0));
    assert_eq!(get("mt", "transfer", "strong", "time_to_threshold"), Some(100.0));
    // Dynamics change against the threshold 15: jumpstart 5 - 15 = -10, asymptotic 25 - 15 =
    // 10, back at 15 after 50 steps (150 counting the pre-change steps); the scratch run
    // (paired by role) never reaches 15.
    assert_eq!(get("dc", "heavier", "weak", "threshold"), Some(15.0));
    assert_eq!(get("dc", "heavier", "weak", "jumpstart"), Some(-10.0));
    assert_eq!(get("dc", "heavier", "weak", "asymptotic"), Some(10.0));
    assert_eq!(get("dc", "heavier", "weak", "time_to_threshold"), Some(50.0));
    assert_eq!(get("dc", "heavier", "strong", "time_to_threshold"), Some(150.0));
    assert_eq!(get("dc", "heavier", "weak", "reference_time_to_threshold"), None);
    // Area above the threshold: (5-15 + 15-15) / 2 * 50 + (0 + 10) / 2 * 50 = -250 + 250 = 0.
    assert_eq!(get("dc", "heavier", "weak", "area"), Some(0.0));
    // Baseline and chain: their own last phase. Baseline: first 1, last 3, area (1 + 3) / 2 * 10.
    assert_eq!(get("bl", "baseline", "final", "jumpstart"), Some(1.0));
    assert_eq!(get("bl", "baseline", "final", "asymptotic"), Some(3.0));
    assert_eq!(get("bl", "baseline", "final", "area"), Some(20.0));
    // Chain: phase b, first 4, last 6, area (4 + 6) / 2 * 10 = 50.
    assert_eq!(get("ch", "chain", "final", "jumpstart"), Some(4.0));
    assert_eq!(get("ch", "chain", "final", "asymptotic"), Some(6.0));
    assert_eq!(get("ch", "chain", "final", "area"), Some(50.0));
    // The references get their own final metrics.
    assert_eq!(get("dc", "from scratch", "final", "asymptotic"), Some(10.0));
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    for exp in ["mt", "dc", "bl", "ch"] {
        assert!(
            html.contains(&format!("Experiment <code>{exp}</code>")) || html.contains(exp),
            "{exp}"
        );
        assert!(dir.path().join(format!("plots/{exp}_curves.png")).exists(), "{exp} curves");
    }
    assert!(
        dir.path().join("plots/mt_metrics.svg").exists()
            && dir.path().join("plots/dc_metrics.svg").exists()
    );
    // The page shows no Markdown: inline code is <code>, the versions are words.
    assert!(!html.contains('`'), "a backtick on the page");
    assert!(html.contains("versions: gymnasium_models 1.2.2, mujoco 3.17.0"), "versions line");
    // Steps are whole numbers: 50 steps to the threshold, not 50.0.
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    let dc = md.lines().find(|l| l.starts_with("| heavier | algo_a |")).expect("dc row");
    assert!(dc.contains("| 50 |") && !dc.contains("50.0"), "{dc}");
    // One colour per condition in every figure; the scratch reference takes its change's.
    let data = tb_report::ReportData::load(dir.path()).unwrap();
    let runs: Vec<&tb_report::RunData> = data.experiment_runs("dc").collect();
    let colors = tb_report::condition_colors(&data, &runs);
    assert_eq!((colors["heavier"], colors["from scratch"]), (0, 0), "{colors:?}");
}

#[test]
fn a_corrupt_status_fails_the_report_with_the_file_named() {
    let dir = tempfile::tempdir().unwrap();
    report(dir.path());
    std::fs::write(dir.path().join("nodes/post/status.json"), b"{ not json").unwrap();
    let e = tb_report::write_report(dir.path()).unwrap_err().to_string();
    assert!(e.contains("nodes/post/status.json"), "{e}");
}

#[test]
fn a_run_not_yet_evaluated_is_not_counted_and_links_no_files() {
    let dir = tempfile::tempdir().unwrap();
    report(dir.path());
    // The baseline experiment's one run has not started: no status, no evaluations.
    std::fs::remove_dir_all(dir.path().join("nodes/solo")).unwrap();
    let files = tb_report::write_report(dir.path()).unwrap();
    assert_eq!((files.runs, files.unfinished), (6, 1));
    let csv = std::fs::read_to_string(dir.path().join("metrics.csv")).unwrap();
    assert!(!csv.lines().any(|l| l.starts_with("bl,")), "a pending run has metric rows:\n{csv}");
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    // No aggregate row counts it (it used to say n = 1 with no value)...
    let bl = md.split("## Experiment `bl`").nth(1).unwrap().split("## Experiment").next().unwrap();
    assert!(bl.contains("No run of this experiment has an evaluation yet"), "{bl}");
    assert!(!bl.contains("| baseline | algo_a |"), "{bl}");
    // ...the Runs table lists it as pending, with no links to files it does not have...
    let row = md.lines().find(|l| l.starts_with("| `bl.r` |")).expect("bl.r in the Runs table");
    assert!(row.contains("pending") && row.ends_with("| – | – |"), "{row}");
    // ...and a run with evaluations keeps its links.
    let done = md.lines().find(|l| l.starts_with("| `ch.r` |")).unwrap();
    assert!(done.contains("[evals.csv](runs/ch.r/evals.csv)"), "{done}");
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert!(!html.contains("runs/bl.r/evals.csv") && html.contains("runs/ch.r/evals.csv"));
}
