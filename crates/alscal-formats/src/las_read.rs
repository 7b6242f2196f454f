//! LAS 1.0–1.4 and LAZ input, streamed in chunks (bounded memory), every point format 0–10.
//!
//! The `las` crate decodes the header, VLRs and (for LAZ) the compressed chunks; points are read
//! `max` at a time into one reused buffer ([`las::Reader::fill_points`]) and decoded column by
//! column into [`LasRecord`]s. Memory is the chunk, whatever the file size.
//!
//! What is kept of each point is what alscal uses: coordinates (scaled and offset, in the file's
//! CRS), GPS time (formats 1 and 3–10; NaN when the format has none), intensity, return number and
//! count, classification, scan angle (degrees: the 1-degree rank of formats 0–5, the 0.006-degree
//! angle of formats 6–10), point source id (the flight line / strip) and user data.
//!
//! The file's time scale comes from the global-encoding bit 0 (ASPRS LAS 1.4 R15, Table 4):
//! clear, seconds of the GPS week; set, adjusted standard GPS time ([`crate::gpstime`]).
//! The CRS comes from the OGC WKT VLR or the GeoTIFF-key VLRs ([`crate::crs::PointCrs`]).

use crate::crs::PointCrs;
use crate::error::{FormatError, Result};
use crate::gpstime::TimeScale;
use las::{PointData, PointDataBuilder, Reader};
use std::path::{Path, PathBuf};

/// One point as alscal uses it.
#[derive(Copy, Clone, Debug, PartialEq, Default)]
pub struct LasRecord {
    /// Coordinates in the file's CRS (scale and offset applied).
    pub xyz: [f64; 3],
    /// GPS time, s (NaN if the point format has none).
    pub gps_time: f64,
    /// Intensity.
    pub intensity: u16,
    /// Return number.
    pub return_number: u8,
    /// Number of returns of the pulse.
    pub number_of_returns: u8,
    /// Classification.
    pub classification: u8,
    /// Scan angle, degrees; LAS counts the left side of the aircraft negative, so positive is to
    /// starboard, as in docs/model.md.
    pub scan_angle_deg: f64,
    /// Point source id: the flight line (strip).
    pub point_source_id: u16,
    /// User data byte.
    pub user_data: u8,
}

/// A declared extra-bytes field (LAS 1.4 "Extra Bytes" VLR, LASF_Spec record 4).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ExtraBytesField {
    /// Name.
    pub name: String,
    /// LAS data type code (1–10: u8 i8 u16 i16 u32 i32 u64 i64 f32 f64; 0: undocumented bytes;
    /// 11–30: the deprecated 2- and 3-element arrays of LAS 1.4 R13).
    pub data_type: u8,
    /// Description.
    pub description: String,
    /// Bytes per point (for type 0, the descriptor's options byte).
    pub size: u16,
    /// Scale (options bit 3), applied on read: value = raw · scale + offset.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale: Option<f64>,
    /// Offset (options bit 4), applied on read.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
}

impl ExtraBytesField {
    /// Bytes of one element of a data type 1–10.
    fn element_size(t: u8) -> u16 {
        match t {
            1 | 2 => 1,
            3 | 4 => 2,
            5 | 6 | 9 => 4,
            7 | 8 | 10 => 8,
            _ => 0,
        }
    }
    /// Decodes this field's raw bytes (`raw.len() == size`) as scaled and offset `f64`, or NaN
    /// for undocumented bytes and arrays.
    #[inline]
    pub fn decode(&self, raw: &[u8]) -> f64 {
        let v = match (self.data_type, raw) {
            (1, &[a]) => a as f64,
            (2, &[a]) => a as i8 as f64,
            (3, &[a, b]) => u16::from_le_bytes([a, b]) as f64,
            (4, &[a, b]) => i16::from_le_bytes([a, b]) as f64,
            (5, r) if r.len() == 4 => u32::from_le_bytes(r.try_into().expect("4")) as f64,
            (6, r) if r.len() == 4 => i32::from_le_bytes(r.try_into().expect("4")) as f64,
            (7, r) if r.len() == 8 => u64::from_le_bytes(r.try_into().expect("8")) as f64,
            (8, r) if r.len() == 8 => i64::from_le_bytes(r.try_into().expect("8")) as f64,
            (9, r) if r.len() == 4 => f32::from_le_bytes(r.try_into().expect("4")) as f64,
            (10, r) if r.len() == 8 => f64::from_le_bytes(r.try_into().expect("8")),
            _ => return f64::NAN,
        };
        v * self.scale.unwrap_or(1.0) + self.offset.unwrap_or(0.0)
    }
}

/// Header facts about a LAS/LAZ file.
#[derive(Clone, Debug)]
pub struct LasInfo {
    /// LAS version, e.g. (1, 4).
    pub version: (u8, u8),
    /// Point format 0–10.
    pub point_format: u8,
    /// LAZ-compressed.
    pub compressed: bool,
    /// Number of points.
    pub points: u64,
    /// Bounds from the header: min and max x, y, z.
    pub bounds: [[f64; 3]; 2],
    /// Scale factors.
    pub scale: [f64; 3],
    /// Offsets.
    pub offset: [f64; 3],
    /// True if the point format has GPS time.
    pub has_gps_time: bool,
    /// The time scale of GPS times (global-encoding bit 0).
    pub time_scale: TimeScale,
    /// The CRS, or why there is none.
    pub crs: std::result::Result<PointCrs, String>,
    /// Declared extra-bytes fields.
    pub extra_bytes: Vec<ExtraBytesField>,
    /// Undeclared extra bytes per point (record length beyond the format and the declared fields).
    pub extra_bytes_len: u16,
    /// System identifier.
    pub system_identifier: String,
    /// Generating software.
    pub generating_software: String,
}

/// Streams the points of a LAS or LAZ file.
pub struct LasReader {
    path: PathBuf,
    reader: Reader,
    data: PointData,
    info: LasInfo,
    read: u64,
    failed: bool,
}

impl std::fmt::Debug for LasReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LasReader")
            .field("path", &self.path)
            .field("read", &self.read)
            .finish()
    }
}

fn las_error(path: &Path, e: las::Error) -> FormatError {
    match e {
        las::Error::Io(io) => FormatError::invalid(path, format!("not a readable LAS/LAZ file: {io}")),
        other => FormatError::invalid(path, format!("not a valid LAS/LAZ file: {other}")),
    }
}

/// The CRS of a LAS header: WKT first (LAS 1.4 says WKT when global-encoding bit 4 is set, and
/// writers that add both keep them equal), then GeoTIFF keys.
pub fn header_crs(header: &las::Header) -> std::result::Result<PointCrs, String> {
    if let Some(bytes) = header.get_wkt_crs_bytes() {
        let text = String::from_utf8_lossy(bytes);
        return PointCrs::from_wkt(text.trim_end_matches('\0')).map_err(|e| format!("WKT CRS VLR: {e}"));
    }
    match header.get_geotiff_crs() {
        Ok(Some(g)) => {
            let keys: Vec<(u16, u16)> = g
                .entries
                .iter()
                .filter_map(|e| match e.data {
                    las::crs::GeoTiffData::U16(v) => Some((e.id, v)),
                    _ => None,
                })
                .collect();
            let doubles: Vec<(u16, f64)> = g
                .entries
                .iter()
                .filter_map(|e| match &e.data {
                    las::crs::GeoTiffData::Doubles(v) => v.first().map(|d| (e.id, *d)),
                    _ => None,
                })
                .collect();
            let mut crs =
                PointCrs::from_geotiff_keys_and_doubles(&keys, &doubles).map_err(|e| format!("GeoTIFF keys: {e}"))?;
            // VerticalCitationGeoKey (4097): the file's words for its heights ("NAVD88 - Geoid03
            // (Feet)" in mvk-thin.las); GeoTIFF ASCII values end in '|'. "unknown" says nothing.
            crs.vertical_citation = g.entries.iter().find_map(|e| match &e.data {
                las::crs::GeoTiffData::String(t) if e.id == 4097 => {
                    let t = t.trim_end_matches(['|', '\0']).trim();
                    (!t.is_empty() && !t.eq_ignore_ascii_case("unknown")).then(|| t.to_string())
                }
                _ => None,
            });
            Ok(crs)
        }
        Ok(None) => Err("the file has no CRS (neither a WKT nor a GeoTIFF-key VLR)".into()),
        Err(e) => Err(format!("bad GeoTIFF-key VLR: {e}")),
    }
}

fn extra_bytes_fields(header: &las::Header) -> Vec<ExtraBytesField> {
    let mut out = Vec::new();
    for v in header.all_vlrs() {
        if v.user_id.trim_end_matches('\0') == "LASF_Spec" && v.record_id == 4 {
            for rec in v.data.chunks_exact(192) {
                let cstr = |b: &[u8]| {
                    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
                    String::from_utf8_lossy(&b[..end]).into_owned()
                };
                // ASPRS LAS 1.4 R15 Table 24: options bit 3 scale, bit 4 offset (doubles at bytes
                // 112 and 136, the first of three); for type 0 the options byte is the size.
                let (t, options) = (rec[2], rec[3]);
                let double = |at: usize| f64::from_le_bytes(rec[at..at + 8].try_into().expect("8 bytes"));
                let size = match t {
                    0 => options as u16,
                    1..=10 => ExtraBytesField::element_size(t),
                    11..=20 => 2 * ExtraBytesField::element_size(t - 10),
                    21..=30 => 3 * ExtraBytesField::element_size(t - 20),
                    _ => 0,
                };
                let scaled = (1..=10).contains(&t);
                out.push(ExtraBytesField {
                    data_type: t,
                    name: cstr(&rec[4..36]),
                    description: cstr(&rec[160..192]),
                    size,
                    scale: (scaled && options & 0x08 != 0).then(|| double(112)),
                    offset: (scaled && options & 0x10 != 0).then(|| double(136)),
                });
            }
        }
    }
    out
}

fn file_version(path: &Path) -> Option<las::Version> {
    use std::io::Read;
    let mut b = [0u8; 26];
    std::fs::File::open(path).ok()?.read_exact(&mut b).ok()?;
    Some(las::Version::new(b[24], b[25]))
}

impl LasReader {
    /// Opens a LAS or LAZ file and reads its header.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let file = std::fs::File::open(&path).map_err(|e| FormatError::io(&path, e))?;
        let opened = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            Reader::new(std::io::BufReader::with_capacity(1 << 20, file))
        }))
        .map_err(|_| FormatError::invalid(&path, "not a valid LAS/LAZ file: the header decoder failed"))?;
        let reader = opened.map_err(|e| las_error(&path, e))?;
        let h = reader.header();
        let fmt = h.point_format();
        let t = h.transforms();
        let b = h.bounds();
        // The version as the file states it (the `las` crate may report the version it upgraded to).
        let v = file_version(&path).unwrap_or(h.version());
        let extra_bytes = extra_bytes_fields(h);
        let declared: u16 = extra_bytes.iter().map(|f| f.size).sum();
        if declared > fmt.extra_bytes {
            return Err(FormatError::invalid(
                &path,
                format!(
                    "the Extra Bytes VLR declares {declared} bytes per point but the records carry {}",
                    fmt.extra_bytes
                ),
            ));
        }
        let info = LasInfo {
            version: (v.major, v.minor),
            point_format: fmt
                .to_u8()
                .map_err(|e| FormatError::invalid(&path, format!("point format: {e}")))?,
            compressed: fmt.is_compressed,
            points: h.number_of_points(),
            bounds: [[b.min.x, b.min.y, b.min.z], [b.max.x, b.max.y, b.max.z]],
            scale: [t.x.scale, t.y.scale, t.z.scale],
            offset: [t.x.offset, t.y.offset, t.z.offset],
            has_gps_time: fmt.has_gps_time,
            time_scale: match h.gps_time_type() {
                las::GpsTimeType::Week => TimeScale::WeekSeconds,
                las::GpsTimeType::Standard => TimeScale::AdjustedStandard,
            },
            crs: header_crs(h),
            extra_bytes_len: fmt.extra_bytes.saturating_sub(declared),
            extra_bytes,
            system_identifier: h.system_identifier().trim_end_matches('\0').to_string(),
            generating_software: h.generating_software().trim_end_matches('\0').to_string(),
        };
        for (axis, s) in ["x", "y", "z"].iter().zip(info.scale) {
            if !(s.is_finite() && s != 0.0) {
                return Err(FormatError::invalid(
                    &path,
                    format!("{axis} scale factor {s} is not usable"),
                ));
            }
        }
        let data = PointDataBuilder::new().for_header(reader.header()).build();
        Ok(Self {
            path,
            reader,
            data,
            info,
            read: 0,
            failed: false,
        })
    }

    /// Header facts.
    pub fn info(&self) -> &LasInfo {
        &self.info
    }
    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }
    /// The `las` crate's header (VLRs, CRS, ...).
    pub fn header(&self) -> &las::Header {
        self.reader.header()
    }
    /// Points read so far.
    pub fn records_read(&self) -> u64 {
        self.read
    }
    /// The CRS, or an error naming the file.
    pub fn crs(&self) -> Result<PointCrs> {
        self.info.crs.clone().map_err(|e| FormatError::invalid(&self.path, e))
    }

    /// As [`LasReader::next_chunk`], also decoding the declared extra-bytes fields of each point
    /// into `extra` (one row of `info().extra_bytes.len()` values per point, as `f64`, with the
    /// descriptor's scale and offset applied, raw · scale + offset, as laspy does; NaN for
    /// undocumented bytes (type 0) and the deprecated array types). No-data values are not
    /// replaced (laspy does not either).
    pub fn next_chunk_with_extra(
        &mut self,
        out: &mut Vec<LasRecord>,
        extra: &mut Vec<f64>,
        max: usize,
    ) -> Result<usize> {
        let n = self.next_chunk(out, max)?;
        extra.clear();
        let fields = &self.info.extra_bytes;
        if n == 0 || fields.is_empty() {
            return Ok(n);
        }
        let len = self.data.record_len();
        let fmt_extra = self.reader.header().point_format().extra_bytes as usize;
        let base = len - fmt_extra;
        extra.reserve(n * fields.len());
        for rec in self.data.raw_bytes().chunks_exact(len) {
            let mut o = base;
            for f in fields {
                let size = f.size as usize;
                extra.push(rec.get(o..o + size).map(|raw| f.decode(raw)).unwrap_or(f64::NAN));
                o += size;
            }
        }
        Ok(n)
    }

    /// Replaces `out`'s contents with up to `max` further points; returns how many (0 at the end).
    pub fn next_chunk(&mut self, out: &mut Vec<LasRecord>, max: usize) -> Result<usize> {
        out.clear();
        let remaining = self.info.points.saturating_sub(self.read);
        let n = remaining.min(max as u64);
        if n == 0 {
            return Ok(0);
        }
        if self.failed {
            return Err(FormatError::invalid(&self.path, "reading stopped at an earlier error"));
        }
        // The LAZ decoder (laz 0.13) can panic on corrupt data (an integer overflow in its GPS
        // time model, with overflow checks on): contain it and report the file as corrupt.
        let reader = &mut self.reader;
        let data = &mut self.data;
        let filled = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| reader.fill_points(n, data)));
        let filled = match filled {
            Ok(r) => r,
            Err(_) => {
                self.failed = true;
                return Err(FormatError::record(
                    &self.path,
                    self.read + 1,
                    "corrupt point data (the LAS/LAZ decoder failed)",
                ));
            }
        };
        let got = filled.map_err(|e| match e {
            las::Error::Io(io) => FormatError::record(
                &self.path,
                self.read + 1,
                format!("cannot read points (truncated file?): {io}"),
            ),
            other => FormatError::record(&self.path, self.read + 1, format!("bad point record: {other}")),
        })?;
        if got == 0 {
            return Err(FormatError::invalid(
                &self.path,
                format!(
                    "the header says {} points but the file ends after {} (truncated)",
                    self.info.points, self.read
                ),
            ));
        }
        let d = &self.data;
        out.reserve(d.len());
        let mut times = d.gps_time();
        for (((((((x, y), z), i), (r, nr)), (c, a)), ps), ud) in d
            .x()
            .zip(d.y())
            .zip(d.z())
            .zip(d.intensity())
            .zip(d.return_number().zip(d.number_of_returns()))
            .zip(d.classification().zip(d.scan_angle_degrees()))
            .zip(d.point_source_id())
            .zip(d.user_data())
        {
            let gps_time = times.as_mut().and_then(|t| t.next()).unwrap_or(f64::NAN);
            out.push(LasRecord {
                xyz: [x, y, z],
                gps_time,
                intensity: i,
                return_number: r,
                number_of_returns: nr,
                classification: c,
                scan_angle_deg: a as f64,
                point_source_id: ps,
                user_data: ud,
            });
        }
        self.read += out.len() as u64;
        Ok(out.len())
    }
}
/// The GPS times of a LAS file's points: points are rarely in time order (a LAS file is often
/// tiled or sorted by return), so the span is from the earliest to the latest, and the times of
/// the first and last points in file order are given apart.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct LasTimeSpan {
    /// Earliest time, s.
    pub min: f64,
    /// Latest time, s.
    pub max: f64,
    /// Time of the first point in file order (with a finite time), s.
    pub first_point: f64,
    /// Time of the last point in file order (with a finite time), s.
    pub last_point: f64,
}

/// What a pass over a LAS file's points finds ([`LasReader::statistics`]).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct LasStatistics {
    /// Points read.
    pub points: u64,
    /// Smallest and largest coordinates (file CRS), `None` without points.
    pub bounds: Option<[[f64; 3]; 2]>,
    /// Smallest and largest scan angle, degrees, `None` without points.
    pub scan_angle_deg: Option<[f64; 2]>,
    /// The finite GPS times, `None` when there are none (or the format has none).
    pub gps_time: Option<LasTimeSpan>,
    /// Points per point source id (strip).
    pub strips: std::collections::BTreeMap<u16, u64>,
    /// Points per return number.
    pub returns: std::collections::BTreeMap<u8, u64>,
}

impl LasReader {
    /// Reads every remaining point (in chunks, bounded memory) and returns what they hold.
    pub fn statistics(&mut self) -> Result<LasStatistics> {
        let mut buf = Vec::new();
        let (mut tmin, mut tmax) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut tfirst, mut tlast) = (None, None);
        let (mut amin, mut amax) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut s = LasStatistics::default();
        while self.next_chunk(&mut buf, 1 << 18)? > 0 {
            for p in &buf {
                if p.gps_time.is_finite() {
                    tmin = tmin.min(p.gps_time);
                    tmax = tmax.max(p.gps_time);
                    tfirst.get_or_insert(p.gps_time);
                    tlast = Some(p.gps_time);
                }
                amin = amin.min(p.scan_angle_deg);
                amax = amax.max(p.scan_angle_deg);
                for k in 0..3 {
                    lo[k] = lo[k].min(p.xyz[k]);
                    hi[k] = hi[k].max(p.xyz[k]);
                }
                *s.strips.entry(p.point_source_id).or_default() += 1;
                *s.returns.entry(p.return_number).or_default() += 1;
            }
            s.points += buf.len() as u64;
        }
        if s.points > 0 {
            s.bounds = Some([lo, hi]);
            s.scan_angle_deg = Some([amin, amax]);
        }
        if let (Some(first_point), Some(last_point)) = (tfirst, tlast) {
            s.gps_time = Some(LasTimeSpan {
                min: tmin,
                max: tmax,
                first_point,
                last_point,
            });
        }
        Ok(s)
    }
}
