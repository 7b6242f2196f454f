//! LAS 1.4 / LAZ output, streamed in chunks.
//!
//! Points are written in point format 6 (GPS time, 16-bit scan angle in 0.006° steps,
//! point source id = strip, return number, intensity), with the CRS as an OGC WKT VLR.
//! Coordinates are stored as 32-bit integers with a scale of 0.1 mm (1e-9° for latitude and
//! longitude, about 0.1 mm on the ground) and an offset fixed from the first point (rounded
//! to 1 km): the quantisation error is at most 0.05 mm, 20 times below the model's 1 mm, and
//! the integers reach ±214 km from the offset. A point beyond that is an error, not a wrap.
//! The extension `.laz` selects LAZ compression.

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
    rec[16] = 0; // classification: created, never classified
    rec[17] = 0; // user data
    let angle = (p.scan_angle_deg / 0.006).round().clamp(-30000.0, 30000.0) as i16;
    rec[18..20].copy_from_slice(&angle.to_le_bytes());
    rec[20..22].copy_from_slice(&p.point_source_id.to_le_bytes());
    rec[22..30].copy_from_slice(&p.gps_time.to_le_bytes());
    Ok(())
}

/// A streaming LAS/LAZ writer (nothing appears at the path until [`LasWriter::finish`]).
pub struct LasWriter {
    path: PathBuf,
    crs: Crs,
    file: Option<AtomicFile>,
    writer: Option<las::Writer<BufWriter<std::fs::File>>>,
    transforms: [Transform; 3],
    bytes: Vec<u8>,
    count: u64,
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
        let path = path.as_ref().to_path_buf();
        let file = AtomicFile::create(&path)?;
        Ok(Self {
            path,
            crs,
            file: Some(file),
            writer: None,
            transforms: [Transform {
                scale: 1.0,
                offset: 0.0,
            }; 3],
            bytes: Vec::new(),
            count: 0,
        })
    }

    fn open(&mut self, first: Option<&LasPoint>) -> Result<()> {
        let scale = self.crs.las_scale();
        let mut t = [Transform {
            scale: 1.0,
            offset: 0.0,
        }; 3];
        for i in 0..3 {
            let round = if scale[i] < 1e-6 { 1.0 } else { 1000.0 };
            let offset = first.map(|p| (p.xyz[i] / round).round() * round).unwrap_or(0.0);
            t[i] = Transform {
                scale: scale[i],
                offset,
            };
        }
        self.transforms = t;
        let mut b = Builder::from(Version::new(1, 4));
        b.point_format = las::point::Format::new(6).map_err(|e| FormatError::invalid(&self.path, e.to_string()))?;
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
        b.gps_time_type = match first {
            Some(p) if !(0.0..=604_800.0).contains(&p.gps_time) => GpsTimeType::Standard,
            _ => GpsTimeType::Week,
        };
        let mut header = b
            .into_header()
            .map_err(|e| FormatError::invalid(&self.path, e.to_string()))?;
        header
            .set_wkt_crs(self.crs.wkt().into_bytes())
            .map_err(|e| FormatError::invalid(&self.path, e.to_string()))?;
        let file = self.file.as_mut().expect("open before finish");
        let inner = file.file().try_clone().map_err(|e| FormatError::io(&self.path, e))?;
        let w = las::Writer::new(BufWriter::with_capacity(1 << 20, inner), header)
            .map_err(|e| FormatError::invalid(&self.path, e.to_string()))?;
        self.writer = Some(w);
        Ok(())
    }

    /// Appends points.
    pub fn write(&mut self, points: &[LasPoint]) -> Result<()> {
        if points.is_empty() {
            return Ok(());
        }
        if self.writer.is_none() {
            self.open(points.first())?;
        }
        // Encode in parallel into one slab of point format 6 records.
        self.bytes.clear();
        self.bytes.resize(points.len() * FORMAT6_LEN, 0);
        let transforms = self.transforms;
        let overflow = self
            .bytes
            .par_chunks_mut(FORMAT6_LEN * 4096)
            .zip(points.par_chunks(4096))
            .enumerate()
            .filter_map(|(c, (out, pts))| {
                for (k, (rec, p)) in out.chunks_exact_mut(FORMAT6_LEN).zip(pts).enumerate() {
                    if let Err(i) = encode_format6(rec, p, &transforms) {
                        return Some((c * 4096 + k, i));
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
