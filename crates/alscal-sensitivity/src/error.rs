//! The crate's error type.

use alscal_design::DesignError;
use alscal_formats::FormatError;
use alscal_model::ModelError;
use std::path::PathBuf;
use thiserror::Error;

/// What can go wrong in a sensitivity analysis or a run over files.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SensitivityError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The error-budget TOML is malformed or has an unknown key.
    #[error("error budget{}: {message}", path.as_ref().map(|p| format!(" {}", p.display())).unwrap_or_default())]
    Budget {
        /// The file, when read from one.
        path: Option<PathBuf>,
        /// What is wrong, naming the key.
        message: String,
    },
    /// A nominal strip or calibration design is invalid, or its normal matrix cannot be built.
    #[error(transparent)]
    Design(#[from] DesignError),
    /// A measurement could not be evaluated (outside the trajectory, not finite).
    #[error("measurement {index} (time {time:.6} s): {source}")]
    Measurement {
        /// Index of the measurement in the input (0-based).
        index: u64,
        /// Its time.
        time: f64,
        /// The model's error.
        source: ModelError,
    },
    /// A file could not be read or written, or is malformed.
    #[error(transparent)]
    Format(#[from] FormatError),
    /// The output directory could not be created.
    #[error("{}: cannot create the directory: {source}", path.display())]
    CreateDir {
        /// The directory.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A measurement of a survey file could not be evaluated (outside the trajectory, not finite).
    #[error("{}: record {record}: {}", path.display(), source.problem())]
    Record {
        /// The measurement file.
        path: PathBuf,
        /// 1-based record number.
        record: u64,
        /// The model's error.
        source: ModelError,
    },
    /// A survey's measurement file holds no measurements.
    #[error("{}: no measurements", path.display())]
    NoMeasurements {
        /// The measurement file.
        path: PathBuf,
    },
    /// The analysis was given no points.
    #[error("no measurements to analyse")]
    Empty,
}
