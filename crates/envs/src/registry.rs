//! The envs by id: one list that [`crate::make`], change validation, `transfer-bench envs`,
//! specs and the Python binding all read, and [`EnvConfig`], an env's typed constructor
//! options behind one face.
//!
//! Adding an env: write its [`Task`] in one file (observation, reward, termination, reset
//! noise, and its registration: id, model file, time limit, changeable parameters), then add
//! one line to [`builtins`], or call [`register`] from your own binary or test.
//! docs/architecture.md ("Adding an env") has a complete example.

use std::any::Any;
use std::fmt::Debug;
use std::path::PathBuf;
use std::sync::{Arc, RwLock};

use mujoco_rs::prelude::MjModel;
use serde_json::{Map, Value};

use crate::changes::Param;
use crate::envs::{
    ant::AntConfig, half_cheetah::HalfCheetahConfig, hopper::HopperConfig,
    inverted_double_pendulum::InvertedDoublePendulumConfig,
    inverted_pendulum::InvertedPendulumConfig, reacher::ReacherConfig, swimmer::SwimmerConfig,
    walker2d::Walker2dConfig,
};
use crate::{model, Env, EnvError, MujocoEnv, Task};

/// The envs that come with the crate, Gymnasium's MuJoCo v5 set: one line each.
pub fn builtins() -> Vec<Box<dyn EnvEntry>> {
    vec![
        entry::<InvertedPendulumConfig>(),
        entry::<InvertedDoublePendulumConfig>(),
        entry::<HopperConfig>(),
        entry::<Walker2dConfig>(),
        entry::<HalfCheetahConfig>(),
        entry::<AntConfig>(),
        entry::<SwimmerConfig>(),
        entry::<ReacherConfig>(),
    ]
}

/// The object-safe face of a registered env.
pub trait EnvEntry: Send + Sync {
    /// Gymnasium id.
    fn id(&self) -> &'static str;
    /// Full path of the model file.
    fn model_path(&self) -> PathBuf;
    /// Episode step limit.
    fn max_episode_steps(&self) -> u32;
    /// The named parameters changes may target.
    fn params(&self) -> Vec<Param>;
    /// The names of its constructor arguments.
    fn arguments(&self) -> Vec<String>;
    /// Each constructor argument's name, default (as Rust writes it) and meaning.
    fn argument_docs(&self) -> Vec<(&'static str, String, &'static str)>;
    /// An error naming the keys that are no constructor argument, and the valid ones.
    fn check_arguments(&self, keys: &[&str]) -> Result<(), String>;
    /// The default constructor options.
    fn default_config(&self) -> EnvConfig;
    /// Constructor options from a JSON object of arguments (the others keep their defaults).
    fn config_from_json(&self, value: &Value) -> Result<EnvConfig, EnvError>;
}

// `fn() -> T`: the entry is Send + Sync whatever `T` is (it holds no `T`).
struct Registered<T>(std::marker::PhantomData<fn() -> T>);

impl<T: Task> EnvEntry for Registered<T> {
    fn id(&self) -> &'static str {
        T::ID
    }
    fn model_path(&self) -> PathBuf {
        // An absolute MODEL_FILE replaces the assets folder.
        model::assets_dir().join(T::MODEL_FILE)
    }
    fn max_episode_steps(&self) -> u32 {
        T::MAX_EPISODE_STEPS
    }
    fn params(&self) -> Vec<Param> {
        T::params()
    }
    fn arguments(&self) -> Vec<String> {
        T::fields().iter().map(|f| f.0.to_string()).collect()
    }
    fn argument_docs(&self) -> Vec<(&'static str, String, &'static str)> {
        T::fields().into_iter().zip(T::default_values()).map(|((n, doc), d)| (n, d, doc)).collect()
    }
    fn check_arguments(&self, keys: &[&str]) -> Result<(), String> {
        T::check_keys(keys.iter().copied(), "argument")
    }
    fn default_config(&self) -> EnvConfig {
        EnvConfig(Arc::new(Typed(T::default())))
    }
    fn config_from_json(&self, value: &Value) -> Result<EnvConfig, EnvError> {
        let config: T = serde_json::from_value(value.clone())
            .map_err(|e| EnvError::Arguments { env: T::ID.into(), message: e.to_string() })?;
        Ok(EnvConfig(Arc::new(Typed(config))))
    }
}

/// The registry entry of the env whose options are `T`.
pub fn entry<T: Task>() -> Box<dyn EnvEntry> {
    Box::new(Registered::<T>(std::marker::PhantomData))
}

static REGISTRY: RwLock<Vec<&'static dyn EnvEntry>> = RwLock::new(Vec::new());

fn with_builtins<R>(f: impl FnOnce(&mut Vec<&'static dyn EnvEntry>) -> R) -> R {
    let mut r = REGISTRY.write().unwrap_or_else(|e| e.into_inner());
    if r.is_empty() {
        r.extend(builtins().into_iter().map(|e| &*Box::leak(e)));
    }
    f(&mut r)
}

/// Adds the env whose options are `T` (for a binary or test of your own); an id already taken
/// is an error.
pub fn register<T: Task>() -> Result<(), EnvError> {
    with_builtins(|r| {
        if r.iter().any(|e| e.id() == T::ID) {
            return Err(EnvError::Arguments {
                env: T::ID.into(),
                message: "an env with this id is already registered".into(),
            });
        }
        r.push(Box::leak(entry::<T>()));
        Ok(())
    })
}

/// Every registered env, built-ins first.
pub fn entries() -> Vec<&'static dyn EnvEntry> {
    with_builtins(|r| r.clone())
}

/// The ids of every registered env, built-ins first.
pub fn ids() -> Vec<&'static str> {
    entries().iter().map(|e| e.id()).collect()
}

/// The env with id `id`, or an error listing the valid ids.
pub fn find(id: &str) -> Result<&'static dyn EnvEntry, EnvError> {
    entries()
        .into_iter()
        .find(|e| e.id() == id)
        .ok_or_else(|| EnvError::UnknownEnv { id: id.to_string() })
}

/// What [`EnvConfig`] holds: a typed config behind an object-safe face.
trait ErasedTask: Send + Sync + Debug {
    fn id(&self) -> &'static str;
    fn to_json(&self) -> Value;
    fn frame_skip(&self) -> usize;
    fn build(&self, model: MjModel) -> Box<dyn Env>;
    fn as_any(&self) -> &dyn Any;
}

#[derive(Debug)]
struct Typed<T: Task>(T);

impl<T: Task> ErasedTask for Typed<T> {
    fn id(&self) -> &'static str {
        T::ID
    }
    fn to_json(&self) -> Value {
        serde_json::to_value(&self.0).expect("env configs serialise")
    }
    fn frame_skip(&self) -> usize {
        self.0.frame_skip()
    }
    fn build(&self, model: MjModel) -> Box<dyn Env> {
        Box::new(MujocoEnv::new(self.0.clone(), model))
    }
    fn as_any(&self) -> &dyn Any {
        &self.0
    }
}

/// The constructor options of one registered env (Gymnasium's keyword arguments), typed
/// inside (see [`EnvConfig::get`]).
#[derive(Clone, Debug)]
pub struct EnvConfig(Arc<dyn ErasedTask>);

impl PartialEq for EnvConfig {
    fn eq(&self, other: &Self) -> bool {
        self.id() == other.id() && self.to_json() == other.to_json()
    }
}

impl EnvConfig {
    /// Gymnasium's defaults for env `id`.
    pub fn default_for(id: &str) -> Result<Self, EnvError> {
        Ok(find(id)?.default_config())
    }

    /// Env `id`'s defaults with `overrides` (arguments by name) applied. An unknown argument
    /// or a wrong type is an error naming it and listing the valid arguments.
    pub fn parse(id: &str, overrides: &Map<String, Value>) -> Result<Self, EnvError> {
        let entry = find(id)?;
        let keys: Vec<&str> = overrides.keys().map(String::as_str).collect();
        entry
            .check_arguments(&keys)
            .map_err(|message| EnvError::Arguments { env: id.into(), message })?;
        // Only the overrides go through JSON: a default such as Hopper's unbounded
        // `healthy_z_range` (infinity) has no JSON form.
        entry.config_from_json(&Value::Object(overrides.clone()))
    }

    /// The env id.
    pub fn id(&self) -> &'static str {
        self.0.id()
    }

    /// Every argument as JSON (an infinite bound reads `null`).
    pub fn to_json(&self) -> Value {
        self.0.to_json()
    }

    /// The typed options, if they are a `T`.
    pub fn get<T: Task>(&self) -> Option<&T> {
        self.0.as_any().downcast_ref()
    }

    /// The episode step limit of the env's registration (1000; Reacher 50).
    pub fn max_episode_steps(&self) -> u32 {
        self.entry().max_episode_steps()
    }

    /// MuJoCo steps per env step.
    pub fn frame_skip(&self) -> usize {
        self.0.frame_skip()
    }

    /// Full path of the model file.
    pub fn model_path(&self) -> PathBuf {
        self.entry().model_path()
    }

    /// The named parameters changes may target.
    pub fn params(&self) -> Vec<Param> {
        self.entry().params()
    }

    /// The env on a compiled model of it.
    pub(crate) fn build(&self, model: MjModel) -> Box<dyn Env> {
        self.0.build(model)
    }

    fn entry(&self) -> &'static dyn EnvEntry {
        find(self.id()).expect("a config comes from a registered env")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn object(v: Value) -> Map<String, Value> {
        v.as_object().unwrap().clone()
    }

    #[test]
    fn arguments_left_out_keep_their_defaults_infinite_ones_too() {
        let c =
            EnvConfig::parse("Hopper-v5", &object(serde_json::json!({"frame_skip": 2}))).unwrap();
        let h = c.get::<HopperConfig>().unwrap();
        assert_eq!((h.frame_skip, h.healthy_z_range), (2, (0.7, f64::INFINITY)));
        assert_eq!(c.frame_skip(), 2);
        let e = EnvConfig::parse("Hopper-v5", &object(serde_json::json!({"reset_nois_scale": 1})))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("Hopper-v5: unknown argument(s) `reset_nois_scale`; valid: "), "{e}");
        assert!(e.contains("reset_noise_scale"), "{e}");
        let e = EnvConfig::parse("Hopper-v5", &object(serde_json::json!({"frame_skip": "x"})))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("Hopper-v5: invalid type"), "{e}");
        assert!(EnvConfig::parse("Hopper-v9", &Map::new()).is_err());
    }
}
