//! The auto choice on strips alone (no control) with the navigation errors as random effects:
//! the default scenario's plan at 10 kHz, seed 2, simulated by alscal-sim (an independent
//! implementation of the survey).
//!
//! The auto choice's re-selection judges with the random-effects normal matrix at the solution,
//! linearised with equal weights (docs/calibration.md, *Parameters: which, and merged*). The
//! residuals there lie between the random-effects system and the least-squares planes; without
//! control the vertical offset is weak and that step is large, so robust weights would cut many
//! observations and could leave a matrix with negative variances, in which every candidate after
//! the first looks "not determined". Asserted: the random-effects estimator is used, the
//! calibration converges, every calibration target (the boresight rotations, the horizontal lever
//! arms, the range bias) is estimated and within its tolerance, and the strips fit (height RMS
//! under 5 cm).

mod common;

use alscal_calib::stats::discrepancies;
use alscal_calib::tolerance::ACCEPTANCE;
use alscal_calib::ParamChoice;
use alscal_calib::{calibrate, Settings};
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
    let cal = calibrate(&survey, &sim.nominal_system, &ParamChoice::Auto, None, &[], &settings).unwrap();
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
            .find(|e| e.members.first().is_some_and(|(n, _)| *n == p))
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
    let after = discrepancies(&survey, &cal.system, None, &cal.patch_set, &[])
        .height
        .rms;
    assert!(after < 0.05, "height RMS after {after}");
}
