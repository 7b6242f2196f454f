//! The crate's error type.

use alscal_model::ModelError;
use std::path::PathBuf;
use thiserror::Error;

/// What can go wrong building a design or its normal matrix.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum DesignError {
    /// A design file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The calibration-design TOML is malformed or has an unknown key.
    #[error("calibration design{}: {message}", path.as_ref().map(|p| format!(" {}", p.display())).unwrap_or_default())]
    Design {
        /// The file, when read from one.
        path: Option<PathBuf>,
        /// What is wrong, naming the key.
        message: String,
    },
    /// A nominal-strip value is out of range.
    #[error("design parameter {name} = {value}: {reason}")]
    BadDesignParameter {
        /// The value's name (`flying_height`, `fov`, ...).
        name: &'static str,
        /// Its value.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A nominal pulse could not be evaluated (outside the strip's trajectory).
    #[error("measurement {index} (time {time:.6} s): {source}")]
    Measurement {
        /// Index of the pulse in its strip (0-based).
        index: u64,
        /// Its time.
        time: f64,
        /// The model's error.
        source: ModelError,
    },
}
