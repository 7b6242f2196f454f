//! `alscal demo`: the whole chain on the built-in default scenario, or on another scenario and
//! seed (`--scenario`, `--seed`).
//!
//! 1. **simulate** the simulator's default scenario (five strips, both ways, at 300 m and again at
//!    1400 m, and two cross strips at 900 m over hills with 100 buildings, every error of docs/model.md section 4,
//!    PPK-like navigation noise and scanner noise) into `DIR/simulation/`, with
//!    the nominal system file beside the truth;
//! 2. **sensitivity**: which errors matter over this survey and which the design determines
//!    (`DIR/sensitivity/`);
//! 3. **calibrate** from the strips' overlaps and the simulated survey's control (`control.csv`:
//!    ground points and roof planes), starting from the nominal system, with the parameters the
//!    design analysis recommends and the simulator's navigation error model
//!    (`navigation_noise.toml`) for the standard deviations (`DIR/calibration/`: calibration.json,
//!    system.calibrated.toml, report.html);
//! 4. **report**: the estimates against the simulation's truth (combined parameters compared as
//!    combinations, docs/model.md section 7; the navigation errors with the flight mean of their
//!    time-varying part), each with its acceptance tolerance (`alscal_calib::tolerance`) and
//!    whether it is met, and the
//!    strip-to-strip discrepancies before, after and with the true system (the floor the
//!    navigation noise leaves); which tolerances the design does not determine (3σ above them);
//!    the same table in `DIR/demo.json`.

use crate::commands::calibrate::{calibrate_and_write, read_measurements};
use crate::progress::Bar;
use alscal_calib::read_control;
use alscal_calib::stats::discrepancies;
use alscal_calib::tolerance::{acceptance_tolerance, ACCEPTANCE};
use alscal_calib::Settings;
use alscal_calib::Survey;
use alscal_formats::system::write_system;
use alscal_formats::trajectory::read_trajectory;
use alscal_model::prelude::*;
use alscal_sensitivity::run::{run as run_sensitivity, Flight, SensitivityJob};
use alscal_sim::output::simulate_to_dir;
use alscal_sim::{Scenario, Simulation};
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

/// Run the whole chain on the built-in default scenario (or --scenario FILE): simulate,
/// sensitivity, calibrate, report against the truth (console and DIR/demo.json).
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Directory for the simulated survey and every result (created if missing).
    #[arg(long, value_name = "DIR", default_value = "alscal-demo")]
    pub output: PathBuf,
    /// Run the chain on this scenario (TOML, docs/simulator.md) instead of the built-in default.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Random seed, overriding the scenario's (another realisation of the same survey's noise).
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// No progress bars.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Runs the demo.
pub fn run(a: DemoArgs) -> Result<()> {
    let started = Instant::now();
    let sim_dir = a.output.join("simulation");
    std::fs::create_dir_all(&sim_dir).with_context(|| format!("creating {}", sim_dir.display()))?;

    // 1. Simulate.
    let mut scenario = match &a.scenario {
        Some(p) => Scenario::read(p)?,
        None => Scenario::default(),
    };
    if let Some(seed) = a.seed {
        scenario.seed = seed;
    }
    let which = a
        .scenario
        .as_ref()
        .map_or("the default scenario".to_string(), |p| p.display().to_string());
    let sim = Simulation::prepare(&scenario).with_context(|| format!("preparing {which}"))?;
    let pb = crate::progress::bar(Some(sim.pulse_slots()), "simulate", a.quiet);
    let summary = simulate_to_dir(&sim, &sim_dir, &mut |done| pb.set_position(done))?;
    pb.finish_and_clear();
    let nominal_path = sim_dir.join("nominal.toml");
    write_system(&nominal_path, &sim.nominal_system)?;
    println!(
        "1. simulated {which} (seed {}): {} strips, {} returns ({} on roofs), {:.1} s  -> {}",
        scenario.seed,
        summary.strip_count,
        summary.hits,
        summary.roof_hits,
        started.elapsed().as_secs_f64(),
        sim_dir.display()
    );

    // 2. Sensitivity over the simulated survey.
    let t = Instant::now();
    let sens_dir = a.output.join("sensitivity");
    let job = SensitivityJob {
        flight: Flight::Survey {
            trajectory: sim_dir.join("trajectory.sbet"),
            measurements: sim_dir.join("measurements.alsm"),
        },
        system: Some(nominal_path.clone()),
        budget: None,
        design: None,
        output: sens_dir.clone(),
        per_point: None,
        markdown: None,
    };
    run_sensitivity(&job, &mut Bar::new("sensitivity", true))?;
    println!(
        "2. sensitivity of every error over the survey, {:.1} s  -> {}",
        t.elapsed().as_secs_f64(),
        sens_dir.join("report.html").display()
    );

    // 3. Calibrate from the files, as a user would: the strips and the surveyed control.
    let t = Instant::now();
    let cal_dir = a.output.join("calibration");
    let trajectory = read_trajectory(sim_dir.join("trajectory.sbet"))?;
    let strips = read_measurements(&sim_dir.join("measurements.alsm"))?;
    let survey = Survey::new(trajectory, strips.measurements, strips.strips, &sim.nominal_system)?;
    let control_path = sim_dir.join("control.csv");
    let control = if control_path.is_file() {
        let zone = alscal_sim::control::control_zone(&sim);
        let crs = format!("utm:{}{}", zone.zone, if zone.north { "n" } else { "s" });
        read_control(&control_path, &crs, &survey.frame)?
    } else {
        Vec::new()
    };
    // The slow navigation errors' model that the simulator wrote, for honest standard deviations.
    let nav_path = sim_dir.join("navigation_noise.toml");
    let settings = Settings {
        navigation: if nav_path.is_file() {
            Some(alscal_formats::navnoise::read_navigation_noise(&nav_path)?)
        } else {
            None
        },
        ..Settings::default()
    };
    let (cal, before, after) =
        calibrate_and_write(&survey, &sim.nominal_system, "auto", &control, &settings, &cal_dir)?;
    let ideal = discrepancies(&survey, &sim.truth_system, None, &cal.patch_set, &control);
    let effects = cal.navigation_effects.as_ref().map_or(String::new(), |n| {
        format!(
            ", the navigation errors as {} random effects over {} blocks of {} s",
            n.random_effects, n.blocks, n.block_seconds
        )
    });
    println!(
        "3. calibrated from the strip overlaps and {} control targets ({} observations on {} patches, {} outliers, σ0 {:.2}{}), {:.1} s  -> {}",
        cal.control_targets,
        cal.observations,
        cal.patches,
        cal.outliers,
        cal.sigma0,
        effects,
        t.elapsed().as_secs_f64(),
        cal_dir.join("report.html").display()
    );

    // 4. What was found, against the truth.
    println!(
        "4. estimates against the simulation's truth (truth.toml; for the navigation errors plus the flight mean of \
         their time-varying part, summary.json navigation_error_mean), with the acceptance tolerances:"
    );
    println!(
        "   {:50} {:>12} {:>12} {:>10} {:>7} {:>9}  {:5}  least-squares σ (its largest slow-navigation share)",
        "parameter", "estimate", "truth", "σ", "dev/σ", "tolerance", "3σ+tol"
    );
    let truth_of = |p: &Param| -> f64 { sim.truth_system.errors[*p] + summary.navigation_error_mean.of(*p) };
    let mut failed = Vec::new();
    let mut undetermined = Vec::new();
    let mut rows = Vec::new();
    // A scanner with an along-track angle (Palmer) has boresight roll and the scan-angle offset
    // estimated apart (they are not identical there); the rotation about the scan axis that has a
    // tolerance is then their combination, with σ from the estimates' covariance.
    let has = |e: &alscal_calib::Estimate, p: Param| e.members.iter().any(|(n, _)| *n == p);
    let roll_row = cal
        .estimates
        .iter()
        .position(|e| has(e, Param::BoresightRoll) && !has(e, Param::ScanAngleOffset));
    let offset_row = cal
        .estimates
        .iter()
        .position(|e| has(e, Param::ScanAngleOffset) && !has(e, Param::BoresightRoll));
    let scan_axis = roll_row.zip(offset_row);
    let mut report = |name: &str,
                      unit: &str,
                      estimate: f64,
                      truth: f64,
                      sigma: f64,
                      tol: Option<f64>,
                      least_squares: Option<f64>,
                      navigation: &std::collections::BTreeMap<String, f64>| {
        let dev = estimate - truth;
        let ok = dev.abs() <= 3.0 * sigma && tol.is_none_or(|t| dev.abs() <= t);
        if !ok {
            failed.push(name.to_string());
        }
        // Met by the design, or by the luck of this realisation?
        let determined = tol.is_none_or(|t| 3.0 * sigma <= t);
        if !determined {
            undetermined.push(format!(
                "{} (3σ = {:.4} {} against {} {})",
                name,
                3.0 * sigma,
                unit,
                tol.unwrap_or(0.0),
                unit
            ));
        }
        rows.push(serde_json::json!({
            "name": name, "unit": unit, "estimate": estimate, "truth": truth, "sigma": sigma,
            "deviation_sigmas": dev / sigma, "tolerance": tol, "pass": ok,
            "sigma_navigation": navigation, "determined_to_tolerance": determined,
            "sigma_least_squares": least_squares,
        }));
        let share = navigation
            .iter()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or(String::new(), |(n, v)| format!("({n} {v:.6})"));
        let share = match least_squares {
            Some(ls) => format!("{ls:.6} {share}"),
            None => share,
        };
        println!(
            "   {:50} {:>+12.6} {:>+12.6} {:>10.6} {:>+7.2} {:>9}  {:5}  {}",
            name,
            estimate,
            truth,
            sigma,
            dev / sigma,
            tol.map_or("-".to_string(), |t| format!("{t} {unit}")),
            if ok { "pass" } else { "FAIL" },
            share
        );
    };
    let truth_row = |e: &alscal_calib::Estimate| -> f64 { e.members.iter().map(|(n, c)| c * truth_of(n)).sum() };
    for (i, e) in cal.estimates.iter().enumerate() {
        let tol = if scan_axis.is_some_and(|(r, _)| r == i) {
            None // the combination below carries the tolerance
        } else {
            acceptance_tolerance(e.members.iter().map(|(p, _)| *p))
        };
        report(
            &e.name,
            &e.unit,
            e.estimate,
            truth_row(e),
            e.sigma,
            tol,
            e.sigma_least_squares,
            &e.sigma_navigation,
        );
    }
    if let Some((r, o)) = scan_axis {
        // The merge's sign (docs/model.md section 7): roll ∓ offset as R_LN e_x = ±e_x.
        let c = -sim.nominal_system.mounting.matrix()[(0, 0)].signum();
        let (estimate, sigma) = cal.combination(&[(r, 1.0), (o, c)]);
        let (er, eo) = (&cal.estimates[r], &cal.estimates[o]);
        let name = format!("{}{}{} (combined)", er.name, if c > 0.0 { '+' } else { '-' }, eo.name);
        let truth = truth_row(er) + c * truth_row(eo);
        report(
            &name,
            &er.unit,
            estimate,
            truth,
            sigma,
            acceptance_tolerance([Param::BoresightRoll, Param::ScanAngleOffset]),
            None,
            &Default::default(),
        );
    }
    for (p, _) in ACCEPTANCE {
        if !cal.estimates.iter().any(|e| e.members.iter().any(|(n, _)| *n == p)) {
            println!("   {:50} not estimated: FAIL", p.name());
            failed.push(p.name().to_string());
        }
    }
    for m in &cal.design_merges {
        println!("   merged: {m}");
    }
    if let Some(sel) = &cal.selection {
        for x in &sel.excluded {
            println!("   not estimated: {}: {}", x.name, x.reason);
        }
    }
    if !undetermined.is_empty() {
        println!(
            "   the design does not determine to its tolerance (3σ above it; met or not by this realisation's luck): {}",
            undetermined.join(", ")
        );
    }
    for w in &cal.warnings {
        println!("   warning: {w}");
    }
    let at_noise = after.height.rms <= 1.05 * ideal.height.rms;
    if !at_noise {
        failed.push("strip-to-strip height RMS".into());
    }
    println!(
        "   strip-to-strip height differences RMS: {:.4} m before, {:.4} m after, {:.4} m with the true system \
         (within-strip noise {:.4} m; the rest is navigation noise): {}",
        before.height.rms,
        after.height.rms,
        ideal.height.rms,
        after.noise_rms,
        if at_noise {
            "at the noise level (within 5 % of the true system's)"
        } else {
            "FAIL: above the noise level"
        }
    );
    if after.control_summary.count > 0 {
        println!(
            "   control residuals RMS: {:.4} m before, {:.4} m after, {:.4} m with the true system; median |dz| \
             {:.4}, {:.4}, {:.4} m ({} target-strip residuals)",
            before.control_summary.rms,
            after.control_summary.rms,
            ideal.control_summary.rms,
            before.control_summary.median_abs,
            after.control_summary.median_abs,
            ideal.control_summary.median_abs,
            after.control_summary.count
        );
    }
    println!(
        "   strip-pair planimetric shifts RMS: {:.4} m before, {:.4} m after, {:.4} m with the true system",
        before.planimetric_rms, after.planimetric_rms, ideal.planimetric_rms
    );
    let json = serde_json::json!({
        "scenario": which, "seed": scenario.seed, "estimates": rows,
        "height_rms": {"before": before.height.rms, "after": after.height.rms, "true_system": ideal.height.rms},
        "control_rms": {"before": before.control_summary.rms, "after": after.control_summary.rms,
                        "true_system": ideal.control_summary.rms},
        "failed": failed, "not_determined_to_tolerance": undetermined,
    });
    alscal_formats::atomic::write_atomic(
        a.output.join("demo.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    if failed.is_empty() {
        println!("   acceptance: every quantity within 3σ of the truth and within its tolerance");
    } else {
        println!("   acceptance: not met for {}", failed.join(", "));
    }
    println!(
        "done in {:.1} s; calibrated system: {}",
        started.elapsed().as_secs_f64(),
        cal_dir.join("system.calibrated.toml").display()
    );
    Ok(())
}
