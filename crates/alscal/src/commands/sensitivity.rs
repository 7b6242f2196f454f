//! `alscal sensitivity`: which errors matter over a survey (or a nominal strip), and which a
//! calibration can estimate (the seed's section 4 and Table 5; docs/sensitivity.md;
//! `alscal_sensitivity::run`).

use crate::progress::Bar;
use alscal_design::NominalStrip;
use alscal_sensitivity::run::{run as run_sensitivity, Flight, SensitivityJob};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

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

impl SensitivityArgs {
    /// The library's job for these arguments.
    pub fn job(&self) -> SensitivityJob {
        let flight = match (&self.trajectory, &self.measurements) {
            (Some(trajectory), Some(measurements)) => Flight::Survey {
                trajectory: trajectory.clone(),
                measurements: measurements.clone(),
            },
            _ => Flight::Nominal {
                strip: NominalStrip {
                    flying_height: self.flying_height,
                    speed: self.speed,
                    fov: self.fov,
                    pulse_rate: self.pulse_rate,
                    scan_rate: self.scan_rate,
                    length: self.length,
                    heading: self.heading,
                    cross_offset: 0.0,
                    lat: self.lat,
                    lon: self.lon,
                    ground_height: self.ground_height,
                },
                sweep_heights: self.sweep_heights.clone(),
            },
        };
        SensitivityJob {
            flight,
            system: self.system.clone(),
            budget: self.budget.clone(),
            design: self.design.clone(),
            output: self.output.clone(),
            per_point: self.per_point.clone(),
            markdown: self.markdown.clone(),
        }
    }
}

/// Runs the command.
pub fn run(a: SensitivityArgs) -> Result<()> {
    let outcome = run_sensitivity(&a.job(), &mut Bar::new("sensitivity", a.quiet))?;
    if !a.quiet {
        let report = &outcome.report;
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
            outcome
                .correlation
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
