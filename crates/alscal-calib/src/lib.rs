//! # alscal-calib: estimate the systematic errors of an airborne LiDAR system from its strips
//!
//! The seed's purpose (its sections 4 and 5): model the systematic errors, estimate them against
//! reference data by minimising the discrepancies, and recompute the points. This crate does that
//! as a rigorous strip adjustment with plane-based self-calibration (docs/calibration.md), laid
//! out along its data flow:
//!
//! - **unknowns**: [`unknowns`] (system parameters, with the identities of docs/model.md section 7
//!   merged into combined parameters), [`timevarying`] (per-strip trajectory corrections in time:
//!   constant, linear, B-spline; Glira et al. 2016), and the plane of each patch;
//! - **observations**, one kind per module ([`observations`]): the planar patches in the overlaps
//!   of strips, found again as the solution moves (the ICP-like loop of Glira et al. 2015), a pulse
//!   on a patch, control points and planes, and a priori knowledge;
//! - **robust kernels** ([`robust`]), separate from the observations they weight;
//! - **the linear system** (`normals`): normal equations with the planes eliminated plane by plane
//!   (Skaloud and Lichti 2006), summed in a fixed order, with per-cluster sums (`clusters`);
//! - **solving** (`solve`) with the per-strip corrections' constraints, and the design check with
//!   level-flight merges (`design`);
//! - **the optimiser** (`adjustment`): Gauss-Newton with step halving inside the outer
//!   patch-finding loop, in stages; the automatic choice of unknowns (`selection`);
//! - **marginals**: the formal and cluster-robust covariance (`covariance`), the slow navigation
//!   errors as random effects (`random_effects`);
//! - **results** ([`result`]): `calibration.json`; [`stats`]: strip-to-strip discrepancies before
//!   and after; [`report`]: an HTML report;
//! - [`survey`]: the data and the local frame; [`synthetic`]: surveys with known truth over planar
//!   scenes, for tests and benchmarks.
#![warn(missing_docs)]

mod adjustment;
mod clusters;
mod covariance;
mod design;
pub mod error;
mod normals;
pub mod observations;
mod random_effects;
pub mod report;
pub mod result;
pub mod robust;
mod selection;
pub mod settings;
mod solve;
pub mod stats;
pub mod survey;
pub mod synthetic;
pub mod timevarying;
pub mod tolerance;
pub mod unknowns;

#[cfg(test)]
mod test_support;

pub use adjustment::calibrate;
pub use design::LEVEL_FLIGHT_CORRELATION;
pub use error::CalibError;
pub use observations::control::{read_control, ControlTarget};
pub use random_effects::MAX_RANDOM_EFFECTS;
pub use result::{Calibration, Estimate, IterationLog, NavigationEffects, TimeVaryingResult};
pub use robust::{Robust, OUTLIER_LIMIT};
pub use settings::{Settings, MAX_UNKNOWNS};
pub use survey::{LocalFrame, Survey};
pub use unknowns::ParamChoice;
