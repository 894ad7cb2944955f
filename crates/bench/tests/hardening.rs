//! Hostile and careless specs: the cases a 316-case probe found (issue 20) as regression tests
//! with their expected messages, and a seeded fuzzer that mutates the presets and asserts that
//! `plan` (parse + compile) never panics, aborts, hangs or grows without bound.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use tb_bench::plan::compile;
use tb_bench::spec::Spec;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn preset(path: &str) -> String {
    std::fs::read_to_string(root().join("experiments").join(path)).unwrap()
}

/// Parses and compiles `text` at `scale`: the error text, or `None` when it is a valid plan.
fn plan_error(text: &str, scale: f64) -> Option<String> {
    match Spec::parse(text) {
        Err(problems) => Some(problems.join("\n")),
        Ok(spec) => compile(&spec, scale).err().map(|e| e.to_string()),
    }
}

/// Figure 4a with `from` replaced by `to` (which must occur).
fn fig4a_with(from: &str, to: &str) -> String {
    let text = preset("paper/fig4a.toml");
    assert!(text.contains(from), "fig4a.toml has no `{from}`");
    text.replacen(from, to, 1)
}

/// The fig4a preset with a table inserted before its experiment.
fn fig4a_plus(table: &str) -> String {
    fig4a_with("[[experiment]]", &format!("{table}\n\n[[experiment]]"))
}

#[test]
fn the_probes_cases_get_clear_errors_before_training() {
    let chain = |phase: &str, second: &str| {
        format!(
            "name = \"c\"\nalgorithms = [\"td3\"]\nseeds = 1\n[[experiment]]\nname = \"ch\"\nkind = \"chain\"\n\
             [[experiment.phases]]\nkind = \"train\"\nname = \"{phase}\"\nenv = \"InvertedPendulum-v5\"\nsteps = 1000\n\
             [[experiment.phases]]\nkind = \"transfer\"\nlayers = \"l1\"\n\
             [[experiment.phases]]\nkind = \"train\"\nname = \"{second}\"\nenv = \"InvertedPendulum-v5\"\nsteps = 1000\n"
        )
    };
    let name = "a name becomes a path; use 1 to 64 of the characters";
    // (case, spec text, scale, expected part of the error)
    let cases: Vec<(&str, String, f64, &str)> = vec![
        ("name ..", fig4a_with("name = \"fig4a\"", "name = \"..\""), 1.0, name),
        ("name absolute", fig4a_with("name = \"fig4a\"", "name = \"/abs/path\""), 1.0, name),
        ("name ../escape", fig4a_with("name = \"fig4a\"", "name = \"../escape\""), 1.0, name),
        ("name empty", fig4a_with("name = \"fig4a\"", "name = \"\""), 1.0, name),
        ("name .", fig4a_with("name = \"fig4a\"", "name = \".\""), 1.0, name),
        ("name a/b", fig4a_with("name = \"fig4a\"", "name = \"a/b\""), 1.0, name),
        ("name newline", fig4a_with("name = \"fig4a\"", "name = \"a\\nb\""), 1.0, "`a\\nb`"),
        ("experiment ../x", fig4a_with("name = \"pole_mass\"", "name = \"../x\""), 1.0, name),
        ("phase escape", chain("../../../../X", "p2"), 1.0, name),
        ("two phases p", chain("p", "p"), 1.0, "`p` names another phase of this chain"),
        (
            "hidden 1e8",
            fig4a_plus("[agent]\nhidden = [100000000, 100000000]"),
            1.0,
            "at most 16 layers of at most 16384 units each",
        ),
        ("seeds 1e8", fig4a_with("seeds = 1", "seeds = 100000000"), 1.0, "at most 1000 seeds"),
        (
            "negative mass",
            fig4a_with("\"pole.mass*=2.5\"", "\"pole.mass+=-100\""),
            1.0,
            "must stay positive",
        ),
        (
            "tiny mass",
            fig4a_with("\"pole.mass*=2.5\"", "\"pole.mass*=1e-300\""),
            1.0,
            "mass and inertia of moving bodies must be larger than mjMINVAL",
        ),
        (
            "empty range",
            fig4a_with("\"pole.mass*=2.5\"", "\"joint:hinge.range[0]=100\""),
            1.0,
            "range[0] should be smaller than range[1]",
        ),
        (
            "huge gravity",
            fig4a_with("\"pole.mass*=2.5\"", "\"gravity=-1e30\""),
            1.0,
            "the physics is unstable",
        ),
        (
            "timestep 10",
            fig4a_with("\"pole.mass*=2.5\"", "\"option.timestep=10\""),
            1.0,
            "the physics is unstable",
        ),
        (
            "scale 1e300",
            preset("paper/fig4a.toml"),
            1e300,
            "--scale 1e300: must be a number in (0, 1000]",
        ),
        (
            "pre_steps i64::MAX",
            fig4a_with("pre_steps = 50_000", "pre_steps = 9223372036854775807"),
            1.0,
            "over the limit of 1000000000 env steps per phase",
        ),
        (
            "threshold_k 1e5",
            fig4a_with("threshold_k = 3", "threshold_k = 100000"),
            1.0,
            "threshold_k = 100000, but the phase before the change has 11 evaluations",
        ),
        (
            "eval_episodes 1e8",
            fig4a_plus("[loop]\neval_episodes = 100000000"),
            1.0,
            "eval_episodes = 100000000 is over the limit of 10000",
        ),
        (
            "threshold_fraction < 0",
            fig4a_plus("[report]\nthreshold_fraction = -0.5"),
            1.0,
            "threshold_fraction must be a number >= 0",
        ),
        (
            "[agent.sac] unused",
            fig4a_plus("[agent.sac]\nalpha = 0.2"),
            1.0,
            "`sac` is not in `algorithms` (td3, ddpg): add it there, or remove this table",
        ),
        (
            "changes [[]]",
            fig4a_with("changes = [", "changes = [[], "),
            1.0,
            "an empty list of changes",
        ),
        (
            "seeds collide with evaluation seeds",
            fig4a_with("seeds = 1", "seeds = [0, 100]"),
            1.0,
            "seed 0's evaluations would use seed 100, which another run trains with",
        ),
        (
            "actor_lr nan",
            fig4a_plus("[agent]\nactor_lr = nan"),
            1.0,
            "`agent.actor_lr`: `nan`: give a finite number",
        ),
        (
            "[agent.ppo]",
            fig4a_plus("[agent.ppo]\nx = 1"),
            1.0,
            "`ppo` is not an algorithm; valid: td3, ddpg, sac",
        ),
        (
            "duplicate change",
            fig4a_with("\"pole.mass*=3\"", "\"pole.mass*=2.5\""),
            1.0,
            "12: `experiment[0].changes[1]`: the same changes as `experiment[0].changes[0]`",
        ),
    ];
    let mut failures = Vec::new();
    for (case, text, scale, expected) in &cases {
        match plan_error(text, *scale) {
            Some(e) if e.contains(expected) => {}
            Some(e) => failures.push(format!("{case}: expected `{expected}` in:\n{e}")),
            None => failures.push(format!("{case}: accepted")),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn listing_layers_allocates_no_full_size_network() {
    // 16384 x 16384 weights per layer would take a GiB each; `plan` must not build them.
    let text = fig4a_plus("[agent]\nhidden = [16384, 16384, 16384]");
    let start = Instant::now();
    assert_eq!(plan_error(&text, 1.0), None);
    assert!(start.elapsed() < Duration::from_secs(5), "plan took {:?}", start.elapsed());
    assert!(peak_rss_mib() < 1024, "peak RSS {} MiB", peak_rss_mib());
}

/// The process's peak resident memory, MiB (Linux).
fn peak_rss_mib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        .map_or(0, |kb| kb / 1024)
}

/// A small seeded generator (xorshift64*), so that a failing case is reproducible from its
/// number alone.
struct Gen(u64);

impl Gen {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[(self.next() % items.len() as u64) as usize]
    }
}

/// Values a careless or hostile user might write anywhere.
const VALUES: &[&str] = &[
    "0",
    "-1",
    "1",
    "3",
    "9223372036854775807",
    "-9223372036854775808",
    "1e300",
    "-1e300",
    "nan",
    "inf",
    "0.5",
    "\"\"",
    "\"..\"",
    "\"../../x\"",
    "\"/tmp/x\"",
    "\"a\\nb\"",
    "\"td3\"",
    "\"l1,l2\"",
    "\"actor.l9\"",
    "\"*\"",
    "\"pole.mass*=3\"",
    "true",
    "[]",
    "[[]]",
    "[0, 0]",
    "[100000000, 100000000]",
    "[\"pole.mass*=0\"]",
    "[\"gravity=-1e30\"]",
    "[\"option.timestep=10\"]",
    "[\"foot.length*=-1\"]",
    "[\"geom:nope.size[0]*=2\"]",
    "[\"pole.mass*=1e-300\", \"pole.mass*=2\"]",
    "{ }",
    "{ x = 1 }",
];

/// Keys worth setting, at the top level, in `[agent]`, `[loop]`, `[report]` and the first
/// experiment.
const KEYS: &[&str] = &[
    "name",
    "algorithms",
    "seeds",
    "external_algorithms",
    "agent.hidden",
    "agent.batch_size",
    "agent.actor_lr",
    "agent.start_steps",
    "agent.buffer_capacity",
    "agent.td3",
    "agent.ddpg",
    "agent.sac",
    "agent.ppo",
    "loop.eval_every",
    "loop.eval_episodes",
    "loop.checkpoint_every",
    "loop.eval_seed_offset",
    "loop.log_every",
    "loop.updates",
    "report.asymptote_k",
    "report.threshold_fraction",
    "report.threshold",
    "report.bootstrap_reps",
    "experiment.name",
    "experiment.kind",
    "experiment.env",
    "experiment.source",
    "experiment.target",
    "experiment.changes",
    "experiment.base_changes",
    "experiment.pre_steps",
    "experiment.post_steps",
    "experiment.source_steps",
    "experiment.target_steps",
    "experiment.baseline_steps",
    "experiment.transfer",
    "experiment.threshold_k",
    "experiment.buffer",
    "experiment.optimizer",
    "experiment.detector",
    "experiment.change_at",
];

/// One mutation of `doc`: a key set to a value, or removed.
fn mutate(g: &mut Gen, doc: &mut toml::Table) {
    let key = *g.pick(KEYS);
    let (table, leaf) = match key.split_once('.') {
        None => (Some(&mut *doc), key),
        Some(("experiment", leaf)) => {
            let t = doc
                .get_mut("experiment")
                .and_then(|e| e.as_array_mut())
                .and_then(|a| a.first_mut())
                .and_then(|e| e.as_table_mut());
            (t, leaf)
        }
        Some((section, leaf)) => {
            let t = doc
                .entry(section)
                .or_insert_with(|| toml::Value::Table(Default::default()))
                .as_table_mut();
            (t, leaf)
        }
    };
    let Some(table) = table else { return };
    if g.next().is_multiple_of(8) {
        table.remove(leaf);
        return;
    }
    let text = format!("v = {}", g.pick(VALUES));
    if let Ok(mut v) = text.parse::<toml::Table>() {
        if let Some(value) = v.remove("v") {
            table.insert(leaf.to_string(), value);
        }
    }
}

#[test]
fn a_seeded_fuzzer_of_the_presets_never_panics_hangs_or_grows() {
    let presets: Vec<String> = [
        "paper/fig2a.toml",
        "paper/fig2b.toml",
        "paper/fig3.toml",
        "paper/fig4a.toml",
        "paper/fig4b.toml",
        "detect/pole_mass.toml",
        "detect/foot_length.toml",
        "suite/dynamics.toml",
        "suite/multitask.toml",
    ]
    .iter()
    .map(|p| preset(p))
    .collect();
    let cases: u64 =
        std::env::var("TB_FUZZ_CASES").ok().and_then(|n| n.parse().ok()).unwrap_or(3000);
    let scales = [1.0, 0.01, 0.001, 1000.0, 1e-9];
    let start = Instant::now();
    let mut rejected = 0;
    for case in 0..cases {
        let mut g = Gen(0x9E37_79B9_7F4A_7C15 ^ (case + 1));
        let mut doc: toml::Table = g.pick(&presets).parse().unwrap();
        for _ in 0..1 + g.next() % 3 {
            mutate(&mut g, &mut doc);
        }
        let text = toml::to_string(&doc).unwrap();
        let scale = *g.pick(&scales);
        if std::env::var_os("TB_FUZZ_SHOW").is_some() {
            eprintln!("case {case} scale {scale}:\n{text}");
        }
        let t = Instant::now();
        let result = std::panic::catch_unwind(|| plan_error(&text, scale));
        let took = t.elapsed();
        match result {
            Ok(Some(e)) => {
                rejected += 1;
                assert!(!e.trim().is_empty(), "case {case}: an empty error for:\n{text}");
            }
            Ok(None) => {}
            Err(_) => panic!("case {case} (scale {scale}) panicked on:\n{text}"),
        }
        assert!(took < Duration::from_secs(2), "case {case} took {took:?}:\n{text}");
    }
    let rss = peak_rss_mib();
    eprintln!(
        "{cases} mutated specs in {:.1}s, {rejected} rejected with an error, peak RSS {rss} MiB",
        start.elapsed().as_secs_f64()
    );
    assert!(rejected > cases / 4, "most mutations should be caught: {rejected} of {cases}");
    assert!(rss < 1024, "peak RSS {rss} MiB");
}
