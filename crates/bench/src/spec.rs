//! The experiment spec (TOML): parsed and validated whole before anything runs. Every problem
//! is reported with its line, field and the valid choices; unknown keys are errors.
//! The format is documented in docs/spec.md.

use std::path::Path;

use serde_json::{Map, Value};
use tb_agents::registry;
use tb_agents::AgentConfig;
use tb_results::settings::{Settings, STUCK_TOLERANCE_GONE};
use tb_results::{LoopConfig, MetricsConfig};

use crate::kinds::{self, AnyKind, ExperimentKind};
use crate::limits;
pub(crate) use crate::spec_check::join;
pub use crate::spec_check::{changes_text, Check, Table};
use crate::spec_lines::Lines;
use crate::BenchError;

mod claims;

pub use crate::kinds::detect_change::{default_watch, DETECTORS};
pub use tb_results::plan::{BufferMode, EnvRef, OptimizerMode, TransferSpec};

/// One experiment of a spec.
#[derive(Debug, Clone)]
pub struct Experiment {
    /// Unique name.
    pub name: String,
    /// What it does: one of the [`kinds`](crate::kinds).
    pub kind: Box<dyn AnyKind>,
}

impl PartialEq for Experiment {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name && self.kind.same(other.kind.as_ref())
    }
}

impl Experiment {
    /// The settings of this experiment if it is of kind `K`.
    pub fn get<K: ExperimentKind>(&self) -> Option<&K> {
        self.kind.as_any().downcast_ref()
    }
}

/// A validated spec.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    /// Name of the spec.
    pub name: String,
    /// The algorithms to run, each with its full config (defaults, then the common `[agent]`
    /// fields, then `[agent.NAME]`), typed and validated.
    pub agents: Vec<AgentConfig>,
    /// Algorithms trained outside transfer-bench (a researcher's own, in Python), whose runs
    /// the plan holds and `transfer_bench.Recorder` fills (`external_algorithms`).
    pub external: Vec<String>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Loop options.
    pub loop_config: LoopConfig,
    /// Experiments.
    pub experiments: Vec<Experiment>,
    /// Metric options of the report (`[report]`).
    pub report: MetricsConfig,
    /// What the report is to judge (`[[claim]]`).
    pub claims: Vec<tb_results::Claim>,
}

const TOP_KEYS: &[&str] = &[
    "name",
    "algorithms",
    "external_algorithms",
    "seeds",
    "agent",
    "loop",
    "report",
    "experiment",
    "claim",
];

impl Spec {
    /// Reads and validates a spec file.
    pub fn from_file(path: &Path) -> Result<Self, BenchError> {
        let text = std::fs::read_to_string(path).map_err(|e| BenchError::io(path, e))?;
        Self::parse_named(&text, &path.display().to_string())
    }

    /// Parses and validates spec text from `label` (a file, a preset), every problem named
    /// `label:line: message`.
    pub fn parse_named(text: &str, label: &str) -> Result<Self, BenchError> {
        Self::parse(text).map_err(|problems| {
            let list: Vec<String> = problems.iter().map(|p| format!("  {label}:{p}")).collect();
            BenchError::invalid(format!(
                "{label} has {} problem(s):\n{}",
                problems.len(),
                list.join("\n")
            ))
        })
    }

    /// Parses and validates spec text; on failure, every problem as `line: message`.
    pub fn parse(text: &str) -> Result<Self, Vec<String>> {
        let doc: Table = match text.parse() {
            Ok(d) => d,
            Err(e) => {
                return Err(vec![format!(
                    "{}: {}",
                    e.span().map_or(0, |s| 1 + text[..s.start].matches('\n').count()),
                    e.message()
                )])
            }
        };
        let lines = Lines::new(text);
        let mut c = Check { lines: &lines, problems: Vec::new(), layers: Vec::new() };
        c.keys(&doc, "", TOP_KEYS);
        let name = c.id(&doc, "", "name", None).unwrap_or_default();
        let algorithms = parse_algorithms(&mut c, doc.get("algorithms"));
        let external = parse_external(&mut c, doc.get("external_algorithms"));
        let seeds = parse_seeds(&mut c, doc.get("seeds"));
        let agents = parse_agent(&mut c, doc.get("agent"), &algorithms);
        check_layer_names(&mut c, &algorithms, &agents);
        let loop_config = parse_loop(&mut c, doc.get("loop"));
        check_eval_seeds(&mut c, &seeds, loop_config.eval_seed_offset);
        let report = parse_report(&mut c, doc.get("report"));
        let experiments = parse_experiments(&mut c, doc.get("experiment"));
        let algorithms: Vec<String> = agents
            .iter()
            .map(|a| a.algorithm().to_string())
            .chain(external.iter().cloned())
            .collect();
        let claims = claims::parse(&mut c, doc.get("claim"), &experiments, &algorithms);
        if c.problems.is_empty() {
            Ok(Spec { name, agents, external, seeds, loop_config, experiments, report, claims })
        } else {
            c.problems.sort_by_key(|(l, _)| *l);
            Err(c.problems.into_iter().map(|(l, m)| format!("{l}: {m}")).collect())
        }
    }
}

/// Each algorithm's layer names, from its config (or its defaults when the config has
/// problems), so that transfer patterns are checked against them.
fn check_layer_names(c: &mut Check, algorithms: &[&'static str], agents: &[AgentConfig]) {
    for name in algorithms {
        let config = match agents.iter().find(|a| a.algorithm() == *name) {
            Some(a) => a.clone(),
            None => match registry::find(name) {
                Ok(e) => e.default_config(),
                Err(_) => continue,
            },
        };
        match config.layer_names() {
            Ok(names) => c.layers.push((config.algorithm(), names)),
            Err(e) => c.problem("agent", format!("{name}: {e}")),
        }
    }
}

/// A run's evaluation episodes start from seed + eval_seed_offset: that must not be another
/// run's training seed, or the evaluation replays that run's first episode.
fn check_eval_seeds(c: &mut Check, seeds: &[u64], offset: u64) {
    if offset > limits::MAX_SEED {
        c.problem(
            "loop.eval_seed_offset",
            format!("`{offset}`: at most 2^52 = {}", limits::MAX_SEED),
        );
    } else if let Some((a, b)) =
        seeds.iter().find_map(|&a| seeds.iter().find(|&&b| b == a + offset).map(|&b| (a, b)))
    {
        let max = seeds.iter().max().copied().unwrap_or(0);
        let at = if c.lines.get("loop.eval_seed_offset").is_some() {
            "loop.eval_seed_offset"
        } else {
            "seeds"
        };
        c.problem(
            at,
            format!(
                "eval_seed_offset = {offset}: seed {a}'s evaluations would use seed {b}, {}; set `[loop] eval_seed_offset` above {max} (the largest seed)",
                if a == b { "its own training seed" } else { "which another run trains with" }
            ),
        );
    }
}

fn parse_report(c: &mut Check, v: Option<&toml::Value>) -> MetricsConfig {
    let mut v = v.cloned();
    if let Some(t) = v.as_mut().and_then(toml::Value::as_table_mut) {
        if t.remove("stuck_tolerance").is_some() {
            c.problem("report", STUCK_TOLERANCE_GONE);
        }
    }
    match v.map(toml::Value::try_into::<MetricsConfig>) {
        None => Default::default(),
        Some(Ok(r)) => {
            for p in r.problems() {
                c.problem("report", p);
            }
            r
        }
        Some(Err(e)) => {
            c.problem(
                "report",
                format!("{}; fields: {}", e.message(), MetricsConfig::field_list()),
            );
            Default::default()
        }
    }
}

fn parse_experiments(c: &mut Check, v: Option<&toml::Value>) -> Vec<Experiment> {
    let mut experiments = Vec::new();
    match v {
        None => c.problem("experiment", "missing: add at least one [[experiment]] table"),
        Some(toml::Value::Array(items)) => {
            let mut names: Vec<&str> = Vec::new();
            for (i, item) in items.iter().enumerate() {
                let path = format!("experiment[{i}]");
                match item.as_table() {
                    Some(t) => {
                        if let Some(name) = t.get("name").and_then(toml::Value::as_str) {
                            if names.contains(&name) {
                                c.problem(
                                    &join(&path, "name"),
                                    format!("`{name}` is used by another experiment"),
                                );
                            }
                            names.push(name);
                        }
                        if let Some(e) = parse_experiment(c, t, &path) {
                            experiments.push(e);
                        }
                    }
                    None => c.problem(&path, "expected a table ([[experiment]])"),
                }
            }
        }
        Some(_) => c.problem("experiment", "expected [[experiment]] tables"),
    }
    experiments
}

fn parse_algorithms(c: &mut Check, v: Option<&toml::Value>) -> Vec<&'static str> {
    let valid = registry::names().join(", ");
    // Without `algorithms`, the paper's two (a spec's runs never change when one is added).
    let Some(v) = v else {
        return vec!["td3", "ddpg"];
    };
    let Some(items) = v.as_array() else {
        c.problem(
            "algorithms",
            format!("expected an array, e.g. [\"td3\", \"ddpg\"]; valid: {valid}"),
        );
        return Vec::new();
    };
    let mut out = Vec::new();
    for (i, a) in items.iter().enumerate() {
        match a.as_str().map(registry::find) {
            Some(Ok(e)) if !out.contains(&e.name()) => out.push(e.name()),
            Some(Ok(_)) => c.problem(&format!("algorithms[{i}]"), "listed twice"),
            _ => c.problem(
                &format!("algorithms[{i}]"),
                format!("`{a}` is not an algorithm; valid: {valid}"),
            ),
        }
    }
    if out.is_empty() && c.problems.is_empty() {
        c.problem("algorithms", format!("empty; valid: {valid}"));
    }
    out
}

/// `external_algorithms = ["my_sac"]`: names of the researcher's own algorithms (up to 64
/// lowercase letters, digits, `_`; not a registered algorithm's name).
fn parse_external(c: &mut Check, v: Option<&toml::Value>) -> Vec<String> {
    let Some(v) = v else {
        return Vec::new();
    };
    let Some(items) = v.as_array() else {
        c.problem("external_algorithms", "expected an array of names, e.g. [\"my_sac\"]");
        return Vec::new();
    };
    let mut out: Vec<String> = Vec::new();
    for (i, a) in items.iter().enumerate() {
        let path = format!("external_algorithms[{i}]");
        let Some(name) = a.as_str() else {
            c.problem(&path, "expected a string");
            continue;
        };
        let well_formed = name.starts_with(|ch: char| ch.is_ascii_lowercase())
            && name.len() <= tb_util::id::MAX_LEN
            && name.chars().all(|ch| ch.is_ascii_lowercase() || ch.is_ascii_digit() || ch == '_');
        if !well_formed {
            c.problem(
                &path,
                format!(
                    "`{}`: use 1 to {} lowercase letters, digits and `_`, starting with a letter",
                    name.escape_debug(),
                    tb_util::id::MAX_LEN
                ),
            );
        } else if registry::find(name).is_ok() {
            c.problem(&path, format!("`{name}` is a built-in algorithm; list it in `algorithms`, or give yours another name"));
        } else if out.iter().any(|o| o == name) {
            c.problem(&path, "listed twice");
        } else {
            out.push(name.to_string());
        }
    }
    out
}

fn parse_seeds(c: &mut Check, v: Option<&toml::Value>) -> Vec<u64> {
    match v {
        None => vec![0, 1, 2],
        Some(toml::Value::Integer(n)) if *n > limits::MAX_SEEDS as i64 => {
            c.problem("seeds", format!("`{n}`: at most {} seeds per spec", limits::MAX_SEEDS));
            Vec::new()
        }
        Some(toml::Value::Array(items)) if items.len() > limits::MAX_SEEDS => {
            c.problem(
                "seeds",
                format!("{} seeds: at most {} per spec", items.len(), limits::MAX_SEEDS),
            );
            Vec::new()
        }
        Some(toml::Value::Integer(n)) if *n > 0 => (0..*n as u64).collect(),
        Some(toml::Value::Array(items)) if !items.is_empty() => {
            let mut out = Vec::new();
            for (i, s) in items.iter().enumerate() {
                match s.as_integer() {
                    Some(n) if n as u64 > limits::MAX_SEED => c.problem(
                        &format!("seeds[{i}]"),
                        format!("`{n}`: seeds go up to 2^52 = {}", limits::MAX_SEED),
                    ),
                    Some(n) if n >= 0 && !out.contains(&(n as u64)) => out.push(n as u64),
                    _ => c.problem(
                        &format!("seeds[{i}]"),
                        format!("`{s}`: seeds are distinct non-negative integers"),
                    ),
                }
            }
            out
        }
        Some(v) => {
            c.problem(
                "seeds",
                format!("`{v}`: expected a count (3 means seeds 0, 1, 2) or a list of seeds"),
            );
            Vec::new()
        }
    }
}

/// Whether `v` holds no NaN or infinite float (TOML has them, JSON does not, and serde would
/// then report a null without the field); a problem at `path` when it does.
fn finite(c: &mut Check, path: &str, v: &toml::Value) -> bool {
    let ok = match v {
        toml::Value::Float(f) => f.is_finite(),
        toml::Value::Array(a) => {
            a.iter().all(|x| !matches!(x, toml::Value::Float(f) if !f.is_finite()))
        }
        _ => true,
    };
    if !ok {
        c.problem(path, format!("`{v}`: give a finite number"));
    }
    ok
}

fn to_json(v: &toml::Value) -> Value {
    serde_json::to_value(v).expect("TOML is JSON")
}

/// The config of each algorithm: its defaults, the common `[agent]` fields, then its own
/// `[agent.NAME]` table. Unknown fields point at their line and list the valid ones.
fn parse_agent(
    c: &mut Check,
    v: Option<&toml::Value>,
    algorithms: &[&'static str],
) -> Vec<AgentConfig> {
    let mut common = Map::new();
    let mut per: Vec<(String, Map<String, Value>)> = Vec::new();
    if let Some(v) = v {
        let Some(t) = v.as_table() else {
            c.problem("agent", "expected a table of agent config fields");
            return Vec::new();
        };
        for (k, v) in t {
            match (registry::find(k), v.as_table()) {
                (Ok(_), Some(_)) if !algorithms.contains(&k.as_str()) => c.problem(
                    &format!("agent.{k}"),
                    format!(
                        "`{k}` is not in `algorithms` ({}): add it there, or remove this table",
                        algorithms.join(", ")
                    ),
                ),
                (Ok(_), Some(sub)) => {
                    let mut fields = Map::new();
                    for (f, v) in sub {
                        if finite(c, &format!("agent.{k}.{f}"), v) {
                            fields.insert(f.clone(), to_json(v));
                        }
                    }
                    per.push((k.clone(), fields));
                }
                (Err(_), Some(_)) => c.problem(
                    &format!("agent.{k}"),
                    format!(
                        "`[agent.{k}]`: `{k}` is not an algorithm; valid: {}",
                        registry::names().join(", ")
                    ),
                ),
                _ => {
                    if finite(c, &format!("agent.{k}"), v) {
                        common.insert(k.clone(), to_json(v));
                    }
                }
            }
        }
    }
    let mut out = Vec::new();
    for &a in algorithms {
        let Ok(entry) = registry::find(a) else {
            continue;
        };
        let fields = entry.fields();
        let valid: Vec<&str> = fields.iter().map(|f| f.0).collect();
        let own = per.iter().find(|(n, _)| n == a).map(|p| p.1.clone()).unwrap_or_default();
        let mut unknown = false;
        for (k, section) in common
            .keys()
            .map(|k| (k, "agent".to_string()))
            .chain(own.keys().map(|k| (k, format!("agent.{a}"))))
        {
            if !valid.contains(&k.as_str()) {
                c.problem(
                    &format!("{section}.{k}"),
                    format!("unknown {a} config field; valid: {}", valid.join(", ")),
                );
                unknown = true;
            }
        }
        let mut m = common.clone();
        m.extend(own);
        if !unknown {
            match AgentConfig::parse(a, &m) {
                Ok(config) => out.push(config),
                Err(e) => c.problem(&format!("agent.{a}"), e.to_string()),
            }
        }
    }
    out
}

fn parse_loop(c: &mut Check, v: Option<&toml::Value>) -> LoopConfig {
    let Some(v) = v else {
        return LoopConfig::default();
    };
    match v.clone().try_into::<LoopConfig>() {
        Ok(l) => {
            for p in l.problems() {
                c.problem("loop", p);
            }
            l
        }
        Err(e) => {
            c.problem("loop", format!("{}; fields: {}", e.message(), LoopConfig::field_list()));
            LoopConfig::default()
        }
    }
}

fn parse_experiment(c: &mut Check, t: &Table, path: &str) -> Option<Experiment> {
    // Names become file names (plots/NAME_curves.png), run ids and HTML ids.
    let name = c.id(t, path, "name", None);
    let kind = c.string(t, path, "kind", None)?;
    let Some(entry) = kinds::find(&kind) else {
        let valid = kinds::names().join(", ");
        c.problem(&join(path, "kind"), format!("`{kind}`; valid: {valid}"));
        return None;
    };
    let kind = entry.parse(c, t, path)?;
    Some(Experiment { name: name?, kind })
}
