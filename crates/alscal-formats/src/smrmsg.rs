//! Applanix SMRMSG accuracy files (`smrmsg_*.out`): the per-epoch RMS of the smoothed
//! trajectory (SBET) that POSPac writes beside it, used by the uncertainty analysis.
//!
//! # Layout
//!
//! A headerless sequence of records of 10 little-endian `f64` (80 bytes), as declared by the
//! `RMS_OUTPUT_T` structure of `FileRMSOutput.h` in the PFM/ABE hydrographic tools (J. C. Depner,
//! U.S. Naval Oceanographic Office, public domain) and read field for field by PDAL's
//! `readers.smrmsg` (GpsTime, North/East/Down position RMS, North/East/Down velocity RMS,
//! Roll/Pitch/Heading RMS):
//!
//! | # | field | unit in the file |
//! |---|---|---|
//! | 0 | time | GPS seconds of the week |
//! | 1–3 | north, east, down position RMS | m |
//! | 4–6 | north, east, down velocity RMS | m/s |
//! | 7–9 | roll, pitch, heading RMS | **arc minutes** |
//!
//! (`FileRMSOutput.h` names the second and fifth fields "south"; they are the east components.)
//! alscal converts the attitude RMS to radians on reading and back on writing.
//!
//! [`AccuracySeries::at`] interpolates linearly in time between epochs (the RMS are smooth over
//! the 1–200 Hz spacing of these files); a time outside the file is an error, never an
//! extrapolation.

use crate::error::{FormatError, Result};
use std::path::Path;

/// Bytes per SMRMSG record.
pub const SMRMSG_RECORD_LEN: usize = 10 * 8;
/// Radians per arc minute.
pub const ARCMIN: f64 = core::f64::consts::PI / (180.0 * 60.0);

/// The accuracy of the trajectory at one epoch (SI units: metres, m/s, radians).
#[derive(Copy, Clone, Debug, PartialEq, Default)]
pub struct AccuracyRecord {
    /// Time, GPS seconds of the week.
    pub time: f64,
    /// Position RMS north, east, down, m.
    pub position_ned: [f64; 3],
    /// Velocity RMS north, east, down, m/s.
    pub velocity_ned: [f64; 3],
    /// Roll, pitch, heading RMS, radians.
    pub attitude: [f64; 3],
}

impl AccuracyRecord {
    fn from_bytes(b: &[u8]) -> Self {
        let f = |i: usize| f64::from_le_bytes(b[i * 8..i * 8 + 8].try_into().expect("8 bytes"));
        AccuracyRecord {
            time: f(0),
            position_ned: [f(1), f(2), f(3)],
            velocity_ned: [f(4), f(5), f(6)],
            attitude: [f(7) * ARCMIN, f(8) * ARCMIN, f(9) * ARCMIN],
        }
    }
    fn fields(&self) -> [f64; 10] {
        let [p0, p1, p2] = self.position_ned;
        let [v0, v1, v2] = self.velocity_ned;
        let [a0, a1, a2] = self.attitude;
        [self.time, p0, p1, p2, v0, v1, v2, a0 / ARCMIN, a1 / ARCMIN, a2 / ARCMIN]
    }
}

const NAMES: [&str; 10] = [
    "time",
    "north position RMS",
    "east position RMS",
    "down position RMS",
    "north velocity RMS",
    "east velocity RMS",
    "down velocity RMS",
    "roll RMS",
    "pitch RMS",
    "heading RMS",
];

/// Parses SMRMSG bytes; `path` is only used in messages. Rejected with a message naming the
/// record: a length that is not a whole number of 80-byte records, a non-finite or negative RMS,
/// non-increasing times.
pub fn parse_smrmsg(path: &Path, bytes: &[u8]) -> Result<Vec<AccuracyRecord>> {
    if bytes.is_empty() {
        return Err(FormatError::invalid(path, "empty SMRMSG file"));
    }
    if !bytes.len().is_multiple_of(SMRMSG_RECORD_LEN) {
        return Err(FormatError::invalid(
            path,
            format!(
                "not an SMRMSG file or truncated: {} bytes is not a whole number of {}-byte records \
                 ({} complete, {} bytes left over)",
                bytes.len(),
                SMRMSG_RECORD_LEN,
                bytes.len() / SMRMSG_RECORD_LEN,
                bytes.len() % SMRMSG_RECORD_LEN
            ),
        ));
    }
    let mut out: Vec<AccuracyRecord> = Vec::with_capacity(bytes.len() / SMRMSG_RECORD_LEN);
    for (i, chunk) in bytes.chunks_exact(SMRMSG_RECORD_LEN).enumerate() {
        let record = i as u64 + 1;
        let raw: Vec<f64> = (0..10)
            .map(|k| f64::from_le_bytes(chunk[k * 8..k * 8 + 8].try_into().expect("8 bytes")))
            .collect();
        for (k, (name, v)) in NAMES.iter().zip(&raw).enumerate() {
            if !v.is_finite() {
                return Err(FormatError::record(path, record, format!("{name} is not finite ({v})")));
            }
            if k > 0 && *v < 0.0 {
                return Err(FormatError::record(path, record, format!("{name} is negative ({v})")));
            }
        }
        let r = AccuracyRecord::from_bytes(chunk);
        if let Some(prev) = out.last() {
            if r.time <= prev.time {
                return Err(FormatError::record(
                    path,
                    record,
                    format!("time {} s does not increase (previous record {} s)", r.time, prev.time),
                ));
            }
        }
        out.push(r);
    }
    Ok(out)
}

/// Reads an SMRMSG file.
pub fn read_smrmsg(path: impl AsRef<Path>) -> Result<Vec<AccuracyRecord>> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| FormatError::io(path, e))?;
    parse_smrmsg(path, &bytes)
}

/// Writes an SMRMSG file atomically (attitude RMS converted back to arc minutes).
pub fn write_smrmsg(path: impl AsRef<Path>, records: &[AccuracyRecord]) -> Result<()> {
    crate::atomic::write_f64_records(path, records.iter().map(|r| r.fields()))
}

/// A per-epoch accuracy series, interpolated in time.
#[derive(Clone, Debug)]
pub struct AccuracySeries {
    records: Vec<AccuracyRecord>,
}

impl AccuracySeries {
    /// From records with strictly increasing times (as [`read_smrmsg`] returns them).
    pub fn new(records: Vec<AccuracyRecord>) -> std::result::Result<Self, String> {
        if records.is_empty() {
            return Err("an accuracy series needs at least one record".into());
        }
        if let Some(w) = records.windows(2).position(|w| w[1].time <= w[0].time) {
            return Err(format!("record {}: time does not increase", w + 2));
        }
        Ok(Self { records })
    }
    /// Reads an SMRMSG file into a series.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::new(read_smrmsg(path)?).map_err(|e| FormatError::invalid(path, e))
    }
    /// The records.
    pub fn records(&self) -> &[AccuracyRecord] {
        &self.records
    }
    /// First and last epoch times.
    pub fn span(&self) -> (f64, f64) {
        (self.records[0].time, self.records[self.records.len() - 1].time)
    }
    /// The accuracy at time `t`, linear between epochs; an error outside the series.
    pub fn at(&self, t: f64) -> std::result::Result<AccuracyRecord, String> {
        let (t0, t1) = self.span();
        if !(t >= t0 && t <= t1) {
            return Err(format!("time {t} s is outside the accuracy file {t0}–{t1} s"));
        }
        let r = &self.records;
        let i = r
            .partition_point(|x| x.time <= t)
            .saturating_sub(1)
            .min(r.len().saturating_sub(2));
        if r.len() == 1 {
            return Ok(r[0]);
        }
        let (a, b) = (&r[i], &r[i + 1]);
        let u = (t - a.time) / (b.time - a.time);
        let lerp3 = |x: [f64; 3], y: [f64; 3]| [0, 1, 2].map(|k| x[k] + u * (y[k] - x[k]));
        Ok(AccuracyRecord {
            time: t,
            position_ned: lerp3(a.position_ned, b.position_ned),
            velocity_ned: lerp3(a.velocity_ned, b.velocity_ned),
            attitude: lerp3(a.attitude, b.attitude),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(time: f64, k: f64) -> AccuracyRecord {
        AccuracyRecord {
            time,
            position_ned: [0.02 * k, 0.03 * k, 0.05 * k],
            velocity_ned: [0.001 * k, 0.002 * k, 0.003 * k],
            attitude: [0.5 * k * ARCMIN, 0.6 * k * ARCMIN, 1.2 * k * ARCMIN],
        }
    }

    #[test]
    fn bytes_are_the_documented_layout_and_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("smrmsg_test.out");
        let recs = vec![rec(400825.0, 1.0), rec(400825.005, 2.0), rec(400825.01, 4.0)];
        write_smrmsg(&p, &recs).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(bytes.len(), 3 * 80);
        // Field 9 of record 2 is the heading RMS in arc minutes: 1.2 · 2 = 2.4.
        let heading = f64::from_le_bytes(bytes[80 + 72..80 + 80].try_into().unwrap());
        assert!((heading - 2.4).abs() < 1e-12);
        let back = read_smrmsg(&p).unwrap();
        for (a, b) in recs.iter().zip(&back) {
            assert_eq!(a.time, b.time);
            assert_eq!(a.position_ned, b.position_ned);
            for k in 0..3 {
                // Through arc minutes and back: a few ulps.
                assert!((a.attitude[k] - b.attitude[k]).abs() < 1e-18);
            }
        }
    }

    #[test]
    fn interpolation_is_linear_and_bounded() {
        let s = AccuracySeries::new(vec![rec(10.0, 1.0), rec(11.0, 3.0), rec(13.0, 4.0)]).unwrap();
        // A quarter of the way from k = 1 to 3 is k = 1.5; the north RMS is then 0.03 m.
        let a = s.at(10.25).unwrap();
        assert!((a.position_ned[0] - 0.03).abs() < 1e-15);
        assert!((a.attitude[2] - 1.8 * ARCMIN).abs() < 1e-15);
        assert_eq!(s.at(13.0).unwrap().position_ned, rec(13.0, 4.0).position_ned);
        assert_eq!(s.at(10.0).unwrap().velocity_ned, rec(10.0, 1.0).velocity_ned);
        assert!(s.at(9.99).unwrap_err().contains("outside"));
        assert!(s.at(f64::NAN).is_err());
        let one = AccuracySeries::new(vec![rec(5.0, 1.0)]).unwrap();
        assert_eq!(one.at(5.0).unwrap().position_ned, rec(5.0, 1.0).position_ned);
    }

    #[test]
    fn bad_files_name_the_record() {
        let p = Path::new("smrmsg_bad.out");
        let e = parse_smrmsg(p, &[0u8; 81]).unwrap_err().to_string();
        assert!(e.contains("smrmsg_bad.out") && e.contains("80-byte"), "{e}");
        let mut b = Vec::new();
        for r in [rec(2.0, 1.0), rec(1.0, 1.0)] {
            for v in r.fields() {
                b.extend_from_slice(&v.to_le_bytes());
            }
        }
        let e = parse_smrmsg(p, &b).unwrap_err().to_string();
        assert!(e.contains("record 2") && e.contains("does not increase"), "{e}");
        b[8..16].copy_from_slice(&(-1.0f64).to_le_bytes());
        let e = parse_smrmsg(p, &b).unwrap_err().to_string();
        assert!(e.contains("record 1") && e.contains("negative"), "{e}");
    }
}
