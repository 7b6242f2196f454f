//! The crate's error type.

use alscal_model::ModelError;
use std::path::PathBuf;
use thiserror::Error;

/// What can go wrong reading an uncertainty model or propagating it.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum TpuError {
    /// The uncertainty file or calibration file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The uncertainty TOML does not parse (unknown key, wrong type, ...).
    #[error("{path}: {message}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// The parser's message (names the key and line).
        message: String,
    },
    /// The calibration JSON does not parse.
    #[error("{path}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A value is out of its allowed range.
    #[error("{path}: `{key}` = {value}: {problem}")]
    BadValue {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// The value.
        value: f64,
        /// What is wrong with it.
        problem: &'static str,
    },
    /// The calibration covariance is inconsistent.
    #[error("{path}: {problem}")]
    BadCalibration {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// The model could not be evaluated (time outside the trajectory, non-finite input).
    #[error(transparent)]
    Model(#[from] ModelError),
}
