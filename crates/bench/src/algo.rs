//! The algorithms by name, and building an agent from a name plus config overrides.

use serde::{Deserialize, Serialize};
use tb_agents::{Agent, Ddpg, DdpgConfig, Td3, Td3Config};

use crate::BenchError;

/// An algorithm of this benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algo {
    /// TD3 (Fujimoto et al. 2018).
    Td3,
    /// "Our DDPG" of the TD3 paper.
    Ddpg,
}

impl Algo {
    /// Every algorithm.
    pub const ALL: [Algo; 2] = [Algo::Td3, Algo::Ddpg];

    /// Lower-case name, as in specs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Algo::Td3 => "td3",
            Algo::Ddpg => "ddpg",
        }
    }

    /// Parses a name, with the valid choices in the error.
    pub fn parse(s: &str) -> Result<Self, BenchError> {
        Self::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| {
                BenchError::invalid(format!("unknown algorithm `{s}`; valid: td3, ddpg"))
            })
    }

    /// The default config of the algorithm as JSON (the TD3 paper's values).
    pub fn default_config(self) -> serde_json::Value {
        match self {
            Algo::Td3 => serde_json::to_value(Td3Config::default()),
            Algo::Ddpg => serde_json::to_value(DdpgConfig::default()),
        }
        .expect("configs serialise")
    }

    /// The config with `overrides` (a JSON object of fields) applied; unknown fields and
    /// out-of-range values are errors that name them.
    pub fn config(self, overrides: &serde_json::Value) -> Result<serde_json::Value, BenchError> {
        let mut value = self.default_config();
        let obj = value.as_object_mut().expect("config is an object");
        if let Some(o) = overrides.as_object() {
            for (k, v) in o {
                if !obj.contains_key(k) {
                    let valid: Vec<&String> = obj.keys().collect();
                    return Err(BenchError::invalid(format!(
                        "unknown {} config field `{k}`; valid: {}",
                        self.name(),
                        valid
                            .iter()
                            .map(|s| s.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )));
                }
                obj.insert(k.clone(), v.clone());
            }
        }
        // Round-trip through the typed config: types are checked and defaults filled.
        let typed = match self {
            Algo::Td3 => serde_json::from_value::<Td3Config>(value.clone())
                .map_err(|e| e.to_string())
                .and_then(|c| {
                    c.validate()
                        .map_err(|e| e.to_string())
                        .map(|_| serde_json::to_value(c))
                }),
            Algo::Ddpg => serde_json::from_value::<DdpgConfig>(value.clone())
                .map_err(|e| e.to_string())
                .and_then(|c| {
                    c.validate()
                        .map_err(|e| e.to_string())
                        .map(|_| serde_json::to_value(c))
                }),
        };
        typed
            .map_err(|e| BenchError::invalid(format!("{} config: {e}", self.name())))
            .map(|v| v.expect("serialises"))
    }

    /// A fresh agent for an env with `obs_dim` observations and symmetric bounds `max_action`.
    pub fn make_agent(
        self,
        config: &serde_json::Value,
        obs_dim: usize,
        max_action: &[f64],
        seed: u64,
    ) -> Result<Box<dyn Agent>, BenchError> {
        let config = self.config(config)?;
        let agent: Box<dyn Agent> = match self {
            Algo::Td3 => Box::new(Td3::new(
                obs_dim,
                max_action,
                serde_json::from_value(config).unwrap(),
                seed,
            )?),
            Algo::Ddpg => Box::new(Ddpg::new(
                obs_dim,
                max_action,
                serde_json::from_value(config).unwrap(),
                seed,
            )?),
        };
        Ok(agent)
    }
}
