//! The simulator's error type.

use std::path::PathBuf;
use thiserror::Error;

/// What can go wrong building or running a simulation.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SimError {
    /// The scenario file is not valid TOML or has an unknown key or a wrong type.
    #[error("{}: {message}", path.display())]
    ScenarioParse {
        /// The scenario file (`<built-in>` for the default).
        path: PathBuf,
        /// The parser's message (it names the key and the line).
        message: String,
    },
    /// A scenario value is out of range or inconsistent.
    #[error("scenario: {field}: {message}")]
    Scenario {
        /// The offending key, as in the file (`scanner.pulse_rate`).
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The DEM could not be read or generated.
    #[error(transparent)]
    Dem(#[from] alscal_dem::DemError),
    /// The model rejected a trajectory (internal: the generated trajectory is invalid).
    #[error("trajectory: {0}")]
    Model(#[from] alscal_model::ModelError),
    /// Writing an output file failed (the message names the file).
    #[error(transparent)]
    Format(#[from] alscal_formats::FormatError),
    /// Writing an output failed.
    #[error("{}: {message}", path.display())]
    Output {
        /// The output file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl SimError {
    /// A [`SimError::Scenario`] for `field`.
    pub fn scenario(field: impl Into<String>, message: impl Into<String>) -> Self {
        SimError::Scenario {
            field: field.into(),
            message: message.into(),
        }
    }
}
