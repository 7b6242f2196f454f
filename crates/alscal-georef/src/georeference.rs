//! Georeferencing a measurement file (the seed's eq. 2 with every systematic error of the system):
//! measurements are read in chunks by a reader thread, georeferenced in parallel (rayon, one
//! trajectory-segment hint per sub-chunk, no allocation per point), and written in order (LAS/LAZ
//! by a writer thread), so memory stays bounded by the chunk size whatever the input size.

use crate::error::GeorefError;
use alscal_formats::atomic::AtomicFile;
use alscal_formats::crs::{Crs, CrsRequest};
use alscal_formats::las::{LasPoint, LasWriter};
use alscal_formats::measurements::{Columns, MeasurementReader, MeasurementRecord};
use alscal_formats::progress::Progress;
use alscal_model::prelude::*;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Measurements per chunk: 256 Ki records is 10 MB of records and 6 MB of points.
pub const CHUNK: usize = 1 << 18;
/// Measurements per parallel task (one trajectory search, then sequential hints).
const TASK: usize = 1 << 14;

/// What a georeferencing run produced.
#[derive(Debug, Clone, serde::Serialize)]
pub struct GeorefSummary {
    /// Points written.
    pub points: u64,
    /// The output file.
    pub output: PathBuf,
    /// The output CRS (EPSG code).
    pub epsg: u32,
}

enum Sink {
    Csv {
        file: AtomicFile,
        out: std::io::BufWriter<std::fs::File>,
        columns: Columns,
        text: Vec<String>,
    },
    /// LAS/LAZ: a writer thread encodes and writes chunk k while chunk k + 1 is computed.
    Las(LasThread),
}

/// The LAS writer thread and its queue.
struct LasThread {
    tx: Option<std::sync::mpsc::SyncSender<Vec<LasPoint>>>,
    writer: Option<std::thread::JoinHandle<Result<LasWriter, GeorefError>>>,
}

impl LasThread {
    /// Closes the queue and takes the thread's result.
    fn join(&mut self) -> Result<Option<LasWriter>, GeorefError> {
        drop(self.tx.take());
        match self.writer.take() {
            Some(h) => h
                .join()
                .map_err(|_| GeorefError::Thread { what: "LAS writer" })?
                .map(Some),
            None => Ok(None),
        }
    }
}

impl Drop for LasThread {
    /// On an early return the writer thread is joined, so that its unfinished temporary file is
    /// removed before the process exits (nothing half-written is left behind).
    fn drop(&mut self) {
        let _ = self.join();
    }
}

/// LAS coordinates of a point: as [`Crs::coordinates`], except that a geographic LAS stores
/// longitude as x and latitude as y (ASPRS LAS 1.4, and what laspy and PDAL expect).
#[inline]
fn las_xyz(crs: &Crs, p: &Vector<Ecef>) -> [f64; 3] {
    let c = crs.coordinates(p);
    match crs {
        Crs::Geodetic => [c[1], c[0], c[2]],
        _ => c,
    }
}

/// Output kind from the extension.
fn output_kind(path: &Path) -> Result<&'static str, GeorefError> {
    match alscal_formats::extension(path).as_str() {
        "csv" => Ok("csv"),
        "las" => Ok("las"),
        "laz" => Ok("laz"),
        _ => Err(GeorefError::OutputKind {
            path: path.to_owned(),
            expected: ".csv, .las or .laz",
        }),
    }
}

/// How to georeference.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct GeorefOptions {
    /// The output coordinate system (resolved at the first point: the UTM zone of the first
    /// point for `utm`).
    pub crs: CrsRequest,
}

/// Georeferences every measurement of `reader` with `trajectory` and `system` into `output`:
/// `.csv` (time, the CRS's three coordinates, then the input's intensity, return number and strip
/// columns when it has them) or `.las`/`.laz` (LAS 1.4, point format 6, WKT CRS). Progress counts
/// measurements. The first measurement that cannot be georeferenced (not finite, outside the
/// trajectory) or projected stops the run, naming its record; nothing is left at `output` then.
pub fn georeference(
    trajectory: &Trajectory,
    system: &SystemModel,
    mut reader: MeasurementReader,
    output: &Path,
    options: &GeorefOptions,
    progress: &mut dyn Progress,
) -> Result<GeorefSummary, GeorefError> {
    let kind = output_kind(output)?;
    let crs = options.crs;
    let io = |source| GeorefError::Io {
        path: output.to_owned(),
        source,
    };
    let geo = Georeferencer::new(system);
    // The attributes carried to the output (the along-track angle is a measurement, not carried).
    let columns = alscal_formats::measurements::Columns {
        along_angle: false,
        ..reader.columns()
    };
    let input = reader.path().to_path_buf();
    progress.start(reader.total());
    // A reader thread keeps the next chunks coming while this one is computed and written.
    let (tx, rx) = std::sync::mpsc::sync_channel::<alscal_formats::error::Result<Vec<MeasurementRecord>>>(2);
    let reading = std::thread::spawn(move || loop {
        let mut chunk = Vec::with_capacity(CHUNK);
        match reader.next_chunk(&mut chunk, CHUNK) {
            Ok(0) => break,
            Ok(_) => {
                if tx.send(Ok(chunk)).is_err() {
                    break;
                }
            }
            Err(e) => {
                let _ = tx.send(Err(e));
                break;
            }
        }
    });
    let mut points: Vec<[f64; 3]> = vec![[0.0; 3]; CHUNK];
    let mut sink: Option<Sink> = None;
    let mut resolved: Option<Crs> = None;
    let mut done = 0u64;
    for chunk in rx.iter() {
        let records = chunk?;
        let n = records.len();
        let base = done;
        // The first failing record (lowest index) is the one reported.
        let failure = points[..n]
            .par_chunks_mut(TASK)
            .zip(records.par_chunks(TASK))
            .enumerate()
            .filter_map(|(k, (out, recs))| {
                let mut hint = 0usize;
                for (i, (o, r)) in out.iter_mut().zip(recs).enumerate() {
                    match geo.point_hinted(trajectory, &r.measurement(), &mut hint) {
                        Ok(p) => *o = p.to_array(),
                        Err(e) => return Some((k * TASK + i, e)),
                    }
                }
                None
            })
            .min_by_key(|(i, _)| *i);
        if let Some((i, source)) = failure {
            return Err(GeorefError::Record {
                path: input,
                record: base + i as u64 + 1,
                source,
            });
        }
        let crs = *resolved.get_or_insert_with(|| crs.resolve(&Vector::from_array(points[0])));
        if sink.is_none() {
            sink = Some(match kind {
                "csv" => {
                    let mut file = AtomicFile::create(output)?;
                    let f = file.file().try_clone().map_err(io)?;
                    let mut out = std::io::BufWriter::with_capacity(1 << 20, f);
                    let mut header = format!("time,{}", crs.columns().join(","));
                    for c in columns.names() {
                        header.push(',');
                        header.push_str(c);
                    }
                    writeln!(out, "{header}").map_err(io)?;
                    Sink::Csv {
                        file,
                        out,
                        columns,
                        text: Vec::new(),
                    }
                }
                _ => {
                    let mut w = LasWriter::create(output, crs)?;
                    let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<LasPoint>>(1);
                    let writer = std::thread::spawn(move || -> Result<LasWriter, GeorefError> {
                        for buf in rx.iter() {
                            w.write(&buf)?;
                        }
                        Ok(w)
                    });
                    Sink::Las(LasThread {
                        tx: Some(tx),
                        writer: Some(writer),
                    })
                }
            });
        }
        match sink.as_mut().expect("created above") {
            Sink::Csv { out, columns, text, .. } => {
                // Format in parallel, one string per task, written in order.
                records[..n]
                    .par_chunks(TASK)
                    .zip(points[..n].par_chunks(TASK))
                    .map(|(recs, pts)| {
                        let mut s = String::with_capacity(recs.len() * 64);
                        for (r, p) in recs.iter().zip(pts) {
                            let c = crs.coordinates(&Vector::from_array(*p));
                            if !c.iter().all(|v| v.is_finite()) {
                                // Outside the projection's domain: marked here, reported below.
                                s.clear();
                                s.push('\0');
                                return s;
                            }
                            let _ = write!(s, "{},{},{},{}", r.time, c[0], c[1], c[2]);
                            if columns.intensity {
                                let _ = write!(s, ",{}", r.intensity);
                            }
                            if columns.return_number {
                                let _ = write!(s, ",{}", r.return_number);
                            }
                            if columns.strip {
                                let _ = write!(s, ",{}", r.strip);
                            }
                            s.push('\n');
                        }
                        s
                    })
                    .collect_into_vec(text);
                if let Some(k) = text.iter().position(|t| t.starts_with('\0')) {
                    let first = base as usize + k * TASK;
                    let at = (first..(first + TASK).min(base as usize + n))
                        .find(|&i| {
                            let c = crs.coordinates(&Vector::from_array(points[i - base as usize]));
                            !c.iter().all(|v| v.is_finite())
                        })
                        .unwrap_or(first);
                    return Err(GeorefError::Unprojectable {
                        path: input,
                        record: at as u64 + 1,
                        epsg: crs.epsg(),
                    });
                }
                for s in text.iter() {
                    out.write_all(s.as_bytes()).map_err(io)?;
                }
            }
            Sink::Las(las) => {
                let mut buf = Vec::with_capacity(n);
                records[..n]
                    .par_iter()
                    .zip(points[..n].par_iter())
                    .map(|(r, p)| LasPoint {
                        xyz: las_xyz(&crs, &Vector::from_array(*p)),
                        gps_time: r.time,
                        scan_angle_deg: r.scan_angle_deg,
                        intensity: r.intensity,
                        return_number: r.return_number,
                        point_source_id: r.strip,
                        classification: 0,
                    })
                    .collect_into_vec(&mut buf);
                if let Some(i) = buf.par_iter().position_first(|p| !p.xyz.iter().all(|v| v.is_finite())) {
                    return Err(GeorefError::Unprojectable {
                        path: input,
                        record: base + i as u64 + 1,
                        epsg: crs.epsg(),
                    });
                }
                let sent = las.tx.as_ref().map(|t| t.send(buf).is_ok()).unwrap_or(false);
                if !sent {
                    // The writer stopped on an error: report it.
                    las.join()?;
                    return Err(GeorefError::WriterStopped {
                        path: output.to_owned(),
                    });
                }
            }
        }
        done += n as u64;
        progress.set_position(done);
    }
    progress.finish();
    reading.join().map_err(|_| GeorefError::Thread {
        what: "measurement reader",
    })?;
    let crs = resolved.unwrap_or_else(|| crs.resolve(&Geodetic::default().to_ecef()));
    match sink {
        Some(Sink::Csv { file, mut out, .. }) => {
            out.flush().map_err(io)?;
            drop(out);
            file.commit()?;
        }
        Some(Sink::Las(mut las)) => {
            if let Some(w) = las.join()? {
                w.finish()?;
            }
        }
        None => match kind {
            "csv" => {
                let header = format!("time,{}\n", crs.columns().join(","));
                alscal_formats::atomic::write_atomic(output, header.as_bytes())?;
            }
            _ => {
                LasWriter::create(output, crs)?.finish()?;
            }
        },
    }
    Ok(GeorefSummary {
        points: done,
        output: output.to_path_buf(),
        epsg: crs.epsg(),
    })
}
