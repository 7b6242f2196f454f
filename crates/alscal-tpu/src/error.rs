//! The crate's error type.

use alscal_formats::FormatError;
use alscal_georef::GeorefError;
use alscal_model::ModelError;
use std::path::PathBuf;
use thiserror::Error;

/// What can go wrong reading an uncertainty model, propagating it or running over files.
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
    /// An input or output file could not be read or written, or is malformed.
    #[error(transparent)]
    Format(#[from] FormatError),
    /// LAS points could not be turned into measurements.
    #[error(transparent)]
    Georef(#[from] GeorefError),
    /// The SMRMSG per-epoch sigmas are inconsistent.
    #[error("{path}: {problem}")]
    Epochs {
        /// The SMRMSG file.
        path: PathBuf,
        /// What is wrong (the epoch and the value).
        problem: String,
    },
    /// The per-point output has an extension the run does not write.
    #[error("{path}: the per-point output must end in .csv, .las or .laz")]
    OutputKind {
        /// The output.
        path: PathBuf,
    },
    /// A pulse's uncertainty could not be propagated.
    #[error("{path}: record {record} (time {time:.6} s): {source}")]
    Record {
        /// The input.
        path: PathBuf,
        /// 1-based record number.
        record: u64,
        /// The pulse time, s.
        time: f64,
        /// What is wrong.
        source: ModelError,
    },
    /// A pulse could not be georeferenced (for its surface normal).
    #[error("{path}: record {record}: {source}")]
    Point {
        /// The input.
        path: PathBuf,
        /// 1-based record number.
        record: u64,
        /// What is wrong.
        source: ModelError,
    },
}
