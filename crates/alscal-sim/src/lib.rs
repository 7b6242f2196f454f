//! # alscal-sim: an airborne LiDAR survey simulator
//!
//! Simulates a survey with every error of the model (MODEL.md section 4) and the seed's future
//! work (time-varying INS errors, a realistic flight over a DEM, interpolation errors of
//! section 2.2), to produce ground truth for calibration and uncertainty.
#![warn(missing_docs)]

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
