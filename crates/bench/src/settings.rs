//! Agent config overrides and loop options from a TOML file and `--set key=value` pairs.

use std::path::Path;

use serde_json::{Map, Value};

use tb_agents::AgentConfig;

use crate::train::LoopConfig;
use crate::BenchError;

/// What a run's training is configured with, besides env, algorithm, seed and steps.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Settings {
    /// Fields of the algorithm's config that differ from its defaults.
    pub agent: Map<String, Value>,
    /// Loop options (evaluation schedule, update schedule, checkpoints).
    pub loop_config: LoopConfig,
}

fn toml_to_json(v: toml::Value) -> Value {
    serde_json::to_value(v).expect("TOML values are JSON values")
}

/// Parses the right side of `--set key=value` as a TOML value; bare words are strings.
fn parse_value(text: &str) -> Value {
    toml::from_str::<toml::Table>(&format!("v = {text}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .map(toml_to_json)
        .unwrap_or_else(|| Value::String(text.to_string()))
}

impl Settings {
    /// Reads a TOML file with optional `[agent]` and `[loop]` tables.
    pub fn from_file(path: &Path) -> Result<Self, BenchError> {
        let text = std::fs::read_to_string(path).map_err(|e| BenchError::io(path, e))?;
        let mut table: toml::Table = toml::from_str(&text)
            .map_err(|e| BenchError::invalid(format!("{}: {e}", path.display())))?;
        let mut s = Settings::default();
        if let Some(agent) = table.remove("agent") {
            match toml_to_json(agent) {
                Value::Object(m) => s.agent = m,
                _ => {
                    return Err(BenchError::invalid(format!(
                        "{}: `agent` must be a table",
                        path.display()
                    )))
                }
            }
        }
        if let Some(lp) = table.remove("loop") {
            s.loop_config = lp
                .try_into()
                .map_err(|e| BenchError::invalid(format!("{}: [loop]: {e}", path.display())))?;
        }
        if let Some(k) = table.keys().next() {
            return Err(BenchError::invalid(format!(
                "{}: unknown key `{k}`; valid: agent, loop",
                path.display()
            )));
        }
        Ok(s)
    }

    /// Applies `key=value`: `loop.FIELD=..` sets a loop option, `agent.FIELD=..` or a bare
    /// `FIELD=..` an agent config field. Values are TOML (`3e-4`, `[256, 256]`, `true`).
    pub fn set(&mut self, assignment: &str) -> Result<(), BenchError> {
        let (key, value) = assignment.split_once('=').ok_or_else(|| {
            BenchError::invalid(format!("--set `{assignment}`: expected KEY=VALUE"))
        })?;
        let (key, value) = (key.trim(), parse_value(value.trim()));
        if let Some(field) = key.strip_prefix("loop.") {
            let mut lp = serde_json::to_value(&self.loop_config).expect("serialises");
            let obj = lp.as_object_mut().expect("object");
            if !obj.contains_key(field) {
                let valid: Vec<&str> = obj.keys().map(String::as_str).collect();
                return Err(BenchError::invalid(format!(
                    "--set {key}: unknown loop option; valid: {}",
                    valid.join(", ")
                )));
            }
            obj.insert(field.to_string(), value);
            self.loop_config = serde_json::from_value(lp)
                .map_err(|e| BenchError::invalid(format!("--set {key}: {e}")))?;
        } else {
            let field = key.strip_prefix("agent.").unwrap_or(key);
            self.agent.insert(field.to_string(), value);
        }
        Ok(())
    }

    /// The config of `algorithm` with these overrides (names, types and ranges checked, the
    /// loop options' too).
    pub fn agent_config(&self, algorithm: &str) -> Result<AgentConfig, BenchError> {
        let problems = self.loop_config.problems();
        if !problems.is_empty() {
            return Err(BenchError::invalid(format!("loop options: {}", problems.join("; "))));
        }
        Ok(AgentConfig::parse(algorithm, &self.agent)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_parses_toml_values() {
        let mut s = Settings::default();
        s.set("actor_lr=3e-4").unwrap();
        s.set("agent.hidden=[256, 256]").unwrap();
        s.set("loop.eval_every=1000").unwrap();
        s.set("loop.updates=episode_end").unwrap();
        assert_eq!(s.agent["actor_lr"], serde_json::json!(3e-4));
        assert_eq!(s.agent["hidden"], serde_json::json!([256, 256]));
        assert_eq!(s.loop_config.eval_every, 1000);
        assert_eq!(s.loop_config.updates, crate::UpdateSchedule::EpisodeEnd);
        assert!(s.agent_config("td3").is_ok());
        let e = s.set("loop.nope=1").unwrap_err().to_string();
        assert!(e.contains("eval_every") && e.contains("updates"), "{e}");
        s.set("batch_sise=3").unwrap();
        let e = s.agent_config("td3").unwrap_err().to_string();
        assert!(e.contains("td3 config: unknown field(s) `batch_sise`"), "{e}");
    }
}
