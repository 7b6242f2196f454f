//! `alscal measurements`: LAS/LAZ points + trajectory + system file → the laser measurements
//! (range, scan angle) that produced them, by the exact inversion of the model
//! (`alscal_georef::recover`), with each point's out-of-plane residual (a mounting diagnostic).

use crate::progress::Bar;
use alscal_georef::recover::{recover_file, RecoveryJob};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// Recover laser measurements (range, scan angle) from LAS/LAZ points with GPS time, a
/// trajectory and a system file: the exact inverse of the georeferencing equation (docs/model.md
/// section 4), with the residual out of the scan plane.
#[derive(Args, Debug)]
pub struct MeasurementsArgs {
    /// LAS or LAZ points (any version 1.0–1.4, point format with GPS time: 1, 3–10), with a CRS
    /// in a WKT or GeoTIFF-key VLR (heights taken as ellipsoidal).
    #[arg(long, value_name = "FILE")]
    pub las: PathBuf,
    /// Trajectory: SBET (binary, radians) or CSV with header time,lat,lon,height,roll,pitch,heading
    /// (GPS seconds, degrees, ellipsoidal metres).
    #[arg(long, value_name = "FILE")]
    pub trajectory: PathBuf,
    /// System file (TOML): trajectory reference, lever arms (m), mounting (deg), [errors].
    #[arg(long, value_name = "FILE")]
    pub system: PathBuf,
    /// Output measurements: .csv (time,range,scan_angle,intensity,return_number,strip,along_angle,
    /// out_of_plane; s, m, deg, -, -, point source id, deg, m), .alsm (binary version 2,
    /// docs/formats.md; no out-of-plane column), or .las/.laz: the points themselves (LAS 1.4 point
    /// format 6 in the input's CRS, scale and offsets, coordinates unchanged; GPS time, scan angle,
    /// intensity, return number, classification and point source id kept) with extra bytes
    /// `range` (m), `recovered_scan_angle` (deg), `out_of_plane` (m) and `along_angle` (deg). An
    /// input CRS that cannot be written as WKT falls back to WGS 84 / UTM of the first point, with
    /// a warning. The along-track angle β is the beam's rotation out of the scan plane that puts it
    /// on the point: with it, `alscal georef` reproduces every point exactly; for a planar scanner
    /// whose system file is right it is ~0, and a non-zero value is a mounting error the system
    /// file does not describe.
    #[arg(long, value_name = "FILE")]
    pub output: PathBuf,
    /// GPS week of the survey, needed when the LAS times and the trajectory times are on
    /// different scales (adjusted standard GPS time vs seconds of the week). Output times are on
    /// the trajectory's scale.
    #[arg(long, value_name = "N")]
    pub gps_week: Option<u32>,
    /// No progress bar and no summary.
    #[arg(long, short)]
    pub quiet: bool,
}

impl MeasurementsArgs {
    /// The library's job for these arguments.
    pub fn job(&self) -> RecoveryJob {
        RecoveryJob {
            las: self.las.clone(),
            trajectory: self.trajectory.clone(),
            system: self.system.clone(),
            output: self.output.clone(),
            gps_week: self.gps_week,
        }
    }
}

/// Runs the command.
pub fn run(a: MeasurementsArgs) -> Result<()> {
    let s = recover_file(&a.job(), &mut Bar::new("measurements", a.quiet))?;
    if !a.quiet {
        if s.points == 0 {
            eprintln!("0 points -> {}", a.output.display());
        } else {
            eprintln!(
                "{} points -> {}: range {:.3}–{:.3} m, scan angle {:.3}–{:.3}°, out-of-plane residual \
                 RMS {:.3} m, max {:.3} m",
                s.points,
                a.output.display(),
                s.range[0],
                s.range[1],
                s.scan_angle_deg[0],
                s.scan_angle_deg[1],
                s.out_of_plane_rms,
                s.out_of_plane_max
            );
        }
    }
    Ok(())
}
