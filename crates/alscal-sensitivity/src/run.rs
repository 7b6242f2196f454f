//! A sensitivity run over files: the sensitivity of every error over a survey (trajectory,
//! measurements and system files) or over a nominal strip (design mode, with sweeps over flying
//! height and scan angle), and the correlation analysis of a calibration design (the standard
//! design at the survey's or the strip's geometry by default), written as `sensitivity.json`,
//! `sensitivity.csv`, `correlation.json` and `report.html` in the output directory.

use crate::analysis::{SensitivityAnalysis, SensitivityReport};
use crate::budget::ErrorBudget;
use crate::error::SensitivityError;
use crate::kernel::PointDisplacements;
use crate::report::{self, DesignInfo};
use crate::survey::SurveyGeometry;
use alscal_design::{analyse_design, CalibrationDesign, CorrelationReport, NominalStrip};
use alscal_formats::atomic::AtomicFile;
use alscal_formats::measurements::{MeasurementReader, MeasurementRecord};
use alscal_formats::progress::Progress;
use alscal_formats::system::read_system;
use alscal_formats::trajectory::read_trajectory;
use alscal_model::prelude::*;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Measurements per chunk read and analysed at once.
const CHUNK: usize = 1 << 17;

/// What is flown.
#[derive(Clone, Debug, PartialEq)]
pub enum Flight {
    /// A survey: its trajectory (SBET or CSV) and measurements (CSV or `.alsm`; with a strip
    /// column the figures are also given per strip).
    Survey {
        /// The trajectory file.
        trajectory: PathBuf,
        /// The measurement file.
        measurements: PathBuf,
    },
    /// A nominal strip over flat ground, with a sweep over these flying heights.
    Nominal {
        /// The strip.
        strip: NominalStrip,
        /// Flying heights of the sweep, metres.
        sweep_heights: Vec<f64>,
    },
}

/// What a sensitivity run reads and writes.
#[derive(Clone, Debug, PartialEq)]
pub struct SensitivityJob {
    /// The flight analysed.
    pub flight: Flight,
    /// System file (TOML); `None`: an aligned scanner, no lever arms, no errors.
    pub system: Option<PathBuf>,
    /// Error budget (TOML); `None`: the seed's Table 4.
    pub budget: Option<PathBuf>,
    /// Calibration design (TOML); `None`: the standard design at the flight's geometry.
    pub design: Option<PathBuf>,
    /// Output directory (created if missing; removed again if the run creates it and fails).
    pub output: PathBuf,
    /// Also one row per point and parameter component (time,parameter,de,dn,du).
    pub per_point: Option<PathBuf>,
    /// Also the summary as Markdown.
    pub markdown: Option<PathBuf>,
}

/// What a run found (and wrote).
#[derive(Clone, Debug, PartialEq)]
pub struct SensitivityOutcome {
    /// The sensitivity of every component over the flight.
    pub report: SensitivityReport,
    /// The design analysis: which parameters a calibration can estimate.
    pub correlation: CorrelationReport,
}

/// An output directory that is removed on drop if this run created it and left it empty.
struct CreatedDir {
    path: Option<PathBuf>,
}

impl CreatedDir {
    fn create(path: &Path) -> Result<Self, SensitivityError> {
        let existed = path.is_dir();
        std::fs::create_dir_all(path).map_err(|source| SensitivityError::CreateDir {
            path: path.to_owned(),
            source,
        })?;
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
    fn io(&self) -> impl Fn(std::io::Error) -> SensitivityError + '_ {
        |source| SensitivityError::Io {
            path: self.path.clone(),
            source,
        }
    }
    fn create(path: &Path) -> Result<Self, SensitivityError> {
        let io = |source| SensitivityError::Io {
            path: path.to_owned(),
            source,
        };
        let mut file = AtomicFile::create(path)?;
        let f = file.file().try_clone().map_err(io)?;
        let mut out = std::io::BufWriter::with_capacity(1 << 20, f);
        writeln!(out, "time,parameter,de,dn,du").map_err(io)?;
        Ok(Self {
            file,
            out,
            path: path.to_owned(),
            buffer: Vec::new(),
            text: Vec::new(),
        })
    }
    fn write(&mut self, times: &[f64]) -> Result<(), SensitivityError> {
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
            self.out.write_all(s.as_bytes()).map_err(self.io())?;
        }
        Ok(())
    }
    fn finish(mut self) -> Result<(), SensitivityError> {
        self.out.flush().map_err(self.io())?;
        drop(self.out);
        self.file.commit()?;
        Ok(())
    }
}

/// A survey's analysis: its measurements streamed in chunks; the nominal strip that stands for it.
fn survey(
    trajectory_path: &Path,
    measurements: &Path,
    system: &SystemModel,
    budget: &ErrorBudget,
    per_point: &mut Option<PerPoint>,
    progress: &mut dyn Progress,
) -> Result<(SensitivityReport, NominalStrip), SensitivityError> {
    let trajectory = read_trajectory(trajectory_path)?;
    let mut reader = MeasurementReader::open(measurements)?;
    let with_strips = reader.columns().strip;
    progress.start(reader.total());
    let mut analysis = SensitivityAnalysis::new(system, budget, &trajectory);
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
            .map_err(|e| match e {
                SensitivityError::Measurement { index, source, .. } => SensitivityError::Record {
                    path: measurements.to_owned(),
                    record: index + 1,
                    source,
                },
                other => other,
            })?;
        if let Some(p) = per_point.as_mut() {
            times.clear();
            times.extend(records.iter().map(|r| r.time));
            p.write(&times)?;
        }
        progress.set_position(first + ms.len() as u64);
    }
    progress.finish();
    let report = analysis.finish().map_err(|e| match e {
        SensitivityError::Empty => SensitivityError::NoMeasurements {
            path: measurements.to_owned(),
        },
        other => other,
    })?;
    let strip = geometry.nominal(&trajectory, &report);
    Ok((report, strip))
}

/// A nominal strip's analysis, with its sweeps.
fn nominal(
    strip: &NominalStrip,
    sweep_heights: &[f64],
    system: &SystemModel,
    budget: &ErrorBudget,
    per_point: &mut Option<PerPoint>,
    progress: &mut dyn Progress,
) -> Result<(SensitivityReport, DesignInfo), SensitivityError> {
    strip.validate()?;
    for &h in sweep_heights {
        NominalStrip {
            flying_height: h,
            ..*strip
        }
        .validate()?;
    }
    let trajectory = strip.trajectory()?;
    let measurements = strip.measurements(system, &trajectory)?;
    let mut analysis = SensitivityAnalysis::new(system, budget, &trajectory);
    progress.start(Some(measurements.len() as u64));
    for ms in measurements.chunks(CHUNK) {
        let buffer = per_point.as_mut().map(|p| &mut p.buffer);
        analysis.add_chunk(ms, None, buffer)?;
        if let Some(p) = per_point.as_mut() {
            let times: Vec<f64> = ms.iter().map(|m| m.time).collect();
            p.write(&times)?;
        }
        progress.set_position(analysis.points());
    }
    progress.finish();
    let report = analysis.finish()?;
    let info = report::design_info(system, budget, strip, sweep_heights)?;
    Ok((report, info))
}

/// Runs the job; progress counts measurements.
pub fn run(job: &SensitivityJob, progress: &mut dyn Progress) -> Result<SensitivityOutcome, SensitivityError> {
    let budget = match &job.budget {
        Some(p) => ErrorBudget::from_path(p)?,
        None => ErrorBudget::seed(),
    };
    let system = match &job.system {
        Some(p) => read_system(p)?,
        None => SystemModel::default(),
    };
    let calibration = match &job.design {
        Some(p) => Some(CalibrationDesign::from_path(p)?),
        None => None,
    };
    // A directory created here is removed again if the run fails before writing into it.
    let created = CreatedDir::create(&job.output)?;
    let mut per_point = match &job.per_point {
        Some(p) => Some(PerPoint::create(p)?),
        None => None,
    };
    let (report, design_info, standard_strip, title) = match &job.flight {
        Flight::Survey {
            trajectory,
            measurements,
        } => {
            let (report, strip) = survey(trajectory, measurements, &system, &budget, &mut per_point, progress)?;
            let title = format!("alscal sensitivity: {}", measurements.display());
            (report, None, strip, title)
        }
        Flight::Nominal { strip, sweep_heights } => {
            let (report, info) = nominal(strip, sweep_heights, &system, &budget, &mut per_point, progress)?;
            let title = format!(
                "alscal sensitivity: nominal strip, {} m, ±{}°, {} m/s",
                strip.flying_height,
                strip.fov / 2.0,
                strip.speed
            );
            (report, Some(info), *strip, title)
        }
    };
    if let Some(p) = per_point {
        p.finish()?;
    }

    let description = match &job.design {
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
    let mut correlation = analyse_design(&system, &budget.typical.0, &normals, calibration.max_sigma_ratio);
    correlation.design = description;

    let out = |name: &str| job.output.join(name);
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
    if let Some(md) = &job.markdown {
        report::write_atomic(md, report::markdown(&report, design_info.as_ref()).as_bytes())?;
    }
    Ok(SensitivityOutcome { report, correlation })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A nominal strip's job writing into `dir/out`.
    fn nominal_job(dir: &Path, strip: NominalStrip, sweep_heights: Vec<f64>) -> SensitivityJob {
        SensitivityJob {
            flight: Flight::Nominal { strip, sweep_heights },
            system: None,
            budget: None,
            design: None,
            output: dir.join("out"),
            per_point: None,
            markdown: None,
        }
    }

    #[test]
    fn a_nominal_run_writes_its_four_files_and_recommends() {
        let dir = tempfile::tempdir().unwrap();
        let strip = NominalStrip {
            pulse_rate: 2000.0,
            scan_rate: 20.0,
            length: 100.0,
            ..Default::default()
        };
        let job = SensitivityJob {
            per_point: Some(dir.path().join("pp.csv")),
            ..nominal_job(dir.path(), strip, vec![500.0, 1000.0])
        };
        let outcome = run(&job, &mut ()).unwrap();
        for f in ["sensitivity.json", "sensitivity.csv", "correlation.json", "report.html"] {
            assert!(job.output.join(f).is_file(), "{f}");
        }
        let rows = std::fs::read_to_string(dir.path().join("pp.csv"))
            .unwrap()
            .lines()
            .count();
        assert_eq!(rows, outcome.report.points as usize * 21 + 1);
        assert!(!outcome.correlation.recommended.is_empty());
    }

    #[test]
    fn a_failed_run_leaves_no_directory_it_created() {
        let dir = tempfile::tempdir().unwrap();
        let strip = NominalStrip {
            fov: 200.0,
            ..Default::default()
        };
        let job = nominal_job(dir.path(), strip, vec![]);
        let e = run(&job, &mut ()).unwrap_err().to_string();
        assert!(e.contains("fov"), "{e}");
        assert!(!job.output.exists());
    }
}
