//! `alscal tpu`: per-point total propagated uncertainty (issue 7, docs/uncertainty.md).
//!
//! Measurements (or LAS points, reverse-georeferenced) + trajectory + system file + uncertainty
//! file → per-point σ east/north/up/horizontal/vertical and 95 % values (CSV), a per-strip summary
//! (JSON), a self-contained HTML report with maps, and optionally a Monte Carlo check of the
//! propagation on a sample of pulses.

use alscal_formats::atomic::{write_atomic, AtomicFile};
use alscal_formats::crs::{Crs, CrsRequest, PointCrs};
use alscal_formats::gpstime::{convert, TimeScale};
use alscal_formats::las::{ExtraField, ExtraType, LasPoint, LasWriter};
use alscal_formats::las_read::{LasReader, LasRecord};
use alscal_formats::measurements::{MeasurementReader, MeasurementRecord};
use alscal_formats::smrmsg::read_smrmsg;
use alscal_formats::system::read_system;
use alscal_formats::trajectory::read_trajectory;
use alscal_model::inverse::recover;
use alscal_model::prelude::*;
use alscal_tpu::model::{EpochSigma, NormalSource, SigmaSeries};
use alscal_tpu::report::{html, MapPoint, McRow, ReportInput};
use alscal_tpu::summary::SummaryAccumulator;
use alscal_tpu::{monte_carlo, normals, PointTpu, Propagator, SurfaceNormal, UncertaintyModel};
use anyhow::{anyhow, bail, Context, Result};
use clap::{ArgGroup, Args};
use nalgebra::Vector3;
use rayon::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Per-point total propagated uncertainty (TPU): first-order propagation of the random error
/// model through the analytic Jacobian of the georeferencing equation, with a Monte Carlo check.
///
/// Every σ is 1-sigma. 95 % values: horizontal = 2.4477·√((σE²+σN²)/2) (NSSDA circular),
/// vertical = 1.96·σU.
#[derive(Args, Debug)]
#[command(group(ArgGroup::new("input").required(true).args(["measurements", "las"])))]
pub struct TpuArgs {
    /// Trajectory: SBET (binary, radians) or CSV with header time,lat,lon,height,roll,pitch,heading
    /// (GPS seconds, degrees, ellipsoidal metres).
    #[arg(long, value_name = "FILE")]
    pub trajectory: PathBuf,
    /// Measurements: CSV with header time,range,scan_angle (s, m, deg) and optional
    /// intensity,return_number,strip and along_angle (deg, the along-track angle of a conical
    /// scanner; absent = 0), or the binary .alsm format (docs/formats.md).
    #[arg(long, value_name = "FILE")]
    pub measurements: Option<PathBuf>,
    /// Instead of measurements: LAS/LAZ points with GPS time and a CRS; their ranges and scan angles
    /// are recovered by reverse georeferencing with the system file (alscal measurements).
    #[arg(long, value_name = "FILE")]
    pub las: Option<PathBuf>,
    /// System file (TOML): trajectory reference, lever arms (m), mounting (deg), [errors].
    #[arg(long, value_name = "FILE")]
    pub system: PathBuf,
    /// Uncertainty file (TOML, docs/uncertainty.md): 1-sigma GNSS (m), INS roll/pitch/heading
    /// (deg), range (m, ppm), scan angle (deg), boresight (deg), lever arms (m), time (s),
    /// footprint (beam divergence in mrad, normals), optional SMRMSG and calibration.json.
    #[arg(long, value_name = "FILE")]
    pub uncertainty: PathBuf,
    /// Per-point output. .csv: time (s), latitude, longitude (deg), height (m, ellipsoidal),
    /// sigma_east, sigma_north, sigma_up, sigma_horizontal, sigma_vertical (1-sigma, m),
    /// horizontal_95, vertical_95 (m), cov_en, cov_eu, cov_nu (m²), incidence (deg), strip.
    /// .las/.laz: LAS 1.4 point format 6 in the UTM zone of the first point, with the same σ,
    /// 95 % values and incidence as f32 extra bytes (incidence NaN without a normal).
    #[arg(long, value_name = "FILE")]
    pub output: PathBuf,
    /// Per-strip summary (JSON). Default: the output with extension .summary.json.
    #[arg(long, value_name = "FILE")]
    pub summary: Option<PathBuf>,
    /// HTML report with maps (one self-contained file). Default: the output with extension .html.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Monte Carlo check: samples per checked pulse (0: no check; 2000 or more for a 1.6 %
    /// standard error of the sampled σ).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub monte_carlo: usize,
    /// Number of pulses checked by Monte Carlo, spread evenly over the input.
    #[arg(long, value_name = "K", default_value_t = 20)]
    pub mc_pulses: usize,
    /// Seed of the Monte Carlo sampling (ChaCha8; the same seed gives the same output).
    #[arg(long, value_name = "SEED", default_value_t = 1)]
    pub seed: u64,
    /// GPS week, when the LAS times and the trajectory are on different time scales.
    #[arg(long, value_name = "N")]
    pub gps_week: Option<u32>,
    /// Pulses per chunk (memory is bounded by about 600 bytes per pulse of a chunk).
    #[arg(long, value_name = "N", default_value_t = 1 << 20)]
    pub chunk: usize,
    /// No progress bar and no summary on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

enum Input {
    Measurements(MeasurementReader),
    Las {
        reader: Box<LasReader>,
        crs: PointCrs,
        las_scale: TimeScale,
        traj_scale: TimeScale,
        week: Option<u32>,
    },
}

/// One chunk of pulses: measurements, strips and (for LAS input) the points themselves.
#[derive(Default)]
struct Chunk {
    records: Vec<MeasurementRecord>,
    las: Vec<LasRecord>,
    measurements: Vec<Measurement>,
    strips: Vec<u16>,
    points: Vec<Vector3<f64>>,
    /// Per pulse: GPS time as in the input, intensity, return number (for LAS output).
    attributes: Vec<(f64, u16, u8)>,
}

impl Input {
    fn path(&self) -> PathBuf {
        match self {
            Input::Measurements(r) => r.path().to_path_buf(),
            Input::Las { reader, .. } => reader.path().to_path_buf(),
        }
    }
    fn total(&self) -> Option<u64> {
        match self {
            Input::Measurements(r) => r.total(),
            Input::Las { reader, .. } => Some(reader.info().points),
        }
    }
    /// Reads the next chunk; `base` is the number of pulses read before it.
    fn next(&mut self, c: &mut Chunk, max: usize, geo: &Georeferencer, traj: &Trajectory) -> Result<usize> {
        c.measurements.clear();
        c.strips.clear();
        c.points.clear();
        c.attributes.clear();
        match self {
            Input::Measurements(r) => {
                let n = r.next_chunk(&mut c.records, max)?;
                c.measurements.extend(c.records[..n].iter().map(|x| x.measurement()));
                c.strips.extend(c.records[..n].iter().map(|x| x.strip));
                c.attributes
                    .extend(c.records[..n].iter().map(|x| (x.time, x.intensity, x.return_number)));
                Ok(n)
            }
            Input::Las {
                reader,
                crs,
                las_scale,
                traj_scale,
                week,
            } => {
                let base = reader.records_read();
                let path = reader.path().to_path_buf();
                let n = reader.next_chunk(&mut c.las, max)?;
                let (ls, ts, wk) = (*las_scale, *traj_scale, *week);
                let res: Vec<std::result::Result<(Measurement, Vector3<f64>), String>> = c.las[..n]
                    .par_chunks(8192)
                    .flat_map_iter(|pts| {
                        let mut hint = 0usize;
                        pts.iter()
                            .map(|p| {
                                let time = convert(p.gps_time, ls, ts, wk)?;
                                let ecef = crs.to_ecef(p.xyz)?;
                                let m = recover(geo, traj, time, &ecef, &mut hint)
                                    .map_err(|e| format!("GPS time {}: {e}", p.gps_time))?;
                                Ok((
                                    Measurement {
                                        time,
                                        range: m.range,
                                        scan_angle: m.scan_angle,
                                        along_angle: m.along_angle,
                                    },
                                    ecef.v,
                                ))
                            })
                            .collect::<Vec<_>>()
                    })
                    .collect();
                for (i, r) in res.into_iter().enumerate() {
                    let (m, p) = r.map_err(|e| anyhow!("{}: point {}: {e}", path.display(), base + i as u64 + 1))?;
                    c.measurements.push(m);
                    c.points.push(p);
                }
                c.strips.extend(c.las[..n].iter().map(|p| p.point_source_id));
                c.attributes
                    .extend(c.las[..n].iter().map(|p| (p.gps_time, p.intensity, p.return_number)));
                Ok(n)
            }
        }
    }
}

fn with_extension(p: &Path, ext: &str) -> PathBuf {
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    p.with_file_name(format!("{stem}.{ext}"))
}

fn format_row(s: &mut String, m: &Measurement, t: &PointTpu, strip: u16) {
    use std::fmt::Write as _;
    let c = &t.covariance;
    let inc = if t.incidence.is_finite() {
        format!("{:.3}", t.incidence.to_degrees())
    } else {
        String::new()
    };
    let g = t.position();
    let _ = writeln!(
        s,
        "{:.6},{:.9},{:.9},{:.4},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.6e},{:.6e},{:.6e},{inc},{strip}",
        m.time,
        g.lat.to_degrees(),
        g.lon.to_degrees(),
        g.height,
        t.sigma_east(),
        t.sigma_north(),
        t.sigma_up(),
        t.sigma_horizontal(),
        t.sigma_vertical(),
        t.horizontal_95(),
        t.vertical_95(),
        c[(0, 1)],
        c[(0, 2)],
        c[(1, 2)],
    );
}

/// The LAS extra-bytes fields (f32), in order.
const LAS_FIELDS: [(&str, &str); 8] = [
    ("sigma_east", "1-sigma east, m"),
    ("sigma_north", "1-sigma north, m"),
    ("sigma_up", "1-sigma up, m"),
    ("sigma_horizontal", "1-sigma horizontal, m"),
    ("sigma_vertical", "1-sigma vertical, m"),
    ("horizontal_95", "95 % horizontal (NSSDA), m"),
    ("vertical_95", "95 % vertical, m"),
    ("incidence", "incidence angle, deg"),
];

/// Writes one chunk as LAS points (UTM of the writer) with the σ as extra bytes.
fn write_las_chunk(
    writer: &mut LasWriter,
    crs: &Crs,
    tpus: &[PointTpu],
    chunk: &Chunk,
    points: &mut Vec<LasPoint>,
    extra: &mut Vec<f64>,
) -> Result<()> {
    tpus.par_iter()
        .zip(chunk.measurements.par_iter())
        .zip(chunk.attributes.par_iter())
        .zip(chunk.strips.par_iter())
        .map(|(((t, m), (time, intensity, ret)), strip)| LasPoint {
            xyz: crs.coordinates(&t.point),
            gps_time: *time,
            scan_angle_deg: m.scan_angle.to_degrees(),
            intensity: *intensity,
            return_number: *ret,
            point_source_id: *strip,
            classification: 0,
        })
        .collect_into_vec(points);
    extra.clear();
    for t in tpus {
        extra.extend_from_slice(&[
            t.sigma_east(),
            t.sigma_north(),
            t.sigma_up(),
            t.sigma_horizontal(),
            t.sigma_vertical(),
            t.horizontal_95(),
            t.vertical_95(),
            t.incidence.to_degrees(),
        ]);
    }
    writer.write_with_extra(points, extra)?;
    Ok(())
}

const CSV_HEADER: &str = "time,latitude,longitude,height,sigma_east,sigma_north,sigma_up,sigma_horizontal,sigma_vertical,horizontal_95,vertical_95,cov_en,cov_eu,cov_nu,incidence,strip";
const MAP_MAX: usize = 20_000;

/// Runs the command.
pub fn run(a: TpuArgs) -> Result<()> {
    let ext = a
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let las_out = match ext.as_str() {
        "csv" => false,
        "las" | "laz" => true,
        _ => bail!(
            "{}: the per-point output must end in .csv, .las or .laz",
            a.output.display()
        ),
    };
    if a.chunk == 0 {
        bail!("--chunk must be at least 1");
    }
    let summary_path = a
        .summary
        .clone()
        .unwrap_or_else(|| with_extension(&a.output, "summary.json"));
    let report_path = a.report.clone().unwrap_or_else(|| with_extension(&a.output, "html"));
    let system = read_system(&a.system)?;
    let trajectory = read_trajectory(&a.trajectory)?;
    let mut model = UncertaintyModel::read(&a.uncertainty)?;
    if let Some(p) = model.smrmsg.clone() {
        let recs = read_smrmsg(&p)?;
        let epochs = recs
            .iter()
            .map(|r| EpochSigma {
                time: r.time,
                ned: r.position_ned,
                rph: r.attitude,
            })
            .collect();
        model.epochs = Some(SigmaSeries::new(epochs).map_err(|e| anyhow!("{}: {e}", p.display()))?);
    }
    let geo = Georeferencer::new(&system);
    let mut input = if let Some(m) = &a.measurements {
        Input::Measurements(MeasurementReader::open(m)?)
    } else {
        let path = a.las.as_ref().expect("clap requires one input");
        let reader = LasReader::open(path)?;
        let info = reader.info().clone();
        if !info.has_gps_time {
            bail!(
                "{}: point format {} has no GPS time: points cannot be matched to the trajectory",
                path.display(),
                info.point_format
            );
        }
        let crs = reader.crs()?;
        let (t0, t1) = trajectory.span();
        let traj_scale = TimeScale::guess_from_times(t0, t1);
        if info.time_scale != traj_scale && a.gps_week.is_none() {
            bail!(
                "{}: times are in {} but the trajectory {} is in {}: give the GPS week with --gps-week N",
                path.display(),
                info.time_scale.describe(),
                a.trajectory.display(),
                traj_scale.describe()
            );
        }
        Input::Las {
            reader: Box::new(reader),
            crs,
            las_scale: info.time_scale,
            traj_scale,
            week: a.gps_week,
        }
    };
    let input_path = input.path();
    let total = input.total();
    let mc_stride = match total {
        Some(n) if a.mc_pulses > 0 => (n / a.mc_pulses as u64).max(1),
        _ => 10_000,
    };
    let normal_source = model.footprint.normals;
    let k = model.footprint.neighbours;
    let default_normal = match normal_source {
        NormalSource::None => SurfaceNormal::None,
        NormalSource::Vertical | NormalSource::Pca => SurfaceNormal::Vertical,
    };
    let prop = Propagator::new(&system, model.clone());

    let mut csv = if las_out {
        None
    } else {
        Some(AtomicFile::create(&a.output)?)
    };
    let mut w = csv
        .as_mut()
        .map(|f| std::io::BufWriter::with_capacity(1 << 20, f.file()));
    if let Some(w) = w.as_mut() {
        writeln!(w, "{CSV_HEADER}").with_context(|| a.output.display().to_string())?;
    }
    let mut las: Option<(LasWriter, Crs)> = None;
    let mut las_points: Vec<LasPoint> = Vec::new();
    let mut las_extra: Vec<f64> = Vec::new();
    let pb = crate::progress::bar(total, "tpu", a.quiet);
    let mut chunk = Chunk::default();
    let mut tpus: Vec<PointTpu> = Vec::new();
    let mut acc = SummaryAccumulator::default();
    let mut map: Vec<MapPoint> = Vec::new();
    let mut map_stride = 1u64;
    let mut origin: Option<(Vector<Ecef>, nalgebra::Matrix3<f64>)> = None;
    let mut mc_rows: Vec<McRow> = Vec::new();
    let mut done = 0u64;
    let mut fallback = 0u64;
    loop {
        let n = input.next(&mut chunk, a.chunk, &geo, &trajectory)?;
        if n == 0 {
            break;
        }
        let normals: Option<Vec<SurfaceNormal>> = if normal_source == NormalSource::Pca {
            if chunk.points.is_empty() {
                let pts: Result<Vec<Vector3<f64>>> = chunk
                    .measurements
                    .par_iter()
                    .enumerate()
                    .map(|(i, m)| {
                        geo.point(&trajectory, m)
                            .map(|p| p.v)
                            .map_err(|e| anyhow!("{}: record {}: {e}", input_path.display(), done + i as u64 + 1))
                    })
                    .collect();
                chunk.points = pts?;
            }
            let ns: Vec<SurfaceNormal> = normals::pca_normals(&chunk.points, k)
                .into_iter()
                .map(|n| match n {
                    Some(v) => SurfaceNormal::Given(v),
                    None => SurfaceNormal::Vertical,
                })
                .collect();
            fallback += ns.iter().filter(|n| **n == SurfaceNormal::Vertical).count() as u64;
            Some(ns)
        } else {
            None
        };
        prop.batch(
            &trajectory,
            &chunk.measurements,
            normals.as_deref(),
            default_normal,
            &mut tpus,
        )
        .map_err(|(i, e)| {
            anyhow!(
                "{}: record {} (time {:.6} s): {e}",
                input_path.display(),
                done + i as u64 + 1,
                chunk.measurements[i].time
            )
        })?;

        // Monte Carlo on the selected pulses of this chunk.
        if a.monte_carlo > 0 {
            let first = done.div_ceil(mc_stride) * mc_stride;
            let mut g = first;
            while g < done + n as u64 && mc_rows.len() < a.mc_pulses {
                let i = (g - done) as usize;
                let normal = normals.as_ref().map(|v| v[i]).unwrap_or(default_normal);
                let m = &chunk.measurements[i];
                let c = monte_carlo(
                    &system,
                    &model,
                    &trajectory,
                    m,
                    normal,
                    a.monte_carlo,
                    a.seed.wrapping_add(g),
                )?;
                mc_rows.push(McRow {
                    index: g,
                    time: m.time,
                    comparison: c,
                });
                g += mc_stride;
            }
        }

        if let Some(w) = w.as_mut() {
            // Rows, formatted in parallel and written in order.
            let blocks: Vec<String> = tpus
                .par_chunks(8192)
                .zip(chunk.measurements.par_chunks(8192))
                .zip(chunk.strips.par_chunks(8192))
                .map(|((t, m), s)| {
                    let mut out = String::with_capacity(t.len() * 160);
                    for ((t, m), s) in t.iter().zip(m).zip(s) {
                        format_row(&mut out, m, t, *s);
                    }
                    out
                })
                .collect();
            for b in &blocks {
                w.write_all(b.as_bytes())
                    .with_context(|| a.output.display().to_string())?;
            }
        } else {
            if las.is_none() {
                let crs = CrsRequest::Utm(None).resolve(&tpus[0].point);
                let fields = LAS_FIELDS
                    .iter()
                    .map(|(n, d)| ExtraField::new(n, ExtraType::F32, d))
                    .collect();
                las = Some((LasWriter::create_with(&a.output, crs.into(), fields)?, crs));
            }
            let (writer, crs) = las.as_mut().expect("created above");
            write_las_chunk(writer, crs, &tpus, &chunk, &mut las_points, &mut las_extra)?;
        }
        for (i, (t, s)) in tpus.iter().zip(&chunk.strips).enumerate() {
            acc.add(*s, t);
            let g = done + i as u64;
            if g.is_multiple_of(map_stride) {
                let (o, r) = origin.get_or_insert((t.point, t.enu));
                let d = *r * (t.point - *o).v;
                map.push(MapPoint {
                    east: d.x,
                    north: d.y,
                    sigma_horizontal: t.sigma_horizontal(),
                    sigma_vertical: t.sigma_vertical(),
                });
                if map.len() >= MAP_MAX {
                    // Keep every other point and double the stride: bounded, evenly spread.
                    let kept: Vec<MapPoint> = map.iter().step_by(2).copied().collect();
                    map = kept;
                    map_stride *= 2;
                }
            }
        }
        done += n as u64;
        pb.set_position(done);
    }
    pb.finish_and_clear();
    if let Some(mut w) = w.take() {
        w.flush().with_context(|| a.output.display().to_string())?;
    }
    drop(w);
    if let Some(c) = csv {
        c.commit()?;
    }
    match las {
        Some((l, _)) => {
            l.finish()?;
        }
        None if las_out => {
            LasWriter::create(&a.output, CrsRequest::Utm(None).resolve(&Geodetic::default().to_ecef()))?.finish()?;
        }
        None => {}
    }

    let (strips, all) = acc.summaries();
    let worst_mc = mc_rows
        .iter()
        .map(|r| r.comparison.worst_relative_difference())
        .fold(0.0, f64::max);
    let mc_json: Vec<serde_json::Value> = mc_rows
        .iter()
        .map(|r| {
            serde_json::json!({
                "index": r.index,
                "time": r.time,
                "sigma_propagated_enu": r.comparison.sigma_propagated(),
                "sigma_monte_carlo_enu": r.comparison.sigma_empirical(),
                "relative_difference_enu": r.comparison.relative_difference(),
            })
        })
        .collect();
    let mut summary = serde_json::json!({
        "command": "alscal tpu",
        "inputs": {
            "trajectory": a.trajectory,
            "measurements": a.measurements,
            "las": a.las,
            "system": a.system,
            "uncertainty": a.uncertainty,
        },
        "confidence": {
            "sigma": "1-sigma standard deviations (68.3 % per axis)",
            "horizontal_95": "2.4477 * sqrt((sigma_east^2 + sigma_north^2) / 2), NSSDA circular 95 % (FGDC-STD-007.3-1998)",
            "vertical_95": "1.96 * sigma_up, 95 % (NSSDA / ASPRS 2014)",
        },
        "model": {
            "per_epoch_sigmas": model.smrmsg,
            "beam_divergence_mrad": model.footprint.beam_divergence * 1e3,
            "normals": format!("{:?}", model.footprint.normals).to_lowercase(),
            "footprint_in_scan_angle": model.footprint.in_scan_angle,
            "calibration_parameters": model.calibration.as_ref().map(|c| c.params.iter().map(|p| p.name()).collect::<Vec<_>>()),
        },
        "points": done,
        "pca_fallback_to_vertical": if normal_source == NormalSource::Pca { Some(fallback) } else { None },
        "strips": strips,
        "all": all,
        "monte_carlo": if mc_rows.is_empty() { serde_json::Value::Null } else { serde_json::json!({
            "samples_per_pulse": a.monte_carlo,
            "seed": a.seed,
            "sampling_error_of_sigma": 1.0 / (2.0 * (a.monte_carlo as f64 - 1.0)).sqrt(),
            "worst_relative_difference": worst_mc,
            "pulses": mc_json,
        })},
    });
    for (key, values) in model.written_sigmas() {
        summary["model"][key] = match values[..] {
            [one] => serde_json::json!(one),
            _ => serde_json::json!(values),
        };
    }
    write_atomic(&summary_path, serde_json::to_string_pretty(&summary)?.as_bytes())?;
    let inputs = vec![
        ("trajectory".to_string(), a.trajectory.display().to_string()),
        ("input".to_string(), input_path.display().to_string()),
        ("system".to_string(), a.system.display().to_string()),
        ("uncertainty".to_string(), a.uncertainty.display().to_string()),
        ("points".to_string(), done.to_string()),
        (
            "normals".to_string(),
            format!("{:?}", normal_source).to_lowercase()
                + &if normal_source == NormalSource::Pca {
                    format!(" ({fallback} fell back to vertical)")
                } else {
                    String::new()
                },
        ),
    ];
    let page = html(&ReportInput {
        inputs,
        strips: &strips,
        all: Some(&all),
        map: &map,
        map_total: done,
        monte_carlo: &mc_rows,
    });
    write_atomic(&report_path, page.as_bytes())?;
    if !a.quiet {
        eprintln!(
            "{done} points -> {}: σ horizontal median {:.3} m (95 % {:.3} m), σ vertical median {:.3} m (95 % {:.3} m); {} and {}",
            a.output.display(),
            all.sigma_horizontal.median,
            all.horizontal_95.median,
            all.sigma_vertical.median,
            all.vertical_95.median,
            summary_path.display(),
            report_path.display()
        );
        if !mc_rows.is_empty() {
            eprintln!(
                "Monte Carlo: {} pulses × {} samples, worst |σ_MC/σ_propagated − 1| = {:.2} % (σ standard error {:.2} %)",
                mc_rows.len(),
                a.monte_carlo,
                100.0 * worst_mc,
                100.0 / (2.0 * (a.monte_carlo as f64 - 1.0)).sqrt()
            );
        }
    }
    Ok(())
}
