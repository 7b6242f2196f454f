//! Shared by the calibration tests that simulate a survey with alscal-sim (an independent
//! implementation of the survey): run a scenario and keep what the scanner records.

use alscal_calib::Survey;
use alscal_model::prelude::*;
use alscal_sim::scenario::Scenario;
use alscal_sim::simulate::{PulseRecord, Simulation};

/// Simulates `scenario` and returns it with the survey as a user has it: the recorded trajectory,
/// the measurements, their strips, and the nominal system.
pub fn simulate_survey(scenario: &Scenario) -> (Simulation, Survey) {
    let sim = Simulation::prepare(scenario).unwrap();
    let mut records: Vec<PulseRecord> = Vec::new();
    sim.run(&mut records, &mut |_| {}).unwrap();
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
    (sim, survey)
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
