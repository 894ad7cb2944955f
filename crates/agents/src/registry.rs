//! The algorithms by name: one registry that specs, the command line (`--algo`) and
//! `transfer-bench algos` all read, and the typed, validated [`AgentConfig`] that travels from
//! a spec to the manifest.
//!
//! Adding an algorithm: implement [`Agent`] for it and [`Algorithm`] for it (name, config,
//! constructor), then add one line to [`builtins`] (or call [`register`] from your own binary).
//! docs/architecture.md has a complete example.

use std::any::Any;
use std::fmt::Debug;
use std::sync::{Arc, RwLock};

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::{Map, Value};

use crate::agent::Agent;
use crate::config::{CommonConfig, Hyperparameters};
use crate::error::{AgentError, Result};
use tb_util::settings::Settings;

/// An algorithm: its name, its typed config and how to build an agent from it.
pub trait Algorithm: 'static {
    /// The typed config: every field with a default (serde `default`) and a one-line doc.
    type Config: Hyperparameters
        + Clone
        + Debug
        + PartialEq
        + Serialize
        + DeserializeOwned
        + Default
        + Send
        + Sync;
    /// Registry name, as in specs and on the command line (`td3`).
    const NAME: &'static str;
    /// One line about it, with its paper.
    const ABOUT: &'static str;
    /// Training steps per second relative to TD3's at the same networks and batch, for wall-time
    /// estimates (`transfer-bench plan`); measured with `transfer-bench bench-loop`.
    const RELATIVE_SPEED: f64 = 1.0;
    /// Every out-of-range value of `config`.
    fn validate(config: &Self::Config) -> Result<()>;
    /// A fresh agent for observations of `obs_dim` and actions in `[-max_action, max_action]`.
    fn build(
        config: &Self::Config,
        obs_dim: usize,
        max_action: &[f64],
        seed: u64,
    ) -> Result<Box<dyn Agent>>;
}

/// The object-safe face of an [`Algorithm`] in the registry.
pub trait Entry: Send + Sync {
    /// Registry name.
    fn name(&self) -> &'static str;
    /// One line about it.
    fn about(&self) -> &'static str;
    /// Training speed relative to TD3's ([`Algorithm::RELATIVE_SPEED`]).
    fn relative_speed(&self) -> f64;
    /// Name and doc of every config field.
    fn fields(&self) -> Vec<(&'static str, &'static str)>;
    /// The default config.
    fn default_config(&self) -> AgentConfig;
    /// A config from JSON holding every field (a plan's, a manifest's); errors name the fields.
    fn config_from_json(&self, value: &Value) -> Result<AgentConfig>;
}

// `fn() -> A`: the entry is Send + Sync whatever `A` is (it holds no `A`).
struct Registered<A>(std::marker::PhantomData<fn() -> A>);

impl<A: Algorithm> Entry for Registered<A> {
    fn name(&self) -> &'static str {
        A::NAME
    }
    fn about(&self) -> &'static str {
        A::ABOUT
    }
    fn relative_speed(&self) -> f64 {
        A::RELATIVE_SPEED
    }
    fn fields(&self) -> Vec<(&'static str, &'static str)> {
        A::Config::fields()
    }
    fn default_config(&self) -> AgentConfig {
        AgentConfig(Arc::new(Typed::<A>(A::Config::default())))
    }
    fn config_from_json(&self, value: &Value) -> Result<AgentConfig> {
        // serde cannot deny unknown fields with `flatten`: check the names here.
        let keys = value.as_object().into_iter().flat_map(|o| o.keys()).map(String::as_str);
        A::Config::check_keys(keys, "field")
            .map_err(|m| AgentError::Config(format!("{} config: {m}", A::NAME)))?;
        let config: A::Config = serde_json::from_value(value.clone())
            .map_err(|e| AgentError::Config(format!("{} config: {e}", A::NAME)))?;
        AgentConfig::new::<A>(config)
    }
}

/// What [`AgentConfig`] holds: a typed config behind an object-safe face.
trait ErasedConfig: Send + Sync + Debug {
    fn algorithm(&self) -> &'static str;
    fn to_json(&self) -> Value;
    fn common(&self) -> &CommonConfig;
    fn with_common(&self, common: CommonConfig) -> Arc<dyn ErasedConfig>;
    fn build(&self, obs_dim: usize, max_action: &[f64], seed: u64) -> Result<Box<dyn Agent>>;
    fn as_any(&self) -> &dyn Any;
}

struct Typed<A: Algorithm>(A::Config);

impl<A: Algorithm> Debug for Typed<A> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {:?}", A::NAME, self.0)
    }
}

impl<A: Algorithm> ErasedConfig for Typed<A> {
    fn algorithm(&self) -> &'static str {
        A::NAME
    }
    fn to_json(&self) -> Value {
        serde_json::to_value(&self.0).expect("configs serialise")
    }
    fn common(&self) -> &CommonConfig {
        self.0.common()
    }
    fn with_common(&self, common: CommonConfig) -> Arc<dyn ErasedConfig> {
        let mut c = self.0.clone();
        *c.common_mut() = common;
        Arc::new(Typed::<A>(c))
    }
    fn build(&self, obs_dim: usize, max_action: &[f64], seed: u64) -> Result<Box<dyn Agent>> {
        A::build(&self.0, obs_dim, max_action, seed)
    }
    fn as_any(&self) -> &dyn Any {
        &self.0
    }
}

/// A validated config of some registered algorithm (typed inside; see [`AgentConfig::get`]).
#[derive(Clone, Debug)]
pub struct AgentConfig(Arc<dyn ErasedConfig>);

impl PartialEq for AgentConfig {
    fn eq(&self, other: &Self) -> bool {
        self.algorithm() == other.algorithm() && self.to_json() == other.to_json()
    }
}

impl AgentConfig {
    /// Wraps a typed config after validating it.
    pub fn new<A: Algorithm>(config: A::Config) -> Result<Self> {
        A::validate(&config)?;
        Ok(AgentConfig(Arc::new(Typed::<A>(config))))
    }

    /// `algorithm`'s defaults with `overrides` (fields by name) applied. Unknown fields, wrong
    /// types and out-of-range values are errors that name them and list the valid fields.
    pub fn parse(algorithm: &str, overrides: &Map<String, Value>) -> Result<Self> {
        let entry = find(algorithm)?;
        let mut value = entry.default_config().to_json();
        let obj = value.as_object_mut().expect("configs are objects");
        obj.extend(overrides.iter().map(|(k, v)| (k.clone(), v.clone())));
        entry.config_from_json(&value)
    }

    /// A config stored as JSON (plan.json, manifest.json) for `algorithm`.
    pub fn from_json(algorithm: &str, value: &Value) -> Result<Self> {
        find(algorithm)?.config_from_json(value)
    }

    /// The algorithm's registry name.
    pub fn algorithm(&self) -> &'static str {
        self.0.algorithm()
    }

    /// Every field as JSON (what plan.json and the manifest store).
    pub fn to_json(&self) -> Value {
        self.0.to_json()
    }

    /// The shared settings.
    pub fn common(&self) -> &CommonConfig {
        self.0.common()
    }

    /// This config with the shared settings changed by `f` (validated again).
    pub fn map_common(&self, f: impl FnOnce(&mut CommonConfig)) -> Result<Self> {
        let mut c = self.common().clone();
        f(&mut c);
        let next = AgentConfig(self.0.with_common(c));
        find(self.algorithm())?.config_from_json(&next.to_json())
    }

    /// The typed config, if it is a `C`.
    pub fn get<C: 'static>(&self) -> Option<&C> {
        self.0.as_any().downcast_ref()
    }

    /// A fresh agent.
    pub fn build(&self, obs_dim: usize, max_action: &[f64], seed: u64) -> Result<Box<dyn Agent>> {
        self.0.build(obs_dim, max_action, seed)
    }

    /// The layer names an agent of this config has. They depend on neither the env's sizes nor
    /// the layers' widths, so they come from a tiny agent of the same depth: listing them never
    /// allocates a full-size network.
    pub fn layer_names(&self) -> Result<Vec<String>> {
        let tiny = self.map_common(|c| c.hidden.iter_mut().for_each(|w| *w = 1))?;
        Ok(tiny.build(1, &[1.0], 0)?.layer_names())
    }
}

/// The algorithms that come with the crate: one line each.
pub fn builtins() -> Vec<Box<dyn Entry>> {
    vec![entry::<crate::Td3>(), entry::<crate::Ddpg>(), entry::<crate::Sac>()]
}

/// The registry entry of algorithm `A`.
pub fn entry<A: Algorithm>() -> Box<dyn Entry> {
    Box::new(Registered::<A>(std::marker::PhantomData))
}

static REGISTRY: RwLock<Vec<&'static dyn Entry>> = RwLock::new(Vec::new());

fn with_builtins<R>(f: impl FnOnce(&mut Vec<&'static dyn Entry>) -> R) -> R {
    let mut r = REGISTRY.write().unwrap_or_else(|e| e.into_inner());
    if r.is_empty() {
        r.extend(builtins().into_iter().map(|e| &*Box::leak(e)));
    }
    f(&mut r)
}

/// Adds algorithm `A` to the registry (for a binary or test of your own); a name already
/// taken is an error.
pub fn register<A: Algorithm>() -> Result<()> {
    with_builtins(|r| {
        if r.iter().any(|e| e.name() == A::NAME) {
            return Err(AgentError::Config(format!(
                "an algorithm named `{}` is already registered",
                A::NAME
            )));
        }
        r.push(Box::leak(entry::<A>()));
        Ok(())
    })
}

/// Every registered algorithm, built-ins first.
pub fn algorithms() -> Vec<&'static dyn Entry> {
    with_builtins(|r| r.clone())
}

/// The names of every registered algorithm.
pub fn names() -> Vec<&'static str> {
    algorithms().iter().map(|e| e.name()).collect()
}

/// The algorithm named `name`, or an error listing the valid names.
pub fn find(name: &str) -> Result<&'static dyn Entry> {
    algorithms().into_iter().find(|e| e.name() == name).ok_or_else(|| {
        AgentError::Config(format!("unknown algorithm `{name}`; valid: {}", names().join(", ")))
    })
}
