//! # alscal-sensitivity: which errors matter
//!
//! The seed's central result (its section 4 and Table 5) is a list of formulas for how each
//! systematic error moves a ground point, and its conclusion is that a calibration should estimate
//! the parameters with **large sensitivity and low correlation**. The seed never evaluates the
//! formulas over a survey; this crate does, over a survey or a nominal strip (docs/model.md section 5,
//! `docs/sensitivity.md`), and reports them with the design analysis that makes the choice
//! ([`alscal_design`], docs/model.md sections 6 and 7).
//!
//! - [`kernel`]: per point, the exact displacement `P*(p_typ) − P` and the first-order one
//!   `J p_typ` of every parameter component, in east/north/up at the point;
//! - [`analysis`]: statistics over a survey (RMS and maximum horizontal, vertical and 3D, exact
//!   and first-order, over all points and per strip; profile against scan angle; ranking by 3D
//!   RMS), streamed in chunks and evaluated in parallel;
//! - [`budget`]: the typical values (the seed's Table 4 by default) and their TOML file;
//! - [`survey`]: the nominal strip that stands for a survey, for its default calibration design;
//! - [`report`] and [`svg`]: JSON, CSV, Markdown and a self-contained HTML report with inline SVG
//!   (with sweeps over flying height and scan angle of a nominal strip);
//! - [`run`]: a run over files (a survey's trajectory and measurements, or a nominal strip) that
//!   writes the outputs of `alscal sensitivity`.
//!
//! Nominal strips, calibration designs and the correlation analysis that recommends the
//! parameters to estimate are in [`alscal_design`].
//!
//! ```
//! use alscal_model::prelude::*;
//! use alscal_design::NominalStrip;
//! use alscal_sensitivity::{analysis::analyse, budget::ErrorBudget};
//!
//! // A short strip 1000 m above flat ground, ±30°, thinned for the example.
//! let strip = NominalStrip { pulse_rate: 2000.0, scan_rate: 20.0, length: 60.0, ..Default::default() };
//! let system = SystemModel::default();
//! let trajectory = strip.trajectory()?;
//! let measurements = strip.measurements(&system, &trajectory)?;
//! let report = analyse(&system, &ErrorBudget::seed(), &trajectory, &measurements, None)?;
//! // A 0.3° boresight error at 1000 m moves points by metres; a 2 cm range bias by 2 cm at most.
//! assert!(report.parameter(Param::BoresightPitch).exact.rms_3d > 4.0);
//! assert!(report.parameter(Param::RangeBias).exact.max_3d <= 0.02 + 1e-9);
//! # Ok::<(), alscal_sensitivity::SensitivityError>(())
//! ```
#![warn(missing_docs)]

pub mod analysis;
pub mod budget;
pub mod error;
pub mod kernel;
pub mod report;
pub mod run;
pub mod seed;
pub mod stats;
pub mod survey;
pub mod svg;

pub use error::SensitivityError;
