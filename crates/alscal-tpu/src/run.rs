//! A TPU run over files: measurements (or LAS/LAZ points, reverse-georeferenced) + trajectory +
//! system file + uncertainty file → per-point σ (CSV or LAS/LAZ), a per-strip summary (JSON,
//! [`TpuSummary`]), a self-contained HTML report with a map, and optionally a Monte Carlo check of
//! the propagation on pulses spread evenly over the input.
//!
//! The input is streamed in chunks of [`TpuJob::chunk`] pulses: memory is bounded by about 600
//! bytes per pulse of a chunk whatever the input size.

use crate::error::TpuError;
use crate::model::{EpochSigma, NormalSource, SigmaSeries, UncertaintyModel};
use crate::montecarlo::monte_carlo;
use crate::normals::pca_normals;
use crate::propagate::{PointTpu, Propagator, SurfaceNormal};
use crate::report::{html, MapPoint, McRow, ReportInput};
use crate::summary::{StripSummary, SummaryAccumulator};
use alscal_formats::atomic::{write_atomic, AtomicFile};
use alscal_formats::crs::{Crs, CrsRequest};
use alscal_formats::las::{ExtraField, ExtraType, LasPoint, LasWriter};
use alscal_formats::las_read::{LasReader, LasRecord};
use alscal_formats::measurements::{MeasurementReader, MeasurementRecord};
use alscal_formats::progress::Progress;
use alscal_formats::smrmsg::read_smrmsg;
use alscal_formats::system::read_system;
use alscal_formats::trajectory::read_trajectory;
use alscal_georef::recover::{LasTimes, RecoveredPoint, Recoverer};
use alscal_model::prelude::*;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Where the pulses come from.
#[derive(Clone, Debug, PartialEq)]
pub enum TpuInput {
    /// Measurements: CSV (time,range,scan_angle and optional columns) or `.alsm`.
    Measurements(PathBuf),
    /// LAS/LAZ points with GPS time and a CRS, whose ranges and scan angles are recovered with the
    /// system file; `gps_week` when the LAS times and the trajectory's are on different scales.
    Las {
        /// The file.
        path: PathBuf,
        /// The GPS week of the survey.
        gps_week: Option<u32>,
    },
}

/// What a TPU run reads and writes.
#[derive(Clone, Debug, PartialEq)]
pub struct TpuJob {
    /// Trajectory: SBET or CSV.
    pub trajectory: PathBuf,
    /// The pulses.
    pub input: TpuInput,
    /// System file (TOML).
    pub system: PathBuf,
    /// Uncertainty file (TOML, docs/uncertainty.md).
    pub uncertainty: PathBuf,
    /// Per-point output: `.csv`, or `.las`/`.laz` (LAS 1.4 point format 6 in the UTM zone of the
    /// first point, the σ as f32 extra bytes).
    pub output: PathBuf,
    /// Per-strip summary (JSON).
    pub summary: PathBuf,
    /// HTML report.
    pub report: PathBuf,
    /// Monte Carlo samples per checked pulse (0: no check).
    pub monte_carlo: usize,
    /// Pulses checked by Monte Carlo, spread evenly over the input.
    pub mc_pulses: usize,
    /// Seed of the Monte Carlo sampling (pulse `i` uses `seed + i`).
    pub seed: u64,
    /// Pulses per chunk (at least 1).
    pub chunk: usize,
}

impl TpuJob {
    /// The default summary path of an output: `tpu.csv` → `tpu.summary.json`.
    pub fn default_summary(output: &Path) -> PathBuf {
        with_extension(output, "summary.json")
    }
    /// The default report path of an output: `tpu.csv` → `tpu.html`.
    pub fn default_report(output: &Path) -> PathBuf {
        with_extension(output, "html")
    }
    fn input_path(&self) -> &Path {
        match &self.input {
            TpuInput::Measurements(p) => p,
            TpuInput::Las { path, .. } => path,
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

/// The files a run read (`summary.json` `inputs`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Inputs {
    /// The LAS/LAZ input, if that was the input.
    pub las: Option<PathBuf>,
    /// The measurement input, if that was the input.
    pub measurements: Option<PathBuf>,
    /// The system file.
    pub system: PathBuf,
    /// The trajectory.
    pub trajectory: PathBuf,
    /// The uncertainty file.
    pub uncertainty: PathBuf,
}

/// What the σ and 95 % values mean (`summary.json` `confidence`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Confidence {
    /// The 95 % horizontal value.
    pub horizontal_95: &'static str,
    /// The σ.
    pub sigma: &'static str,
    /// The 95 % vertical value.
    pub vertical_95: &'static str,
}

impl Default for Confidence {
    fn default() -> Self {
        Self {
            horizontal_95:
                "2.4477 * sqrt((sigma_east^2 + sigma_north^2) / 2), NSSDA circular 95 % (FGDC-STD-007.3-1998)",
            sigma: "1-sigma standard deviations (68.3 % per axis)",
            vertical_95: "1.96 * sigma_up, 95 % (NSSDA / ASPRS 2014)",
        }
    }
}

/// One source group's standard deviations: a number, or one per component.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum GroupSigma {
    /// A scalar source.
    One(f64),
    /// A vector source's components, in table order.
    Components(Vec<f64>),
}

/// The random error model as used (`summary.json` `model`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModelSummary {
    /// Full beam divergence, mrad.
    pub beam_divergence_mrad: f64,
    /// The calibration's parameters, when its covariance was added.
    pub calibration_parameters: Option<Vec<&'static str>>,
    /// Whether the footprint also enters the scan-angle variance.
    pub footprint_in_scan_angle: bool,
    /// The surface normals' source (`none`, `vertical`, `pca`).
    pub normals: String,
    /// The SMRMSG file of per-epoch sigmas, if any.
    pub per_epoch_sigmas: Option<PathBuf>,
    /// Each source group's σ in its written unit, by its summary key
    /// ([`crate::sources::SourceSpec::summary_key`]: `gnss_ned_m`, `boresight_deg`, ...).
    #[serde(flatten)]
    pub sigmas: BTreeMap<&'static str, GroupSigma>,
}

impl ModelSummary {
    fn of(model: &UncertaintyModel) -> Self {
        Self {
            beam_divergence_mrad: model.footprint.beam_divergence * 1e3,
            calibration_parameters: model
                .calibration
                .as_ref()
                .map(|c| c.params.iter().map(|p| p.name()).collect()),
            footprint_in_scan_angle: model.footprint.in_scan_angle,
            normals: format!("{:?}", model.footprint.normals).to_lowercase(),
            per_epoch_sigmas: model.smrmsg.clone(),
            sigmas: model
                .written_sigmas()
                .into_iter()
                .map(|(key, values)| {
                    let v = match values[..] {
                        [one] => GroupSigma::One(one),
                        _ => GroupSigma::Components(values),
                    };
                    (key, v)
                })
                .collect(),
        }
    }
}

/// One pulse checked by Monte Carlo (`summary.json` `monte_carlo.pulses`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct McPulse {
    /// Index of the pulse in the input (0-based).
    pub index: u64,
    /// `σ_MC/σ_propagated − 1`, east, north, up.
    pub relative_difference_enu: [f64; 3],
    /// Sampled σ, east, north, up, m.
    pub sigma_monte_carlo_enu: [f64; 3],
    /// Propagated σ, east, north, up, m.
    pub sigma_propagated_enu: [f64; 3],
    /// Its time, s.
    pub time: f64,
}

/// The Monte Carlo check (`summary.json` `monte_carlo`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct McSummary {
    /// The checked pulses.
    pub pulses: Vec<McPulse>,
    /// Relative standard error of a sampled σ, `1/√(2(N−1))`.
    pub sampling_error_of_sigma: f64,
    /// Samples per pulse.
    pub samples_per_pulse: usize,
    /// The seed.
    pub seed: u64,
    /// The largest `|σ_MC/σ_propagated − 1|` over the pulses and axes.
    pub worst_relative_difference: f64,
}

/// What a run produced: serialised, it is `summary.json` ([`TpuSummary::to_json_pretty`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TpuSummary {
    /// All points.
    pub all: StripSummary,
    /// `alscal tpu`.
    pub command: &'static str,
    /// What the σ mean.
    pub confidence: Confidence,
    /// The files read.
    pub inputs: Inputs,
    /// The random error model.
    pub model: ModelSummary,
    /// The Monte Carlo check, if asked for.
    pub monte_carlo: Option<McSummary>,
    /// With PCA normals: points whose neighbourhood gave no normal (the vertical was used).
    pub pca_fallback_to_vertical: Option<u64>,
    /// Points processed.
    pub points: u64,
    /// Per strip (point source id or strip column).
    pub strips: Vec<StripSummary>,
}

impl TpuSummary {
    /// The JSON document (keys in alphabetical order at every level).
    pub fn to_json_pretty(&self) -> String {
        let v = serde_json::to_value(self).expect("a summary always serialises");
        serde_json::to_string_pretty(&v).expect("a JSON value always prints")
    }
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

const CSV_HEADER: &str = "time,latitude,longitude,height,sigma_east,sigma_north,sigma_up,sigma_horizontal,sigma_vertical,horizontal_95,vertical_95,cov_en,cov_eu,cov_nu,incidence,strip";
/// Most points on the report's map (evenly decimated).
const MAP_MAX: usize = 20_000;

/// The pulses, read chunk by chunk.
enum Input<'a> {
    Measurements(MeasurementReader),
    Las {
        reader: Box<LasReader>,
        recoverer: Box<Recoverer<'a>>,
    },
}

/// One chunk of pulses: measurements, strips and (for LAS input) the points themselves.
#[derive(Default)]
struct Chunk {
    records: Vec<MeasurementRecord>,
    las: Vec<LasRecord>,
    recovered: Vec<RecoveredPoint>,
    measurements: Vec<Measurement>,
    strips: Vec<u16>,
    points: Vec<Vector3<f64>>,
    /// Per pulse: GPS time as in the input, intensity, return number (for LAS output).
    attributes: Vec<(f64, u16, u8)>,
}

impl Input<'_> {
    fn total(&self) -> Option<u64> {
        match self {
            Input::Measurements(r) => r.total(),
            Input::Las { reader, .. } => Some(reader.info().points),
        }
    }

    /// Reads the next chunk of up to `max` pulses; returns how many (0 at the end).
    fn next(&mut self, c: &mut Chunk, max: usize) -> Result<usize, TpuError> {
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
            Input::Las { reader, recoverer } => {
                let base = reader.records_read();
                let n = reader.next_chunk(&mut c.las, max)?;
                recoverer.chunk(&c.las[..n], &mut c.recovered, reader.path(), base)?;
                c.measurements.extend(c.recovered.iter().map(|r| r.measurement));
                c.points.extend(c.recovered.iter().map(|r| r.ecef.v));
                c.strips.extend(c.las[..n].iter().map(|p| p.point_source_id));
                c.attributes
                    .extend(c.las[..n].iter().map(|p| (p.gps_time, p.intensity, p.return_number)));
                Ok(n)
            }
        }
    }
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
    let _ = write!(
        s,
        "{:.6},{:.9},{:.9},{:.4}",
        m.time,
        g.lat.to_degrees(),
        g.lon.to_degrees(),
        g.height
    );
    for v in t.reported() {
        let _ = write!(s, ",{v:.5}");
    }
    let _ = writeln!(
        s,
        ",{:.6e},{:.6e},{:.6e},{inc},{strip}",
        c[(0, 1)],
        c[(0, 2)],
        c[(1, 2)]
    );
}

/// Writes one chunk as LAS points (UTM of the writer) with the σ as extra bytes.
fn write_las_chunk(
    writer: &mut LasWriter,
    crs: &Crs,
    tpus: &[PointTpu],
    chunk: &Chunk,
    points: &mut Vec<LasPoint>,
    extra: &mut Vec<f64>,
) -> Result<(), TpuError> {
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
        extra.extend_from_slice(&t.reported());
        extra.push(t.incidence.to_degrees());
    }
    writer.write_with_extra(points, extra)?;
    Ok(())
}

/// The uncertainty file, with its SMRMSG per-epoch sigmas read when it names one.
fn read_model(path: &Path) -> Result<UncertaintyModel, TpuError> {
    let mut model = UncertaintyModel::read(path)?;
    if let Some(p) = model.smrmsg.clone() {
        let epochs = read_smrmsg(&p)?
            .iter()
            .map(|r| EpochSigma {
                time: r.time,
                ned: r.position_ned,
                rph: r.attitude,
            })
            .collect();
        model.epochs = Some(SigmaSeries::new(epochs).map_err(|problem| TpuError::Epochs { path: p, problem })?);
    }
    Ok(model)
}

/// Where the per-point rows go.
enum PointSink {
    Csv {
        file: AtomicFile,
        out: std::io::BufWriter<std::fs::File>,
    },
    /// Created at the first chunk: the UTM zone is the first point's.
    Las(Option<Box<(LasWriter, Crs)>>),
}

/// Runs the job; progress counts pulses.
pub fn run(job: &TpuJob, progress: &mut dyn Progress) -> Result<TpuSummary, TpuError> {
    let ext = alscal_formats::extension(&job.output);
    let las_out = match ext.as_str() {
        "csv" => false,
        "las" | "laz" => true,
        _ => {
            return Err(TpuError::OutputKind {
                path: job.output.clone(),
            })
        }
    };
    let chunk_size = job.chunk.max(1);
    let system = read_system(&job.system)?;
    let trajectory = read_trajectory(&job.trajectory)?;
    let model = read_model(&job.uncertainty)?;
    let geo = Georeferencer::new(&system);
    let mut input = match &job.input {
        TpuInput::Measurements(m) => Input::Measurements(MeasurementReader::open(m)?),
        TpuInput::Las { path, gps_week } => {
            let reader = LasReader::open(path)?;
            let times = LasTimes::check(path, reader.info(), &trajectory, &job.trajectory, *gps_week)?;
            let crs = reader.crs()?;
            Input::Las {
                recoverer: Box::new(Recoverer::new(&system, &trajectory, crs, times)),
                reader: Box::new(reader),
            }
        }
    };
    let input_path = job.input_path().to_path_buf();
    let total = input.total();
    let mc_stride = match total {
        Some(n) if job.mc_pulses > 0 => (n / job.mc_pulses as u64).max(1),
        _ => 10_000,
    };
    let normal_source = model.footprint.normals;
    let k = model.footprint.neighbours;
    let default_normal = match normal_source {
        NormalSource::None => SurfaceNormal::None,
        NormalSource::Vertical | NormalSource::Pca => SurfaceNormal::Vertical,
    };
    let prop = Propagator::new(&system, model.clone());
    let io = |source| TpuError::Io {
        path: job.output.clone(),
        source,
    };

    let mut sink = if las_out {
        PointSink::Las(None)
    } else {
        let mut file = AtomicFile::create(&job.output)?;
        let mut out = std::io::BufWriter::with_capacity(1 << 20, file.file().try_clone().map_err(io)?);
        writeln!(out, "{CSV_HEADER}").map_err(io)?;
        PointSink::Csv { file, out }
    };
    let mut las_points: Vec<LasPoint> = Vec::new();
    let mut las_extra: Vec<f64> = Vec::new();
    progress.start(total);
    let mut chunk = Chunk::default();
    let mut tpus: Vec<PointTpu> = Vec::new();
    let mut acc = SummaryAccumulator::default();
    let mut map: Vec<MapPoint> = Vec::new();
    let mut map_stride = 1u64;
    let mut origin: Option<(Vector<Ecef>, Matrix3<f64>)> = None;
    let mut mc_rows: Vec<McRow> = Vec::new();
    let mut done = 0u64;
    let mut fallback = 0u64;
    loop {
        let n = input.next(&mut chunk, chunk_size)?;
        if n == 0 {
            break;
        }
        let normals: Option<Vec<SurfaceNormal>> = if normal_source == NormalSource::Pca {
            if chunk.points.is_empty() {
                let pts: Result<Vec<Vector3<f64>>, TpuError> = chunk
                    .measurements
                    .par_iter()
                    .enumerate()
                    .map(|(i, m)| {
                        geo.point(&trajectory, m)
                            .map(|p| p.v)
                            .map_err(|source| TpuError::Point {
                                path: input_path.clone(),
                                record: done + i as u64 + 1,
                                source,
                            })
                    })
                    .collect();
                chunk.points = pts?;
            }
            let ns: Vec<SurfaceNormal> = pca_normals(&chunk.points, k)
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
        .map_err(|(i, source)| TpuError::Record {
            path: input_path.clone(),
            record: done + i as u64 + 1,
            time: chunk.measurements[i].time,
            source,
        })?;

        // Monte Carlo on the selected pulses of this chunk.
        if job.monte_carlo > 0 {
            let first = done.div_ceil(mc_stride) * mc_stride;
            let mut g = first;
            while g < done + n as u64 && mc_rows.len() < job.mc_pulses {
                let i = (g - done) as usize;
                let normal = normals.as_ref().map(|v| v[i]).unwrap_or(default_normal);
                let m = &chunk.measurements[i];
                let c = monte_carlo(
                    &system,
                    &model,
                    &trajectory,
                    m,
                    normal,
                    job.monte_carlo,
                    job.seed.wrapping_add(g),
                )?;
                mc_rows.push(McRow {
                    index: g,
                    time: m.time,
                    comparison: c,
                });
                g += mc_stride;
            }
        }

        match &mut sink {
            PointSink::Csv { out, .. } => {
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
                    out.write_all(b.as_bytes()).map_err(io)?;
                }
            }
            PointSink::Las(las) => {
                if las.is_none() {
                    let crs = CrsRequest::Utm(None).resolve(&tpus[0].point);
                    let fields = LAS_FIELDS
                        .iter()
                        .map(|(n, d)| ExtraField::new(n, ExtraType::F32, d))
                        .collect();
                    *las = Some(Box::new((
                        LasWriter::create_with(&job.output, crs.into(), fields)?,
                        crs,
                    )));
                }
                let (writer, crs) = &mut **las.as_mut().expect("created above");
                write_las_chunk(writer, crs, &tpus, &chunk, &mut las_points, &mut las_extra)?;
            }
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
        progress.set_position(done);
    }
    progress.finish();
    match sink {
        PointSink::Csv { file, mut out } => {
            out.flush().map_err(io)?;
            drop(out);
            file.commit()?;
        }
        PointSink::Las(Some(las)) => {
            las.0.finish()?;
        }
        PointSink::Las(None) => {
            LasWriter::create(
                &job.output,
                CrsRequest::Utm(None).resolve(&Geodetic::default().to_ecef()),
            )?
            .finish()?;
        }
    }

    let (strips, all) = acc.summaries();
    let monte_carlo = (!mc_rows.is_empty()).then(|| McSummary {
        pulses: mc_rows
            .iter()
            .map(|r| McPulse {
                index: r.index,
                relative_difference_enu: r.comparison.relative_difference(),
                sigma_monte_carlo_enu: r.comparison.sigma_empirical(),
                sigma_propagated_enu: r.comparison.sigma_propagated(),
                time: r.time,
            })
            .collect(),
        sampling_error_of_sigma: 1.0 / (2.0 * (job.monte_carlo as f64 - 1.0)).sqrt(),
        samples_per_pulse: job.monte_carlo,
        seed: job.seed,
        worst_relative_difference: mc_rows
            .iter()
            .map(|r| r.comparison.worst_relative_difference())
            .fold(0.0, f64::max),
    });
    let (measurements, las) = match &job.input {
        TpuInput::Measurements(p) => (Some(p.clone()), None),
        TpuInput::Las { path, .. } => (None, Some(path.clone())),
    };
    let summary = TpuSummary {
        all,
        command: "alscal tpu",
        confidence: Confidence::default(),
        inputs: Inputs {
            las,
            measurements,
            system: job.system.clone(),
            trajectory: job.trajectory.clone(),
            uncertainty: job.uncertainty.clone(),
        },
        model: ModelSummary::of(&model),
        monte_carlo,
        pca_fallback_to_vertical: (normal_source == NormalSource::Pca).then_some(fallback),
        points: done,
        strips,
    };
    write_atomic(&job.summary, summary.to_json_pretty().as_bytes())?;
    let inputs = vec![
        ("trajectory".to_string(), job.trajectory.display().to_string()),
        ("input".to_string(), input_path.display().to_string()),
        ("system".to_string(), job.system.display().to_string()),
        ("uncertainty".to_string(), job.uncertainty.display().to_string()),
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
        strips: &summary.strips,
        all: Some(&summary.all),
        map: &map,
        map_total: done,
        monte_carlo: &mc_rows,
    });
    write_atomic(&job.report, page.as_bytes())?;
    Ok(summary)
}
