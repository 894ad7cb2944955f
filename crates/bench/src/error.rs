//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in an experiment.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// Invalid input (spec, option, config); the message names the field and the valid choices.
    #[error("{0}")]
    Invalid(String),
    /// An env could not be made.
    #[error(transparent)]
    Env(#[from] tb_envs::EnvError),
    /// An agent failed (other than divergence, which is an outcome).
    #[error(transparent)]
    Agent(#[from] tb_agents::AgentError),
    /// A file operation failed (the message names the file).
    #[error(transparent)]
    File(#[from] std::io::Error),
    /// The results folder could not be read or written.
    #[error(transparent)]
    Results(#[from] tb_results::ResultsError),
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl BenchError {
    /// An invalid-input error.
    pub fn invalid(message: impl Into<String>) -> Self {
        Self::Invalid(message.into())
    }

    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, e: impl std::fmt::Display) -> Self {
        Self::Io { path: path.into(), message: e.to_string() }
    }
}
