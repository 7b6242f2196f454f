//! `--params auto` on flat ground flown in one direction: an unobservable design is detected and
//! reported. The level-flight merge of boresight yaw with the INS heading error gives the roll
//! unknown a tilt part `−sin p̄ · ins_attitude.d`, so the roll unknown also involves the heading
//! error; it must not be taken for the heading error's level-flight partner, which would merge yaw
//! *and roll* into one "rotation" degrees off. Roll and yaw must stay apart, and what cannot be
//! separated must be said.

mod common;

use alscal_calib::ParamChoice;
use alscal_calib::{calibrate, Settings};
use alscal_model::prelude::*;
use alscal_sim::scenario::{AreaConfig, TerrainKind};
use alscal_sim::Scenario;

#[test]
fn flat_ground_in_one_direction_keeps_roll_and_yaw_apart_and_reports_what_it_cannot_separate() {
    let mut s = Scenario::default();
    s.terrain.kind = TerrainKind::Flat;
    s.buildings.count = 0;
    s.control.roof_planes = 0;
    s.flight.altitudes = Vec::new();
    s.flight.strips = Vec::new();
    s.flight.area = AreaConfig {
        alternate: false,
        cross_strips: 0,
        ..s.flight.area.clone()
    };
    let (sim, survey) = common::simulate_survey(&s);
    // As the demo runs it: the surveyed ground control (control.csv) and the navigation model.
    let control = common::control_as_read(&sim, &survey);
    let settings = Settings {
        navigation: Some(sim.scenario.noise.navigation_noise(&sim.scenario.navigation)),
        ..Settings::default()
    };
    let cal = calibrate(
        &survey,
        &sim.nominal_system,
        &ParamChoice::Auto,
        None,
        &control,
        &settings,
    )
    .unwrap();
    for e in &cal.estimates {
        println!("{:60} {:+.6} ± {:.6}", e.name, e.estimate, e.sigma);
    }
    for m in &cal.design_merges {
        println!("merged: {m}");
    }
    let has = |e: &alscal_calib::Estimate, p: Param| e.members.iter().any(|(n, c)| *n == p && c.abs() > 0.5);
    assert!(
        !cal.estimates
            .iter()
            .any(|e| has(e, Param::BoresightRoll) && has(e, Param::BoresightYaw)),
        "roll and yaw merged"
    );
    // The rotation about the scan axis is still seen (flat ground shows roll as a tilt across the
    // swath): its estimate is within the bias the left-out parameters can give it, not degrees off.
    let roll = cal.estimates.iter().find(|e| has(e, Param::BoresightRoll)).unwrap();
    let truth = sim.truth_system.errors[Param::BoresightRoll] - sim.truth_system.errors[Param::ScanAngleOffset];
    assert!(
        (roll.estimate - truth).abs() < 0.05,
        "{} against {truth}",
        roll.estimate
    );
    // What the design cannot separate is reported, with the flight plan it needs.
    let excluded = &cal.selection.as_ref().unwrap().excluded;
    assert!(excluded.iter().any(|x| x.reason.contains("not separable")));
    assert!(excluded.iter().any(|x| x.reason.contains("opposite")));
}
