//! Shared by the calibration tests that simulate a survey with alscal-sim (an independent
//! implementation of the survey): run a scenario and keep what the scanner records.

use alscal_calib::{calibrate, Calibration, ControlTarget, Estimate, Settings};
use alscal_calib::{ParamChoice, Survey};
use alscal_model::prelude::*;
use alscal_sim::scenario::{AreaConfig, NoiseConfig, ScanPattern, Scenario};
use alscal_sim::simulate::{PulseRecord, Simulation, Summary};

/// Simulates `scenario` and returns it with the survey as a user has it: the recorded trajectory,
/// the measurements, their strips, and the nominal system.
#[allow(dead_code)]
pub fn simulate_survey(scenario: &Scenario) -> (Simulation, Survey) {
    let (sim, survey, _) = simulate_survey_summary(scenario);
    (sim, survey)
}

/// [`simulate_survey`] with the simulation's summary (its flight means of the navigation errors).
#[allow(dead_code)]
pub fn simulate_survey_summary(scenario: &Scenario) -> (Simulation, Survey, Summary) {
    let sim = Simulation::prepare(scenario).unwrap();
    let mut records: Vec<PulseRecord> = Vec::new();
    let summary = sim.run(&mut records, &mut |_| {}).unwrap();
    let ms: Vec<Measurement> = records
        .iter()
        .map(|r| Measurement {
            time: r.time,
            range: r.range,
            scan_angle: r.scan_angle,
            along_angle: r.along_angle,
        })
        .collect();
    let strips: Vec<u16> = records.iter().map(|r| r.strip).collect();
    let survey = Survey::new(sim.navigation.recorded.clone(), ms, strips, &sim.nominal_system).unwrap();
    (sim, survey, summary)
}

/// Constant errors from `(parameter, value)` pairs, the others zero.
#[allow(dead_code)] // not every test that shares this module injects its own errors
pub fn errors(values: &[(Param, f64)]) -> ErrorParams {
    let mut e = ErrorParams::zero();
    for (p, v) in values {
        e[*p] = *v;
    }
    e
}

/// The small design of the σ and model tests: three 700 m lines 50 % overlapped at 500 m and again
/// at 1000 m above ground, both directions, one cross strip at 800 m, 20 kHz (7 strips of about 12 s,
/// 0.6–0.9 M pulses) over the default terrain and buildings, with `pattern`, `noise` and `seed`.
#[allow(dead_code)] // not every test that shares this module flies it
pub fn small_design(seed: u64, pattern: ScanPattern, noise: NoiseConfig) -> Scenario {
    let mut s = Scenario {
        seed,
        ..Scenario::default()
    };
    s.scanner.pattern = pattern;
    s.scanner.pulse_rate = 20_000.0;
    s.flight.height = 500.0;
    s.flight.altitudes = vec![1000.0];
    s.flight.strips = Vec::new();
    s.flight.area = AreaConfig {
        centre: [0.0, 0.0],
        length: 700.0,
        width: 400.0,
        direction: 0.0,
        line_spacing: 0.0,
        side_overlap: 0.5,
        alternate: true,
        cross_strips: 1,
        cross_height: Some(800.0),
    };
    s.noise = noise;
    s
}

/// The small designs' errors for the rotation about the scan axis (boresight roll and the
/// scan-angle offset, with the rest of the boresight, the cross-track lever arm and the range
/// bias; the other errors zero) and the parameters calibrated (`palmer.rs`,
/// `small_design_sigma.rs`).
#[allow(dead_code)]
pub const SCAN_AXIS_TRUTH: &[(Param, f64)] = &[
    (Param::BoresightRoll, 0.2),
    (Param::BoresightPitch, -0.15),
    (Param::BoresightYaw, 0.25),
    (Param::ScanAngleOffset, 0.05),
    (Param::LeverArmScannerY, 0.05),
    (Param::RangeBias, 0.05),
];
#[allow(dead_code)]
pub const SCAN_AXIS_PARAMS: &str = "boresight,scan_angle_offset,lever_arm_scanner.y,range_bias";

/// Injects `truth` (the other errors zero) into `scenario`, simulates it and calibrates the listed
/// parameters from the strips alone with the default settings: the truth, the survey and the
/// calibration.
#[allow(dead_code)]
pub fn simulate_and_calibrate(
    scenario: &mut Scenario,
    truth: &[(Param, f64)],
    params: &str,
) -> (ErrorParams, Survey, Calibration) {
    let truth = errors(truth);
    scenario.errors.0 = truth;
    let (sim, survey) = simulate_survey(scenario);
    let cal = calibrate(
        &survey,
        &sim.nominal_system,
        &ParamChoice::parse(params).unwrap(),
        None,
        &[],
        &Settings::default(),
    )
    .unwrap();
    (truth, survey, cal)
}

/// The true value of an estimate (its members' combination of `truth`).
#[allow(dead_code)]
pub fn truth_of(e: &Estimate, truth: &ErrorParams) -> f64 {
    e.members.iter().map(|(m, c)| c * truth[*m]).sum()
}

/// The true value of an estimate as a calibration can know it: its members' combination of
/// `truth`, with the flight mean of the slow navigation errors added to the `ins_attitude` and
/// `gnss_bias_ned` members (a calibration cannot tell a constant error from the flight mean of a
/// slow one).
#[allow(dead_code)]
pub fn truth_with_flight_mean(e: &Estimate, truth: &ErrorParams, summary: &Summary) -> f64 {
    e.members
        .iter()
        .map(|(p, c)| c * (truth[*p] + summary.navigation_error_mean.of(*p)))
        .sum()
}

/// The simulation's surveyed control as a user gets it: written to control.csv (its UTM zone) and
/// read back by the calibrate command's reader.
#[allow(dead_code)]
pub fn control_as_read(sim: &Simulation, survey: &Survey) -> Vec<ControlTarget> {
    use alscal_sim::control::{control_csv, control_zone, surveyed_control};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("control.csv");
    let zone = control_zone(sim);
    std::fs::write(&path, control_csv(&surveyed_control(sim), zone)).unwrap();
    let crs = format!("utm:{}{}", zone.zone, if zone.north { "n" } else { "s" });
    alscal_calib::read_control(&path, &crs, &survey.frame).unwrap()
}
