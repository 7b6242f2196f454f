//! The level-flight identity of boresight yaw and the INS heading error (docs/model.md section 7)
//! under stronger roll motion, with the navigation errors as random effects (docs/calibration.md,
//! "Parameters: which, and merged").
//!
//! With roll turbulence of 2° and strips at 300 m the pairwise cosine of the two rotations' design
//! columns drops below 0.9 (0.87 on the default scenario), and least squares, which ignores the
//! slow heading error, may see them as separable. The random-effects estimator that will be used
//! cannot tell a constant heading error from the flight mean of the slow one: on the default
//! scenario the pair's separate σ are some 0.0015° each, correlated −0.975, and only their sum is
//! determined. The check must merge the pair and report the sum, as on a level flight, within 3σ
//! of its truth. The survey comes from alscal-sim (an independent implementation of the survey,
//! with the default scenario's slow GNSS/INS errors).

mod common;

use alscal_calib::ParamChoice;
use alscal_calib::{calibrate, Settings};
use alscal_model::prelude::*;
use alscal_sim::scenario::{NoiseConfig, ScanPattern};

#[test]
fn yaw_and_the_heading_error_are_merged_when_the_random_effects_cannot_separate_them() {
    let mut s = common::small_design(7, ScanPattern::Sawtooth, NoiseConfig::default_scenario());
    s.flight.height = 300.0;
    s.dynamics.roll_sigma = 2.0;
    s.errors.0 = common::errors(&[
        (Param::BoresightRoll, 0.2),
        (Param::BoresightPitch, -0.15),
        (Param::BoresightYaw, 0.25),
        (Param::InsAttitudeD, 0.005),
        (Param::ScanAngleOffset, 0.03),
        (Param::LeverArmScannerX, 0.05),
        (Param::LeverArmScannerY, -0.08),
        (Param::RangeBias, 0.05),
    ]);
    let (sim, survey, summary) = common::simulate_survey_summary(&s);
    let settings = Settings {
        navigation: Some(sim.scenario.noise.navigation_noise(&sim.scenario.navigation)),
        ..Settings::default()
    };
    let cal = calibrate(
        &survey,
        &sim.nominal_system,
        &ParamChoice::parse(
            "boresight,scan_angle_offset,ins_attitude.d,lever_arm_scanner.x,lever_arm_scanner.y,range_bias",
        )
        .unwrap(),
        None,
        &[],
        &settings,
    )
    .unwrap();
    assert!(
        cal.navigation_effects.is_some(),
        "the random-effects estimator was not used"
    );
    assert!(
        cal.design_merges
            .iter()
            .any(|m| m.starts_with("boresight.yaw and ins_attitude.d merged")),
        "not merged: {:#?}",
        cal.design_merges
    );
    let yaw = cal
        .estimates
        .iter()
        .find(|e| e.name.starts_with("boresight.yaw+ins_attitude.d"))
        .expect("the merged rotation about the vertical");
    // Its truth: the constant errors plus the flight mean of the slow heading error (a calibration
    // cannot tell them apart), with the merged members' coefficients.
    let truth = common::truth_with_flight_mean(yaw, &sim.truth_system.errors, &summary);
    let dev = (yaw.estimate - truth) / yaw.sigma;
    // 3σ: the demo's test of every estimate (docs/calibration.md, *The default scenario*). The σ
    // itself: below a third of the 0.002° tolerance (unmerged, each of the pair has σ near 0.0015°,
    // so this also says the sum is what is reported).
    assert!(
        dev.abs() < 3.0,
        "yaw+heading {:.6}° against {truth:.6}°: {dev:+.2}σ",
        yaw.estimate
    );
    assert!(yaw.sigma < 0.002 / 3.0, "σ {:.6}°", yaw.sigma);
}
