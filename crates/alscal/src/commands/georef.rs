//! `alscal georef`: measurements + trajectory + system file → 3D points.

use crate::progress::Bar;
use alscal_formats::crs::CrsRequest;
use alscal_formats::measurements::MeasurementReader;
use alscal_formats::system::read_system;
use alscal_formats::trajectory::read_trajectory;
use alscal_georef::georeference::{georeference, GeorefOptions};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// Georeference laser measurements (the seed's eq. 2 with every systematic error of the system file).
#[derive(Args, Debug)]
pub struct GeorefArgs {
    /// Trajectory: SBET (binary, radians) or CSV with header time,lat,lon,height,roll,pitch,heading
    /// (GPS seconds, degrees, ellipsoidal metres).
    #[arg(long, value_name = "FILE")]
    pub trajectory: PathBuf,
    /// Measurements: CSV with header time,range,scan_angle (s, m, deg) and optional
    /// intensity,return_number,strip and along_angle (deg, the along-track angle of a conical
    /// scanner; absent = 0), or the binary .alsm format (docs/formats.md).
    #[arg(long, value_name = "FILE")]
    pub measurements: PathBuf,
    /// System file (TOML): trajectory reference, lever arms (m), mounting (deg), [errors].
    #[arg(long, value_name = "FILE")]
    pub system: PathBuf,
    /// Output: .csv (time,x,y,z or per --crs), .las or .laz (LAS 1.4, point format 6, WKT CRS).
    #[arg(long, value_name = "FILE")]
    pub output: PathBuf,
    /// Output coordinate system: ecef (metres), geodetic (lat, lon in degrees, ellipsoidal height),
    /// utm (zone of the first point), utm:<zone><n|s>, or EPSG:<code> (4978, 4979, 4326, 326zz, 327zz,
    /// or a projected code of the projection database, in its own linear unit).
    /// Default: ecef for CSV, utm for LAS/LAZ.
    #[arg(long, value_name = "CRS")]
    pub crs: Option<String>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Runs the command.
pub fn run(a: GeorefArgs) -> Result<()> {
    let is_csv = a
        .output
        .extension()
        .map(|e| e.eq_ignore_ascii_case("csv"))
        .unwrap_or(false);
    let crs = match &a.crs {
        Some(s) => CrsRequest::parse(s).map_err(anyhow::Error::msg)?,
        None if is_csv => CrsRequest::Ecef,
        None => CrsRequest::Utm(None),
    };
    let system = read_system(&a.system)?;
    let trajectory = read_trajectory(&a.trajectory)?;
    let reader = MeasurementReader::open(&a.measurements)?;
    let summary = georeference(
        &trajectory,
        &system,
        reader,
        &a.output,
        &GeorefOptions { crs },
        &mut Bar::new("georef", a.quiet),
    )?;
    if !a.quiet {
        eprintln!(
            "{} points -> {} (EPSG:{})",
            summary.points,
            summary.output.display(),
            summary.epsg
        );
    }
    Ok(())
}
