//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in this crate.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// A loss, a Q value or a weight became NaN or infinite during training.
    #[error(
        "training diverged at iteration {iteration}: {what} is not finite ({value}); \
         lower the learning rates, or check rewards and observations for NaN/inf"
    )]
    Diverged {
        /// Training iteration (1-based) at which the problem was seen.
        iteration: u64,
        /// What was not finite (`critic_loss`, `q1`, `actor.l2.weight`, ...).
        what: String,
        /// The offending value.
        value: f64,
    },
    /// A tensor copied between agents has different shapes in the two.
    #[error("tensor `{tensor}`: source shape {src:?} does not match destination shape {dst:?}")]
    ShapeMismatch {
        /// Full tensor name, e.g. `actor.l1.weight`.
        tensor: String,
        /// Shape in the source agent.
        src: Vec<usize>,
        /// Shape in the destination agent.
        dst: Vec<usize>,
    },
    /// A layer pattern matched no layer.
    #[error("layer pattern `{pattern}` matches no layer; valid layers are: {}", valid.join(", "))]
    UnknownLayer {
        /// The pattern as given.
        pattern: String,
        /// Every valid layer name (`actor.l1`, ..., `critic1_target.l3`) and bare `lN`.
        valid: Vec<String>,
    },
    /// Several problems found while validating one request; each is listed.
    #[error("{} problems:\n{}", .0.len(), .0.iter().map(|e| format!("  - {e}")).collect::<Vec<_>>().join("\n"))]
    Multiple(Vec<AgentError>),
    /// A configuration value is out of range.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// An observation, action or buffer has the wrong length.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// A checkpoint file is malformed or belongs to a different agent.
    #[error("checkpoint {path}: {msg}")]
    Checkpoint {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong with it.
        msg: String,
    },
    /// An I/O error while reading or writing `path`.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

impl AgentError {
    /// Collapse a list of problems: none is `Ok`, one is itself, more are [`AgentError::Multiple`].
    pub fn from_list(mut problems: Vec<AgentError>) -> Result<(), AgentError> {
        match problems.len() {
            0 => Ok(()),
            1 => Err(problems.pop().unwrap()),
            _ => Err(AgentError::Multiple(problems)),
        }
    }
}

/// Shorthand for `Result<T, AgentError>`.
pub type Result<T, E = AgentError> = std::result::Result<T, E>;
