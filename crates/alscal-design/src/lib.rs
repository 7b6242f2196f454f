//! # alscal-design: which parameters a calibration design can estimate
//!
//! The seed concludes that a calibration should estimate the parameters with **large sensitivity
//! and low correlation**, and gives no procedure for the choice (docs/model.md section 6). This crate
//! is that procedure, for a design on paper or for the observations of a real calibration:
//!
//! - [`strip`]: nominal strips ([`NominalStrip`]): straight, level flights over flat ground,
//!   their trajectory and measurements, with no files;
//! - [`site`]: a calibration design ([`CalibrationDesign`]: strips over a test site, planar
//!   patches, control points, observation accuracy; TOML), the usual design at a given height and
//!   field of view, and the normal matrix of its observations ([`DesignNormals`]);
//! - [`correlation`]: the correlation analysis of a normal matrix and the recommendation of the
//!   parameters to estimate ([`analyse_design`] → [`CorrelationReport`]), with the exact
//!   identities of docs/model.md section 7 merged first ([`alscal_model::identities`]).
//!
//! Calibration uses the analysis on its own normal matrix to choose what to estimate; the
//! sensitivity reports use it on a design.
//!
//! ```
//! use alscal_design::{analyse_design, CalibrationDesign, NominalStrip};
//! use alscal_model::params::{ErrorParams, Param};
//! use alscal_model::system::SystemModel;
//!
//! // The usual calibration flight at 500 m, ±20°, thinned for the example.
//! let strip = NominalStrip { flying_height: 500.0, fov: 40.0, length: 300.0, ..Default::default() };
//! let mut design = CalibrationDesign::standard(&strip);
//! design.observations_per_patch = 20;
//! let system = SystemModel::default();
//! let normals = design.normal_matrix(&system)?;
//! let report = analyse_design(&system, &ErrorParams::typical().0, &normals, design.max_sigma_ratio);
//! // Boresight roll and the scan-angle offset are one parameter for an aligned scanner.
//! assert!(report.candidates.iter().any(|c| c.name == "boresight.roll-scan_angle_offset"));
//! assert!(report.is_recommended(Param::BoresightPitch.name()));
//! # Ok::<(), alscal_design::DesignError>(())
//! ```
#![warn(missing_docs)]

pub mod correlation;
pub mod error;
pub mod site;
pub mod strip;

pub use correlation::{analyse_design, candidates, CorrelationReport};
pub use error::DesignError;
pub use site::{CalibrationDesign, DesignNormals, NormalMatrix};
pub use strip::NominalStrip;
