//! Errors of the calibration.

use std::path::PathBuf;

/// One combination of parameters that a design cannot determine: a near-null singular vector
/// of the reduced normal matrix (parameters scaled to their typical size, unit diagonal).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct NullDirection {
    /// The singular value (eigenvalue of the unit-diagonal normal matrix; the largest is of order
    /// the number of parameters).
    pub singular_value: f64,
    /// The parameters in the direction and their weights (unit vector, weights above 0.05 shown).
    pub parameters: Vec<(String, f64)>,
}

impl core::fmt::Display for NullDirection {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let terms: Vec<String> = self.parameters.iter().map(|(n, w)| format!("{w:+.3}·{n}")).collect();
        write!(f, "[{}] (singular value {:.3e})", terms.join(" "), self.singular_value)
    }
}

/// What can go wrong in a calibration.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibError {
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A control file record is bad.
    #[error("{path}: record {record}: {message}")]
    Control {
        /// The file.
        path: PathBuf,
        /// 1-based record number (after the header).
        record: usize,
        /// The problem.
        message: String,
    },
    /// A parameter name in `--params` is not known.
    #[error("unknown parameter '{name}' (use a component such as boresight.roll, a group such as boresight or lever_arm_scanner, or auto)")]
    UnknownParameter {
        /// The name given.
        name: String,
    },
    /// A measurement lies outside the trajectory, or another model error.
    #[error("measurement {index}: {source}")]
    Model {
        /// Index of the measurement.
        index: usize,
        /// The cause.
        source: alscal_model::ModelError,
    },
    /// Too little data to calibrate.
    #[error("not enough observations: {message}")]
    TooFewObservations {
        /// What is missing.
        message: String,
    },
    /// The requested parameters cannot be separated by this design.
    #[error("the design cannot determine the requested parameters: {}", describe(.directions))]
    Unobservable {
        /// The near-null directions.
        directions: Vec<NullDirection>,
        /// Advice in words.
        advice: String,
    },
    /// A bad setting.
    #[error("bad setting {name}: {message}")]
    Setting {
        /// The setting.
        name: &'static str,
        /// The problem.
        message: String,
    },
}

fn describe(d: &[NullDirection]) -> String {
    d.iter().map(|x| x.to_string()).collect::<Vec<_>>().join("; ")
}
