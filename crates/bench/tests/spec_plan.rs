//! Spec parsing (valid presets, a corpus of invalid files with their messages) and plan
//! sharing (phases and training steps of every preset).

use std::path::{Path, PathBuf};

use tb_bench::plan::compile;
use tb_bench::spec::Spec;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn preset(name: &str) -> Spec {
    Spec::from_file(&root().join("experiments/paper").join(name))
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn invalid_specs_list_every_problem_with_line_field_and_choices() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/specs/bad");
    let expected = std::fs::read_to_string(dir.join("expected.txt")).unwrap();
    let mut checked = 0;
    for line in expected.lines().filter(|l| !l.starts_with('#') && !l.is_empty()) {
        let (file, needle) = line.split_once('\t').unwrap();
        let err = Spec::from_file(&dir.join(file)).expect_err(file).to_string();
        assert!(err.contains(needle), "{file}: expected `{needle}` in:\n{err}");
        assert!(err.contains(file), "the error names the file: {err}");
        checked += 1;
    }
    assert!(checked >= 15);
}

#[test]
fn presets_parse_and_share_source_training() {
    // (file, runs, nodes, steps with sharing, steps without)
    let cases = [
        ("fig2a.toml", 12, 18, 1_800_000, 1_800_000),
        ("fig2b.toml", 12, 18, 1_800_000, 1_800_000),
        // DDPG x 3 seeds: two transfer runs each (50k and 1M sources) and two baseline runs
        // that are the same training.
        (
            "fig3.toml",
            12,
            15,
            3 * (50_000 + 100_000 + 1_000_000 + 100_000 + 150_000),
            3 * (150_000 + 1_100_000 + 2 * 150_000),
        ),
        // 2 algorithms x 1 seed x 3 masses; the 50k before the change is trained once per algorithm.
        ("fig4a.toml", 6, 8, 2 * (50_000 + 3 * 50_000), 6 * 100_000),
        ("fig4b.toml", 6, 8, 2 * (50_000 + 3 * 50_000), 6 * 100_000),
        // The same with 5 seeds.
        ("fig4a-5seeds.toml", 30, 40, 10 * (50_000 + 3 * 50_000), 30 * 100_000),
        ("fig4b-5seeds.toml", 30, 40, 10 * (50_000 + 3 * 50_000), 30 * 100_000),
    ];
    for (file, runs, nodes, shared, unshared) in cases {
        let plan = compile(&preset(file), 1.0).unwrap().plan;
        assert_eq!(plan.runs.len(), runs, "{file} runs");
        assert_eq!(plan.nodes.len(), nodes, "{file} nodes");
        assert_eq!(plan.total_steps(), (shared, unshared), "{file} steps");
        for n in &plan.nodes {
            if let Some(p) = &n.parent {
                let pi = plan.nodes.iter().position(|x| &x.id == p).unwrap();
                let ni = plan.nodes.iter().position(|x| x.id == n.id).unwrap();
                assert!(pi < ni, "parents come first");
            }
        }
    }
}

#[test]
fn scale_multiplies_steps_intervals_and_start_steps() {
    let plan = compile(&preset("fig4a.toml"), 0.1).unwrap().plan;
    assert_eq!(plan.loop_config.eval_every, 500);
    assert_eq!(plan.loop_config.checkpoint_every, 1000);
    assert!(plan.nodes.iter().all(|n| n.steps == 5000));
    assert!(plan.nodes.iter().all(|n| n.agent["start_steps"] == 100));
    assert_ne!(plan.hash, compile(&preset("fig4a.toml"), 1.0).unwrap().plan.hash);
    assert!(compile(&preset("fig4a.toml"), 0.0).is_err());
}

#[test]
fn strong_transfer_offsets_count_source_steps() {
    let plan = compile(&preset("fig2a.toml"), 1.0).unwrap().plan;
    let run = plan.runs.iter().find(|r| r.condition == "transfer").unwrap();
    assert_eq!(run.phases[1].step_offset, 50_000);
    assert_eq!(run.phases[1].transfer_in.as_ref().unwrap().layers.as_str(), "l2");
}

#[test]
fn every_pattern_plan_accepts_transfers_and_every_rejection_names_what_exists() {
    let patterns = [
        "l1",
        "l2",
        "l3",
        "l9",
        "actor.l1",
        "actor.l3",
        "critic.l2",
        "critic1.l1",
        "critic2.l1",
        "critic_target.l2",
        "critic1_target.l2",
        "actor_target.l3",
        "policy.l1",
        "l2, actor.l3",
    ];
    let (mut accepted, mut rejected) = (0, 0);
    for algo in ["td3", "ddpg"] {
        for (src, dst) in [("Hopper-v5", "Walker2d-v5"), ("Hopper-v5", "Hopper-v5")] {
            for pat in patterns {
                let text = format!(
                    "name = \"p\"\nalgorithms = [\"{algo}\"]\nseeds = [0]\n[agent]\nhidden = [8, 8]\n\
                     [[experiment]]\nname = \"m\"\nkind = \"multi_task\"\nsource = \"{src}\"\n\
                     target = \"{dst}\"\nsource_steps = 10\ntarget_steps = 10\ntransfer = \"{pat}\"\n"
                );
                let compiled = Spec::parse(&text)
                    .map_err(|e| e.join("\n"))
                    .and_then(|s| compile(&s, 1.0).map_err(|e| e.to_string()));
                match compiled {
                    Ok(c) => {
                        // What plan accepted transfers between agents of the real sizes.
                        let agent = |env: &str| {
                            let e = tb_envs::make(env, &[]).unwrap();
                            let max = tb_bench::train::max_action(e.as_ref()).unwrap();
                            c.agent(algo)
                                .unwrap()
                                .build(e.observation_space().dim(), &max, 0)
                                .unwrap()
                        };
                        let (s, mut d) = (agent(src), agent(dst));
                        let opts = tb_agents::TransferOptions::parse(pat);
                        tb_agents::transfer_layers(s.as_ref(), d.as_mut(), &opts).unwrap_or_else(
                            |e| panic!("{algo} {src}->{dst} `{pat}` planned but: {e}"),
                        );
                        accepted += 1;
                    }
                    Err(e) => {
                        assert!(
                            e.contains("valid layers are: actor.l1")
                                || e.contains("does not match destination shape"),
                            "{algo} {src}->{dst} `{pat}` rejected without the valid names or shapes: {e}"
                        );
                        rejected += 1;
                    }
                }
            }
        }
    }
    // l1 between Hopper (11) and Walker2d (17) is a shape problem; critic2 is not DDPG's.
    assert!(accepted >= 20 && rejected >= 12, "accepted {accepted}, rejected {rejected}");
}

#[test]
fn suite_presets_plan_every_env_and_all_three_algorithms() {
    let dir = root().join("experiments/suite");
    let spec = |f: &str| Spec::from_file(&dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    // 8 envs x 2 changes x 3 algorithms x 3 seeds; the pre-change phase shared per env.
    let dynamics = compile(&spec("dynamics.toml"), 1.0).unwrap().plan;
    assert_eq!(dynamics.runs.len(), 8 * 2 * 3 * 3);
    assert_eq!(dynamics.nodes.len(), 8 * 3 * 3 * (1 + 2));
    let envs: std::collections::BTreeSet<&str> =
        dynamics.nodes.iter().map(|n| n.env.id.as_str()).collect();
    assert_eq!(envs.len(), tb_envs::env_ids().len());
    // 3 pairs x 3 algorithms x 3 seeds, each with its baseline.
    let multitask = compile(&spec("multitask.toml"), 1.0).unwrap().plan;
    assert_eq!(multitask.runs.len(), 3 * 3 * 3 * 2);
    assert!(multitask
        .runs
        .iter()
        .any(|r| r.algo == "sac" && r.agent["hidden"] == serde_json::json!([400, 300])));
}

#[test]
fn shards_of_every_preset_hold_whole_trees_once_and_are_balanced() {
    use std::collections::BTreeMap;
    use tb_bench::shard::{assign, trees, work, Shard};
    let mut files = Vec::new();
    for sub in ["experiments/paper", "experiments/suite"] {
        for e in std::fs::read_dir(root().join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    assert!(files.len() >= 7, "{files:?}");
    for f in files {
        let plan = compile(&Spec::from_file(&f).unwrap(), 1.0).unwrap().plan;
        let t = trees(&plan);
        // A node's parent and every phase of a run lie in the node's tree.
        let tree_of: BTreeMap<&str, usize> = t
            .iter()
            .enumerate()
            .flat_map(|(i, t)| t.nodes.iter().map(move |n| (n.as_str(), i)))
            .collect();
        assert_eq!(tree_of.len(), plan.nodes.len(), "{f:?}: every node in one tree");
        for n in &plan.nodes {
            if let Some(p) = &n.parent {
                assert_eq!(tree_of[p.as_str()], tree_of[n.id.as_str()], "{f:?}");
            }
        }
        for r in &plan.runs {
            let first = tree_of[r.phases[0].node.as_str()];
            assert!(r.phases.iter().all(|p| tree_of[p.node.as_str()] == first), "{f:?} {}", r.id);
        }
        for n in [1, 2, 3, t.len(), t.len() + 2] {
            let shards = assign(&plan, n);
            assert_eq!(shards.len(), n);
            let mut nodes = Vec::new();
            let mut runs = 0;
            for i in 0..n {
                let w = work(&plan, Shard::new(i, n).unwrap());
                nodes.extend(w.nodes);
                runs += w.runs.len();
            }
            nodes.sort();
            let mut all: Vec<String> = plan.nodes.iter().map(|n| n.id.clone()).collect();
            all.sort();
            assert_eq!(nodes, all, "{f:?} {n} shards: every node exactly once");
            assert_eq!(runs, plan.runs.len(), "{f:?} {n} shards: every run once");
            // Longest first: no shard exceeds another by more than the largest tree.
            let load: Vec<f64> = shards.iter().map(|s| s.iter().map(|t| t.cost_s).sum()).collect();
            let largest = t.iter().map(|t| t.cost_s).fold(0.0, f64::max);
            let (lo, hi) = load.iter().fold((f64::MAX, 0.0_f64), |(a, b), &x| (a.min(x), b.max(x)));
            assert!(hi - lo <= largest + 1e-9, "{f:?} {n}: loads {load:?}");
            assert_eq!(shards, assign(&plan, n), "deterministic");
        }
    }
}

#[test]
fn detect_presets_share_training_up_to_each_branch() {
    for (file, env) in
        [("pole_mass.toml", "InvertedPendulum-v5"), ("foot_length.toml", "Hopper-v5")]
    {
        let spec = Spec::from_file(&root().join("experiments/detect").join(file)).unwrap();
        let plan = compile(&spec, 1.0).unwrap().plan;
        // Per algorithm and seed: the oracle's 3 change runs, and 3 changes + 1 control for
        // each of the other four detectors.
        assert_eq!(plan.runs.len(), 2 * 5 * (3 + 4 * 4), "{file} runs");
        for algo in ["td3", "ddpg"] {
            for seed in 0..5 {
                let runs: Vec<_> =
                    plan.runs.iter().filter(|r| r.algo == algo && r.seed == seed).collect();
                let d = runs[0].detection.as_ref().unwrap();
                let c = d.change_step.unwrap();
                assert!((50_000..=100_000).contains(&c), "{file}: change at {c}");
                assert!(runs.iter().all(|r| r.detection.as_ref().unwrap().window_start == 50_000));
                // Every run of the seed starts from one `pre` node and changes at the same step.
                let pre = &runs[0].phases[0].node;
                assert!(runs.iter().all(|r| &r.phases[0].node == pre && r.phases[0].env.id == env));
                for r in &runs {
                    let d = r.detection.as_ref().unwrap();
                    let last = r.phases.last().unwrap();
                    assert_eq!(last.step_offset, c, "{}", r.id);
                    assert_eq!(d.end, c + 50_000);
                    assert_eq!(d.change_step.is_some(), last.name == "post");
                    assert_eq!(last.env.changes.is_empty(), last.name == "control");
                }
                // A detector's watch before the change is one node for its changes and control.
                for det in ["cusum", "mbcd", "bocpd", "page_hinkley"] {
                    let watches: std::collections::BTreeSet<_> = runs
                        .iter()
                        .filter(|r| r.detection.as_ref().unwrap().detector == det)
                        .map(|r| r.phases[1].node.clone())
                        .collect();
                    assert_eq!(watches.len(), 1, "{file} {algo} s{seed} {det}");
                }
            }
        }
        // The seeds' change steps differ (drawn per seed).
        let steps: std::collections::BTreeSet<_> =
            plan.runs.iter().filter_map(|r| r.detection.as_ref()?.change_step).collect();
        assert!(steps.len() > 1, "{file}: every seed changes at the same step");
    }
}
