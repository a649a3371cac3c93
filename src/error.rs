//! The library's error type: one enum for every fallible operation, with a stable kind per variant.

use std::path::PathBuf;

/// Result alias used across the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in the library. Messages are complete sentences a user can act on.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An argument is malformed, out of range, or inconsistent with another argument.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// A number that must be finite is NaN or infinite.
    #[error("non-finite value: {0}")]
    NonFinite(String),
    /// A file or text could not be parsed.
    #[error("parse error in {source_name}, line {line}: {message}")]
    Parse {
        /// File name or description of the text being parsed.
        source_name: String,
        /// 1-based line number (0 when not applicable).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// An input would need more memory or time than the library allows.
    #[error("resource limit: {0}")]
    Limit(String),
    /// A model bundle or runtime library is missing, malformed or of the wrong version.
    #[error("model error: {0}")]
    Model(String),
    /// The inference runtime failed.
    #[error("runtime error: {0}")]
    Runtime(String),
    /// The simulation could not proceed.
    #[error("simulation error: {0}")]
    Simulation(String),
    /// The operation was cancelled by the caller.
    #[error("cancelled")]
    Cancelled,
}

impl Error {
    /// Shorthand for [`Error::InvalidArgument`].
    pub fn invalid(msg: impl Into<String>) -> Error {
        Error::InvalidArgument(msg.into())
    }

    /// Shorthand for [`Error::Io`].
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Error {
        Error::Io { path: path.into(), source }
    }
}
