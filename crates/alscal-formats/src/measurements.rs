//! Laser measurements: CSV `time,range,scan_angle[,intensity,return_number,strip,along_angle]`
//! (s, m, deg, …, deg) and the binary `.alsm` format for large inputs.
//!
//! `along_angle` is the beam's along-track angle `β` (degrees, positive forward; see
//! [`alscal_model::georef`]): absent, it is zero, as for every scanner whose beam stays in the scan
//! plane. A conical (Palmer) scanner, or measurements recovered from points that lie off the scan
//! plane, carry it.
//!
//! # The `.alsm` binary format (versions 1 and 2)
//!
//! Little-endian throughout. A 64-byte header, then fixed 32-byte records (version 1) or 40-byte
//! records (version 2, written only when the along-track angle is present: the first 32 bytes as in
//! version 1, then `f64` along-track angle in degrees at offset 32):
//!
//! | offset | type | header field |
//! |---|---|---|
//! | 0 | `[u8; 8]` | magic `ALSMEAS1` |
//! | 8 | `u32` | version = 1 or 2 |
//! | 12 | `u32` | header size = 64 |
//! | 16 | `u32` | record size = 32 (version 1) or 40 (version 2) |
//! | 20 | `u32` | columns present: bit 0 intensity, bit 1 return_number, bit 2 strip, bit 3 along_angle |
//! | 24 | `u64` | number of records |
//! | 32 | `[u8; 32]` | reserved, zero |
//!
//! | offset | type | record field |
//! |---|---|---|
//! | 0 | `f64` | time, s |
//! | 8 | `f64` | range, m |
//! | 16 | `f64` | scan angle, degrees |
//! | 24 | `u16` | intensity |
//! | 26 | `u8` | return number |
//! | 27 | `u8` | reserved |
//! | 28 | `u16` | strip (written as LAS point source id) |
//! | 30 | `u16` | reserved |
//! | 32 | `f64` | along-track angle, degrees (version 2 only) |
//!
//! In Python: `np.fromfile(path, dtype=np.dtype([("time", "<f8"), ("range", "<f8"),
//! ("scan_angle", "<f8"), ("intensity", "<u2"), ("return_number", "u1"), ("_r0", "u1"),
//! ("strip", "<u2"), ("_r1", "<u2")]), offset=64)` for version 1; append `("along_angle", "<f8")`
//! for version 2.

use crate::atomic::AtomicFile;
use crate::csvutil::{csv_error, field_f64, field_uint, find_columns, find_optional};
use crate::error::{FormatError, Result};
use alscal_model::georef::Measurement;
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Magic bytes of the binary format.
pub const ALSM_MAGIC: &[u8; 8] = b"ALSMEAS1";
/// Header length of the binary format.
pub const ALSM_HEADER_LEN: usize = 64;
/// Record length of the binary format, version 1.
pub const ALSM_RECORD_LEN: usize = 32;
/// Record length of the binary format, version 2 (with the along-track angle).
pub const ALSM_RECORD_LEN_V2: usize = 40;

/// One measurement with the attributes carried through to the output.
#[derive(Copy, Clone, Debug, PartialEq, Default)]
pub struct MeasurementRecord {
    /// Pulse time, s.
    pub time: f64,
    /// Range, m.
    pub range: f64,
    /// Scan angle, degrees (positive to starboard).
    pub scan_angle_deg: f64,
    /// Intensity (0 if absent).
    pub intensity: u16,
    /// Return number (0 if absent).
    pub return_number: u8,
    /// Strip / flight line (0 if absent).
    pub strip: u16,
    /// Along-track angle `β`, degrees (positive forward; 0 if absent: the beam in the scan plane).
    pub along_angle_deg: f64,
}

impl MeasurementRecord {
    /// The model's measurement (scan angle in radians).
    #[inline]
    pub fn measurement(&self) -> Measurement {
        Measurement {
            time: self.time,
            range: self.range,
            scan_angle: self.scan_angle_deg.to_radians(),
            along_angle: self.along_angle_deg.to_radians(),
        }
    }
}

/// Which optional columns a measurement file has.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Default)]
pub struct Columns {
    /// `intensity`.
    pub intensity: bool,
    /// `return_number`.
    pub return_number: bool,
    /// `strip`.
    pub strip: bool,
    /// `along_angle` (a `.alsm` file with it is version 2).
    pub along_angle: bool,
}

impl Columns {
    /// All optional columns.
    pub const ALL: Columns = Columns {
        intensity: true,
        return_number: true,
        strip: true,
        along_angle: true,
    };
    /// The attribute columns (intensity, return number, strip) without the along-track angle: a
    /// planar scanner's measurements.
    pub const ATTRIBUTES: Columns = Columns {
        intensity: true,
        return_number: true,
        strip: true,
        along_angle: false,
    };
    fn bits(self) -> u32 {
        self.intensity as u32
            | (self.return_number as u32) << 1
            | (self.strip as u32) << 2
            | (self.along_angle as u32) << 3
    }
    fn from_bits(b: u32) -> Self {
        Columns {
            intensity: b & 1 != 0,
            return_number: b & 2 != 0,
            strip: b & 4 != 0,
            along_angle: b & 8 != 0,
        }
    }
    fn record_len(self) -> usize {
        if self.along_angle {
            ALSM_RECORD_LEN_V2
        } else {
            ALSM_RECORD_LEN
        }
    }
    /// Names of the present optional columns, in file order.
    pub fn names(self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.intensity {
            v.push("intensity");
        }
        if self.return_number {
            v.push("return_number");
        }
        if self.strip {
            v.push("strip");
        }
        if self.along_angle {
            v.push("along_angle");
        }
        v
    }
}

/// True if the path names a binary measurement file (`.alsm`).
pub fn is_binary(path: &Path) -> bool {
    path.extension()
        .map(|e| e.eq_ignore_ascii_case("alsm"))
        .unwrap_or(false)
}

enum Source {
    Csv {
        rdr: Box<csv::Reader<BufReader<std::fs::File>>>,
        cols: [usize; 3],
        opt: [Option<usize>; 4],
        rec: csv::StringRecord,
    },
    Binary {
        rdr: BufReader<std::fs::File>,
        remaining: u64,
        record_len: usize,
        buf: Vec<u8>,
    },
}

/// Reads measurements in chunks (bounded memory), CSV or binary by extension.
pub struct MeasurementReader {
    path: PathBuf,
    source: Source,
    columns: Columns,
    /// Records read so far (the 1-based number of the last one).
    read: u64,
    total: Option<u64>,
}

impl std::fmt::Debug for MeasurementReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeasurementReader")
            .field("path", &self.path)
            .field("read", &self.read)
            .finish()
    }
}

impl MeasurementReader {
    /// Opens a measurement file and checks its header.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let file = std::fs::File::open(&path).map_err(|e| FormatError::io(&path, e))?;
        if is_binary(&path) {
            let len = file.metadata().map_err(|e| FormatError::io(&path, e))?.len();
            let mut rdr = BufReader::with_capacity(1 << 20, file);
            let mut h = [0u8; ALSM_HEADER_LEN];
            rdr.read_exact(&mut h)
                .map_err(|_| FormatError::invalid(&path, "too short for an .alsm header (64 bytes)"))?;
            if &h[0..8] != ALSM_MAGIC {
                return Err(FormatError::invalid(&path, "not an .alsm measurement file (bad magic)"));
            }
            let u32_at = |i: usize| u32::from_le_bytes(h[i..i + 4].try_into().expect("4 bytes"));
            let (version, hlen, rlen) = (u32_at(8), u32_at(12), u32_at(16));
            let columns = Columns::from_bits(u32_at(20));
            let layout_ok = hlen as usize == ALSM_HEADER_LEN
                && match version {
                    1 => rlen as usize == ALSM_RECORD_LEN && !columns.along_angle,
                    2 => rlen as usize == ALSM_RECORD_LEN_V2 && columns.along_angle,
                    _ => false,
                };
            if !layout_ok {
                return Err(FormatError::invalid(
                    &path,
                    format!(
                        "unsupported .alsm layout (version {version}, header {hlen}, record {rlen} bytes, \
                         along_angle {})",
                        if columns.along_angle { "present" } else { "absent" }
                    ),
                ));
            }
            let count = u64::from_le_bytes(h[24..32].try_into().expect("8 bytes"));
            let expected = count
                .checked_mul(rlen as u64)
                .and_then(|b| b.checked_add(ALSM_HEADER_LEN as u64))
                .unwrap_or(u64::MAX);
            if len != expected {
                return Err(FormatError::invalid(
                    &path,
                    format!("header says {count} records ({expected} bytes) but the file has {len} bytes (truncated?)"),
                ));
            }
            return Ok(Self {
                columns,
                source: Source::Binary {
                    rdr,
                    remaining: count,
                    record_len: rlen as usize,
                    buf: Vec::new(),
                },
                path,
                read: 0,
                total: Some(count),
            });
        }
        let mut rdr = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(BufReader::with_capacity(1 << 20, file));
        let header = rdr.headers().map_err(|e| csv_error(&path, 0, e))?.clone();
        let c = find_columns(&path, &header, &["time", "range", "scan_angle"])?;
        let opt = [
            find_optional(&header, "intensity"),
            find_optional(&header, "return_number"),
            find_optional(&header, "strip"),
            find_optional(&header, "along_angle"),
        ];
        let columns = Columns {
            intensity: opt[0].is_some(),
            return_number: opt[1].is_some(),
            strip: opt[2].is_some(),
            along_angle: opt[3].is_some(),
        };
        Ok(Self {
            source: Source::Csv {
                rdr: Box::new(rdr),
                cols: [c[0], c[1], c[2]],
                opt,
                rec: csv::StringRecord::new(),
            },
            columns,
            path,
            read: 0,
            total: None,
        })
    }

    /// The optional columns present.
    pub fn columns(&self) -> Columns {
        self.columns
    }
    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }
    /// The number of records, when the format says so up front (binary).
    pub fn total(&self) -> Option<u64> {
        self.total
    }
    /// Records read so far.
    pub fn records_read(&self) -> u64 {
        self.read
    }

    /// Reads every remaining measurement with its strip: the file's strip column, or without
    /// one, strips split where the time jumps by more than [`STRIP_GAP_S`]
    /// ([`strips_by_time_gaps`]).
    pub fn read_strips(mut self) -> Result<StripMeasurements> {
        let has_strip = self.columns().strip;
        let mut measurements = Vec::new();
        let mut strips = Vec::new();
        let mut chunk: Vec<MeasurementRecord> = Vec::new();
        loop {
            chunk.clear();
            if self.next_chunk(&mut chunk, 1 << 17)? == 0 {
                break;
            }
            for r in &chunk {
                measurements.push(r.measurement());
                strips.push(r.strip);
            }
        }
        if !has_strip {
            strips = strips_by_time_gaps(&measurements);
        }
        Ok(StripMeasurements { measurements, strips })
    }

    /// Replaces `out`'s contents with up to `max` further records; returns how many (0 at the end).
    pub fn next_chunk(&mut self, out: &mut Vec<MeasurementRecord>, max: usize) -> Result<usize> {
        out.clear();
        match &mut self.source {
            Source::Binary {
                rdr,
                remaining,
                record_len,
                buf,
            } => {
                let n = (*remaining).min(max as u64) as usize;
                buf.resize(n * *record_len, 0);
                rdr.read_exact(buf).map_err(|e| FormatError::io(&self.path, e))?;
                for (i, b) in buf.chunks_exact(*record_len).enumerate() {
                    let f = |o: usize| f64::from_le_bytes(b[o..o + 8].try_into().expect("8 bytes"));
                    let r = MeasurementRecord {
                        time: f(0),
                        range: f(8),
                        scan_angle_deg: f(16),
                        intensity: u16::from_le_bytes([b[24], b[25]]),
                        return_number: b[26],
                        strip: u16::from_le_bytes([b[28], b[29]]),
                        along_angle_deg: if b.len() >= ALSM_RECORD_LEN_V2 { f(32) } else { 0.0 },
                    };
                    let record = self.read + i as u64 + 1;
                    for (name, v) in [
                        ("time", r.time),
                        ("range", r.range),
                        ("scan_angle", r.scan_angle_deg),
                        ("along_angle", r.along_angle_deg),
                    ] {
                        if !v.is_finite() {
                            return Err(FormatError::record(
                                &self.path,
                                record,
                                format!("{name} is not finite ({v})"),
                            ));
                        }
                    }
                    out.push(r);
                }
                *remaining -= n as u64;
                self.read += n as u64;
                Ok(n)
            }
            Source::Csv { rdr, cols, opt, rec } => {
                while out.len() < max {
                    let record = self.read + 1;
                    match rdr.read_record(rec) {
                        Ok(true) => {}
                        Ok(false) => break,
                        Err(e) => return Err(csv_error(&self.path, record, e)),
                    }
                    let p = &self.path;
                    let mut r = MeasurementRecord {
                        time: field_f64(p, rec, record, cols[0], "time")?,
                        range: field_f64(p, rec, record, cols[1], "range")?,
                        scan_angle_deg: field_f64(p, rec, record, cols[2], "scan_angle")?,
                        ..Default::default()
                    };
                    if let Some(c) = opt[0] {
                        r.intensity = field_uint(p, rec, record, c, "intensity", u16::MAX as u64)? as u16;
                    }
                    if let Some(c) = opt[1] {
                        r.return_number = field_uint(p, rec, record, c, "return_number", 15)? as u8;
                    }
                    if let Some(c) = opt[2] {
                        r.strip = field_uint(p, rec, record, c, "strip", u16::MAX as u64)? as u16;
                    }
                    if let Some(c) = opt[3] {
                        r.along_angle_deg = field_f64(p, rec, record, c, "along_angle")?;
                    }
                    out.push(r);
                    self.read = record;
                }
                Ok(out.len())
            }
        }
    }
}

/// Writes measurements, CSV or binary by extension, atomically (nothing appears until
/// [`MeasurementWriter::finish`]).
pub struct MeasurementWriter {
    file: Option<AtomicFile>,
    out: BufWriter<std::fs::File>,
    binary: bool,
    columns: Columns,
    extra: usize,
    count: u64,
    path: PathBuf,
}

impl std::fmt::Debug for MeasurementWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeasurementWriter")
            .field("path", &self.path)
            .field("count", &self.count)
            .finish()
    }
}

impl MeasurementWriter {
    /// Starts a measurement file with the given optional columns.
    pub fn create(path: impl AsRef<Path>, columns: Columns) -> Result<Self> {
        Self::create_with_extra(path, columns, &[])
    }

    /// Starts a measurement file with further `f64` columns after the standard ones (CSV only:
    /// readers of measurements ignore them; the `.alsm` format has no room for them and drops
    /// them). Write with [`MeasurementWriter::write_with_extra`].
    pub fn create_with_extra(path: impl AsRef<Path>, columns: Columns, extra: &[&str]) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let mut file = AtomicFile::create(&path)?;
        let clone = file.file().try_clone().map_err(|e| FormatError::io(&path, e))?;
        let mut out = BufWriter::with_capacity(1 << 20, clone);
        let binary = is_binary(&path);
        let io = |e| FormatError::io(&path, e);
        if binary {
            out.write_all(&[0u8; ALSM_HEADER_LEN]).map_err(io)?;
        } else {
            let mut h = String::from("time,range,scan_angle");
            for n in columns.names().into_iter().chain(extra.iter().copied()) {
                h.push(',');
                h.push_str(n);
            }
            writeln!(out, "{h}").map_err(io)?;
        }
        Ok(Self {
            file: Some(file),
            out,
            binary,
            columns,
            extra: extra.len(),
            count: 0,
            path,
        })
    }

    /// Appends records.
    pub fn write(&mut self, records: &[MeasurementRecord]) -> Result<()> {
        self.write_with_extra(records, &[])
    }

    /// Appends records with the values of the extra columns (`extra.len()` = records × extra
    /// columns, row by row; ignored for `.alsm`).
    pub fn write_with_extra(&mut self, records: &[MeasurementRecord], extra: &[f64]) -> Result<()> {
        let k = self.extra;
        if !self.binary && k > 0 && extra.len() != records.len() * k {
            return Err(FormatError::invalid(
                &self.path,
                format!(
                    "{} extra values for {} records of {k} extra columns",
                    extra.len(),
                    records.len()
                ),
            ));
        }
        let path = &self.path;
        let io = |e| FormatError::io(path, e);
        for (i, r) in records.iter().enumerate() {
            if self.binary {
                let mut b = [0u8; ALSM_RECORD_LEN_V2];
                b[0..8].copy_from_slice(&r.time.to_le_bytes());
                b[8..16].copy_from_slice(&r.range.to_le_bytes());
                b[16..24].copy_from_slice(&r.scan_angle_deg.to_le_bytes());
                b[24..26].copy_from_slice(&r.intensity.to_le_bytes());
                b[26] = r.return_number;
                b[28..30].copy_from_slice(&r.strip.to_le_bytes());
                b[32..40].copy_from_slice(&r.along_angle_deg.to_le_bytes());
                self.out.write_all(&b[..self.columns.record_len()]).map_err(io)?;
            } else {
                write!(self.out, "{},{},{}", r.time, r.range, r.scan_angle_deg).map_err(io)?;
                if self.columns.intensity {
                    write!(self.out, ",{}", r.intensity).map_err(io)?;
                }
                if self.columns.return_number {
                    write!(self.out, ",{}", r.return_number).map_err(io)?;
                }
                if self.columns.strip {
                    write!(self.out, ",{}", r.strip).map_err(io)?;
                }
                if self.columns.along_angle {
                    write!(self.out, ",{}", r.along_angle_deg).map_err(io)?;
                }
                if k > 0 {
                    for v in &extra[i * k..(i + 1) * k] {
                        write!(self.out, ",{v}").map_err(io)?;
                    }
                }
                writeln!(self.out).map_err(io)?;
            }
        }
        self.count += records.len() as u64;
        Ok(())
    }

    /// Completes the header and renames the file into place.
    pub fn finish(mut self) -> Result<u64> {
        let path = self.path.clone();
        let io = |e| FormatError::io(&path, e);
        self.out.flush().map_err(io)?;
        if self.binary {
            let f = self.out.get_mut();
            f.seek(SeekFrom::Start(0)).map_err(io)?;
            let mut h = [0u8; ALSM_HEADER_LEN];
            h[0..8].copy_from_slice(ALSM_MAGIC);
            let version: u32 = if self.columns.along_angle { 2 } else { 1 };
            h[8..12].copy_from_slice(&version.to_le_bytes());
            h[12..16].copy_from_slice(&(ALSM_HEADER_LEN as u32).to_le_bytes());
            h[16..20].copy_from_slice(&(self.columns.record_len() as u32).to_le_bytes());
            h[20..24].copy_from_slice(&self.columns.bits().to_le_bytes());
            h[24..32].copy_from_slice(&self.count.to_le_bytes());
            f.write_all(&h).map_err(io)?;
            f.flush().map_err(io)?;
        }
        self.file.take().expect("finish called once").commit()?;
        Ok(self.count)
    }
}

/// For measurements without a strip column, a time gap longer than this (seconds) between
/// consecutive measurements starts a new strip: pulses come every few microseconds within a
/// strip, and the turn between two strips takes tens of seconds.
pub const STRIP_GAP_S: f64 = 2.0;

/// The measurements of a survey and the strip (flight line) of each.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct StripMeasurements {
    /// The measurements, in file order.
    pub measurements: Vec<Measurement>,
    /// The strip of each.
    pub strips: Vec<u16>,
}

/// Strips 0, 1, 2, … for measurements in time order: each gap of more than [`STRIP_GAP_S`]
/// seconds starts the next (the count stops at 65 535).
pub fn strips_by_time_gaps(measurements: &[Measurement]) -> Vec<u16> {
    let mut strip = 0u16;
    measurements
        .iter()
        .enumerate()
        .map(|(i, m)| {
            if i > 0 && m.time - measurements[i - 1].time > STRIP_GAP_S {
                strip = strip.saturating_add(1);
            }
            strip
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn records() -> Vec<MeasurementRecord> {
        (0..1000)
            .map(|i| MeasurementRecord {
                time: 100.0 + i as f64 * 1e-4,
                range: 1000.0 + i as f64 * 0.123,
                scan_angle_deg: -30.0 + i as f64 * 0.06,
                intensity: i as u16,
                return_number: (i % 4) as u8 + 1,
                strip: (i / 300) as u16,
                along_angle_deg: 0.0,
            })
            .collect()
    }

    #[test]
    fn round_trip_csv_and_binary() {
        let dir = tempfile::tempdir().unwrap();
        // A conical scanner's records (along-track angle present: .alsm version 2) and a planar
        // scanner's (absent: version 1, the 32-byte records older readers know).
        let conical: Vec<_> = records()
            .into_iter()
            .enumerate()
            .map(|(i, r)| MeasurementRecord {
                along_angle_deg: 20.0 * (i as f64 * 0.01).cos(),
                ..r
            })
            .collect();
        for (columns, expected, record_len) in [
            (Columns::ALL, conical, ALSM_RECORD_LEN_V2),
            (Columns::ATTRIBUTES, records(), ALSM_RECORD_LEN),
        ] {
            for name in ["m.csv", "m.alsm"] {
                let path = dir.path().join(name);
                let mut w = MeasurementWriter::create(&path, columns).unwrap();
                w.write(&expected[..400]).unwrap();
                w.write(&expected[400..]).unwrap();
                assert_eq!(w.finish().unwrap(), 1000);
                if name.ends_with(".alsm") {
                    let len = std::fs::metadata(&path).unwrap().len() as usize;
                    assert_eq!(len, ALSM_HEADER_LEN + 1000 * record_len);
                }
                let mut r = MeasurementReader::open(&path).unwrap();
                assert_eq!(r.columns(), columns);
                let mut all = Vec::new();
                let mut chunk = Vec::new();
                while r.next_chunk(&mut chunk, 333).unwrap() > 0 {
                    all.extend_from_slice(&chunk);
                }
                // Both formats hold f64 exactly (CSV through Rust's shortest round-trip formatting).
                assert_eq!(all, expected, "{name}");
            }
        }
    }

    #[test]
    fn alsm_version_and_record_size_must_agree() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.alsm");
        let mut w = MeasurementWriter::create(&path, Columns::ALL).unwrap();
        w.write(&records()[..3]).unwrap();
        w.finish().unwrap();
        let mut bytes = std::fs::read(&path).unwrap();
        // Claim version 1 while the records are 40 bytes: rejected, naming the layout.
        bytes[8..12].copy_from_slice(&1u32.to_le_bytes());
        std::fs::write(&path, &bytes).unwrap();
        let e = MeasurementReader::open(&path).unwrap_err().to_string();
        assert!(
            e.contains("unsupported .alsm layout (version 1, header 64, record 40 bytes"),
            "{e}"
        );
    }

    #[test]
    fn bad_rows_name_the_record() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.csv");
        std::fs::write(&path, "time,range,scan_angle\n1,2,3\n1.5,abc,3\n").unwrap();
        let mut r = MeasurementReader::open(&path).unwrap();
        let e = r.next_chunk(&mut Vec::new(), 10).unwrap_err().to_string();
        assert!(e.contains("bad.csv: record 2: range 'abc' is not a number"), "{e}");
        std::fs::write(&path, "time,range,scan_angle\n1,NaN,3\n").unwrap();
        let e = MeasurementReader::open(&path)
            .unwrap()
            .next_chunk(&mut Vec::new(), 10)
            .unwrap_err()
            .to_string();
        assert!(e.contains("record 1: range is not finite"), "{e}");
        std::fs::write(&path, "time,rang,scan_angle\n1,2,3\n").unwrap();
        let e = MeasurementReader::open(&path).unwrap_err().to_string();
        assert!(e.contains("lacks column 'range'"), "{e}");
        std::fs::write(&path, "time,range,scan_angle\n1,2\n").unwrap();
        let e = MeasurementReader::open(&path)
            .unwrap()
            .next_chunk(&mut Vec::new(), 10)
            .unwrap_err()
            .to_string();
        assert!(e.contains("record 1: 2 fields where the header has 3"), "{e}");
    }

    #[test]
    fn truncated_binary_is_rejected() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.alsm");
        let mut w = MeasurementWriter::create(&path, Columns::default()).unwrap();
        w.write(&records()).unwrap();
        w.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 5]).unwrap();
        let e = MeasurementReader::open(&path).unwrap_err().to_string();
        assert!(e.contains("truncated"), "{e}");
    }

    #[test]
    fn a_time_gap_of_more_than_two_seconds_starts_a_strip() {
        let m = |time: f64| Measurement::in_plane(time, 100.0, 0.0);
        let ms: Vec<Measurement> = [0.0, 0.5, 2.5, 4.6, 4.7, 40.0].iter().map(|t| m(*t)).collect();
        // 0.5 → 2.5 is exactly 2 s: the same strip; 2.5 → 4.6 and 4.7 → 40 are gaps.
        assert_eq!(strips_by_time_gaps(&ms), vec![0, 0, 0, 1, 1, 2]);
        assert!(strips_by_time_gaps(&[]).is_empty());
    }

    #[test]
    fn read_strips_keeps_the_strip_column_or_splits_by_time() {
        let dir = tempfile::tempdir().unwrap();
        let with = dir.path().join("with.csv");
        std::fs::write(&with, "time,range,scan_angle,strip\n0.0,100,0,7\n10.0,100,0,7\n").unwrap();
        let s = MeasurementReader::open(&with).unwrap().read_strips().unwrap();
        assert_eq!(s.strips, vec![7, 7]);
        let without = dir.path().join("without.csv");
        std::fs::write(&without, "time,range,scan_angle\n0.0,100,0\n10.0,100,0\n10.1,100,0\n").unwrap();
        let s = MeasurementReader::open(&without).unwrap().read_strips().unwrap();
        assert_eq!(s.strips, vec![0, 1, 1]);
        assert_eq!(s.measurements[2].time, 10.1);
    }
}
