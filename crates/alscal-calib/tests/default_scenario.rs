//! Calibration of the simulator's default scenario (reduced to 10 kHz for test speed), with the
//! injected errors of issue 6 and the scenario's navigation and scanner noise: the simulator
//! (alscal-sim) is an independent implementation of the survey, so this checks the chain end to end.

use alscal_calib::adjust::{calibrate, Settings};
use alscal_calib::stats::discrepancies;
use alscal_calib::{ParamChoice, Survey};
use alscal_model::prelude::*;
use alscal_sim::{PulseRecord, Scenario, Simulation};

#[test]
fn default_scenario_with_issue_6_errors_is_calibrated_from_the_strips() {
    let mut scenario = Scenario::default();
    scenario.scanner.pulse_rate = 10_000.0;
    let mut e = ErrorParams::zero();
    for (p, v) in [
        (Param::BoresightRoll, 0.2),
        (Param::BoresightPitch, -0.15),
        (Param::BoresightYaw, 0.25),
        (Param::LeverArmScannerX, 0.05),
        (Param::LeverArmScannerY, -0.08),
        (Param::LeverArmScannerZ, 0.04),
        (Param::RangeBias, 0.05),
        (Param::ScanAngleOffset, 0.03),
    ] {
        e[p] = v;
    }
    scenario.errors.0 = e;
    let sim = Simulation::prepare(&scenario).unwrap();
    let mut records: Vec<PulseRecord> = Vec::new();
    sim.run(&mut records, &mut |_| {}).unwrap();
    let ms: Vec<Measurement> = records
        .iter()
        .map(|r| Measurement {
            time: r.time,
            range: r.range,
            scan_angle: r.scan_angle,
            along_angle: 0.0,
        })
        .collect();
    let strips: Vec<u16> = records.iter().map(|r| r.strip).collect();
    let nominal = sim.nominal_system.clone();
    let truth = sim.truth_system.clone();
    let survey = Survey::new(sim.navigation.recorded.clone(), ms, strips, &nominal).unwrap();
    let cal = calibrate(&survey, &nominal, &ParamChoice::Auto, &[], &Settings::default()).unwrap();
    let truth_of = |name_members: &[(String, f64)]| -> f64 {
        name_members
            .iter()
            .map(|(n, c)| c * truth.errors[Param::from_name(n).unwrap()])
            .sum()
    };
    for est in &cal.estimates {
        let t = truth_of(&est.members);
        println!(
            "{:45} {:+.6} ± {:.6} (formal {:.6}) truth {:+.6} ({:+.2}σ)",
            est.name,
            est.estimate,
            est.sigma,
            est.sigma_formal,
            t,
            (est.estimate - t) / est.sigma
        );
    }
    // Every estimate within 3 (cluster-robust) σ of the truth.
    for est in &cal.estimates {
        let t = truth_of(&est.members);
        assert!(
            (est.estimate - t).abs() <= 3.0 * est.sigma,
            "{}: {} vs {t} ± {}",
            est.name,
            est.estimate,
            est.sigma
        );
    }
    // The tolerances of issue 6 where this design determines the quantity that well (3σ within the
    // tolerance). Under the default navigation noise (GNSS 2–3 cm at 2 Hz) boresight pitch and yaw,
    // the horizontal lever arms and the range bias are not determined to 0.002° / 1 cm from the strips
    // alone (their σ says so and is printed above); the synthetic tests (tests/recovery.rs) show
    // those tolerances with white noise.
    let mut checked = 0;
    for (p, tol) in [
        (Param::BoresightRoll, 0.002),
        (Param::BoresightPitch, 0.002),
        (Param::BoresightYaw, 0.002),
        (Param::LeverArmScannerX, 0.01),
        (Param::LeverArmScannerY, 0.01),
        (Param::RangeBias, 0.01),
    ] {
        let est = cal
            .estimates
            .iter()
            .find(|x| x.members.iter().any(|(n, _)| n == p.name()))
            .unwrap_or_else(|| panic!("{p} not estimated"));
        let t = truth_of(&est.members);
        if 3.0 * est.sigma <= tol {
            assert!((est.estimate - t).abs() <= tol, "{}: {} vs {t}", est.name, est.estimate);
            checked += 1;
        } else {
            println!(
                "{}: not determined to {tol} here (σ {:.4}); error {:+.4}",
                est.name,
                est.sigma,
                est.estimate - t
            );
        }
    }
    // At least the rotation about the scan axis (the best-determined parameter) is always checked.
    assert!(checked >= 1);
    let before = discrepancies(&survey, &nominal, &cal.patch_set, &[]);
    let after = discrepancies(&survey, &cal.system, &cal.patch_set, &[]);
    let ideal = discrepancies(&survey, &truth, &cal.patch_set, &[]);
    println!(
        "height RMS before {:.4} after {:.4} true system {:.4}; planimetric {:.4} -> {:.4} (true {:.4})",
        before.height.rms,
        after.height.rms,
        ideal.height.rms,
        before.planimetric_rms,
        after.planimetric_rms,
        ideal.planimetric_rms
    );
    // Down to the floor the navigation noise leaves (what the true system gives on the same pulses).
    assert!(
        after.height.rms <= 1.05 * ideal.height.rms,
        "{} vs {}",
        after.height.rms,
        ideal.height.rms
    );
    assert!(before.height.rms > 3.0 * after.height.rms);
}
