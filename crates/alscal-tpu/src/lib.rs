//! # alscal-tpu: per-point total propagated uncertainty of airborne LiDAR points
//!
//! The seed (Yoo, Lee, Kim, Kang, *Error Analysis and Modeling of Airborne LIDAR System*) models
//! the **systematic** errors of the multi-sensor equation (its eq. 2, docs/model.md section 4) and their
//! first-order effect on a ground point (its Table 5, docs/model.md section 5). Every one of them has a
//! **random** counterpart: sensor noise (GNSS position, INS attitude, range, scan angle, time) and
//! the remaining uncertainty of the installation (boresight, lever arms) or of a calibration.
//! This crate propagates those standard deviations through the analytic Jacobian of
//! `alscal_model::jacobian` to a 3 × 3 covariance per point in east/north/up at the point
//! ([`propagate`]), with a beam-footprint/incidence-angle term on surfaces whose normal is known
//! or estimated from neighbouring points ([`normals`]), and checks the propagation against a Monte
//! Carlo simulation of the full non-linear equation ([`montecarlo`]).
//!
//! - [`model`]: the random error model (uncertainty TOML, docs/uncertainty.md), per-epoch sigmas;
//! - [`sources`]: the random sources, each with its file key, unit and the parameter it acts
//!   through: the one table the model, the propagation, the Monte Carlo check and the summary read;
//! - [`calibration`]: the calibration's parameter covariance (`calibration.json`);
//! - [`propagate`]: `Σ = Σ_k σ_k² J_k J_kᵀ + J_p C J_pᵀ`, INS Euler-angle columns by the chain rule;
//! - [`normals`]: PCA normals from the k nearest points (kiddo k-d tree);
//! - [`montecarlo`]: sampled versus propagated covariance;
//! - [`summary`]: per-strip statistics (streaming histograms) and the 95 % confidence factors;
//! - [`report`]: a self-contained HTML report with an inline SVG map;
//! - [`run`]: a run over files (measurements or LAS/LAZ, trajectory, system and uncertainty files)
//!   writing the per-point σ, the summary JSON ([`run::TpuSummary`]) and the report.
//!
//! ```
//! use alscal_model::prelude::*;
//! use alscal_tpu::propagate::Cursor;
//! use alscal_tpu::{Propagator, SurfaceNormal, UncertaintyModel};
//!
//! // Level flight due north at 1000 m, a nadir pulse; 3 cm of GNSS noise north, 2 cm range noise.
//! let trajectory = Trajectory::new(vec![
//!     TrajectorySample { time: 0.0, height: 1000.0, ..Default::default() },
//!     TrajectorySample { time: 1.0, lat: 1e-5, height: 1000.0, ..Default::default() },
//! ])?;
//! let model = UncertaintyModel::parse(
//!     "[gnss]\nnorth = 0.03\n[range]\nsigma = 0.02\n",
//!     std::path::Path::new("u.toml"),
//! )?;
//! let prop = Propagator::new(&SystemModel::default(), model);
//! let m = Measurement { time: 0.5, range: 1000.0, scan_angle: 0.0, along_angle: 0.0 };
//! let tpu = prop.measurement(&trajectory, &m, SurfaceNormal::Vertical, &mut Cursor::default())?;
//! assert!((tpu.sigma_north() - 0.03).abs() < 1e-9);
//! assert!((tpu.sigma_vertical() - 0.02).abs() < 1e-9); // the nadir beam is vertical
//! assert!((tpu.vertical_95() - 1.96 * 0.02).abs() < 1e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Confidence levels: every `sigma_*` is 1-sigma; `horizontal_95 = 2.4477 √((σ_E²+σ_N²)/2)`
//! (NSSDA circular, FGDC-STD-007.3-1998) and `vertical_95 = 1.96 σ_U`.
#![warn(missing_docs)]

pub mod calibration;
pub mod error;
pub mod model;
pub mod montecarlo;
pub mod normals;
pub mod propagate;
pub mod report;
pub mod run;
pub mod sources;
pub mod summary;

pub use calibration::CalibrationCovariance;
pub use error::TpuError;
pub use model::{NormalSource, UncertaintyModel};
pub use montecarlo::{monte_carlo, McComparison};
pub use propagate::{PointTpu, Propagator, SurfaceNormal, HORIZONTAL_95, VERTICAL_95};
pub use sources::{Sigmas, Source, SOURCES};
