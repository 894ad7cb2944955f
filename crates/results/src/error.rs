//! The crate's error type.

use std::path::PathBuf;

/// What can go wrong reading or writing a results folder.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    /// Invalid input; the message names the field and the valid choices.
    #[error("{0}")]
    Invalid(String),
    /// A file could not be read, written or parsed.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl ResultsError {
    /// An invalid-input error.
    pub fn invalid(message: impl Into<String>) -> Self {
        Self::Invalid(message.into())
    }

    /// An I/O or format error on `path`.
    pub fn io(path: impl Into<PathBuf>, e: impl std::fmt::Display) -> Self {
        Self::Io { path: path.into(), message: e.to_string() }
    }
}
