//! Applanix SBET (Smoothed Best Estimate of Trajectory) files.
//!
//! A headerless sequence of records of 17 little-endian `f64`: time (s), latitude and
//! longitude (rad), altitude (m, ellipsoidal), velocity x/y/z (m/s), roll, pitch, platform
//! heading, wander angle (rad), body acceleration x/y/z (m/s²), body angular rate x/y/z
//! (rad/s). The true heading is `platform heading − wander angle`.

use crate::error::{FormatError, Result};
use alscal_model::geodesy::wrap_pi;
use alscal_model::trajectory::TrajectorySample;
use std::path::Path;

/// Bytes per SBET record.
pub const SBET_RECORD_LEN: usize = 17 * 8;

/// One SBET record, as stored (angles in radians).
#[derive(Copy, Clone, Debug, PartialEq, Default)]
#[allow(missing_docs)]
pub struct SbetRecord {
    pub time: f64,
    pub latitude: f64,
    pub longitude: f64,
    pub altitude: f64,
    pub x_velocity: f64,
    pub y_velocity: f64,
    pub z_velocity: f64,
    pub roll: f64,
    pub pitch: f64,
    pub platform_heading: f64,
    pub wander_angle: f64,
    pub x_acceleration: f64,
    pub y_acceleration: f64,
    pub z_acceleration: f64,
    pub x_angular_rate: f64,
    pub y_angular_rate: f64,
    pub z_angular_rate: f64,
}

impl SbetRecord {
    fn from_bytes(b: &[u8]) -> Self {
        let f = |i: usize| f64::from_le_bytes(b[i * 8..i * 8 + 8].try_into().expect("8 bytes"));
        SbetRecord {
            time: f(0),
            latitude: f(1),
            longitude: f(2),
            altitude: f(3),
            x_velocity: f(4),
            y_velocity: f(5),
            z_velocity: f(6),
            roll: f(7),
            pitch: f(8),
            platform_heading: f(9),
            wander_angle: f(10),
            x_acceleration: f(11),
            y_acceleration: f(12),
            z_acceleration: f(13),
            x_angular_rate: f(14),
            y_angular_rate: f(15),
            z_angular_rate: f(16),
        }
    }
    fn fields(&self) -> [f64; 17] {
        [
            self.time,
            self.latitude,
            self.longitude,
            self.altitude,
            self.x_velocity,
            self.y_velocity,
            self.z_velocity,
            self.roll,
            self.pitch,
            self.platform_heading,
            self.wander_angle,
            self.x_acceleration,
            self.y_acceleration,
            self.z_acceleration,
            self.x_angular_rate,
            self.y_angular_rate,
            self.z_angular_rate,
        ]
    }
    /// True heading, radians: platform heading − wander angle, wrapped to (−π, π].
    pub fn true_heading(&self) -> f64 {
        wrap_pi(self.platform_heading - self.wander_angle)
    }
    /// The trajectory epoch this record describes.
    pub fn to_sample(&self) -> TrajectorySample {
        TrajectorySample {
            time: self.time,
            lat: self.latitude,
            lon: self.longitude,
            height: self.altitude,
            roll: self.roll,
            pitch: self.pitch,
            heading: self.true_heading(),
        }
    }
    /// A record from a trajectory epoch (zero wander angle, velocities, accelerations and rates).
    pub fn from_sample(s: &TrajectorySample) -> Self {
        SbetRecord {
            time: s.time,
            latitude: s.lat,
            longitude: s.lon,
            altitude: s.height,
            roll: s.roll,
            pitch: s.pitch,
            platform_heading: s.heading,
            ..Default::default()
        }
    }
}

const NAMES: [&str; 17] = [
    "time",
    "latitude",
    "longitude",
    "altitude",
    "x velocity",
    "y velocity",
    "z velocity",
    "roll",
    "pitch",
    "platform heading",
    "wander angle",
    "x acceleration",
    "y acceleration",
    "z acceleration",
    "x angular rate",
    "y angular rate",
    "z angular rate",
];

/// Parses SBET bytes; `path` is only used in error messages.
///
/// Rejected with a message naming the record: a length that is not a whole number of
/// 136-byte records (a truncated file), a non-finite value, a latitude outside ±π/2 or a
/// longitude outside ±2π (angles in degrees, or not an SBET at all).
pub fn parse_sbet(path: &Path, bytes: &[u8]) -> Result<Vec<SbetRecord>> {
    if bytes.is_empty() {
        return Err(FormatError::invalid(path, "empty SBET file"));
    }
    if !bytes.len().is_multiple_of(SBET_RECORD_LEN) {
        return Err(FormatError::invalid(
            path,
            format!(
                "not an SBET file or truncated: {} bytes is not a whole number of {}-byte records \
                 ({} complete, {} bytes left over)",
                bytes.len(),
                SBET_RECORD_LEN,
                bytes.len() / SBET_RECORD_LEN,
                bytes.len() % SBET_RECORD_LEN
            ),
        ));
    }
    let mut out = Vec::with_capacity(bytes.len() / SBET_RECORD_LEN);
    for (i, chunk) in bytes.chunks_exact(SBET_RECORD_LEN).enumerate() {
        let r = SbetRecord::from_bytes(chunk);
        let record = i as u64 + 1;
        for (name, v) in NAMES.iter().zip(r.fields()) {
            if !v.is_finite() {
                return Err(FormatError::record(path, record, format!("{name} is not finite ({v})")));
            }
        }
        if r.latitude.abs() > core::f64::consts::FRAC_PI_2 + 1e-12 {
            return Err(FormatError::record(
                path,
                record,
                format!("latitude {} rad is outside ±π/2 (SBET angles are radians)", r.latitude),
            ));
        }
        if r.longitude.abs() > core::f64::consts::TAU {
            return Err(FormatError::record(
                path,
                record,
                format!("longitude {} rad is outside ±2π (SBET angles are radians)", r.longitude),
            ));
        }
        out.push(r);
    }
    Ok(out)
}

/// Reads an SBET file.
pub fn read_sbet(path: impl AsRef<Path>) -> Result<Vec<SbetRecord>> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| FormatError::io(path, e))?;
    parse_sbet(path, &bytes)
}

/// Writes an SBET file atomically.
pub fn write_sbet(path: impl AsRef<Path>, records: &[SbetRecord]) -> Result<()> {
    crate::atomic::write_f64_records(path, records.iter().map(|r| r.fields()))
}
