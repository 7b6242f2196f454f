//! The auto choice on strips alone (no control) with the navigation errors as random effects:
//! the default scenario's plan at 10 kHz, seed 2, simulated by alscal-sim (an independent
//! implementation of the survey).
//!
//! The auto choice's re-selection judges with the random-effects normal matrix at the solution.
//! It linearised there with Tukey's weights, at residuals between the random-effects system and
//! the least-squares planes. Without control the vertical offset is weak and that step is large,
//! so many observations fell past the cut (weight zero). The matrix then had negative variances, every
//! candidate after the first looked "not determined", and the calibration kept the rotation about
//! the scan axis alone: it did not converge, and boresight pitch and yaw, the lever arms and the
//! range bias were not estimated (height RMS 0.26 m against 0.03 m). Which way it went changed from
//! run to run with the order of the parallel sums. It now linearises with equal weights
//! (docs/calibration.md, *Parameters: which, and merged*).

mod common;

use alscal_calib::adjust::{calibrate, Settings};
use alscal_calib::stats::discrepancies;
use alscal_calib::tolerance::ACCEPTANCE;
use alscal_calib::ParamChoice;
use alscal_sim::scenario::Scenario;

#[test]
fn strips_only_auto_choice_keeps_the_calibration_targets() {
    let mut s = Scenario {
        seed: 2,
        ..Scenario::default()
    };
    s.scanner.pulse_rate = 10_000.0;
    s.control.ground_points = 0;
    s.control.roof_planes = 0;
    let (sim, survey, summary) = common::simulate_survey_summary(&s);
    let settings = Settings {
        navigation: Some(sim.scenario.noise.navigation_noise(&sim.scenario.navigation)),
        ..Settings::default()
    };
    let cal = calibrate(&survey, &sim.nominal_system, &ParamChoice::Auto, &[], &settings).unwrap();
    assert!(
        cal.navigation_effects.is_some(),
        "the random-effects estimator was not used"
    );
    assert!(cal.converged, "not converged: {:#?}", cal.warnings);
    let truth = &sim.truth_system.errors;
    // The quantities with an acceptance tolerance, each estimated (within its unknown, merged or
    // not) and within its tolerance: 0.002° for the rotations, 1 cm for the horizontal lever arms
    // and the range bias.
    for (p, tol) in ACCEPTANCE {
        let e = cal
            .estimates
            .iter()
            .find(|e| e.members.first().is_some_and(|(n, _)| n == p.name()))
            .unwrap_or_else(|| {
                panic!(
                    "{p} not estimated: {:?}",
                    cal.estimates.iter().map(|e| &e.name).collect::<Vec<_>>()
                )
            });
        let t = common::truth_with_flight_mean(e, truth, &summary);
        assert!((e.estimate - t).abs() <= tol, "{}: {} vs {t}", e.name, e.estimate);
    }
    // The strips fit: the height RMS falls from metres to centimetres (0.025 m here; 0.26 m when
    // the choice collapsed).
    let after = discrepancies(&survey, &cal.system, &cal.patch_set, &[]).height.rms;
    assert!(after < 0.05, "height RMS after {after}");
}
