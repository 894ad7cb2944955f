//! Experiment kinds, each one module with its keys, its parse and its plan compilation, behind
//! [`ExperimentKind`] and one list ([`builtins`]), the way algorithms come in. What the report
//! shows of an experiment follows from the roles its runs get ([`Comparison`]), so a new kind
//! that gives its runs the transfer or change roles gets the transfer or change tables,
//! figures and claims with no report code of its own.

use std::any::Any;
use std::fmt::Debug;
use std::sync::RwLock;

use tb_results::{Comparison, Kind};

use crate::plan::Builder;
use crate::spec_check::{Check, Table};
use crate::BenchError;

pub mod baseline;
pub mod chain;
pub mod detect_change;
pub mod dynamics_change;
pub mod multi_task;

pub use baseline::Baseline;
pub use chain::{Chain, ChainPhase};
pub use detect_change::DetectChange;
pub use dynamics_change::DynamicsChange;
pub use multi_task::MultiTask;

/// An experiment kind: what a `[[experiment]]` table with `kind = NAME` means.
pub trait ExperimentKind: Debug + Clone + PartialEq + Send + Sync + 'static {
    /// The spec's `kind`.
    const NAME: &'static str;
    /// Every key of its table, `name` and `kind` first (the unknown-key check lists them).
    const KEYS: &'static [&'static str];
    /// What the report measures; its runs' roles must agree (the plan checks).
    const COMPARISON: Comparison;

    /// Reads and checks the table at `path` (its keys are checked already); every problem
    /// goes to `c`, and `None` means there was one.
    fn parse(c: &mut Check, t: &Table, path: &str) -> Option<Self>;

    /// Adds the experiment's runs to the plan.
    fn compile(&self, plan: &mut Builder) -> Result<(), BenchError>;

    /// The kind as the plan records it.
    fn kind() -> Kind {
        Kind::new(Self::NAME)
    }
}

/// An experiment of any kind, as a spec holds it (every [`ExperimentKind`] is one).
pub trait AnyKind: Debug + Send + Sync {
    /// The kind's name.
    fn name(&self) -> &'static str;
    /// What the report measures.
    fn comparison(&self) -> Comparison;
    /// Adds the experiment's runs to the plan.
    fn compile(&self, plan: &mut Builder) -> Result<(), BenchError>;
    /// The value itself, for downcasting (`Experiment::get`).
    fn as_any(&self) -> &dyn Any;
    /// A boxed copy.
    fn clone_box(&self) -> Box<dyn AnyKind>;
    /// Whether `other` is the same kind with the same settings.
    fn same(&self, other: &dyn AnyKind) -> bool;
}

impl<K: ExperimentKind> AnyKind for K {
    fn name(&self) -> &'static str {
        K::NAME
    }
    fn comparison(&self) -> Comparison {
        K::COMPARISON
    }
    fn compile(&self, plan: &mut Builder) -> Result<(), BenchError> {
        ExperimentKind::compile(self, plan)
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn clone_box(&self) -> Box<dyn AnyKind> {
        Box::new(self.clone())
    }
    fn same(&self, other: &dyn AnyKind) -> bool {
        other.as_any().downcast_ref::<K>() == Some(self)
    }
}

impl Clone for Box<dyn AnyKind> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// A registered kind: its name, keys and parser.
#[derive(Clone, Copy)]
pub struct KindEntry {
    /// The spec's `kind`.
    pub name: &'static str,
    /// Every key of its table.
    pub keys: &'static [&'static str],
    parse: fn(&mut Check, &Table, &str) -> Option<Box<dyn AnyKind>>,
}

impl KindEntry {
    /// Reads the table at `path` as this kind, its keys checked first.
    pub(crate) fn parse(&self, c: &mut Check, t: &Table, path: &str) -> Option<Box<dyn AnyKind>> {
        c.keys(t, path, self.keys);
        (self.parse)(c, t, path)
    }
}

/// The registry entry of kind `K`.
pub fn entry<K: ExperimentKind>() -> KindEntry {
    KindEntry {
        name: K::NAME,
        keys: K::KEYS,
        parse: |c, t, path| K::parse(c, t, path).map(|k| Box::new(k) as Box<dyn AnyKind>),
    }
}

/// The kinds that come with the crate: one line each.
pub fn builtins() -> Vec<KindEntry> {
    vec![
        entry::<Baseline>(),
        entry::<MultiTask>(),
        entry::<DynamicsChange>(),
        entry::<Chain>(),
        entry::<DetectChange>(),
    ]
}

static REGISTRY: RwLock<Vec<KindEntry>> = RwLock::new(Vec::new());

fn with_builtins<R>(f: impl FnOnce(&mut Vec<KindEntry>) -> R) -> R {
    let mut r = REGISTRY.write().unwrap_or_else(|e| e.into_inner());
    if r.is_empty() {
        r.extend(builtins());
    }
    f(&mut r)
}

/// Adds kind `K` to the registry (for a binary or test of your own); a name already taken is
/// an error.
pub fn register<K: ExperimentKind>() -> Result<(), BenchError> {
    with_builtins(|r| {
        if r.iter().any(|e| e.name == K::NAME) {
            return Err(BenchError::invalid(format!(
                "an experiment kind named `{}` is already registered",
                K::NAME
            )));
        }
        r.push(entry::<K>());
        Ok(())
    })
}

/// Every registered kind, built-ins first.
pub fn kinds() -> Vec<KindEntry> {
    with_builtins(|r| r.clone())
}

/// The kind named `name`.
pub fn find(name: &str) -> Option<KindEntry> {
    kinds().into_iter().find(|e| e.name == name)
}

/// The names of every registered kind, for "valid:" lists.
pub fn names() -> Vec<&'static str> {
    kinds().iter().map(|e| e.name).collect()
}
