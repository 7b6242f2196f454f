//! Reverse georeferencing: LAS/LAZ points with GPS time, a trajectory and a system → the laser
//! measurements (range, scan angle, along-track angle) that produced them, by the exact
//! inversion of the model ([`alscal_model::inverse`]), with each point's out-of-plane residual (a
//! mounting diagnostic).
//!
//! - [`LasTimes`]: the LAS file's time scale against the trajectory's, and the GPS week that
//!   converts between them;
//! - [`Recoverer`]: recovers a chunk of points in parallel, reporting the first that fails;
//! - [`recover_file`]: a whole LAS/LAZ file into measurements (CSV, `.alsm`) or into the points
//!   themselves with the recovered values as extra bytes (LAS/LAZ), in bounded memory.
//!
//! The along-track angle β is the beam's rotation out of the scan plane that puts it on the point:
//! with it, georeferencing the measurements reproduces every point exactly; for a planar scanner
//! whose system file is right it is ~0, and a non-zero value is a mounting error the system file
//! does not describe.

use crate::error::GeorefError;
use alscal_formats::crs::{CrsRequest, PointCrs};
use alscal_formats::gpstime::{convert, TimeScale};
use alscal_formats::las::{ExtraField, ExtraType, LasPoint, LasWriter, OutputCrs};
use alscal_formats::las_read::{LasInfo, LasReader, LasRecord};
use alscal_formats::measurements::{is_binary, Columns, MeasurementRecord, MeasurementWriter};
use alscal_formats::progress::Progress;
use alscal_formats::system::read_system;
use alscal_formats::trajectory::read_trajectory;
use alscal_model::inverse::recover;
use alscal_model::prelude::*;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Points per chunk (bounded memory: about 20 MB of records in flight).
const CHUNK: usize = 1 << 18;
/// Points per parallel task (one trajectory search, then sequential hints).
pub const TASK: usize = 1 << 13;

/// The time scales of a LAS file and of the trajectory, and the GPS week between them.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct LasTimes {
    /// The LAS file's scale (its header's global encoding).
    pub las: TimeScale,
    /// The trajectory's scale (judged from its times).
    pub trajectory: TimeScale,
    /// The GPS week of the survey, when the two differ.
    pub week: Option<u32>,
}

impl LasTimes {
    /// Checks that `info`'s points have GPS times that can be put on `trajectory`'s scale (the
    /// same scale, or a GPS week given); `las` and `trajectory_path` name the files in errors.
    pub fn check(
        las: &Path,
        info: &LasInfo,
        trajectory: &Trajectory,
        trajectory_path: &Path,
        week: Option<u32>,
    ) -> Result<Self, GeorefError> {
        if !info.has_gps_time {
            return Err(GeorefError::NoGpsTime {
                path: las.to_owned(),
                point_format: info.point_format,
            });
        }
        let (t0, t1) = trajectory.span();
        let times = Self {
            las: info.time_scale,
            trajectory: TimeScale::guess_from_times(t0, t1),
            week,
        };
        if times.las != times.trajectory && week.is_none() {
            return Err(GeorefError::TimeScales {
                path: las.to_owned(),
                las_scale: times.las.describe(),
                trajectory: trajectory_path.to_owned(),
                trajectory_scale: times.trajectory.describe(),
            });
        }
        Ok(times)
    }
}

/// One point's recovered measurement.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct RecoveredPoint {
    /// The measurement: time on the trajectory's scale, range (m), scan and along-track angles
    /// (radians).
    pub measurement: Measurement,
    /// The out-of-plane residual, metres (scanner x component: what no range and scan angle
    /// produce).
    pub out_of_plane: f64,
    /// The point, ECEF.
    pub ecef: Vector<Ecef>,
}

impl Default for RecoveredPoint {
    fn default() -> Self {
        Self {
            measurement: Measurement::default(),
            out_of_plane: 0.0,
            ecef: Vector::zeros(),
        }
    }
}

/// Recovers the measurements of LAS points for one system, trajectory and CRS.
#[derive(Clone, Debug)]
pub struct Recoverer<'a> {
    geo: Georeferencer,
    trajectory: &'a Trajectory,
    crs: PointCrs,
    times: LasTimes,
}

impl<'a> Recoverer<'a> {
    /// For points in `crs` whose times are on `times.las`.
    pub fn new(system: &SystemModel, trajectory: &'a Trajectory, crs: PointCrs, times: LasTimes) -> Self {
        Self {
            geo: Georeferencer::new(system),
            trajectory,
            crs,
            times,
        }
    }

    /// One point, with a trajectory segment hint kept between sequential calls.
    pub fn point(&self, p: &LasRecord, hint: &mut usize) -> Result<RecoveredPoint, String> {
        let t = &self.times;
        let time = convert(p.gps_time, t.las, t.trajectory, t.week)?;
        let ecef = self.crs.to_ecef(p.xyz)?;
        let m = recover(&self.geo, self.trajectory, time, &ecef, hint)
            .map_err(|e| format!("GPS time {}: {e}", p.gps_time))?;
        Ok(RecoveredPoint {
            measurement: Measurement {
                time,
                range: m.range,
                scan_angle: m.scan_angle,
                along_angle: m.along_angle,
            },
            out_of_plane: m.out_of_plane,
            ecef,
        })
    }

    /// A chunk of points into `out` (resized to it), in parallel tasks of [`TASK`] points. On
    /// failure, the first failing point: `path`'s point `first + i + 1` (1-based) for chunk index `i`.
    pub fn chunk(
        &self,
        points: &[LasRecord],
        out: &mut Vec<RecoveredPoint>,
        path: &Path,
        first: u64,
    ) -> Result<(), GeorefError> {
        out.resize(points.len(), RecoveredPoint::default());
        let failure = out
            .par_chunks_mut(TASK)
            .zip(points.par_chunks(TASK))
            .enumerate()
            .filter_map(|(k, (o, pts))| {
                let mut hint = 0usize;
                for (i, (o, p)) in o.iter_mut().zip(pts).enumerate() {
                    match self.point(p, &mut hint) {
                        Ok(r) => *o = r,
                        Err(message) => return Some((k * TASK + i, message)),
                    }
                }
                None
            })
            .min_by_key(|(i, _)| *i);
        match failure {
            Some((i, message)) => Err(GeorefError::Point {
                path: path.to_owned(),
                point: first + i as u64 + 1,
                message,
            }),
            None => Ok(()),
        }
    }
}

/// What [`recover_file`] reads and writes.
#[derive(Clone, Debug, PartialEq)]
pub struct RecoveryJob {
    /// LAS or LAZ points (any version 1.0–1.4, a point format with GPS time), with a CRS in a WKT
    /// or GeoTIFF-key VLR (heights taken as ellipsoidal).
    pub las: PathBuf,
    /// Trajectory: SBET or CSV.
    pub trajectory: PathBuf,
    /// System file (TOML).
    pub system: PathBuf,
    /// Output: `.csv` (time,range,scan_angle,intensity,return_number,strip,along_angle,
    /// out_of_plane), `.alsm` (binary version 2, no out-of-plane column), or `.las`/`.laz`: the
    /// points themselves (LAS 1.4 point format 6 in the input's CRS, scale and offsets,
    /// coordinates unchanged) with extra bytes `range` (m), `recovered_scan_angle` (deg),
    /// `out_of_plane` (m) and `along_angle` (deg). An input CRS that cannot be written as WKT falls
    /// back to WGS 84 / UTM of the first point, with a warning.
    pub output: PathBuf,
    /// GPS week of the survey, needed when the LAS times and the trajectory's are on different
    /// scales. Output times are on the trajectory's scale.
    pub gps_week: Option<u32>,
}

/// What [`recover_file`] produced.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct RecoverySummary {
    /// Points written.
    pub points: u64,
    /// Smallest and largest recovered range, metres (∞, −∞ without points).
    pub range: [f64; 2],
    /// Smallest and largest recovered scan angle, degrees (∞, −∞ without points).
    pub scan_angle_deg: [f64; 2],
    /// RMS of the out-of-plane residuals, metres (NaN without points).
    pub out_of_plane_rms: f64,
    /// Largest |out-of-plane residual|, metres.
    pub out_of_plane_max: f64,
}

impl RecoverySummary {
    fn empty() -> Self {
        Self {
            points: 0,
            range: [f64::INFINITY, f64::NEG_INFINITY],
            scan_angle_deg: [f64::INFINITY, f64::NEG_INFINITY],
            out_of_plane_rms: 0.0,
            out_of_plane_max: 0.0,
        }
    }

    fn add(&mut self, records: &[MeasurementRecord], out_of_plane: &[f64]) {
        for (m, r) in records.iter().zip(out_of_plane) {
            self.range = [self.range[0].min(m.range), self.range[1].max(m.range)];
            self.scan_angle_deg = [
                self.scan_angle_deg[0].min(m.scan_angle_deg),
                self.scan_angle_deg[1].max(m.scan_angle_deg),
            ];
            // The sum of squares until the end.
            self.out_of_plane_rms += r * r;
            self.out_of_plane_max = self.out_of_plane_max.max(r.abs());
        }
        self.points += records.len() as u64;
    }
}

/// The extra-bytes fields of a LAS output, in order.
const LAS_FIELDS: [(&str, &str); 4] = [
    ("range", "recovered range, m"),
    ("recovered_scan_angle", "recovered scan angle, deg"),
    ("out_of_plane", "out-of-plane residual, m"),
    ("along_angle", "recovered along-track angle, deg"),
];

/// Where the recovered measurements go.
enum Sink {
    Measurements {
        writer: MeasurementWriter,
        binary: bool,
    },
    /// The LAS writer is created at the first chunk (the UTM fallback takes its zone from it).
    Las {
        writer: Option<Box<LasWriter>>,
        crs: Option<OutputCrs>,
        utm: Option<alscal_formats::crs::Crs>,
        adjusted_time: bool,
        points: Vec<LasPoint>,
        extra: Vec<f64>,
    },
}

impl Sink {
    fn write(
        &mut self,
        output: &Path,
        points: &[LasRecord],
        records: &[MeasurementRecord],
        recovered: &[RecoveredPoint],
        out_of_plane: &[f64],
    ) -> Result<(), GeorefError> {
        match self {
            Sink::Measurements { writer, binary: true } => writer.write(records)?,
            Sink::Measurements { writer, .. } => writer.write_with_extra(records, out_of_plane)?,
            Sink::Las {
                writer,
                crs,
                utm,
                adjusted_time,
                points: buf,
                extra,
            } => {
                // `None`: the UTM fallback, zone of the first point.
                if crs.is_none() && utm.is_none() {
                    *utm = Some(CrsRequest::Utm(None).resolve(&recovered[0].ecef));
                }
                if writer.is_none() {
                    let out_crs = match (&*crs, *utm) {
                        (Some(c), _) => c.clone(),
                        (None, Some(u)) => u.into(),
                        (None, None) => unreachable!("one of the two is set"),
                    };
                    let fields = LAS_FIELDS
                        .iter()
                        .map(|(n, d)| ExtraField::new(n, ExtraType::F64, d))
                        .collect();
                    let mut w = LasWriter::create_with(output, out_crs, fields)?;
                    // The times are the input's: so is their scale.
                    w.set_adjusted_standard_time(*adjusted_time);
                    *writer = Some(Box::new(w));
                }
                let utm = *utm;
                points
                    .par_iter()
                    .zip(recovered.par_iter())
                    .map(|(p, r)| LasPoint {
                        xyz: match utm {
                            Some(c) => c.coordinates(&r.ecef),
                            None => p.xyz,
                        },
                        gps_time: p.gps_time,
                        scan_angle_deg: p.scan_angle_deg,
                        intensity: p.intensity,
                        return_number: p.return_number,
                        point_source_id: p.point_source_id,
                        classification: p.classification,
                    })
                    .collect_into_vec(buf);
                extra.clear();
                for (m, r) in records.iter().zip(out_of_plane) {
                    extra.extend_from_slice(&[m.range, m.scan_angle_deg, *r, m.along_angle_deg]);
                }
                writer.as_mut().expect("created above").write_with_extra(buf, extra)?;
            }
        }
        Ok(())
    }

    /// Closes the output; returns the number of points written.
    fn finish(self, output: &Path) -> Result<u64, GeorefError> {
        Ok(match self {
            Sink::Measurements { writer, .. } => writer.finish()?,
            Sink::Las { writer: Some(w), .. } => w.finish()?,
            Sink::Las { writer: None, crs, .. } => match crs {
                Some(c) => LasWriter::create_with(output, c, Vec::new())?.finish()?,
                None => LasWriter::create(output, CrsRequest::Utm(None).resolve(&Geodetic::default().to_ecef()))?
                    .finish()?,
            },
        })
    }
}

/// The output CRS of a LAS output: the input's own WKT VLR verbatim, else a WKT written from its
/// GeoTIFF keys; failing that (a user-defined vertical CRS), `None` (WGS 84 / UTM), with a
/// warning.
fn las_output_crs(
    reader: &LasReader,
    crs: &PointCrs,
    job: &RecoveryJob,
    progress: &mut dyn Progress,
) -> Option<OutputCrs> {
    let info = reader.info();
    let wkt = match reader.header().get_wkt_crs_bytes() {
        Some(b) => Ok(String::from_utf8_lossy(b).trim_end_matches('\0').to_string()),
        None => crs.output_wkt(),
    };
    match wkt {
        Ok(wkt) => Some(OutputCrs {
            wkt,
            scale: info.scale,
            epsg: crs.epsg,
            offset: Some(info.offset),
        }),
        Err(e) => {
            progress.warning(&format!(
                "{}: the input CRS cannot be written to {} ({e}); writing WGS 84 / UTM \
                 (zone of the first point, ellipsoidal heights in metres) instead",
                job.las.display(),
                job.output.display()
            ));
            None
        }
    }
}

/// Recovers the measurements of every point of `job.las` into `job.output` (see [`RecoveryJob`]).
///
/// A reader thread decodes the next chunks (LAZ decompression included) while one is recovered
/// and written; two chunks in flight bound the memory. Progress counts points.
pub fn recover_file(job: &RecoveryJob, progress: &mut dyn Progress) -> Result<RecoverySummary, GeorefError> {
    let ext = alscal_formats::extension(&job.output);
    if !matches!(ext.as_str(), "csv" | "alsm" | "las" | "laz") {
        return Err(GeorefError::OutputKind {
            path: job.output.clone(),
            expected: ".csv, .alsm, .las or .laz",
        });
    }
    let las_out = ext == "las" || ext == "laz";
    let system = read_system(&job.system)?;
    let trajectory = read_trajectory(&job.trajectory)?;
    let reader = LasReader::open(&job.las)?;
    let info = reader.info().clone();
    let times = LasTimes::check(&job.las, &info, &trajectory, &job.trajectory, job.gps_week)?;
    let crs = reader.crs()?;
    let mut sink = if las_out {
        Sink::Las {
            crs: las_output_crs(&reader, &crs, job, progress),
            writer: None,
            utm: None,
            adjusted_time: times.las == TimeScale::AdjustedStandard,
            points: Vec::new(),
            extra: Vec::new(),
        }
    } else if is_binary(&job.output) {
        Sink::Measurements {
            writer: MeasurementWriter::create(&job.output, Columns::ALL)?,
            binary: true,
        }
    } else {
        Sink::Measurements {
            writer: MeasurementWriter::create_with_extra(&job.output, Columns::ALL, &["out_of_plane"])?,
            binary: false,
        }
    };
    let recoverer = Recoverer::new(&system, &trajectory, crs, times);
    progress.start(Some(info.points));
    // (The `las` reader is not `Send`: the thread opens the file again.)
    drop(reader);
    let (tx, rx) = std::sync::mpsc::sync_channel::<alscal_formats::error::Result<(u64, Vec<LasRecord>)>>(1);
    let (back_tx, back_rx) = std::sync::mpsc::channel::<Vec<LasRecord>>();
    let thread_path = job.las.clone();
    let reading = std::thread::spawn(move || {
        let mut reader = match LasReader::open(&thread_path) {
            Ok(r) => r,
            Err(e) => {
                let _ = tx.send(Err(e));
                return;
            }
        };
        loop {
            let mut chunk = back_rx.try_recv().unwrap_or_else(|_| Vec::with_capacity(CHUNK));
            let base = reader.records_read();
            match reader.next_chunk(&mut chunk, CHUNK) {
                Ok(0) => break,
                Ok(_) => {
                    if tx.send(Ok((base, chunk))).is_err() {
                        break;
                    }
                }
                Err(e) => {
                    let _ = tx.send(Err(e));
                    break;
                }
            }
        }
    });
    let mut summary = RecoverySummary::empty();
    let mut points: Vec<LasRecord> = Vec::with_capacity(CHUNK);
    let mut recovered: Vec<RecoveredPoint> = Vec::with_capacity(CHUNK);
    let mut records: Vec<MeasurementRecord> = Vec::with_capacity(CHUNK);
    let mut out_of_plane: Vec<f64> = Vec::with_capacity(CHUNK);
    for msg in rx.iter() {
        let (base, chunk) = msg?;
        let old = std::mem::replace(&mut points, chunk);
        let _ = back_tx.send(old);
        recoverer.chunk(&points, &mut recovered, &job.las, base)?;
        records.clear();
        records.extend(points.iter().zip(&recovered).map(|(p, r)| {
            let m = &r.measurement;
            MeasurementRecord {
                time: m.time,
                range: m.range,
                scan_angle_deg: m.scan_angle.to_degrees(),
                intensity: p.intensity,
                return_number: p.return_number,
                strip: p.point_source_id,
                along_angle_deg: m.along_angle.to_degrees(),
            }
        }));
        out_of_plane.clear();
        out_of_plane.extend(recovered.iter().map(|r| r.out_of_plane));
        summary.add(&records, &out_of_plane);
        sink.write(&job.output, &points, &records, &recovered, &out_of_plane)?;
        progress.set_position(summary.points);
    }
    progress.finish();
    reading.join().map_err(|_| GeorefError::Thread { what: "LAS reader" })?;
    let count = sink.finish(&job.output)?;
    summary.points = count;
    summary.out_of_plane_rms = (summary.out_of_plane_rms / count as f64).sqrt();
    Ok(summary)
}
