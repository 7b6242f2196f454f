//! # alscal-calib: estimate the systematic errors of an airborne LiDAR system from its strips
//!
//! The seed's purpose (its sections 4 and 5): model the systematic errors, estimate them against
//! reference data by minimising the discrepancies, and recompute the points. This crate does that
//! as a rigorous strip adjustment with plane-based self-calibration (docs/calibration.md):
//!
//! - [`patches`]: planar patches in the overlaps of strips (k-d trees, planarity tests), found again
//!   as the solution moves (the ICP-like loop of Glira et al. 2015);
//! - [`adjust`]: Gauss-Newton over the chosen parameters with the analytic Jacobian of
//!   `alscal_model::jacobian` and one plane unknown per patch (Skaloud and Lichti 2006), the planes
//!   eliminated by a Schur complement, robust IRLS weights, a-posteriori σ0, standard deviations and
//!   correlations; control points and planes as planes with priors;
//! - [`unknowns`]: the identities of MODEL.md section 7 merged into combined parameters;
//! - [`stats`]: strip-to-strip discrepancies before and after, on the same pulses;
//! - [`control`]: control targets from CSV; [`survey`]: the data and the local frame;
//! - [`timevarying`]: per-strip INS attitude and GNSS bias corrections in time (constant,
//!   linear, B-spline; Glira et al. 2016), estimated beside the system parameters;
//! - [`synthetic`]: surveys with known truth over planar scenes, for tests and benchmarks;
//! - [`report`]: `calibration.json` and a self-contained HTML report.
#![warn(missing_docs)]

pub mod adjust;
pub mod control;
pub mod error;
pub mod patches;
pub mod report;
pub mod stats;
pub mod survey;
pub mod synthetic;
pub mod timevarying;
pub mod tolerance;
pub mod unknowns;

pub use adjust::{calibrate, Calibration, ControlTarget, Robust, Settings};
pub use error::CalibError;
pub use survey::{LocalFrame, Survey};
pub use unknowns::ParamChoice;
