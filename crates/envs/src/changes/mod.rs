//! Dynamics changes as data: a target (a named parameter of an env, or any attribute of
//! MuJoCo's spec), an operation (`=`, `*=`, `+=`) and a value, applied to the `MjSpec`
//! before compiling.
//!
//! ```
//! use tb_envs::Change;
//! let c: Change = " pole.mass *= 3 ".parse().unwrap();
//! assert_eq!(c.to_string(), "pole.mass*=3");
//! let g: Change = "geom:foot_geom.size[1]*=0.5".parse().unwrap();
//! assert_eq!(g.to_string(), "geom:foot_geom.size[1]*=0.5");
//! ```

mod apply;
mod generic;
mod names;
mod params;
mod parse;

use std::fmt;

pub use apply::{apply_changes, validate_changes};
pub use generic::{ElementKind, ATTRIBUTES};
pub use params::{Param, ParamKind, Segment};

/// The operation of a change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Op {
    /// `=`: set the value.
    Set,
    /// `*=`: multiply by the value.
    Mul,
    /// `+=`: add the value.
    Add,
}

impl Op {
    /// The operator as written.
    pub fn symbol(self) -> &'static str {
        match self {
            Op::Set => "=",
            Op::Mul => "*=",
            Op::Add => "+=",
        }
    }

    /// `current op value`.
    pub fn apply(self, current: f64, value: f64) -> f64 {
        match self {
            Op::Set => value,
            Op::Mul => current * value,
            Op::Add => current + value,
        }
    }
}

/// What a change writes to.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Target {
    /// A named parameter of the env, e.g. `pole.mass` (see [`crate::Task::params`]).
    Param(String),
    /// An attribute of a named spec element, e.g. `geom:foot_geom.size[1]`.
    Element {
        /// Element kind.
        kind: ElementKind,
        /// Element name (an unnamed actuator is named by its joint).
        name: String,
        /// Attribute name, e.g. `size`.
        attr: String,
        /// Index into an array attribute; `None` for a scalar.
        index: Option<usize>,
    },
    /// An attribute of `<option>`, e.g. `option.gravity[2]`.
    Option {
        /// Attribute name.
        attr: String,
        /// Index into an array attribute.
        index: Option<usize>,
    },
}

/// One dynamics change. Its canonical text ([`fmt::Display`]) has no spaces and the value in
/// shortest round-trip form, so equal changes compare, hash and print equal.
#[derive(Debug, Clone)]
pub struct Change {
    /// What is changed.
    pub target: Target,
    /// How.
    pub op: Op,
    /// The operand (finite).
    pub value: f64,
}

impl PartialEq for Change {
    fn eq(&self, other: &Self) -> bool {
        self.to_string() == other.to_string()
    }
}

impl Eq for Change {}

impl std::hash::Hash for Change {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.to_string().hash(state);
    }
}

fn fmt_index(f: &mut fmt::Formatter<'_>, index: Option<usize>) -> fmt::Result {
    match index {
        Some(i) => write!(f, "[{i}]"),
        None => Ok(()),
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Target::Param(p) => write!(f, "{p}"),
            Target::Element { kind, name, attr, index } => {
                write!(f, "{}:{name}.{attr}", kind.as_str())?;
                fmt_index(f, *index)
            }
            Target::Option { attr, index } => {
                write!(f, "option.{attr}")?;
                fmt_index(f, *index)
            }
        }
    }
}

impl fmt::Display for Change {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{}{}", self.target, self.op.symbol(), fmt_number(self.value))
    }
}

/// Shortest round-trip form: `3`, `0.5`, `-4.9`, and exponent form outside [1e-5, 1e16).
pub fn fmt_number(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

impl serde::Serialize for Change {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Change {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}
