//! The crate's error type: every variant names the file, and the record or point where there is
//! one.

use alscal_formats::FormatError;
use alscal_model::ModelError;
use std::path::PathBuf;
use thiserror::Error;

/// What can go wrong georeferencing or reverse-georeferencing a file.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum GeorefError {
    /// A file could not be read or written, or is malformed.
    #[error(transparent)]
    Format(#[from] FormatError),
    /// Writing an output failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The output's extension is not one this run writes.
    #[error("{}: output must end in {expected}", path.display())]
    OutputKind {
        /// The output.
        path: PathBuf,
        /// The extensions it may have (`.csv, .las or .laz`).
        expected: &'static str,
    },
    /// A measurement cannot be georeferenced (not finite, outside the trajectory).
    #[error("{}: record {record}: {}", path.display(), source.problem())]
    Record {
        /// The measurement file.
        path: PathBuf,
        /// 1-based record number.
        record: u64,
        /// What is wrong.
        source: ModelError,
    },
    /// A georeferenced point has no coordinates in the output CRS.
    #[error("{}: record {record}: the point lies outside the domain of the output CRS EPSG:{epsg}", path.display())]
    Unprojectable {
        /// The measurement file.
        path: PathBuf,
        /// 1-based record number.
        record: u64,
        /// The output CRS.
        epsg: u32,
    },
    /// A LAS point cannot be turned into a measurement (its time, its CRS, the trajectory).
    #[error("{}: point {point}: {message}", path.display())]
    Point {
        /// The LAS file.
        path: PathBuf,
        /// 1-based point number.
        point: u64,
        /// What is wrong.
        message: String,
    },
    /// The LAS point format has no GPS time.
    #[error("{}: point format {point_format} has no GPS time: points cannot be matched to the trajectory", path.display())]
    NoGpsTime {
        /// The LAS file.
        path: PathBuf,
        /// Its point format.
        point_format: u8,
    },
    /// The LAS times and the trajectory's are on different scales and no GPS week was given.
    #[error(
        "{}: times are in {las_scale} but the trajectory {} is in {trajectory_scale}: give the GPS week with --gps-week N",
        path.display(),
        trajectory.display()
    )]
    TimeScales {
        /// The LAS file.
        path: PathBuf,
        /// Its time scale, described.
        las_scale: &'static str,
        /// The trajectory file.
        trajectory: PathBuf,
        /// The trajectory's time scale, described.
        trajectory_scale: &'static str,
    },
    /// The LAS writer thread stopped early (its error is reported when there is one).
    #[error("{}: the LAS writer stopped", path.display())]
    WriterStopped {
        /// The output.
        path: PathBuf,
    },
    /// A reader or writer thread stopped without a result.
    #[error("the {what} thread panicked")]
    Thread {
        /// Which thread (`LAS reader`, ...).
        what: &'static str,
    },
}
