//! The experiment spec (TOML): parsed and validated whole before anything runs. Every problem
//! is reported with its line, field and the valid choices; unknown keys are errors.
//! The format is documented in docs/spec.md.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use tb_agents::registry;
use tb_agents::transfer::{select_layers, split_patterns};
use tb_agents::AgentConfig;
use tb_envs::Change;
use tb_results::settings::{Settings, STUCK_TOLERANCE_GONE};

use crate::limits;
use crate::spec_lines::Lines;

mod claims;
mod detect;
use crate::BenchError;
pub use detect::{default_watch, DetectChange, DETECTORS};
use tb_results::{LoopConfig, MetricsConfig};

pub use tb_results::plan::{BufferMode, EnvRef, OptimizerMode, TransferSpec};

/// Changes in canonical form joined with `;`.
pub fn changes_text(changes: &[Change]) -> String {
    changes.iter().map(ToString::to_string).collect::<Vec<_>>().join(";")
}

/// One phase of a `chain` experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ChainPhase {
    /// Train on an env.
    Train {
        /// Phase name.
        name: String,
        /// The env.
        env: EnvRef,
        /// Env steps.
        steps: u64,
    },
    /// Copy layers into a fresh agent for the next train phase.
    Transfer(TransferSpec),
}

/// What an experiment does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ExperimentKind {
    /// Train from scratch.
    Baseline {
        /// The env.
        env: EnvRef,
        /// Env steps.
        steps: u64,
    },
    /// Source task, transfer, target task; plus a from-scratch baseline on the target.
    MultiTask {
        /// Source env.
        source: EnvRef,
        /// Target env.
        target: EnvRef,
        /// Steps on the source.
        source_steps: u64,
        /// Steps on the target after the transfer.
        target_steps: u64,
        /// The transfer.
        transfer: TransferSpec,
        /// Steps of the baseline on the target (0: none).
        baseline_steps: u64,
    },
    /// Train, change the physics, transfer, train on.
    DynamicsChange {
        /// Env (with base changes) before the change.
        env: EnvRef,
        /// Alternative change lists, one run each.
        alternatives: Vec<Vec<Change>>,
        /// Steps before the change.
        pre_steps: u64,
        /// Steps after.
        post_steps: u64,
        /// The transfer.
        transfer: TransferSpec,
        /// Threshold = mean of the last k evaluations before the change.
        threshold_k: usize,
        /// Also train from scratch on each changed env for `post_steps`.
        baseline: bool,
    },
    /// Explicit phases.
    Chain {
        /// Phases in order; starts with a train phase.
        phases: Vec<ChainPhase>,
    },
    /// Train, change the physics at a step the agent is not told, detect it, transfer.
    DetectChange(DetectChange),
}

/// One experiment of a spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Experiment {
    /// Unique name.
    pub name: String,
    /// What it does.
    pub kind: ExperimentKind,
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

/// Collects problems while walking the document.
struct Check<'a> {
    lines: &'a Lines,
    problems: Vec<(usize, String)>,
    /// (algorithm, its layer names), to check transfer patterns against.
    layers: Vec<(&'static str, Vec<String>)>,
}

type Table = toml::Table;

impl Check<'_> {
    fn problem(&mut self, path: &str, msg: impl Into<String>) {
        let line = self.lines.get(path).unwrap_or(0);
        self.problems.push((line, format!("`{path}`: {}", msg.into())));
    }

    fn keys(&mut self, t: &Table, path: &str, valid: &[&str]) {
        for k in t.keys() {
            if !valid.contains(&k.as_str()) {
                let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                self.problem(&p, format!("unknown key; valid keys here: {}", valid.join(", ")));
            }
        }
    }

    fn string(
        &mut self,
        t: &Table,
        path: &str,
        key: &str,
        default: Option<&str>,
    ) -> Option<String> {
        let p = join(path, key);
        match t.get(key) {
            None => match default {
                Some(d) => Some(d.to_string()),
                None => {
                    self.problem(&p, "missing (required)");
                    None
                }
            },
            Some(toml::Value::String(s)) => Some(s.clone()),
            Some(v) => {
                self.problem(&p, format!("expected a string, found {}", v.type_str()));
                None
            }
        }
    }

    /// A required string that becomes a path (see [`tb_util::id`]).
    fn id(&mut self, t: &Table, path: &str, key: &str, default: Option<&str>) -> Option<String> {
        let name = self.string(t, path, key, default)?;
        match tb_util::id::check(&name) {
            Ok(()) => Some(name),
            Err(e) => {
                self.problem(&join(path, key), e);
                None
            }
        }
    }

    /// A count of env steps: at least 1 (a phase of 0 steps, e.g. a transfer from an
    /// untrained source, is almost surely a typo), or 0 where `zero_means` says what it means.
    fn steps(
        &mut self,
        t: &Table,
        path: &str,
        key: &str,
        default: Option<u64>,
        zero_means: Option<&str>,
    ) -> Option<u64> {
        let p = join(path, key);
        match t.get(key) {
            None if default.is_some() => default,
            None => {
                self.problem(&p, "missing (required): a number of env steps");
                None
            }
            Some(toml::Value::Integer(0)) if zero_means.is_some() => Some(0),
            Some(toml::Value::Integer(n)) if *n >= 1 => match limits::check_steps(key, *n as u64) {
                Ok(()) => Some(*n as u64),
                Err(e) => {
                    self.problem(&p, e);
                    None
                }
            },
            Some(v) => {
                let zero = zero_means.map_or(String::new(), |m| format!(" (or 0: {m})"));
                self.problem(&p, format!("expected a positive integer{zero}, found {v}"));
                None
            }
        }
    }

    fn boolean(&mut self, t: &Table, path: &str, key: &str, default: bool) -> bool {
        match t.get(key) {
            None => default,
            Some(toml::Value::Boolean(b)) => *b,
            Some(v) => {
                self.problem(&join(path, key), format!("expected true or false, found {v}"));
                default
            }
        }
    }

    fn env(&mut self, t: &Table, path: &str, key: &str, changes_key: &str) -> Option<EnvRef> {
        let id = self.string(t, path, key, None)?;
        let changes = self.change_list(t.get(changes_key), &join(path, changes_key))?;
        self.check_env(&id, &changes, &join(path, key), &join(path, changes_key))
    }

    /// Checks env `id` with `changes`; env problems point at `path`, change problems at
    /// `changes_path`.
    fn check_env(
        &mut self,
        id: &str,
        changes: &[Change],
        path: &str,
        changes_path: &str,
    ) -> Option<EnvRef> {
        // Compiling and stepping the model catches what only MuJoCo can tell (a negative mass,
        // an empty range, unstable physics) before any training.
        let checked = tb_envs::validate(id, changes).and_then(|()| physics(id, changes));
        match checked {
            Ok(()) => Some(EnvRef {
                id: id.to_string(),
                changes: changes.iter().map(ToString::to_string).collect(),
            }),
            Err(e) => {
                let at = if matches!(
                    e,
                    tb_envs::EnvError::InvalidChanges { .. }
                        | tb_envs::EnvError::GymChanges { .. }
                        | tb_envs::EnvError::Mujoco { .. }
                        | tb_envs::EnvError::Unstable { .. }
                ) && !changes.is_empty()
                {
                    changes_path
                } else {
                    path
                };
                self.problem(at, e.to_string());
                None
            }
        }
    }

    fn change_list(&mut self, v: Option<&toml::Value>, path: &str) -> Option<Vec<Change>> {
        let Some(v) = v else { return Some(Vec::new()) };
        let Some(items) = v.as_array() else {
            self.problem(path, "expected an array of change strings, e.g. [\"pole.mass*=3\"]");
            return None;
        };
        let mut out = Vec::new();
        let mut ok = true;
        for (i, item) in items.iter().enumerate() {
            match item.as_str().map(str::parse::<Change>) {
                Some(Ok(c)) => out.push(c),
                Some(Err(e)) => {
                    self.problem(&format!("{path}[{i}]"), e.to_string());
                    ok = false;
                }
                None => {
                    self.problem(
                        &format!("{path}[{i}]"),
                        "expected a change string, e.g. \"pole.mass*=3\"",
                    );
                    ok = false;
                }
            }
        }
        ok.then_some(out)
    }

    /// The `changes` key of a change experiment: alternatives, each a change string or a list
    /// of them, each checked on `env` with the `base_changes`.
    fn alternatives(&mut self, t: &Table, path: &str, env: Option<&EnvRef>) -> Vec<Vec<Change>> {
        let c = self;
        let mut alternatives = Vec::new();
        match t.get("changes").and_then(|v| v.as_array()) {
            Some(items) if !items.is_empty() => {
                for (i, item) in items.iter().enumerate() {
                    let p = format!("{path}.changes[{i}]");
                    let list = match item {
                        toml::Value::String(_) => c.change_list(Some(&toml::Value::Array(vec![item.clone()])), &p),
                        _ => c.change_list(Some(item), &p),
                    };
                    if list.as_ref().is_some_and(Vec::is_empty) {
                        c.problem(&p, "an empty list of changes: give at least one, e.g. [\"pole.mass*=3\"]");
                        continue;
                    }
                    if let Some(j) = list.as_ref().and_then(|l| alternatives.iter().position(|a| a == l)) {
                        c.problem(&p, format!("the same changes as `{path}.changes[{j}]`"));
                        continue;
                    }
                    if let (Some(list), Some(env)) = (list, &env) {
                        // The base changes are valid (env is Some): parsing them again reports nothing.
                        let mut all = c.change_list(t.get("base_changes"), &join(path, "base_changes")).unwrap_or_default();
                        all.extend(list.iter().cloned());
                        c.check_env(&env.id, &all, &p, &p);
                        alternatives.push(list);
                    }
                }
            }
            _ => c.problem(&join(path, "changes"), "missing: a list of alternatives, e.g. [\"pole.mass*=3\", [\"pole.mass*=4\", \"gravity=-4.9\"]]"),
        }
        alternatives
    }

    fn transfer(
        &mut self,
        t: &Table,
        path: &str,
        layers_key: &str,
        default_layers: &str,
    ) -> TransferSpec {
        let layers = self.string(t, path, layers_key, Some(default_layers)).unwrap_or_default();
        // One grammar, the agents crate's, asked of each algorithm's own layer names.
        let patterns = split_patterns(&layers);
        let errors: Vec<String> = self
            .layers
            .iter()
            .filter_map(|(algo, names)| {
                select_layers(&patterns, names).err().map(|e| format!("{algo}: {e}"))
            })
            .collect();
        for e in errors {
            self.problem(&join(path, layers_key), e);
        }
        let buffer = match self.string(t, path, "buffer", Some("clear")).as_deref() {
            Some("keep") => BufferMode::Keep,
            Some("clear") | None => BufferMode::Clear,
            Some(other) => {
                self.problem(&join(path, "buffer"), format!("`{other}`; valid: clear, keep"));
                BufferMode::Clear
            }
        };
        let optimizer = match self.string(t, path, "optimizer", Some("reset")).as_deref() {
            Some("keep") => OptimizerMode::Keep,
            Some("reset") | None => OptimizerMode::Reset,
            Some(other) => {
                self.problem(&join(path, "optimizer"), format!("`{other}`; valid: reset, keep"));
                OptimizerMode::Reset
            }
        };
        TransferSpec { layers, targets: self.boolean(t, path, "targets", true), buffer, optimizer }
    }
}

/// [`tb_envs::check_physics`], once per env and changes in a process (specs name the same
/// env many times, and the fuzz test parses thousands of specs).
fn physics(id: &str, changes: &[Change]) -> Result<(), tb_envs::EnvError> {
    use std::collections::HashMap;
    use std::sync::Mutex;
    static SEEN: Mutex<Option<HashMap<String, Result<(), tb_envs::EnvError>>>> = Mutex::new(None);
    let key = format!("{id}[{}]", changes_text(changes));
    if let Some(r) =
        SEEN.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert_default().get(&key)
    {
        return r.clone();
    }
    let r = tb_envs::check_physics(id, changes);
    SEEN.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert_default().insert(key, r.clone());
    r
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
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

const KINDS: &str = "baseline, multi_task, dynamics_change, chain, detect_change";

fn parse_experiment(c: &mut Check, t: &Table, path: &str) -> Option<Experiment> {
    // Names become file names (plots/NAME_curves.png), run ids and HTML ids.
    let name = c.id(t, path, "name", None);
    let kind = c.string(t, path, "kind", None)?;
    let kind = match kind.as_str() {
        "baseline" => parse_baseline(c, t, path)?,
        "multi_task" => parse_multi_task(c, t, path)?,
        "dynamics_change" => parse_dynamics_change(c, t, path)?,
        "detect_change" => ExperimentKind::DetectChange(detect::parse(c, t, path)?),
        "chain" => {
            c.keys(t, path, &["name", "kind", "phases"]);
            ExperimentKind::Chain { phases: parse_chain(c, t, path)? }
        }
        other => {
            c.problem(&join(path, "kind"), format!("`{other}`; valid: {KINDS}"));
            return None;
        }
    };
    Some(Experiment { name: name?, kind })
}

/// The keys of a transfer's settings, beside its layers.
const TRANSFER_KEYS: [&str; 3] = ["targets", "buffer", "optimizer"];

fn parse_baseline(c: &mut Check, t: &Table, path: &str) -> Option<ExperimentKind> {
    c.keys(t, path, &["name", "kind", "env", "changes", "steps"]);
    let env = c.env(t, path, "env", "changes");
    let steps = c.steps(t, path, "steps", None, None);
    Some(ExperimentKind::Baseline { env: env?, steps: steps? })
}

fn parse_multi_task(c: &mut Check, t: &Table, path: &str) -> Option<ExperimentKind> {
    let mut valid = vec![
        "name",
        "kind",
        "source",
        "source_changes",
        "target",
        "target_changes",
        "source_steps",
        "target_steps",
        "transfer",
        "baseline_steps",
    ];
    valid.extend(TRANSFER_KEYS);
    c.keys(t, path, &valid);
    let source = c.env(t, path, "source", "source_changes");
    let target = c.env(t, path, "target", "target_changes");
    let source_steps = c.steps(t, path, "source_steps", None, None);
    let target_steps = c.steps(t, path, "target_steps", None, None);
    let transfer = c.transfer(t, path, "transfer", "l2");
    let baseline_steps = c.steps(
        t,
        path,
        "baseline_steps",
        Some(source_steps.unwrap_or(0) + target_steps.unwrap_or(0)),
        Some("no baseline"),
    );
    if let (Some(s), Some(tg)) = (&source, &target) {
        if transfer.buffer == BufferMode::Keep && s.id != tg.id {
            c.problem(
                &join(path, "buffer"),
                "`keep` needs the same env (observation sizes) in source and target; use `clear`",
            );
        }
    }
    Some(ExperimentKind::MultiTask {
        source: source?,
        target: target?,
        source_steps: source_steps?,
        target_steps: target_steps?,
        transfer,
        baseline_steps: baseline_steps?,
    })
}

fn parse_dynamics_change(c: &mut Check, t: &Table, path: &str) -> Option<ExperimentKind> {
    let mut valid = vec![
        "name",
        "kind",
        "env",
        "base_changes",
        "changes",
        "pre_steps",
        "post_steps",
        "transfer",
        "threshold_k",
        "baseline",
    ];
    valid.extend(TRANSFER_KEYS);
    c.keys(t, path, &valid);
    let env = c.env(t, path, "env", "base_changes");
    let alternatives = c.alternatives(t, path, env.as_ref());
    let pre_steps = c.steps(t, path, "pre_steps", None, None);
    let post_steps = c.steps(t, path, "post_steps", None, None);
    let transfer = c.transfer(t, path, "transfer", "l1,l2");
    let threshold_k = c.steps(t, path, "threshold_k", Some(3), None).unwrap_or(3) as usize;
    let baseline = c.boolean(t, path, "baseline", false);
    Some(ExperimentKind::DynamicsChange {
        env: env?,
        alternatives,
        pre_steps: pre_steps?,
        post_steps: post_steps?,
        transfer,
        threshold_k,
        baseline,
    })
}

fn parse_chain(c: &mut Check, t: &Table, path: &str) -> Option<Vec<ChainPhase>> {
    let p = join(path, "phases");
    let Some(items) = t.get("phases").and_then(|v| v.as_array()) else {
        c.problem(
            &p,
            "missing: [[experiment.phases]] tables with kind = \"train\" or \"transfer\"",
        );
        return None;
    };
    let mut phases = Vec::new();
    let mut ok = true;
    for (i, item) in items.iter().enumerate() {
        let path = format!("{p}[{i}]");
        let Some(t) = item.as_table() else {
            c.problem(&path, "expected a table");
            ok = false;
            continue;
        };
        match c.string(t, &path, "kind", None).as_deref() {
            Some("train") => {
                c.keys(t, &path, &["kind", "name", "env", "changes", "steps"]);
                // A phase's name is a checkpoint link's (runs/<run>/checkpoints/<phase>) and
                // tells the phases apart in evals.csv: an id, unique in its chain.
                let name = c.id(t, &path, "name", Some(&format!("train{}", i + 1)));
                let taken = phases.iter().any(
                    |p| matches!(p, ChainPhase::Train { name: n, .. } if Some(n) == name.as_ref()),
                );
                if taken {
                    let n = name.clone().unwrap_or_default();
                    c.problem(
                        &join(&path, "name"),
                        format!("`{n}` names another phase of this chain"),
                    );
                    ok = false;
                }
                let Some(name) = name else {
                    ok = false;
                    continue;
                };
                match (c.env(t, &path, "env", "changes"), c.steps(t, &path, "steps", None, None)) {
                    (Some(env), Some(steps)) => phases.push(ChainPhase::Train { name, env, steps }),
                    _ => ok = false,
                }
            }
            Some("transfer") => {
                c.keys(t, &path, &["kind", "layers", "targets", "buffer", "optimizer"]);
                phases.push(ChainPhase::Transfer(c.transfer(t, &path, "layers", "l2")));
            }
            Some(other) => {
                c.problem(&join(&path, "kind"), format!("`{other}`; valid: train, transfer"));
                ok = false;
            }
            None => ok = false,
        }
    }
    if ok && !matches!(phases.first(), Some(ChainPhase::Train { .. })) {
        c.problem(&p, "a chain starts with a train phase");
        ok = false;
    }
    if ok
        && phases
            .windows(2)
            .any(|w| matches!((&w[0], &w[1]), (ChainPhase::Transfer(_), ChainPhase::Transfer(_))))
    {
        c.problem(&p, "two transfers in a row");
        ok = false;
    }
    if ok && matches!(phases.last(), Some(ChainPhase::Transfer(_))) {
        c.problem(&p, "a chain ends with a train phase");
        ok = false;
    }
    ok.then_some(phases)
}
