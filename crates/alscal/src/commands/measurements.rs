//! `alscal measurements`: LAS/LAZ points + trajectory + system file → the laser measurements
//! (range, scan angle) that produced them, by the exact inversion of the model
//! (`alscal_model::inverse`), with each point's out-of-plane residual (a mounting diagnostic).

use alscal_formats::crs::CrsRequest;
use alscal_formats::gpstime::{convert, TimeScale};
use alscal_formats::las::{ExtraField, ExtraType, LasPoint, LasWriter, OutputCrs};
use alscal_formats::las_read::{LasReader, LasRecord};
use alscal_formats::measurements::{is_binary, Columns, MeasurementRecord, MeasurementWriter};
use alscal_formats::system::read_system;
use alscal_formats::trajectory::read_trajectory;
use alscal_model::inverse::recover;
use alscal_model::prelude::*;
use anyhow::{bail, Context, Result};
use clap::Args;
use rayon::prelude::*;
use std::path::PathBuf;

/// Points per chunk (bounded memory: about 20 MB of records in flight).
const CHUNK: usize = 1 << 18;
/// Points per parallel task (one trajectory search, then sequential hints).
const TASK: usize = 1 << 13;

/// Recover laser measurements (range, scan angle) from LAS/LAZ points with GPS time, a
/// trajectory and a system file: the exact inverse of the georeferencing equation (MODEL.md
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

/// Statistics of a run.
#[derive(Debug, Default, Clone, Copy)]
struct Stats {
    points: u64,
    range: [f64; 2],
    angle: [f64; 2],
    oop_sq: f64,
    oop_max: f64,
}

/// Runs the command.
pub fn run(a: MeasurementsArgs) -> Result<()> {
    let ext = a
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    if !matches!(ext.as_str(), "csv" | "alsm" | "las" | "laz") {
        bail!("{}: output must end in .csv, .alsm, .las or .laz", a.output.display());
    }
    let las_out = ext == "las" || ext == "laz";
    let system = read_system(&a.system)?;
    let trajectory = read_trajectory(&a.trajectory)?;
    let reader = LasReader::open(&a.las)?;
    let info = reader.info().clone();
    if !info.has_gps_time {
        bail!(
            "{}: point format {} has no GPS time: measurements cannot be matched to the trajectory",
            a.las.display(),
            info.point_format
        );
    }
    let crs = reader.crs()?;
    // The LAS output keeps the input's CRS: its own WKT VLR verbatim, else a WKT written from the
    // GeoTIFF keys; failing that (a user-defined vertical CRS), WGS 84 / UTM with a warning.
    let las_crs: Option<OutputCrs> = if !las_out {
        None
    } else {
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
                eprintln!(
                    "warning: {}: the input CRS cannot be written to {} ({e}); writing WGS 84 / UTM \
                     (zone of the first point, ellipsoidal heights in metres) instead",
                    a.las.display(),
                    a.output.display()
                );
                None
            }
        }
    };
    let (t0, t1) = trajectory.span();
    let traj_scale = TimeScale::guess_from_times(t0, t1);
    let las_scale = info.time_scale;
    if las_scale != traj_scale && a.gps_week.is_none() {
        bail!(
            "{}: times are in {} but the trajectory {} is in {}: give the GPS week with --gps-week N",
            a.las.display(),
            las_scale.describe(),
            a.trajectory.display(),
            traj_scale.describe()
        );
    }
    let week = a.gps_week;
    let geo = Georeferencer::new(&system);
    let binary = is_binary(&a.output);
    enum Sink {
        Meas(MeasurementWriter),
        Las(Option<Box<LasWriter>>, Vec<LasPoint>, Vec<f64>),
    }
    let mut sink = if las_out {
        Sink::Las(None, Vec::new(), Vec::new())
    } else if binary {
        Sink::Meas(MeasurementWriter::create(&a.output, Columns::ALL)?)
    } else {
        Sink::Meas(MeasurementWriter::create_with_extra(
            &a.output,
            Columns::ALL,
            &["out_of_plane"],
        )?)
    };
    let mut out_crs = None;
    let mut ecef: Vec<[f64; 3]> = vec![[0.0; 3]; CHUNK];
    let pb = crate::progress::bar(Some(info.points), "measurements", a.quiet);
    let mut points: Vec<LasRecord> = Vec::with_capacity(CHUNK);
    let mut out: Vec<MeasurementRecord> = vec![MeasurementRecord::default(); CHUNK];
    let mut oop: Vec<f64> = vec![0.0; CHUNK];
    let mut stats = Stats {
        range: [f64::INFINITY, f64::NEG_INFINITY],
        angle: [f64::INFINITY, f64::NEG_INFINITY],
        ..Default::default()
    };
    let las_path = a.las.clone();
    // A reader thread decodes the next chunks (LAZ decompression included) while this one is
    // computed and written; two chunks in flight bound the memory.
    let (tx, rx) = std::sync::mpsc::sync_channel::<alscal_formats::error::Result<(u64, Vec<LasRecord>)>>(1);
    let (back_tx, back_rx) = std::sync::mpsc::channel::<Vec<LasRecord>>();
    // (The `las` reader is not `Send`: the thread opens the file again.)
    drop(reader);
    let thread_path = a.las.clone();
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
    for msg in rx.iter() {
        let (base, chunk) = msg?;
        let n = chunk.len();
        let old = std::mem::replace(&mut points, chunk);
        let _ = back_tx.send(old);
        let failure = out[..n]
            .par_chunks_mut(TASK)
            .zip(oop[..n].par_chunks_mut(TASK))
            .zip(points.par_chunks(TASK))
            .zip(ecef[..n].par_chunks_mut(TASK))
            .enumerate()
            .filter_map(|(k, (((o, r), pts), e))| {
                let mut hint = 0usize;
                for (i, ((o, r), p)) in o.iter_mut().zip(r.iter_mut()).zip(pts).enumerate() {
                    let fail = |msg: String| Some((k * TASK + i, msg));
                    let time = match convert(p.gps_time, las_scale, traj_scale, week) {
                        Ok(t) => t,
                        Err(e) => return fail(e),
                    };
                    let ecef = match crs.to_ecef(p.xyz) {
                        Ok(e) => e,
                        Err(e) => return fail(e),
                    };
                    e[i] = ecef.to_array();
                    match recover(&geo, &trajectory, time, &ecef, &mut hint) {
                        Ok(m) => {
                            *o = MeasurementRecord {
                                time,
                                range: m.range,
                                scan_angle_deg: m.scan_angle.to_degrees(),
                                intensity: p.intensity,
                                return_number: p.return_number,
                                strip: p.point_source_id,
                                along_angle_deg: m.along_angle.to_degrees(),
                            };
                            *r = m.out_of_plane;
                        }
                        Err(e) => return fail(format!("GPS time {}: {e}", p.gps_time)),
                    }
                }
                None
            })
            .min_by_key(|(i, _)| *i);
        if let Some((i, msg)) = failure {
            bail!("{}: point {}: {msg}", las_path.display(), base + i as u64 + 1);
        }
        for (m, r) in out[..n].iter().zip(&oop[..n]) {
            stats.range = [stats.range[0].min(m.range), stats.range[1].max(m.range)];
            stats.angle = [
                stats.angle[0].min(m.scan_angle_deg),
                stats.angle[1].max(m.scan_angle_deg),
            ];
            stats.oop_sq += r * r;
            stats.oop_max = stats.oop_max.max(r.abs());
        }
        stats.points += n as u64;
        match &mut sink {
            Sink::Meas(w) if binary => w.write(&out[..n])?,
            Sink::Meas(w) => w.write_with_extra(&out[..n], &oop[..n])?,
            Sink::Las(w, buf, extra) => {
                // `None`: the UTM fallback, zone of the first point.
                let utm = match las_crs {
                    Some(_) => None,
                    None => Some(
                        *out_crs.get_or_insert_with(|| CrsRequest::Utm(None).resolve(&Vector::from_array(ecef[0]))),
                    ),
                };
                if w.is_none() {
                    *w = Some(Box::new(LasWriter::create_with(
                        &a.output,
                        match (&las_crs, utm) {
                            (Some(c), _) => c.clone(),
                            (None, Some(u)) => u.into(),
                            (None, None) => unreachable!("one of the two is set"),
                        },
                        vec![
                            ExtraField::new("range", ExtraType::F64, "recovered range, m"),
                            ExtraField::new("recovered_scan_angle", ExtraType::F64, "recovered scan angle, deg"),
                            ExtraField::new("out_of_plane", ExtraType::F64, "out-of-plane residual, m"),
                            ExtraField::new("along_angle", ExtraType::F64, "recovered along-track angle, deg"),
                        ],
                    )?));
                    // The times are the input's: so is their scale.
                    if let Some(w) = w.as_mut() {
                        w.set_adjusted_standard_time(las_scale == TimeScale::AdjustedStandard);
                    }
                }
                points[..n]
                    .par_iter()
                    .zip(ecef[..n].par_iter())
                    .map(|(p, e)| LasPoint {
                        xyz: match utm {
                            Some(c) => c.coordinates(&Vector::from_array(*e)),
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
                for (m, r) in out[..n].iter().zip(&oop[..n]) {
                    extra.extend_from_slice(&[m.range, m.scan_angle_deg, *r, m.along_angle_deg]);
                }
                w.as_mut().expect("created above").write_with_extra(buf, extra)?;
            }
        }
        pb.set_position(stats.points);
    }
    pb.finish_and_clear();
    reading
        .join()
        .map_err(|_| anyhow::anyhow!("the LAS reader thread panicked"))?;
    let count = match sink {
        Sink::Meas(w) => w.finish().with_context(|| a.output.display().to_string())?,
        Sink::Las(Some(w), ..) => w.finish()?,
        Sink::Las(None, ..) => match las_crs {
            Some(c) => LasWriter::create_with(&a.output, c, Vec::new())?.finish()?,
            None => {
                LasWriter::create(&a.output, CrsRequest::Utm(None).resolve(&Geodetic::default().to_ecef()))?.finish()?
            }
        },
    };
    if !a.quiet {
        if count == 0 {
            eprintln!("0 points -> {}", a.output.display());
        } else {
            eprintln!(
                "{count} points -> {}: range {:.3}–{:.3} m, scan angle {:.3}–{:.3}°, out-of-plane residual \
                 RMS {:.3} m, max {:.3} m",
                a.output.display(),
                stats.range[0],
                stats.range[1],
                stats.angle[0],
                stats.angle[1],
                (stats.oop_sq / count as f64).sqrt(),
                stats.oop_max
            );
        }
    }
    Ok(())
}
