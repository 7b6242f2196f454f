//! Trajectory files: SBET (binary) and CSV `time,lat,lon,height,roll,pitch,heading`
//! (GPS seconds, degrees, ellipsoidal metres; other columns ignored).

use crate::atomic::AtomicFile;
use crate::csvutil::{csv_error, field_f64, find_columns};
use crate::error::{FormatError, Result};
use crate::sbet::read_sbet;
use alscal_model::trajectory::{Trajectory, TrajectorySample};
use alscal_model::ModelError;
use std::io::Write;
use std::path::Path;

/// The columns a trajectory CSV must have.
pub const TRAJECTORY_CSV_COLUMNS: [&str; 7] = ["time", "lat", "lon", "height", "roll", "pitch", "heading"];

/// True if the path names a CSV file (by extension, case-insensitive).
pub fn is_csv(path: &Path) -> bool {
    path.extension()
        .map(|e| e.eq_ignore_ascii_case("csv") || e.eq_ignore_ascii_case("txt"))
        .unwrap_or(false)
}

/// Reads a trajectory CSV into samples (radians).
pub fn read_trajectory_csv(path: impl AsRef<Path>) -> Result<Vec<TrajectorySample>> {
    let path = path.as_ref();
    let file = std::fs::File::open(path).map_err(|e| FormatError::io(path, e))?;
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(std::io::BufReader::new(file));
    let header = rdr.headers().map_err(|e| csv_error(path, 0, e))?.clone();
    let cols = find_columns(path, &header, &TRAJECTORY_CSV_COLUMNS)?;
    let mut out = Vec::new();
    let mut rec = csv::StringRecord::new();
    let mut n = 0u64;
    loop {
        n += 1;
        match rdr.read_record(&mut rec) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(csv_error(path, n, e)),
        }
        let f = |i: usize| field_f64(path, &rec, n, cols[i], TRAJECTORY_CSV_COLUMNS[i]);
        let lat = f(1)?;
        if lat.abs() > 90.0 {
            return Err(FormatError::record(
                path,
                n,
                format!("lat {lat} is outside ±90 degrees"),
            ));
        }
        out.push(TrajectorySample {
            time: f(0)?,
            lat: lat.to_radians(),
            lon: f(2)?.to_radians(),
            height: f(3)?,
            roll: f(4)?.to_radians(),
            pitch: f(5)?.to_radians(),
            heading: f(6)?.to_radians(),
        });
    }
    Ok(out)
}

/// Writes samples as a trajectory CSV (degrees), atomically.
pub fn write_trajectory_csv(path: impl AsRef<Path>, samples: &[TrajectorySample]) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    let p = f.path().to_path_buf();
    {
        let mut w = f.writer();
        let io = |e| FormatError::io(&p, e);
        writeln!(w, "time,lat,lon,height,roll,pitch,heading").map_err(io)?;
        for s in samples {
            writeln!(
                w,
                "{},{},{},{},{},{},{}",
                s.time,
                s.lat.to_degrees(),
                s.lon.to_degrees(),
                s.height,
                s.roll.to_degrees(),
                s.pitch.to_degrees(),
                s.heading.to_degrees()
            )
            .map_err(|e| FormatError::io(&p, e))?;
        }
        w.flush().map_err(|e| FormatError::io(&p, e))?;
    }
    f.commit()
}

/// Reads a trajectory: CSV for `.csv`/`.txt`, SBET otherwise; validated for interpolation.
pub fn read_trajectory(path: impl AsRef<Path>) -> Result<Trajectory> {
    let path = path.as_ref();
    let samples = if is_csv(path) {
        read_trajectory_csv(path)?
    } else {
        read_sbet(path)?.iter().map(|r| r.to_sample()).collect()
    };
    Trajectory::new(samples).map_err(|e| match e {
        ModelError::NonIncreasingTime { index, previous, time } => FormatError::record(
            path,
            index as u64 + 1,
            format!("time {time} s does not increase (previous record {previous} s)"),
        ),
        ModelError::NonFinite {
            index, field, value, ..
        } => FormatError::record(path, index as u64 + 1, format!("{field} is not finite ({value})")),
        other => FormatError::invalid(path, other.to_string()),
    })
}
