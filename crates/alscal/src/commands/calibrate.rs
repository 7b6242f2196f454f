//! `alscal calibrate`: estimate the systematic errors from the strips' overlaps (and control
//! targets), write the calibrated system file and a report (docs/calibration.md).

use crate::progress::Bar;
use alscal_calib::read_control;
use alscal_calib::report::{corrected_trajectory, corrections_csv, html, CalibrationDocument};
use alscal_calib::stats::{discrepancies, Discrepancies};
use alscal_calib::timevarying::TvRequest;
use alscal_calib::{calibrate, Calibration, Robust, Settings};
use alscal_calib::{ParamChoice, Survey};
use alscal_formats::atomic::write_atomic;
use alscal_formats::crs::CrsRequest;
use alscal_formats::measurements::{MeasurementReader, StripMeasurements};
use alscal_formats::system::{read_system, write_system};
use alscal_formats::trajectory::read_trajectory;
use alscal_formats::trajectory::write_trajectory_csv;
use alscal_georef::georeference::{georeference, GeorefOptions};
use alscal_georef::recover::{recover_file, RecoveryJob};
use alscal_model::prelude::*;
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};

/// Estimate the system's systematic errors from the overlaps of its strips (strip adjustment with
/// plane-based self-calibration) and optional control points or planes.
///
/// Writes DIR/calibration.json (estimates, standard deviations, correlation, σ0, iterations,
/// observation counts, outliers, discrepancies before and after), DIR/system.calibrated.toml and
/// DIR/report.html.
#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// Trajectory: SBET or CSV time,lat,lon,height,roll,pitch,heading (s, deg, m).
    #[arg(long, value_name = "FILE")]
    pub trajectory: PathBuf,
    /// Measurements: CSV time,range,scan_angle[,intensity,return_number,strip,along_angle] (s, m, deg, …, deg) or .alsm.
    /// The strip column separates the flight lines; without it a gap of more than 2 s starts a new strip.
    #[arg(long, value_name = "FILE", required_unless_present = "las")]
    pub measurements: Option<PathBuf>,
    /// LAS/LAZ strips instead of measurements (GPS time needed): each point's range and scan angle
    /// are recovered by inverting the model with --system (`alscal measurements`). With several
    /// files each file is a strip; with one, the point source id separates the strips.
    #[arg(long, value_name = "FILES", num_args = 1.., conflicts_with = "measurements")]
    pub las: Vec<PathBuf>,
    /// GPS week of the survey, when the LAS times (adjusted standard GPS time) and the trajectory
    /// (seconds of the week) are on different scales (with --las).
    #[arg(long, value_name = "N", requires = "las")]
    pub gps_week: Option<u32>,
    /// System file (TOML): lever arms (m), mounting (deg), [errors] as the starting values.
    #[arg(long, value_name = "FILE")]
    pub system: PathBuf,
    /// Control points and planes: CSV id,x,y,z,sigma (metres; three or more rows with one id are a plane).
    #[arg(long, value_name = "FILE")]
    pub control: Option<PathBuf>,
    /// CRS of the control file: ecef, utm (the survey's zone) or utm:<zone><n|s> (easting, northing,
    /// ellipsoidal height).
    #[arg(long, value_name = "CRS", default_value = "utm")]
    pub control_crs: String,
    /// Parameters to estimate: auto (the design analysis's recommendation) or a comma-separated list
    /// of components and groups (boresight,range_bias,scan_angle_offset,lever_arm_scanner.x).
    /// Parameters the equations make identical are estimated once, as one combined parameter.
    #[arg(long, value_name = "auto|LIST", default_value = "auto")]
    pub params: String,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub output: PathBuf,
    /// Also write all points georeferenced with the calibrated system (.las, .laz or .csv; UTM).
    #[arg(long, value_name = "FILE")]
    pub las_out: Option<PathBuf>,
    /// Robust weights of the adjustment.
    #[arg(long, value_enum, default_value = "tukey")]
    pub robust: RobustArg,
    /// Patch radius, metres (default: from the point density, about 30 points per strip and patch).
    #[arg(long, value_name = "M")]
    pub patch_radius: Option<f64>,
    /// Largest RMS of a strip's points about their plane for a planar patch, metres.
    #[arg(long, value_name = "M", default_value_t = 0.10)]
    pub planarity: f64,
    /// Most strip-to-strip observations (points on patches); beyond it patches are thinned evenly.
    #[arg(long, value_name = "N", default_value_t = 400_000)]
    pub max_observations: usize,
    /// Per-strip time-varying trajectory corrections estimated beside the system parameters
    /// (default: none): ins_attitude (INS attitude about north, east, down, deg) and/or gnss_bias
    /// (GNSS position bias north, east, down, m), comma-separated, each optionally with its own
    /// model as KIND:MODEL (e.g. ins_attitude:rate,gnss_bias:constant). Per-strip constants are
    /// deviations that sum to zero in the local level and in the body frame (their common parts are
    /// the global ins_attitude/gnss_bias_ned and boresight/lever arms). Writes
    /// DIR/trajectory_corrections.csv and DIR/trajectory.corrected.csv; --las-out applies them.
    #[arg(long, value_name = "KIND[:MODEL],...")]
    pub time_varying: Option<String>,
    /// Time model of --time-varying kinds given without one: constant (one offset per strip: deg or
    /// m), linear (offset and rate per hour, deg/h or m/h, about the strip's middle), rate (rate
    /// only; the strip's constant is left to the global parameters) or spline (uniform cubic
    /// B-splines over each strip, see --knot-interval).
    #[arg(long, value_name = "MODEL", default_value = "linear", requires = "time_varying")]
    pub drift: String,
    /// Longest knot interval of the spline model, seconds (each strip is divided evenly into
    /// intervals no longer than this).
    #[arg(long, value_name = "SECONDS", default_value_t = 10.0, requires = "time_varying")]
    pub knot_interval: f64,
    /// Model of the trajectory's slow (time-correlated) errors, TOML: [gnss] sigma = [n, e, d]
    /// (metres) and [ins] sigma = [n, e, d] (degrees, as [errors] ins_attitude), each with
    /// correlation_time (seconds) of a first-order Gauss–Markov process, and optionally the white
    /// part beside it: white = [n, e, d] at white_rate (Hz). Without --time-varying the slow
    /// errors are then estimated as random effects (one per 0.5 s block and axis, with this model
    /// as their prior), which makes the estimates far more precise; with --time-varying the
    /// least-squares σ include these errors' correlation between time blocks and strips (without
    /// a model only the correlation within 2 s blocks is covered). `alscal simulate` writes
    /// one (navigation_noise.toml); for real data take σ from the GNSS/INS processing report.
    /// Default: navigation_noise.toml beside the trajectory file if there is one (said on stderr
    /// and recorded in calibration.json); `none` to use no model.
    #[arg(long, value_name = "FILE|none")]
    pub navigation_noise: Option<PathBuf>,
    /// No progress output.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The navigation error model file: `--navigation-noise` (unless `none`), else
/// navigation_noise.toml beside the trajectory if it exists.
fn navigation_noise_file(a: &CalibrateArgs) -> Option<PathBuf> {
    match &a.navigation_noise {
        Some(p) if p.as_os_str() == "none" => None,
        Some(p) => Some(p.clone()),
        None => {
            let beside = a
                .trajectory
                .parent()
                .unwrap_or_else(|| Path::new("."))
                .join("navigation_noise.toml");
            beside.is_file().then_some(beside)
        }
    }
}

/// Robust weight function.
#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum RobustArg {
    /// Tukey's biweight (c = 4.685σ̂; beyond it weight zero).
    Tukey,
    /// Huber (k = 1.345σ̂).
    Huber,
    /// Plain least squares.
    None,
}

/// Reads the measurements and their strips (the strip column, or split by time gaps:
/// `alscal_formats::measurements::strips_by_time_gaps`).
pub fn read_measurements(path: &Path) -> Result<StripMeasurements> {
    let reader = MeasurementReader::open(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(reader.read_strips()?)
}

/// Runs a calibration and writes its outputs; returns the result and the discrepancies.
pub fn calibrate_and_write(
    survey: &Survey,
    system: &SystemModel,
    choice_text: &str,
    control: &[alscal_calib::ControlTarget],
    settings: &Settings,
    output: &Path,
) -> Result<(Calibration, Discrepancies, Discrepancies)> {
    calibrate_and_write_tv(survey, system, choice_text, None, control, settings, output)
}

/// [`calibrate_and_write`] with optional per-strip time-varying corrections; with them also writes
/// DIR/trajectory_corrections.csv and DIR/trajectory.corrected.csv.
pub fn calibrate_and_write_tv(
    survey: &Survey,
    system: &SystemModel,
    choice_text: &str,
    tv: Option<&TvRequest>,
    control: &[alscal_calib::ControlTarget],
    settings: &Settings,
    output: &Path,
) -> Result<(Calibration, Discrepancies, Discrepancies)> {
    let choice = ParamChoice::parse(choice_text)?;
    let cal = calibrate(survey, system, &choice, tv, control, settings)?;
    let before = discrepancies(survey, system, None, &cal.patch_set, control);
    let after = discrepancies(
        survey,
        &cal.system,
        cal.time_varying.as_ref().map(|t| &t.model),
        &cal.patch_set,
        control,
    );
    let doc = CalibrationDocument {
        tool: concat!("alscal calibrate ", env!("CARGO_PKG_VERSION")),
        params: choice_text.to_string(),
        navigation_noise: settings.navigation,
        calibration: &cal,
        before: &before,
        after: &after,
    };
    std::fs::create_dir_all(output).with_context(|| format!("creating {}", output.display()))?;
    let json = serde_json::to_string_pretty(&doc)?;
    write_atomic(output.join("calibration.json"), json.as_bytes())?;
    write_system(output.join("system.calibrated.toml"), &cal.system)?;
    write_atomic(output.join("report.html"), html(&doc).as_bytes())?;
    if let Some(tv) = &cal.time_varying {
        write_atomic(
            output.join("trajectory_corrections.csv"),
            corrections_csv(tv, 1.0).as_bytes(),
        )?;
        let corrected = corrected_trajectory(survey.trajectory.samples(), tv, cal.system.errors.si(Param::TimeOffset));
        write_trajectory_csv(output.join("trajectory.corrected.csv"), &corrected)?;
    }
    Ok((cal, before, after))
}

/// Runs the command.
pub fn run(a: CalibrateArgs) -> Result<()> {
    // LAS input: recover the measurements of each file by reverse georeferencing with the
    // system file (as alscal measurements), into DIR/las-measurements/, then calibrate those.
    let mut recovered = None;
    if !a.las.is_empty() {
        let dir = a.output.join("las-measurements");
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let mut all: (Vec<Measurement>, Vec<u16>) = (Vec::new(), Vec::new());
        for (k, las) in a.las.iter().enumerate() {
            let job = RecoveryJob {
                las: las.clone(),
                trajectory: a.trajectory.clone(),
                system: a.system.clone(),
                output: dir.join(format!("strip{k}.alsm")),
                gps_week: a.gps_week,
            };
            recover_file(&job, &mut Bar::new("measurements", true))
                .with_context(|| format!("recovering measurements from {}", las.display()))?;
            let StripMeasurements { measurements, strips } = read_measurements(&job.output)?;
            all.0.extend(measurements);
            if a.las.len() > 1 {
                all.1.extend(std::iter::repeat_n(k as u16, strips.len()));
            } else {
                all.1.extend(strips);
            }
        }
        recovered = Some(all);
    }
    let mpath = a.measurements.clone().unwrap_or_default();
    if let Some(r) = a.patch_radius {
        if !(r.is_finite() && r > 0.0) {
            bail!("--patch-radius {r}: must be a positive number of metres");
        }
    }
    if !(a.planarity.is_finite() && a.planarity > 0.0) {
        bail!("--planarity {}: must be a positive number of metres", a.planarity);
    }
    let trajectory = read_trajectory(&a.trajectory).with_context(|| format!("reading {}", a.trajectory.display()))?;
    let system = read_system(&a.system).with_context(|| format!("reading {}", a.system.display()))?;
    let (ms, strips) = match recovered {
        Some(r) => r,
        None => {
            let s = read_measurements(&mpath)?;
            (s.measurements, s.strips)
        }
    };
    if !a.quiet {
        eprintln!("calibrate: {} measurements in {} strip(s)", ms.len(), {
            let mut s = strips.clone();
            s.sort_unstable();
            s.dedup();
            s.len()
        });
    }
    let survey =
        Survey::new(trajectory.clone(), ms, strips, &system).with_context(|| format!("{}", mpath.display()))?;
    let control = match &a.control {
        Some(p) => read_control(p, &a.control_crs, &survey.frame)?,
        None => Vec::new(),
    };
    let mut settings = Settings {
        robust: match a.robust {
            RobustArg::Tukey => Robust::Tukey,
            RobustArg::Huber => Robust::Huber,
            RobustArg::None => Robust::None,
        },
        max_observations: a.max_observations,
        navigation: match navigation_noise_file(&a) {
            Some(p) => {
                if !a.quiet && a.navigation_noise.is_none() {
                    eprintln!(
                        "calibrate: using the navigation error model {} (beside the trajectory; --navigation-noise none to use none)",
                        p.display()
                    );
                }
                Some(alscal_formats::navnoise::read_navigation_noise(&p)?)
            }
            None => None,
        },
        ..Settings::default()
    };
    settings.patches.radius = a.patch_radius;
    settings.patches.planarity = a.planarity;
    let tv = match &a.time_varying {
        Some(list) => Some(TvRequest::parse(list, &a.drift, a.knot_interval)?),
        None => None,
    };
    let (cal, before, after) =
        calibrate_and_write_tv(&survey, &system, &a.params, tv.as_ref(), &control, &settings, &a.output)?;
    if let Some(out) = &a.las_out {
        if a.las.len() > 1 {
            bail!("--las-out with several --las files: re-georeference each strip's DIR/las-measurements/strip<k>.alsm with alscal georef");
        }
        let source = if a.las.is_empty() {
            mpath.clone()
        } else {
            a.output.join("las-measurements").join("strip0.alsm")
        };
        let reader = MeasurementReader::open(&source)?;
        // With per-strip corrections the points are georeferenced along the corrected trajectory
        // (DIR/trajectory.corrected.csv): the calibrated system holds only the constant errors.
        let traj = match &cal.time_varying {
            Some(tv) => Trajectory::new(corrected_trajectory(
                trajectory.samples(),
                tv,
                cal.system.errors.si(Param::TimeOffset),
            ))?,
            None => trajectory.clone(),
        };
        let options = GeorefOptions {
            crs: CrsRequest::Utm(None),
        };
        georeference(
            &traj,
            &cal.system,
            reader,
            out,
            &options,
            &mut Bar::new("georef", a.quiet),
        )?;
    }
    print_summary(&cal, &before, &after, &a.output);
    Ok(())
}

/// The human summary.
pub fn print_summary(cal: &Calibration, before: &Discrepancies, after: &Discrepancies, output: &Path) {
    println!(
        "calibration: {} observations on {} patches ({} control targets), {} outliers, σ0 {:.3}, {} iterations{}",
        cal.observations,
        cal.patches,
        cal.control_targets,
        cal.outliers,
        cal.sigma0,
        cal.iterations.len(),
        if cal.converged { "" } else { " (NOT converged)" }
    );
    if let Some(n) = &cal.navigation_effects {
        println!(
            "  navigation errors estimated as {} random effects ({} blocks of {} s, the model's Gauss–Markov prior); \
             least-squares σ in brackets",
            n.random_effects, n.blocks, n.block_seconds
        );
    }
    for e in &cal.estimates {
        println!(
            "  {:45} {:>+12.6} ± {:.6} {} (was {:+.6}){}",
            e.name,
            e.estimate,
            e.sigma,
            e.unit,
            e.initial,
            e.sigma_least_squares.map_or(String::new(), |s| format!(" [{s:.6}]"))
        );
    }
    for m in &cal.design_merges {
        println!("  merged: {m}");
    }
    if let Some(tv) = &cal.time_varying {
        let terms: Vec<String> = tv
            .terms
            .iter()
            .map(|t| format!("{} {}", t.kind, t.model.name()))
            .collect();
        println!(
            "per-strip trajectory corrections ({}; largest |correlation| with a system estimate {:.3}):",
            terms.join(", "),
            tv.max_abs_correlation_with_system
        );
        for st in &tv.strips {
            let coeffs: Vec<String> = tv
                .coefficients
                .iter()
                .filter(|c| c.unknown.strip == st.strip && !c.unknown.basis.starts_with("spline"))
                .map(|c| {
                    format!(
                        "{}.{}.{} {:+.5}±{:.5} {}",
                        c.unknown.kind_name(),
                        c.unknown.axis,
                        c.unknown.basis,
                        c.estimate,
                        c.sigma,
                        c.unknown.unit
                    )
                })
                .collect();
            let mut line = format!("  strip {} (heading {:.0}°):", st.strip, st.heading_deg);
            if coeffs.is_empty() {
                // Splines: the largest correction over the strip per kind and axis.
                let mut max = [[0.0f64; 3]; 2];
                let n = 50;
                for i in 0..=n {
                    let t = st.t0 + (st.t1 - st.t0) * i as f64 / n as f64;
                    if let Some((ins, gnss, _, _)) = tv.correction_at(st.strip, t) {
                        for q in 0..3 {
                            max[0][q] = max[0][q].max(ins[q].abs());
                            max[1][q] = max[1][q].max(gnss[q].abs());
                        }
                    }
                }
                line.push_str(&format!(
                    " max |INS| N/E/D {:.5}/{:.5}/{:.5} deg, max |GNSS| N/E/D {:.4}/{:.4}/{:.4} m",
                    max[0][0], max[0][1], max[0][2], max[1][0], max[1][1], max[1][2]
                ));
            } else {
                line.push(' ');
                line.push_str(&coeffs.join(", "));
            }
            println!("{line}");
        }
        println!(
            "  per-strip corrections: {} and {} (system.calibrated.toml holds only the constant errors)",
            output.join("trajectory_corrections.csv").display(),
            output.join("trajectory.corrected.csv").display()
        );
    }
    for w in &cal.warnings {
        println!("  warning: {w}");
    }
    println!(
        "strip-to-strip height differences RMS {:.4} m before, {:.4} m after (noise level {:.4} m); \
         planimetric strip-pair shifts RMS {:.4} m before, {:.4} m after",
        before.height.rms, after.height.rms, after.noise_rms, before.planimetric_rms, after.planimetric_rms
    );
    if after.control_summary.count > 0 {
        println!(
            "control residuals RMS {:.4} m before, {:.4} m after; median |dz| {:.4} m before, {:.4} m after \
             ({} target-strip residuals)",
            before.control_summary.rms,
            after.control_summary.rms,
            before.control_summary.median_abs,
            after.control_summary.median_abs,
            after.control_summary.count
        );
    }
    println!("report: {}", output.join("report.html").display());
}
