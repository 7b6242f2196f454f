//! LAS 1.4 / LAZ output, streamed in chunks.
//!
//! Points are written in point format 6 (GPS time, 16-bit scan angle in 0.006° steps,
//! point source id = strip, return number, intensity), with the CRS as an OGC WKT VLR.
//! Coordinates are stored as 32-bit integers with a scale of 0.1 mm (1e-9° for latitude and
//! longitude, about 0.1 mm on the ground) and an offset fixed from the first point (rounded
//! to 1 km): the quantisation error is at most 0.05 mm, 20 times below the model's 1 mm, and
//! the integers reach ±214 km from the offset. A point beyond that is an error, not a wrap.
//! The extension `.laz` selects LAZ compression.
//!
//! # Extra bytes
//!
//! Per-point results (uncertainties, displacements, recovered measurements) are written as LAS
//! 1.4 *extra bytes* (ASPRS LAS 1.4 R15, section 2.5.2 and Table 24): each field declared with
//! [`ExtraField`] (a name of at most 32 bytes, `f32` or `f64`, a description) gets one 192-byte
//! descriptor in the "Extra Bytes" VLR (user id `LASF_Spec`, record id 4) and its bytes after the
//! 30 bytes of each point record, in declaration order. laspy, PDAL and LAStools read them by name.
//! Write the values with [`LasWriter::write_with_extra`] (one row of `f64` per point; `f32` fields
//! are rounded to `f32`).
use crate::atomic::AtomicFile;
use crate::crs::Crs;
use crate::error::{FormatError, Result};
use las::{Builder, GpsTimeType, PointDataBuilder, Transform, Vector as LasVector, Version};
use rayon::prelude::*;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Bytes of a point format 6 record.
const FORMAT6_LEN: usize = 30;

/// One output point.
#[derive(Copy, Clone, Debug, PartialEq, Default)]
pub struct LasPoint {
    /// Coordinates in the writer's CRS.
    pub xyz: [f64; 3],
    /// GPS time, s.
    pub gps_time: f64,
    /// Scan angle, degrees.
    pub scan_angle_deg: f64,
    /// Intensity.
    pub intensity: u16,
    /// Return number (1–15; 0 is written as 1).
    pub return_number: u8,
    /// Point source id (the strip).
    pub point_source_id: u16,
    /// ASPRS classification (LAS 1.4 R15 Table 17: 0 created, never classified; 1 unclassified;
    /// 2 ground; 6 building; ...).
    pub classification: u8,
}

/// Encodes one point format 6 record; `Err(axis)` if a coordinate does not fit the integers.
#[inline]
fn encode_format6(rec: &mut [u8], p: &LasPoint, t: &[Transform; 3]) -> std::result::Result<(), usize> {
    for i in 0..3 {
        let q = ((p.xyz[i] - t[i].offset) / t[i].scale).round();
        if !(q >= i32::MIN as f64 && q <= i32::MAX as f64) {
            return Err(i);
        }
        rec[i * 4..i * 4 + 4].copy_from_slice(&(q as i32).to_le_bytes());
    }
    rec[12..14].copy_from_slice(&p.intensity.to_le_bytes());
    let r = p.return_number.clamp(1, 15);
    rec[14] = r | (r << 4); // return number, number of returns (at least the return number)
    rec[15] = 0; // classification flags, scanner channel, scan direction, edge of flight line
    rec[16] = p.classification;
    rec[17] = 0; // user data
    let angle = (p.scan_angle_deg / 0.006).round().clamp(-30000.0, 30000.0) as i16;
    rec[18..20].copy_from_slice(&angle.to_le_bytes());
    rec[20..22].copy_from_slice(&p.point_source_id.to_le_bytes());
    rec[22..30].copy_from_slice(&p.gps_time.to_le_bytes());
    Ok(())
}

/// The storage type of an extra-bytes field.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum ExtraType {
    /// 32-bit float (LAS data type 9).
    F32,
    /// 64-bit float (LAS data type 10).
    F64,
}

impl ExtraType {
    fn size(self) -> usize {
        match self {
            ExtraType::F32 => 4,
            ExtraType::F64 => 8,
        }
    }
    fn code(self) -> u8 {
        match self {
            ExtraType::F32 => 9,
            ExtraType::F64 => 10,
        }
    }
}

/// A named per-point field written as LAS extra bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtraField {
    /// Name (at most 32 bytes), e.g. `range`, `sigma_vertical`.
    pub name: String,
    /// Storage type.
    pub kind: ExtraType,
    /// Description (at most 32 bytes), e.g. the unit.
    pub description: String,
}

impl ExtraField {
    /// A field.
    pub fn new(name: &str, kind: ExtraType, description: &str) -> Self {
        Self {
            name: name.to_string(),
            kind,
            description: description.to_string(),
        }
    }
}

/// Names of the standard LAS dimensions (as laspy and PDAL spell them), which extra bytes may not take.
const STANDARD_NAMES: [&str; 26] = [
    "x",
    "y",
    "z",
    "intensity",
    "return_number",
    "number_of_returns",
    "synthetic",
    "key_point",
    "withheld",
    "overlap",
    "scanner_channel",
    "scan_direction_flag",
    "edge_of_flight_line",
    "classification",
    "user_data",
    "scan_angle",
    "scan_angle_rank",
    "point_source_id",
    "gps_time",
    "red",
    "green",
    "blue",
    "nir",
    "wavepacket_index",
    "wavepacket_offset",
    "classification_flags",
];

/// The "Extra Bytes" VLR payload: one 192-byte descriptor per field.
fn extra_bytes_vlr(fields: &[ExtraField]) -> Vec<u8> {
    let mut out = Vec::with_capacity(192 * fields.len());
    for f in fields {
        let mut d = [0u8; 192];
        d[2] = f.kind.code();
        d[3] = 0; // options: no no_data, min, max, scale or offset
        let n = f.name.as_bytes();
        d[4..4 + n.len().min(32)].copy_from_slice(&n[..n.len().min(32)]);
        let t = f.description.as_bytes();
        d[160..160 + t.len().min(32)].copy_from_slice(&t[..t.len().min(32)]);
        out.extend_from_slice(&d);
    }
    out
}

/// Where the writer's coordinates live: the CRS's WKT and the LAS scale per axis.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputCrs {
    /// OGC WKT (version 1) for the CRS VLR.
    pub wkt: String,
    /// LAS integer scale per axis.
    pub scale: [f64; 3],
    /// EPSG code (for messages and summaries).
    pub epsg: u32,
    /// LAS integer offsets per axis; `None` fixes them from the first point (rounded to 1 km,
    /// or 1 unit for scales below 1e-6). Giving an input file's own scale and offsets keeps its
    /// integer coordinates exactly.
    pub offset: Option<[f64; 3]>,
}

impl From<Crs> for OutputCrs {
    fn from(c: Crs) -> Self {
        OutputCrs {
            wkt: c.wkt(),
            scale: c.las_scale(),
            epsg: c.epsg(),
            offset: None,
        }
    }
}

/// A streaming LAS/LAZ writer (nothing appears at the path until [`LasWriter::finish`]).
pub struct LasWriter {
    path: PathBuf,
    crs: OutputCrs,
    extra: Vec<ExtraField>,
    record_len: usize,
    file: Option<AtomicFile>,
    writer: Option<las::Writer<BufWriter<std::fs::File>>>,
    transforms: [Transform; 3],
    bytes: Vec<u8>,
    count: u64,
    adjusted_time: Option<bool>,
}

impl std::fmt::Debug for LasWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LasWriter")
            .field("path", &self.path)
            .field("count", &self.count)
            .finish()
    }
}

impl LasWriter {
    /// Prepares a LAS (or, for `.laz`, LAZ) file in `crs`.
    pub fn create(path: impl AsRef<Path>, crs: Crs) -> Result<Self> {
        Self::create_with(path, crs.into(), Vec::new())
    }

    /// Prepares a LAS/LAZ file in any CRS (WKT and scale given) with extra-bytes fields.
    pub fn create_with(path: impl AsRef<Path>, crs: OutputCrs, extra: Vec<ExtraField>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        for (i, f) in extra.iter().enumerate() {
            if f.name.is_empty() || f.name.len() > 32 || f.description.len() > 32 {
                return Err(FormatError::invalid(
                    &path,
                    format!(
                        "extra-bytes field {}: name of 1–32 bytes and description of at most 32 bytes",
                        i + 1
                    ),
                ));
            }
            if STANDARD_NAMES.iter().any(|n| n.eq_ignore_ascii_case(&f.name)) {
                return Err(FormatError::invalid(
                    &path,
                    format!(
                        "extra-bytes field '{}' has the name of a standard LAS dimension",
                        f.name
                    ),
                ));
            }
            if extra[..i].iter().any(|g| g.name == f.name) {
                return Err(FormatError::invalid(
                    &path,
                    format!("extra-bytes field '{}' declared twice", f.name),
                ));
            }
        }
        let record_len = FORMAT6_LEN + extra.iter().map(|f| f.kind.size()).sum::<usize>();
        let file = AtomicFile::create(&path)?;
        Ok(Self {
            path,
            crs,
            extra,
            record_len,
            file: Some(file),
            writer: None,
            transforms: [Transform {
                scale: 1.0,
                offset: 0.0,
            }; 3],
            bytes: Vec::new(),
            count: 0,
            adjusted_time: None,
        })
    }

    fn open(&mut self, first: Option<&LasPoint>) -> Result<()> {
        let scale = self.crs.scale;
        let mut t = [Transform {
            scale: 1.0,
            offset: 0.0,
        }; 3];
        for i in 0..3 {
            let round = if scale[i] < 1e-6 { 1.0 } else { 1000.0 };
            let offset = match self.crs.offset {
                Some(o) => o[i],
                None => first.map(|p| (p.xyz[i] / round).round() * round).unwrap_or(0.0),
            };
            t[i] = Transform {
                scale: scale[i],
                offset,
            };
        }
        self.transforms = t;
        let mut b = Builder::from(Version::new(1, 4));
        b.point_format = las::point::Format::new(6).map_err(|e| FormatError::invalid(&self.path, e.to_string()))?;
        b.point_format.extra_bytes = (self.record_len - FORMAT6_LEN) as u16;
        if !self.extra.is_empty() {
            b.vlrs.push(las::Vlr {
                user_id: "LASF_Spec".into(),
                record_id: 4,
                description: "Extra Bytes".into(),
                data: extra_bytes_vlr(&self.extra),
            });
        }
        b.point_format.is_compressed = self
            .path
            .extension()
            .map(|e| e.eq_ignore_ascii_case("laz"))
            .unwrap_or(false);
        b.transforms = LasVector {
            x: t[0],
            y: t[1],
            z: t[2],
        };
        b.generating_software = format!("alscal {}", env!("CARGO_PKG_VERSION"));
        b.system_identifier = "alscal georeferencing".into();
        // Seconds of the GPS week are below 604 800; adjusted standard GPS time (GPS − 1e9) is larger in magnitude.
        b.gps_time_type = match (self.adjusted_time, first) {
            (Some(true), _) => GpsTimeType::Standard,
            (Some(false), _) => GpsTimeType::Week,
            (None, Some(p)) if !(0.0..=604_800.0).contains(&p.gps_time) => GpsTimeType::Standard,
            (None, _) => GpsTimeType::Week,
        };
        let mut header = b
            .into_header()
            .map_err(|e| FormatError::invalid(&self.path, e.to_string()))?;
        header
            .set_wkt_crs(self.crs.wkt.clone().into_bytes())
            .map_err(|e| FormatError::invalid(&self.path, e.to_string()))?;
        let file = self.file.as_mut().expect("open before finish");
        let inner = file.file().try_clone().map_err(|e| FormatError::io(&self.path, e))?;
        let w = las::Writer::new(BufWriter::with_capacity(1 << 20, inner), header)
            .map_err(|e| FormatError::invalid(&self.path, e.to_string()))?;
        self.writer = Some(w);
        Ok(())
    }

    /// States the time scale of the GPS times (global-encoding bit 0: adjusted standard GPS time
    /// if `adjusted`, else seconds of the GPS week) instead of guessing it from the first time;
    /// call before the first write (e.g. with an input LAS file's own scale when its times are
    /// copied).
    pub fn set_adjusted_standard_time(&mut self, adjusted: bool) {
        self.adjusted_time = Some(adjusted);
    }

    /// The declared extra-bytes fields.
    pub fn extra_fields(&self) -> &[ExtraField] {
        &self.extra
    }

    /// Appends points (extra-bytes fields, if declared, are written as zero).
    pub fn write(&mut self, points: &[LasPoint]) -> Result<()> {
        self.write_with_extra(points, &[])
    }

    /// Appends points with their extra-bytes values: `extra` holds one row of
    /// `extra_fields().len()` values per point (or is empty: zeros).
    pub fn write_with_extra(&mut self, points: &[LasPoint], extra: &[f64]) -> Result<()> {
        if points.is_empty() {
            return Ok(());
        }
        let k = self.extra.len();
        if !extra.is_empty() && extra.len() != points.len() * k {
            return Err(FormatError::invalid(
                &self.path,
                format!(
                    "{} extra values for {} points of {k} extra-bytes fields",
                    extra.len(),
                    points.len()
                ),
            ));
        }
        if self.writer.is_none() {
            self.open(points.first())?;
        }
        // Encode in parallel into one slab of point format 6 records (+ extra bytes).
        let len = self.record_len;
        self.bytes.clear();
        self.bytes.resize(points.len() * len, 0);
        let transforms = self.transforms;
        let kinds: Vec<ExtraType> = self.extra.iter().map(|f| f.kind).collect();
        let overflow = self
            .bytes
            .par_chunks_mut(len * 4096)
            .zip(points.par_chunks(4096))
            .enumerate()
            .filter_map(|(c, (out, pts))| {
                for (j, (rec, p)) in out.chunks_exact_mut(len).zip(pts).enumerate() {
                    if let Err(i) = encode_format6(&mut rec[..FORMAT6_LEN], p, &transforms) {
                        return Some((c * 4096 + j, i));
                    }
                    if !extra.is_empty() {
                        let row = &extra[(c * 4096 + j) * k..(c * 4096 + j + 1) * k];
                        let mut o = FORMAT6_LEN;
                        for (v, t) in row.iter().zip(&kinds) {
                            match t {
                                ExtraType::F32 => rec[o..o + 4].copy_from_slice(&(*v as f32).to_le_bytes()),
                                ExtraType::F64 => rec[o..o + 8].copy_from_slice(&v.to_le_bytes()),
                            }
                            o += t.size();
                        }
                    }
                }
                None
            })
            .min_by_key(|(k, _)| *k);
        if let Some((k, i)) = overflow {
            let t = &transforms[i];
            return Err(FormatError::record(
                &self.path,
                self.count + k as u64 + 1,
                format!(
                    "coordinate {} is beyond the LAS integer range of offset {} ± {:.0} (scale {})",
                    points[k].xyz[i],
                    t.offset,
                    t.scale * i32::MAX as f64,
                    t.scale
                ),
            ));
        }
        let w = self.writer.as_mut().expect("opened above");
        let data = PointDataBuilder::new()
            .for_header(w.header())
            .build_from_bytes(std::mem::take(&mut self.bytes))
            .map_err(|e| FormatError::invalid(&self.path, e.to_string()))?;
        w.write_points(&data)
            .map_err(|e| FormatError::invalid(&self.path, e.to_string()))?;
        self.count += points.len() as u64;
        Ok(())
    }

    /// Points written so far.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Writes the header and renames the file into place.
    pub fn finish(mut self) -> Result<u64> {
        if self.writer.is_none() {
            self.open(None)?;
        }
        let w = self.writer.take().expect("opened");
        let mut inner = w
            .into_inner()
            .map_err(|e| FormatError::invalid(&self.path, e.to_string()))?;
        std::io::Write::flush(&mut inner).map_err(|e| FormatError::io(&self.path, e))?;
        drop(inner);
        self.file.take().expect("finish once").commit()?;
        Ok(self.count)
    }
}
