//! `alscal demo`: the whole chain on the built-in default scenario (issue 6, item 7).
//!
//! 1. **simulate** the simulator's default scenario (five strips in both directions and a cross
//!    strip at a second height over hills with 100 buildings, every error of MODEL.md section 4,
//!    navigation and scanner noise) into `DIR/simulation/`, with the nominal system file beside the
//!    truth;
//! 2. **sensitivity**: which errors matter over this survey and which the design determines
//!    (`DIR/sensitivity/`);
//! 3. **calibrate** from the strips' overlaps alone, starting from the nominal system, with the
//!    parameters the design analysis recommends (`DIR/calibration/`: calibration.json,
//!    system.calibrated.toml, report.html);
//! 4. **report**: the estimates against the simulation's truth (combined parameters compared as
//!    combinations, MODEL.md section 7) and the strip-to-strip discrepancies before, after and with
//!    the true system (the floor the navigation noise leaves).

use crate::commands::calibrate::{calibrate_and_write, read_measurements};
use alscal_calib::adjust::Settings;
use alscal_calib::stats::discrepancies;
use alscal_calib::Survey;
use alscal_formats::system::write_system;
use alscal_formats::trajectory::read_trajectory;
use alscal_model::prelude::*;
use alscal_sim::output::simulate_to_dir;
use alscal_sim::{Scenario, Simulation};
use anyhow::{Context, Result};
use clap::{Args, Parser};
use std::path::PathBuf;
use std::time::Instant;

/// Run the whole chain on the built-in default scenario: simulate, sensitivity, calibrate, report.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Directory for the simulated survey and every result (created if missing).
    #[arg(long, value_name = "DIR", default_value = "alscal-demo")]
    pub output: PathBuf,
    /// No progress bars.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Parser)]
struct SensitivityCli {
    #[command(flatten)]
    args: crate::commands::sensitivity::SensitivityArgs,
}

/// Runs the demo.
pub fn run(a: DemoArgs) -> Result<()> {
    let started = Instant::now();
    let sim_dir = a.output.join("simulation");
    std::fs::create_dir_all(&sim_dir).with_context(|| format!("creating {}", sim_dir.display()))?;

    // 1. Simulate.
    let scenario = Scenario::default();
    let sim = Simulation::prepare(&scenario).context("preparing the default scenario")?;
    let pb = crate::progress::bar(Some(sim.pulse_slots()), "simulate", a.quiet);
    let summary = simulate_to_dir(&sim, &sim_dir, &mut |done| pb.set_position(done))?;
    pb.finish_and_clear();
    let nominal_path = sim_dir.join("nominal.toml");
    write_system(&nominal_path, &sim.nominal_system)?;
    println!(
        "1. simulated the default scenario: {} strips, {} returns ({} on roofs), {:.1} s  -> {}",
        summary.strip_count,
        summary.hits,
        summary.roof_hits,
        started.elapsed().as_secs_f64(),
        sim_dir.display()
    );

    // 2. Sensitivity over the simulated survey.
    let t = Instant::now();
    let sens_dir = a.output.join("sensitivity");
    let mut argv: Vec<String> = vec!["sensitivity".into()];
    for (k, v) in [
        ("--trajectory", sim_dir.join("trajectory.sbet")),
        ("--measurements", sim_dir.join("measurements.alsm")),
        ("--system", nominal_path.clone()),
        ("--output", sens_dir.clone()),
    ] {
        argv.push(k.into());
        argv.push(v.display().to_string());
    }
    argv.push("--quiet".into());
    let cli = SensitivityCli::try_parse_from(&argv).context("sensitivity arguments")?;
    crate::commands::sensitivity::run(cli.args)?;
    println!(
        "2. sensitivity of every error over the survey, {:.1} s  -> {}",
        t.elapsed().as_secs_f64(),
        sens_dir.join("report.html").display()
    );

    // 3. Calibrate from the files, as a user would.
    let t = Instant::now();
    let cal_dir = a.output.join("calibration");
    let trajectory = read_trajectory(sim_dir.join("trajectory.sbet"))?;
    let (ms, strips) = read_measurements(&sim_dir.join("measurements.alsm"))?;
    let survey = Survey::new(trajectory, ms, strips, &sim.nominal_system)?;
    let (cal, before, after) = calibrate_and_write(
        &survey,
        &sim.nominal_system,
        "auto",
        &[],
        &Settings::default(),
        &cal_dir,
    )?;
    let ideal = discrepancies(&survey, &sim.truth_system, &cal.patch_set, &[]);
    println!(
        "3. calibrated from the strip overlaps ({} observations on {} patches, {} outliers, σ0 {:.2}), {:.1} s  -> {}",
        cal.observations,
        cal.patches,
        cal.outliers,
        cal.sigma0,
        t.elapsed().as_secs_f64(),
        cal_dir.join("report.html").display()
    );

    // 4. What was found, against the truth.
    println!("4. estimates against the simulation's truth (truth.toml):");
    println!(
        "   {:46} {:>12} {:>12} {:>10} {:>8}",
        "parameter", "estimate", "truth", "σ", "dev/σ"
    );
    for e in &cal.estimates {
        let truth: f64 = e
            .members
            .iter()
            .map(|(n, c)| c * Param::from_name(n).map_or(0.0, |p| sim.truth_system.errors[p]))
            .sum();
        println!(
            "   {:46} {:>+12.6} {:>+12.6} {:>10.6} {:>+8.2}  {}",
            e.name,
            e.estimate,
            truth,
            e.sigma,
            (e.estimate - truth) / e.sigma,
            e.unit
        );
    }
    for m in &cal.design_merges {
        println!("   merged: {m}");
    }
    if let Some(sel) = &cal.selection {
        for x in &sel.excluded {
            println!("   not estimated: {}: {}", x.name, x.reason);
        }
    }
    for w in &cal.warnings {
        println!("   warning: {w}");
    }
    println!(
        "   strip-to-strip height differences RMS: {:.4} m before, {:.4} m after, {:.4} m with the true system \
         (within-strip noise {:.4} m; the rest is navigation noise)",
        before.height.rms, after.height.rms, ideal.height.rms, after.noise_rms
    );
    println!(
        "   strip-pair planimetric shifts RMS: {:.4} m before, {:.4} m after, {:.4} m with the true system",
        before.planimetric_rms, after.planimetric_rms, ideal.planimetric_rms
    );
    println!(
        "done in {:.1} s; calibrated system: {}",
        started.elapsed().as_secs_f64(),
        cal_dir.join("system.calibrated.toml").display()
    );
    Ok(())
}
