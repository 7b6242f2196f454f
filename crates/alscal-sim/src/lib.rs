//! # alscal-sim: an airborne LiDAR survey simulator
//!
//! Simulates a survey with every systematic error of the model (docs/model.md section 4), the
//! seed's future work (time-varying INS errors, a realistic flight over a DEM: docs/model.md section 6)
//! and the interpolation errors of the seed's section 2.2, to produce ground truth for
//! calibration and uncertainty. The user guide is `docs/simulator.md`.
//!
//! | module | what |
//! |---|---|
//! | [`scenario`] | the scenario file: every key with a default, unknown keys rejected |
//! | [`flight`] | flight plan (strips by ends or by area), turns, the 1 kHz truth with wind crab and turbulence |
//! | [`navigation`] | the recorded GNSS/INS solution: the truth inverted through the model's errors, drift, noise |
//! | [`scanner`] | scan patterns: the true mirror angle in time |
//! | [`terrain`] | first hit with the bilinear DEM, exact in WGS84 geodesy |
//! | [`scene`] | buildings (flat, gabled, hipped roofs) in an `f64` BVH, and the first hit with the scene |
//! | [`simulate`] | the parallel, deterministic pulse loop that inverts the model for each return |
//! | [`control`] | surveyed ground control points and roof planes from the true scene (`control.csv`) |
//! | [`output`] | the files of `alscal simulate` |
//!
//! ```
//! use alscal_sim::{Scenario, Simulation};
//! use alscal_model::georef::{Georeferencer, Measurement};
//! use alscal_model::trajectory::Trajectory;
//!
//! // A tiny survey: one 60 m strip at 10 kHz over the default hills, noise off.
//! let mut s = Scenario::default();
//! s.flight.strips = vec![alscal_sim::scenario::StripSpec { start: [0.0, 0.0], end: [0.0, 60.0], height: None }];
//! s.flight.height = 200.0;
//! s.scanner.pulse_rate = 10_000.0;
//! s.buildings.count = 0;
//! s.noise = Default::default();
//! let sim = Simulation::prepare(&s)?;
//! let mut returns = Vec::new();
//! let summary = sim.run(&mut returns, &mut |_| {})?;
//! assert_eq!(summary.hits as usize, returns.len());
//!
//! // The recorded measurements, the truth-rate navigation trajectory and the truth system
//! // (the injected errors) give back the true points.
//! let traj = Trajectory::new(sim.navigation.truth_rate.clone().unwrap())?;
//! let g = Georeferencer::new(&sim.truth_system);
//! let r = &returns[0];
//! let p = g.point(&traj, &Measurement { time: r.time, range: r.range, scan_angle: r.scan_angle, along_angle: r.along_angle })?;
//! assert!((p.v - nalgebra::Vector3::from(r.truth)).norm() < 1e-3);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]
// Validation is written `!(x > 0.0)` on purpose: a NaN fails it, where `x <= 0.0` would let it through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod control;
pub mod error;
pub mod flight;
pub mod navigation;
pub mod output;
pub mod scanner;
pub mod scenario;
pub mod scene;
pub mod simulate;
pub mod terrain;

pub use error::SimError;
pub use scenario::Scenario;
pub use simulate::{PulseRecord, PulseSink, Simulation, Summary};
