//! Reading a spec's TOML: [`Check`] collects every problem with its line and reads the values
//! that the spec and every experiment kind use (envs with their changes, step counts,
//! transfers), each checked before anything runs.

use tb_agents::transfer::select_layers;
use tb_envs::Change;
use tb_results::plan::{BufferMode, EnvRef, Layers, OptimizerMode, TransferSpec};

use crate::limits;
use crate::spec_lines::Lines;

/// Changes in canonical form joined with `;`.
pub fn changes_text(changes: &[Change]) -> String {
    changes.iter().map(ToString::to_string).collect::<Vec<_>>().join(";")
}

/// Collects problems while walking the document; the kinds' parsers read their tables
/// through it.
pub struct Check<'a> {
    pub(crate) lines: &'a Lines,
    pub(crate) problems: Vec<(usize, String)>,
    /// (algorithm, its layer names), to check transfer patterns against.
    pub(crate) layers: Vec<(&'static str, Vec<String>)>,
}

/// A TOML table.
pub type Table = toml::Table;

impl Check<'_> {
    /// Records a problem at `path` (its line is looked up).
    pub fn problem(&mut self, path: &str, msg: impl Into<String>) {
        let line = self.lines.get(path).unwrap_or(0);
        self.problems.push((line, format!("`{path}`: {}", msg.into())));
    }

    /// Every key of `t` is one of `valid`.
    pub fn keys(&mut self, t: &Table, path: &str, valid: &[&str]) {
        for k in t.keys() {
            if !valid.contains(&k.as_str()) {
                let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                self.problem(&p, format!("unknown key; valid keys here: {}", valid.join(", ")));
            }
        }
    }

    /// String `key` of `t`, or `default`; without one it is required.
    pub fn string(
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
    pub fn id(
        &mut self,
        t: &Table,
        path: &str,
        key: &str,
        default: Option<&str>,
    ) -> Option<String> {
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
    pub fn steps(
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

    /// Boolean `key` of `t`, or `default`.
    pub fn boolean(&mut self, t: &Table, path: &str, key: &str, default: bool) -> bool {
        match t.get(key) {
            None => default,
            Some(toml::Value::Boolean(b)) => *b,
            Some(v) => {
                self.problem(&join(path, key), format!("expected true or false, found {v}"));
                default
            }
        }
    }

    /// The env named by `key`, with the changes listed at `changes_key`, checked by
    /// compiling and stepping it.
    pub fn env(&mut self, t: &Table, path: &str, key: &str, changes_key: &str) -> Option<EnvRef> {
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
    pub fn alternatives(
        &mut self,
        t: &Table,
        path: &str,
        env: Option<&EnvRef>,
    ) -> Vec<Vec<Change>> {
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

    /// A transfer: its layer patterns at `layers_key` (checked against every algorithm's
    /// layer names), and `targets`, `buffer` and `optimizer`.
    pub fn transfer(
        &mut self,
        t: &Table,
        path: &str,
        layers_key: &str,
        default_layers: &str,
    ) -> TransferSpec {
        let text = self.string(t, path, layers_key, Some(default_layers)).unwrap_or_default();
        let layers = Layers::parse(&text);
        // One grammar, the agents crate's, asked of each algorithm's own layer names.
        let errors: Vec<String> = self
            .layers
            .iter()
            .filter_map(|(algo, names)| {
                select_layers(layers.patterns(), names).err().map(|e| format!("{algo}: {e}"))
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

/// `path.key`, or `key` at the top.
pub(crate) fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}
