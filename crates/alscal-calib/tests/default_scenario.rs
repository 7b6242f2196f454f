//! Calibration of the simulator's default scenario, unchanged: the survey `alscal demo` runs, with
//! its injected errors (boresight 0.2/−0.15/0.25°, scanner lever arm 5/−8/4 cm, range bias 5 cm,
//! scan-angle offset 0.03°), its PPK-like navigation noise (white plus slow Gauss–Markov parts), the
//! scanner noise, and its surveyed control (`control.csv`). This is the calibration's acceptance
//! test. The simulator (alscal-sim) is an independent implementation of the survey, so this checks
//! the chain end to end.
//!
//! The truth of each estimate is the combination of `truth.toml`'s values that the estimated
//! parameter stands for (docs/model.md section 7); for the navigation errors (`ins_attitude`,
//! `gnss_bias_ned`) plus the flight mean of their time-varying part over the strips
//! (`Summary::navigation_error_mean`): over one flight a constant error and the mean of a slow one
//! are the same thing, and no calibration can tell them apart.

mod common;

use alscal_calib::stats::{discrepancies, Discrepancies};
use alscal_calib::tolerance::acceptance_tolerance;
use alscal_calib::{calibrate, Calibration, Settings};
use alscal_calib::{ParamChoice, Survey};
use alscal_model::prelude::*;
use alscal_sim::{PulseRecord, PulseSink, Scenario, SimError, Simulation, Summary};

/// Keeps only what the scanner records (the full records of 4.7 M pulses would take 0.5 GB).
#[derive(Default)]
struct Recorded {
    ms: Vec<Measurement>,
    strips: Vec<u16>,
}

impl PulseSink for Recorded {
    fn write(&mut self, records: &[PulseRecord]) -> Result<(), SimError> {
        for r in records {
            self.ms.push(Measurement {
                time: r.time,
                range: r.range,
                scan_angle: r.scan_angle,
                along_angle: r.along_angle,
            });
            self.strips.push(r.strip);
        }
        Ok(())
    }
}

struct Outcome {
    cal: Calibration,
    /// (name, estimate, truth, σ, acceptance tolerance)
    rows: Vec<(String, f64, f64, f64, Option<f64>)>,
    after: Discrepancies,
    before: Discrepancies,
    ideal: Discrepancies,
}

/// The acceptance tolerance of an estimated parameter (possibly combined):
/// `alscal_calib::tolerance::acceptance_tolerance` of its members.
fn tolerance(members: &[(Param, f64)]) -> Option<f64> {
    acceptance_tolerance(members.iter().map(|(p, _)| *p))
}

fn effective_truth(sim: &Simulation, summary: &Summary, p: Param) -> f64 {
    sim.truth_system.errors[p] + summary.navigation_error_mean.of(p)
}

fn calibrate_default_scenario() -> Outcome {
    calibrate_scenario(&Scenario::default())
}

fn calibrate_scenario(scenario: &Scenario) -> Outcome {
    let sim = Simulation::prepare(scenario).unwrap();
    let mut rec = Recorded::default();
    let summary = sim.run(&mut rec, &mut |_| {}).unwrap();
    let nominal = sim.nominal_system.clone();
    let survey = Survey::new(sim.navigation.recorded.clone(), rec.ms, rec.strips, &nominal).unwrap();
    // The control as a user gets it: control.csv, read by the calibrate command's reader.
    let control = common::control_as_read(&sim, &survey);
    assert!(control.len() >= 40, "{}", control.len());
    // The slow navigation errors' model, as the simulator writes it (navigation_noise.toml) and the
    // demo passes it: the σ then cover the errors' correlation between strips.
    let settings = Settings {
        navigation: Some(sim.scenario.noise.navigation_noise(&sim.scenario.navigation)),
        ..Settings::default()
    };
    let cal = calibrate(&survey, &nominal, &ParamChoice::Auto, None, &control, &settings).unwrap();
    let mut rows = Vec::new();
    for est in &cal.estimates {
        let t: f64 = est
            .members
            .iter()
            .map(|(n, c)| c * effective_truth(&sim, &summary, *n))
            .sum();
        println!(
            "{:55} {:+.6} ± {:.6} (formal {:.6}) truth {:+.6} ({:+.2}σ) tolerance {:?}",
            est.name,
            est.estimate,
            est.sigma,
            est.sigma_formal,
            t,
            (est.estimate - t) / est.sigma,
            tolerance(&est.members)
        );
        rows.push((est.name.clone(), est.estimate, t, est.sigma, tolerance(&est.members)));
    }
    let before = discrepancies(&survey, &nominal, None, &cal.patch_set, &control);
    let after = discrepancies(&survey, &cal.system, None, &cal.patch_set, &control);
    let ideal = discrepancies(&survey, &sim.truth_system, None, &cal.patch_set, &control);
    println!(
        "height RMS before {:.4} after {:.4} true system {:.4}; planimetric {:.4} -> {:.4} (true {:.4})",
        before.height.rms,
        after.height.rms,
        ideal.height.rms,
        before.planimetric_rms,
        after.planimetric_rms,
        ideal.planimetric_rms
    );
    Outcome {
        cal,
        rows,
        after,
        before,
        ideal,
    }
}

fn row(o: &Outcome, p: Param) -> &(String, f64, f64, f64, Option<f64>) {
    let i = o
        .cal
        .estimates
        .iter()
        .position(|e| e.members.iter().any(|(n, _)| *n == p))
        .unwrap_or_else(|| panic!("{p} not estimated"));
    &o.rows[i]
}

/// The acceptance criteria on the default scenario (the navigation errors estimated as random
/// effects under the navigation error model; σ checked by Monte Carlo in
/// `navigation_covariance.rs` and `scripts/calibration_monte_carlo.py`). Asserted:
/// - every estimate within 3σ of its truth;
/// - every quantity with a tolerance (the rotations about the scan axis, about the scanner's y axis
///   and the vertical, 0.002°; the range bias and both horizontal lever arms, 1 cm) determined by
///   the design to better than it (3σ below it) and within it;
/// - the strip-to-strip height RMS at the noise level (within 5 % of the true system's).
#[test]
fn default_scenario_is_calibrated_from_the_strips_and_control() {
    let o = calibrate_default_scenario();
    for (name, est, truth, sigma, _) in &o.rows {
        assert!((est - truth).abs() <= 3.0 * sigma, "{name}: {est} vs {truth} ± {sigma}");
    }
    for p in [
        Param::BoresightRoll,
        Param::BoresightPitch,
        Param::BoresightYaw,
        Param::LeverArmScannerX,
        Param::LeverArmScannerY,
        Param::RangeBias,
    ] {
        let (name, est, truth, sigma, tol) = row(&o, p);
        let tol = tol.unwrap();
        assert!(3.0 * sigma <= tol, "{name}: σ {sigma} no longer determines it to {tol}");
        assert!((est - truth).abs() <= tol, "{name}: {est} vs {truth}, tolerance {tol}");
    }
    // Every estimate with a tolerance is one of those six.
    assert_eq!(o.rows.iter().filter(|r| r.4.is_some()).count(), 6);
    // Down to the floor the noise leaves: what the true system gives on the same pulses (whose
    // slow navigation errors the calibrated system partly absorbs, so it may come out lower).
    assert!(
        o.after.height.rms <= 1.05 * o.ideal.height.rms,
        "{} vs {}",
        o.after.height.rms,
        o.ideal.height.rms
    );
    assert!(o.before.height.rms > 10.0 * o.after.height.rms);
}

/// The default scenario with every noise off (the control keeps its 1 cm survey noise): the
/// control must still pull the strips. Without noise the robust scale σ̂ is about a millimetre, so
/// a control plane that the strips miss by more than Tukey's cut would get weight zero and never
/// pull; control planes therefore start where the strips' points on them are, and their priors
/// pull the strips (`initial_planes`). Asserted against the true system's control residuals.
#[test]
fn noise_free_strips_are_pulled_to_the_control() {
    let s = Scenario {
        noise: alscal_sim::scenario::NoiseConfig::default(),
        ..Scenario::default()
    };
    let o = calibrate_scenario(&s);
    for p in [Param::GnssBiasN, Param::GnssBiasE] {
        if let Some(i) = o
            .cal
            .estimates
            .iter()
            .position(|e| e.members.iter().any(|(n, _)| *n == p))
        {
            let (name, est, truth, sigma, _) = &o.rows[i];
            assert!((est - truth).abs() <= 3.0 * sigma, "{name}: {est} vs {truth} ± {sigma}");
        }
    }
    assert!(
        o.after.control_summary.rms <= 1.1 * o.ideal.control_summary.rms,
        "control RMS {} against {} with the true system",
        o.after.control_summary.rms,
        o.ideal.control_summary.rms
    );
}
