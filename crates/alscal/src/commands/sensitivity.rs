//! `alscal sensitivity`: which errors matter over a survey (or a nominal strip), and which a
//! calibration can estimate (issue 3; the seed's section 4 and Table 5; docs/sensitivity.md).

use alscal_design::{analyse_design, CalibrationDesign, CorrelationReport, NominalStrip};
use alscal_formats::atomic::AtomicFile;
use alscal_formats::measurements::{MeasurementReader, MeasurementRecord};
use alscal_formats::system::read_system;
use alscal_formats::trajectory::read_trajectory;
use alscal_model::prelude::*;
use alscal_sensitivity::analysis::SensitivityAnalysis;
use alscal_sensitivity::budget::ErrorBudget;
use alscal_sensitivity::kernel::PointDisplacements;
use alscal_sensitivity::report::{self, DesignInfo};
use alscal_sensitivity::survey::SurveyGeometry;
use alscal_sensitivity::SensitivityError;
use anyhow::{Context, Result};
use clap::Args;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Measurements per chunk read and analysed at once.
const CHUNK: usize = 1 << 17;

/// Sensitivity of the ground points to every systematic error, and the parameters a calibration
/// can estimate.
///
/// With --trajectory, --measurements and --system it analyses a survey; without them it analyses a
/// nominal straight strip over flat ground built from --flying-height, --speed, --fov, --pulse-rate
/// and --scan-rate (design mode), with sweeps over flying height and scan angle. Writes
/// DIR/sensitivity.json, DIR/sensitivity.csv, DIR/correlation.json and DIR/report.html.
#[derive(Args, Debug)]
pub struct SensitivityArgs {
    /// Trajectory: SBET or CSV time,lat,lon,height,roll,pitch,heading (s, deg, m). Selects survey mode.
    #[arg(long, value_name = "FILE", requires_all = ["measurements", "system"])]
    pub trajectory: Option<PathBuf>,
    /// Measurements: CSV time,range,scan_angle[,intensity,return_number,strip,along_angle] (s, m, deg, …, deg) or .alsm.
    /// With a strip column the figures are also given per strip.
    #[arg(long, value_name = "FILE", requires = "trajectory")]
    pub measurements: Option<PathBuf>,
    /// System file (TOML): lever arms (m), mounting (deg), [errors]. Optional in design mode
    /// (default: aligned scanner, no lever arms, no errors).
    #[arg(long, value_name = "FILE")]
    pub system: Option<PathBuf>,
    /// Error budget (TOML, [typical] table): the typical size of each error, in the units of the
    /// system file's [errors] (m, ppm, deg, s). Default: the seed's Table 4 (docs/sensitivity.md).
    #[arg(long, value_name = "FILE")]
    pub budget: Option<PathBuf>,
    /// Output directory (created if missing) for sensitivity.json, sensitivity.csv,
    /// correlation.json and report.html.
    #[arg(long, value_name = "DIR", default_value = "alscal-sensitivity")]
    pub output: PathBuf,
    /// Also write one row per point and parameter component: time,parameter,de,dn,du (s, metres,
    /// exact displacement at the typical value, east/north/up at the point).
    #[arg(long, value_name = "FILE.csv")]
    pub per_point: Option<PathBuf>,
    /// Calibration design (TOML: strips, patches, control points; docs/sensitivity.md) for
    /// correlation.json. Default: the standard design at the survey's (or the strip's) flying height
    /// and field of view.
    #[arg(long, value_name = "FILE")]
    pub design: Option<PathBuf>,
    /// Also write the summary as Markdown to this file.
    #[arg(long, value_name = "FILE.md")]
    pub markdown: Option<PathBuf>,
    /// Design mode: flying height above the ground, metres.
    #[arg(long, value_name = "M", default_value_t = 1000.0, conflicts_with = "trajectory")]
    pub flying_height: f64,
    /// Design mode: ground speed, m/s.
    #[arg(long, value_name = "M/S", default_value_t = 60.0, conflicts_with = "trajectory")]
    pub speed: f64,
    /// Design mode: full field of view, degrees (scan angles ±FOV/2).
    #[arg(long, value_name = "DEG", default_value_t = 60.0, conflicts_with = "trajectory")]
    pub fov: f64,
    /// Design mode: pulse rate, Hz.
    #[arg(long, value_name = "HZ", default_value_t = 100_000.0, conflicts_with = "trajectory")]
    pub pulse_rate: f64,
    /// Design mode: scan lines per second (oscillating mirror), Hz.
    #[arg(long, value_name = "HZ", default_value_t = 50.0, conflicts_with = "trajectory")]
    pub scan_rate: f64,
    /// Design mode: strip length, metres.
    #[arg(long, value_name = "M", default_value_t = 1000.0, conflicts_with = "trajectory")]
    pub length: f64,
    /// Design mode: heading, degrees clockwise from north.
    #[arg(long, value_name = "DEG", default_value_t = 0.0, conflicts_with = "trajectory")]
    pub heading: f64,
    /// Design mode: latitude of the strip centre, degrees.
    #[arg(long, value_name = "DEG", default_value_t = 37.5, conflicts_with = "trajectory")]
    pub lat: f64,
    /// Design mode: longitude of the strip centre, degrees.
    #[arg(long, value_name = "DEG", default_value_t = 127.0, conflicts_with = "trajectory")]
    pub lon: f64,
    /// Design mode: ellipsoidal height of the flat ground, metres.
    #[arg(long, value_name = "M", default_value_t = 0.0, conflicts_with = "trajectory")]
    pub ground_height: f64,
    /// Design mode: flying heights of the sweep, metres, comma-separated.
    #[arg(
        long,
        value_name = "M,M,...",
        value_delimiter = ',',
        default_values_t = [500.0, 1000.0, 2000.0, 3000.0],
        conflicts_with = "trajectory"
    )]
    pub sweep_heights: Vec<f64>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// An output directory that is removed on drop if this run created it and left it empty.
struct CreatedDir {
    path: Option<PathBuf>,
}

impl CreatedDir {
    fn create(path: &Path) -> Result<Self> {
        let existed = path.is_dir();
        std::fs::create_dir_all(path).with_context(|| format!("{}: cannot create the directory", path.display()))?;
        Ok(Self {
            path: (!existed).then(|| path.to_owned()),
        })
    }
    fn keep(mut self) {
        self.path = None;
    }
}

impl Drop for CreatedDir {
    fn drop(&mut self) {
        if let Some(p) = &self.path {
            // Fails, harmlessly, unless the directory is empty.
            let _ = std::fs::remove_dir(p);
        }
    }
}

/// The per-point CSV, written as the chunks are analysed.
struct PerPoint {
    file: AtomicFile,
    out: std::io::BufWriter<std::fs::File>,
    path: PathBuf,
    buffer: Vec<PointDisplacements>,
    text: Vec<String>,
}

impl PerPoint {
    fn create(path: &Path) -> Result<Self> {
        let mut file = AtomicFile::create(path)?;
        let f = file.file().try_clone().with_context(|| path.display().to_string())?;
        let mut out = std::io::BufWriter::with_capacity(1 << 20, f);
        writeln!(out, "time,parameter,de,dn,du").with_context(|| path.display().to_string())?;
        Ok(Self {
            file,
            out,
            path: path.to_owned(),
            buffer: Vec::new(),
            text: Vec::new(),
        })
    }
    fn write(&mut self, times: &[f64]) -> Result<()> {
        // Format in parallel, write in order. `{}` prints the shortest exact representation.
        times
            .par_chunks(4096)
            .zip(self.buffer.par_chunks(4096))
            .map(|(ts, ds)| {
                let mut s = String::with_capacity(ts.len() * 21 * 64);
                for (t, d) in ts.iter().zip(ds) {
                    for p in Param::ALL {
                        let e = &d.exact[p.index()];
                        let _ = writeln!(s, "{t},{},{},{},{}", p.name(), e[0], e[1], e[2]);
                    }
                }
                s
            })
            .collect_into_vec(&mut self.text);
        for s in &self.text {
            self.out
                .write_all(s.as_bytes())
                .with_context(|| self.path.display().to_string())?;
        }
        Ok(())
    }
    fn finish(mut self) -> Result<()> {
        self.out.flush().with_context(|| self.path.display().to_string())?;
        drop(self.out);
        self.file.commit()?;
        Ok(())
    }
}

fn measurement_error(input: &Path, first_record: u64, e: SensitivityError) -> anyhow::Error {
    match e {
        SensitivityError::Measurement { index, source, .. } => {
            let detail = match source {
                ModelError::NonFinite { field, value, .. } => format!("{field} is not finite ({value})"),
                other => other.to_string(),
            };
            anyhow::anyhow!("{}: record {}: {detail}", input.display(), first_record + index + 1)
        }
        other => other.into(),
    }
}

/// Runs the command.
pub fn run(a: SensitivityArgs) -> Result<()> {
    let budget = match &a.budget {
        Some(p) => ErrorBudget::from_path(p)?,
        None => ErrorBudget::seed(),
    };
    let system = match &a.system {
        Some(p) => read_system(p)?,
        None => SystemModel::default(),
    };
    let calibration = match &a.design {
        Some(p) => Some(CalibrationDesign::from_path(p)?),
        None => None,
    };
    // A directory created here is removed again if the run fails before writing into it.
    let created = CreatedDir::create(&a.output)?;
    let mut per_point = match &a.per_point {
        Some(p) => Some(PerPoint::create(p)?),
        None => None,
    };

    let (report, design_info, standard_strip, title) = match &a.trajectory {
        Some(traj_path) => {
            let measurements = a.measurements.as_ref().expect("clap requires it");
            let trajectory = read_trajectory(traj_path)?;
            let mut reader = MeasurementReader::open(measurements)?;
            let with_strips = reader.columns().strip;
            let pb = crate::progress::bar(reader.total(), "sensitivity", a.quiet);
            let mut analysis = SensitivityAnalysis::new(&system, &budget, &trajectory);
            let mut records: Vec<MeasurementRecord> = Vec::with_capacity(CHUNK);
            let mut ms: Vec<Measurement> = Vec::with_capacity(CHUNK);
            let mut strips: Vec<u32> = Vec::with_capacity(CHUNK);
            let mut times: Vec<f64> = Vec::with_capacity(CHUNK);
            let mut geometry = SurveyGeometry::default();
            loop {
                records.clear();
                if reader.next_chunk(&mut records, CHUNK)? == 0 {
                    break;
                }
                ms.clear();
                ms.extend(records.iter().map(|r| r.measurement()));
                strips.clear();
                strips.extend(records.iter().map(|r| r.strip as u32));
                geometry.add(&ms);
                let first = analysis.points();
                let buffer = per_point.as_mut().map(|p| &mut p.buffer);
                analysis
                    .add_chunk(&ms, with_strips.then_some(&strips[..]), buffer)
                    .map_err(|e| measurement_error(measurements, 0, e))?;
                if let Some(p) = per_point.as_mut() {
                    times.clear();
                    times.extend(records.iter().map(|r| r.time));
                    p.write(&times)?;
                }
                pb.set_position(first + ms.len() as u64);
            }
            pb.finish_and_clear();
            let report = analysis.finish().map_err(|e| match e {
                SensitivityError::Empty => anyhow::anyhow!("{}: no measurements", measurements.display()),
                other => other.into(),
            })?;
            let strip = geometry.nominal(&trajectory, &report);
            (
                report,
                None,
                strip,
                format!("alscal sensitivity: {}", measurements.display()),
            )
        }
        None => {
            let strip = NominalStrip {
                flying_height: a.flying_height,
                speed: a.speed,
                fov: a.fov,
                pulse_rate: a.pulse_rate,
                scan_rate: a.scan_rate,
                length: a.length,
                heading: a.heading,
                cross_offset: 0.0,
                lat: a.lat,
                lon: a.lon,
                ground_height: a.ground_height,
            };
            strip.validate()?;
            for &h in &a.sweep_heights {
                NominalStrip {
                    flying_height: h,
                    ..strip
                }
                .validate()?;
            }
            let trajectory = strip.trajectory()?;
            let measurements = strip.measurements(&system, &trajectory)?;
            let mut analysis = SensitivityAnalysis::new(&system, &budget, &trajectory);
            let pb = crate::progress::bar(Some(measurements.len() as u64), "sensitivity", a.quiet);
            for ms in measurements.chunks(CHUNK) {
                let buffer = per_point.as_mut().map(|p| &mut p.buffer);
                analysis.add_chunk(ms, None, buffer)?;
                if let Some(p) = per_point.as_mut() {
                    let times: Vec<f64> = ms.iter().map(|m| m.time).collect();
                    p.write(&times)?;
                }
                pb.set_position(analysis.points());
            }
            pb.finish_and_clear();
            let report = analysis.finish()?;
            let info: DesignInfo = report::design_info(&system, &budget, &strip, &a.sweep_heights)?;
            let title = format!(
                "alscal sensitivity: nominal strip, {} m, ±{}°, {} m/s",
                strip.flying_height,
                strip.fov / 2.0,
                strip.speed
            );
            (report, Some(info), strip, title)
        }
    };
    if let Some(p) = per_point {
        p.finish()?;
    }

    let description = match &a.design {
        Some(p) => format!("The calibration design of {}.", p.display()),
        None => format!(
            "The standard calibration design (docs/sensitivity.md) at {:.0} m and ±{:.1}°, {:.0} m/s: 4 strips \
             (north and south over one line, north half a swath east, east across), 1 north at twice the height, \
             flat tiles and 30° roof faces.",
            standard_strip.flying_height,
            standard_strip.fov / 2.0,
            standard_strip.speed
        ),
    };
    let calibration = calibration.unwrap_or_else(|| CalibrationDesign::standard(&standard_strip));
    let normals = calibration.normal_matrix(&system)?;
    let mut correlation: CorrelationReport =
        analyse_design(&system, &budget.typical.0, &normals, calibration.max_sigma_ratio);
    correlation.design = description;

    let out = |name: &str| a.output.join(name);
    report::write_atomic(
        &out("sensitivity.json"),
        report::sensitivity_json(&report, &budget, design_info.as_ref()).as_bytes(),
    )?;
    report::write_atomic(&out("sensitivity.csv"), report::sensitivity_csv(&report).as_bytes())?;
    report::write_atomic(
        &out("correlation.json"),
        report::correlation_json(&correlation).as_bytes(),
    )?;
    report::write_atomic(
        &out("report.html"),
        report::html(&report, &budget, Some(&correlation), design_info.as_ref(), &title).as_bytes(),
    )?;
    created.keep();
    if let Some(md) = &a.markdown {
        report::write_atomic(md, report::markdown(&report, design_info.as_ref()).as_bytes())?;
    }
    if !a.quiet {
        eprintln!("{} points; largest effects (3D RMS):", report.points);
        for name in report.ranking.iter().take(5) {
            let p = report.parameters.iter().find(|p| p.name == *name).expect("ranked");
            eprintln!(
                "  {:24} {:>10.1} mm at {} {}",
                name,
                p.exact.rms_3d * 1000.0,
                p.typical,
                p.unit
            );
        }
        eprintln!(
            "recommended for calibration: {}",
            correlation
                .recommended
                .iter()
                .map(|r| r.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
        eprintln!("-> {}", a.output.display());
    }
    Ok(())
}
