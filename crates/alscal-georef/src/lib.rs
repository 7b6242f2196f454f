//! # alscal-georef: georeference and reverse-georeference files
//!
//! The file-level pipelines of the multi-sensor equation (the seed's eq. 2, docs/model.md sections 3
//! and 4), streamed in bounded memory whatever the input size:
//!
//! - [`georeference`]: trajectory + measurements + system → points (CSV in any supported CRS,
//!   LAS/LAZ), [`georeference::georeference`];
//! - [`recover`]: LAS/LAZ points + trajectory + system → the measurements that produced them
//!   (the exact inverse, with the out-of-plane residual), chunk by chunk ([`recover::Recoverer`])
//!   or file to file ([`recover::recover_file`]).
//!
//! Runs take a typed job or options, return a typed summary and report their progress through
//! [`alscal_formats::progress::Progress`]; errors ([`GeorefError`]) name the file and the record
//! or point.
//!
//! ```
//! use alscal_formats::crs::CrsRequest;
//! use alscal_formats::measurements::{Columns, MeasurementReader, MeasurementRecord, MeasurementWriter};
//! use alscal_formats::progress::Silent;
//! use alscal_georef::georeference::{georeference, GeorefOptions};
//! use alscal_model::prelude::*;
//!
//! let dir = tempfile::tempdir()?;
//! let trajectory = Trajectory::new(vec![
//!     TrajectorySample { time: 0.0, height: 1000.0, ..Default::default() },
//!     TrajectorySample { time: 1.0, lat: 1e-5, height: 1000.0, ..Default::default() },
//! ])?;
//! // One nadir pulse, 1000 m down to the ellipsoid.
//! let input = dir.path().join("m.csv");
//! let mut w = MeasurementWriter::create(&input, Columns::default())?;
//! w.write(&[MeasurementRecord { time: 0.5, range: 1000.0, ..Default::default() }])?;
//! w.finish()?;
//! let output = dir.path().join("p.csv");
//! let summary = georeference(
//!     &trajectory,
//!     &SystemModel::default(),
//!     MeasurementReader::open(&input)?,
//!     &output,
//!     &GeorefOptions { crs: CrsRequest::Geodetic },
//!     &mut Silent,
//! )?;
//! assert_eq!(summary.points, 1);
//! let text = std::fs::read_to_string(&output)?;
//! let height: f64 = text.lines().nth(1).unwrap().split(',').nth(3).unwrap().parse()?;
//! assert!(height.abs() < 1e-6);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod error;
pub mod georeference;
pub mod recover;

pub use error::GeorefError;
