//! The model's error type.

use thiserror::Error;

/// What can go wrong when evaluating the model on given data.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ModelError {
    /// A measurement time (plus the time offset) lies outside the trajectory.
    #[error("time {time:.6} s is outside the trajectory {start:.6}–{end:.6} s (no extrapolation)")]
    OutsideTrajectory {
        /// The time asked for (measurement time + time offset), seconds.
        time: f64,
        /// First trajectory epoch.
        start: f64,
        /// Last trajectory epoch.
        end: f64,
    },
    /// Trajectory times must increase strictly.
    #[error("trajectory record {index}: time {time:.6} s does not increase (previous {previous:.6} s)")]
    NonIncreasingTime {
        /// Record index (0-based).
        index: usize,
        /// The previous record's time.
        previous: f64,
        /// This record's time.
        time: f64,
    },
    /// A value that must be finite is NaN or infinite.
    #[error("{what} {index}: {field} is not finite ({value})")]
    NonFinite {
        /// "trajectory record", "measurement", ...
        what: &'static str,
        /// Record index (0-based).
        index: usize,
        /// The offending field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A trajectory needs two epochs to interpolate between.
    #[error("a trajectory needs at least 2 records, got {0}")]
    TooFewRecords(usize),
}

impl ModelError {
    /// What is wrong, for a message that names the record itself: a non-finite value by its
    /// field alone (`range is not finite (NaN)`), any other error as it reads.
    pub fn problem(&self) -> String {
        match self {
            ModelError::NonFinite { field, value, .. } => format!("{field} is not finite ({value})"),
            other => other.to_string(),
        }
    }
}
