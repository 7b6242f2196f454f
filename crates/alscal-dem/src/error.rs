//! The DEM crate's error type.

use std::path::PathBuf;
use thiserror::Error;

/// What can go wrong reading or building a DEM.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum DemError {
    /// The file could not be opened or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The TIFF decoder rejected the file.
    #[error("{}: not a readable TIFF: {source}", path.display())]
    Tiff {
        /// The file.
        path: PathBuf,
        /// The decoder's error.
        source: tiff::TiffError,
    },
    /// A tag that a GeoTIFF DEM needs is absent.
    #[error("{}: missing GeoTIFF tag {tag} ({name}): cannot place the grid on the Earth", path.display())]
    MissingTag {
        /// The file.
        path: PathBuf,
        /// The tag number.
        tag: u16,
        /// The tag's name.
        name: &'static str,
    },
    /// A tag or the image holds something a DEM cannot be made of.
    #[error("{}: {what}", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What is wrong, in words.
        what: String,
    },
    /// Grid dimensions and values do not agree, or a parameter is out of range.
    #[error("invalid DEM: {0}")]
    Invalid(String),
}
