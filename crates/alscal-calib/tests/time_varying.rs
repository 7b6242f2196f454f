//! Per-strip time-varying trajectory corrections (docs/calibration.md, `alscal_calib::timevarying`)
//! against a simulated survey with known truth: the simulator (`alscal-sim`, an independent
//! implementation of the survey) injects a linear INS attitude drift restarting in the turn before
//! each strip and a GNSS bias drawn afresh for each strip (navigation.rs).

mod common;

use alscal_calib::stats::{discrepancies, Discrepancies};
use alscal_calib::timevarying::{TvModel, TvRequest};
use alscal_calib::tolerance::ACCEPTANCE;
use alscal_calib::{calibrate, Calibration, Settings};
use alscal_calib::{CalibError, ParamChoice, Survey};
use alscal_model::prelude::*;
use alscal_sim::scenario::Scenario;
use alscal_sim::scenario::{AreaConfig, BuildingsConfig, DriftModel, NoiseConfig, TerrainConfig, TerrainKind};
use alscal_sim::simulate::Simulation;

/// Injected INS drift rate about north, east, down, deg/h.
const DRIFT: [f64; 3] = [4.0, -3.0, 2.0];
/// σ of the per-strip GNSS bias, north, east, down, m.
const GNSS_PER_STRIP: [f64; 3] = [0.0, 0.0, 0.06];

fn scenario() -> Scenario {
    let mut s = Scenario {
        seed: 11,
        ..Scenario::default()
    };
    s.terrain = TerrainConfig {
        kind: TerrainKind::Hills,
        height: 150.0,
        size: [3200.0, 3200.0],
        cell: 5.0,
        amplitude: 20.0,
        wavelength: 700.0,
        ..TerrainConfig::default()
    };
    s.buildings = BuildingsConfig {
        count: 100,
        area: [900.0, 900.0],
        ..BuildingsConfig::default()
    };
    s.flight.speed = 60.0;
    s.flight.height = 600.0;
    s.flight.altitudes = Vec::new();
    s.flight.strips = Vec::new();
    s.flight.area = AreaConfig {
        centre: [0.0, 0.0],
        length: 1000.0,
        width: 900.0,
        direction: 0.0,
        line_spacing: 0.0,
        side_overlap: 0.5,
        alternate: true,
        cross_strips: 1,
        cross_height: Some(900.0),
    };
    s.scanner.pulse_rate = 10_000.0;
    // Calm air, roll σ 0.8°: the flight the figures in docs/validation/calibration.md (*Per-strip
    // corrections recover an injected drift and strip biases*) are for; the default scenario flies 2°.
    s.dynamics.roll_sigma = 0.8;
    s.noise = NoiseConfig {
        gnss_position: [0.01, 0.01, 0.015],
        ins_attitude: [0.001, 0.001, 0.002],
        range: 0.015,
        scan_angle: 0.001,
        // White noise only: the slow (correlated) navigation errors are off.
        ..Default::default()
    };
    s.errors.0 = common::errors(&[
        (Param::BoresightRoll, 0.2),
        (Param::BoresightPitch, -0.15),
        (Param::BoresightYaw, 0.25),
        (Param::LeverArmScannerY, -0.08),
        (Param::LeverArmScannerZ, 0.04),
        (Param::RangeBias, 0.05),
        (Param::ScanAngleOffset, 0.03),
    ]);
    s.time_varying.ins_drift = DriftModel::Linear;
    s.time_varying.ins_drift_rate = DRIFT;
    s.time_varying.gnss_bias_per_strip = GNSS_PER_STRIP;
    s
}

struct Data {
    sim: Simulation,
    survey: Survey,
}

/// The simulated survey, made once for the tests of this file.
fn simulate() -> &'static Data {
    static DATA: std::sync::OnceLock<Data> = std::sync::OnceLock::new();
    DATA.get_or_init(make)
}

fn make() -> Data {
    let (sim, survey) = common::simulate_survey(&scenario());
    Data { sim, survey }
}

fn run(d: &Data, params: &str, tv: Option<&str>) -> Result<Calibration, CalibError> {
    let req = tv.map(|t| TvRequest::parse(t, "linear", 10.0).unwrap());
    calibrate(
        &d.survey,
        &d.sim.nominal_system,
        &ParamChoice::parse(params).unwrap(),
        req.as_ref(),
        &[],
        &Settings::default(),
    )
}

fn show(d: &Data, cal: &Calibration) -> (Discrepancies, Discrepancies) {
    let truth = &d.sim.truth_system;
    for est in &cal.estimates {
        let t: f64 = est.members.iter().map(|(n, c)| c * truth.errors[*n]).sum();
        println!(
            "{:45} {:+.6} ± {:.6} truth {:+.6} ({:+.2}σ)",
            est.name,
            est.estimate,
            est.sigma,
            t,
            (est.estimate - t) / est.sigma
        );
    }
    if let Some(tv) = &cal.time_varying {
        for c in &tv.coefficients {
            println!(
                "{:45} {:+.6} ± {:.6} {}",
                c.unknown.name, c.estimate, c.sigma, c.unknown.unit
            );
        }
    }
    let tvm = cal.time_varying.as_ref().map(|t| &t.model);
    let after = discrepancies(&d.survey, &cal.system, tvm, &cal.patch_set, &[]);
    let before = discrepancies(&d.survey, &d.sim.nominal_system, None, &cal.patch_set, &[]);
    println!(
        "height RMS before {:.4} after {:.4} noise {:.4}; planimetric {:.4} -> {:.4}",
        before.height.rms, after.height.rms, after.noise_rms, before.planimetric_rms, after.planimetric_rms
    );
    (before, after)
}

/// The estimated system parameters (no lever arm x: see
/// `a_per_strip_ins_offset_beside_an_along_track_lever_arm_is_reported`).
const PARAMS: &str = "boresight,lever_arm_scanner.y,range_bias,scan_angle_offset";
/// INS: an offset and a rate per strip; GNSS: a vertical offset per strip.
const MODEL: &str = "ins_attitude:linear,gnss_bias.d:constant";

/// The simulator's truth in the model's terms, per strip `k` (navigation.rs): the drift
/// `δ_k(t) = r (t − s_k)` restarts at `s_k` (the flight's start, then the middle of each turn), so
/// about the strip's middle `t_k` it is the offset `c_k = r (t_k − s_k)` and the rate `r`; the GNSS
/// bias `b_k` is constant. The model's per-strip offsets are deviations: `Σ_k R̄_kᵀ c'_k = 0` for
/// the estimated boresight (all three axes) gives `c'_k = c_k − R̄_k β` with `β = (1/K) Σ_k R̄_kᵀ c_k`,
/// the strips' mean INS offset in the body frame, which no observation can tell from the boresight
/// (boresight truth + β); `Σ_k b'_k = 0` gives `b'_k = b_k − mean(b)` (the common part is a vertical
/// shift of every strip, absorbed by the planes).
struct Truth {
    boresight_shift: [f64; 3],
    offsets: Vec<[f64; 3]>,
    gnss_d: Vec<f64>,
    raw_offsets: Vec<[f64; 3]>,
}

fn truth(d: &Data, model: &TvModel) -> Truth {
    let strips = &d.sim.flight.strips;
    let starts: Vec<f64> = (0..strips.len())
        .map(|k| {
            if k == 0 {
                d.sim.navigation.recorded.span().0
            } else {
                0.5 * (strips[k - 1].end_time + strips[k].start_time)
            }
        })
        .collect();
    let mut raw = Vec::new();
    let mut beta = [0.0; 3];
    let mut gnss = Vec::new();
    for st in &model.strips {
        // The simulator's strip ids are its strips in flight order.
        let k = strips.iter().position(|s| s.strip.id == st.strip).unwrap();
        let c = DRIFT.map(|r| r * (st.t_mid - starts[k]) / 3600.0);
        let body = st.r_mid.transpose() * nalgebra::Vector3::from(c);
        for q in 0..3 {
            beta[q] += body[q] / model.strips.len() as f64;
        }
        raw.push(c);
        gnss.push(d.sim.navigation.strip_gnss_bias[k][2]);
    }
    let mean_g = gnss.iter().sum::<f64>() / gnss.len() as f64;
    let offsets = model
        .strips
        .iter()
        .zip(&raw)
        .map(|(st, c)| {
            let rb = st.r_mid * nalgebra::Vector3::from(beta);
            [c[0] - rb[0], c[1] - rb[1], c[2] - rb[2]]
        })
        .collect();
    Truth {
        boresight_shift: beta,
        offsets,
        gnss_d: gnss.iter().map(|g| g - mean_g).collect(),
        raw_offsets: raw,
    }
}

/// The truth as a correction model (raw, unconstrained: what the simulator injected), for the
/// discrepancy floor.
fn truth_model(model: &TvModel, t: &Truth) -> TvModel {
    let mut m = model.clone();
    for (i, u) in model.describe().iter().enumerate() {
        let k = model.strip_of(u.strip).unwrap();
        let axis = ["n", "e", "d"].iter().position(|a| *a == u.axis).unwrap();
        m.coefficients[i] = match (u.kind_name(), u.basis.as_str()) {
            ("ins_attitude", "offset") => t.raw_offsets[k][axis],
            ("ins_attitude", "rate") => DRIFT[axis],
            ("gnss_bias", "offset") => t.gnss_d[k] + 0.0,
            _ => unreachable!(),
        };
    }
    m
}

#[test]
fn per_strip_drift_and_gnss_bias_are_recovered_and_bias_the_constant_only_solution() {
    let d = simulate();
    let truth_sys = &d.sim.truth_system;
    // (a) Constant-only: the drift and the strip biases bias the estimates and leave the strips apart.
    let constant = run(d, PARAMS, None).unwrap();
    println!("--- constant parameters only");
    let (_, after_constant) = show(d, &constant);
    // (b) With the per-strip model.
    let cal = run(d, PARAMS, Some(MODEL)).unwrap();
    println!("--- with {MODEL}");
    let (_, after) = show(d, &cal);
    let tv = cal.time_varying.as_ref().unwrap();
    let t = truth(d, &tv.model);
    println!(
        "truth: boresight shift (mean body-frame INS offset) {:?} deg",
        t.boresight_shift
    );
    for (st, c) in tv.model.strips.iter().zip(&t.raw_offsets) {
        println!(
            "strip {} heading {:.1} t_mid {:.2} raw INS offset {:?}",
            st.strip, st.heading_deg, st.t_mid, c
        );
    }
    // The floor: the true system and the injected corrections on the same pulses (the vertical GNSS
    // biases enter with their common part, a shift of every strip that changes no discrepancy).
    let mut tm = truth_model(&tv.model, &t);
    for (i, u) in tv.model.describe().iter().enumerate() {
        if u.kind_name() == "gnss_bias" {
            let k = tv.model.strip_of(u.strip).unwrap();
            tm.coefficients[i] = d.sim.navigation.strip_gnss_bias[k][2];
        }
    }
    let ideal = discrepancies(&d.survey, truth_sys, Some(&tm), &cal.patch_set, &[]);
    println!(
        "height RMS: constant-only {:.4}, time-varying {:.4}, truth (floor) {:.4}, within-strip noise {:.4}",
        after_constant.height.rms, after.height.rms, ideal.height.rms, after.noise_rms
    );
    let shift = |name: &str| -> f64 {
        match name {
            "boresight.roll" => t.boresight_shift[0],
            "boresight.pitch" => t.boresight_shift[1],
            "boresight.yaw" => t.boresight_shift[2],
            _ => 0.0,
        }
    };
    let truth_of = |members: &[(Param, f64)], with_shift: bool| -> f64 {
        members
            .iter()
            .map(|(n, c)| c * (truth_sys.errors[*n] + if with_shift { shift(n.name()) } else { 0.0 }))
            .sum()
    };
    // (a): some constant-only estimate is off its truth by more than 3σ, and the strips stay apart
    // by more than 1.5 times the floor (it is several times here).
    let worst = constant
        .estimates
        .iter()
        .map(|e| ((e.estimate - truth_of(&e.members, false)) / e.sigma).abs())
        .fold(0.0, f64::max);
    println!("constant-only: worst estimate {worst:.1}σ from the truth");
    assert!(worst > 3.0, "the constant-only solution should be biased ({worst:.1}σ)");
    assert!(after_constant.height.rms > 1.5 * ideal.height.rms);
    // The drift and the strip biases against their truth. Every drift rate within 3σ. The per-strip
    // constants (offsets) within 3σ or a physical tolerance: 0.005° for the INS offsets about the
    // horizontal axes (3 cm at 600 m), 0.015° about the vertical (a heading offset moves points only
    // sideways: 9 cm at the swath edge, seen only on slopes), 1.5 cm for the vertical GNSS offsets.
    // The tolerance is a margin: the σ of a strip's constants come from the few (about 8) 2-s
    // clusters of that strip, where the sandwich estimate is biased low, and the constants share the
    // errors of the global estimates they are deviations from (the range bias here is 2.4 cm off, at
    // 1.9σ); in this run every coefficient is within 3σ, the largest strip 4's vertical offset, 12 mm
    // (2.9σ with the per-strip small-sample factor). docs/validation/calibration.md says so.
    for c in &tv.coefficients {
        let k = tv.model.strip_of(c.unknown.strip).unwrap();
        let axis = ["n", "e", "d"].iter().position(|a| *a == c.unknown.axis).unwrap();
        let tr = match (c.unknown.kind_name(), c.unknown.basis.as_str()) {
            ("ins_attitude", "offset") => t.offsets[k][axis],
            ("ins_attitude", "rate") => DRIFT[axis],
            ("gnss_bias", "offset") => t.gnss_d[k],
            _ => unreachable!(),
        };
        println!(
            "{:40} {:+.5} ± {:.5} (formal {:.5}) truth {:+.5} ({:+.2}σ)",
            c.unknown.name,
            c.estimate,
            c.sigma,
            c.sigma_formal,
            tr,
            (c.estimate - tr) / c.sigma
        );
        let tol = match (c.unknown.kind_name(), c.unknown.basis.as_str(), c.unknown.axis) {
            (_, "rate", _) => 0.0,
            ("ins_attitude", _, "d") => 0.015,
            ("ins_attitude", _, _) => 0.005,
            _ => 0.015,
        };
        assert!(
            (c.estimate - tr).abs() <= (3.0 * c.sigma).max(tol),
            "{}: {} vs {tr} ± {}",
            c.unknown.name,
            c.estimate,
            c.sigma
        );
    }
    // The drift rates are the same about each axis in every strip (the simulator's one rate): their
    // weighted mean must match it within 3 of its σ (here the strip-to-strip scatter is averaged).
    for (axis, name) in ["n", "e", "d"].iter().enumerate() {
        let (mut sw, mut swx) = (0.0, 0.0);
        for c in tv
            .coefficients
            .iter()
            .filter(|c| c.unknown.basis == "rate" && c.unknown.axis == *name)
        {
            let w = 1.0 / (c.sigma * c.sigma);
            sw += w;
            swx += w * c.estimate;
        }
        let (mean, sd) = (swx / sw, 1.0 / sw.sqrt());
        println!(
            "drift rate about {name}: {mean:+.3} ± {sd:.3} deg/h (injected {:+.1})",
            DRIFT[axis]
        );
        assert!((mean - DRIFT[axis]).abs() <= 3.0 * sd);
    }
    // (b) Every system estimate within 3σ of the truth in the model's terms, or (for the quantities
    // with an acceptance tolerance) within that tolerance: the boresight truth here carries the
    // strips' mean body-frame INS offset to first order (β, computed at each strip's middle), and the
    // cluster σ of the rotation about the scan axis (0.0003°) is about a tenth of the 0.002° tolerance.
    let tolerance = |name: &str| -> f64 {
        if name.starts_with("boresight") {
            0.002
        } else if name.starts_with("range_bias") || name.starts_with("lever_arm") {
            0.01
        } else {
            0.0
        }
    };
    for e in &cal.estimates {
        let tr = truth_of(&e.members, true);
        println!(
            "{:45} error {:+.6} ({:+.2}σ)",
            e.name,
            e.estimate - tr,
            (e.estimate - tr) / e.sigma
        );
        assert!(
            (e.estimate - tr).abs() <= (3.0 * e.sigma).max(tolerance(&e.name)),
            "{}: {} vs {tr} ± {}",
            e.name,
            e.estimate,
            e.sigma
        );
    }
    // The acceptance tolerances where the design determines the quantity that well (3σ within
    // it), as in tests/default_scenario.rs: 0.002° for the rotations, 1 cm for range bias and the
    // cross-track lever arm.
    let mut checked = 0;
    for &(p, tol) in ACCEPTANCE.iter().filter(|(p, _)| *p != Param::LeverArmScannerX) {
        let e = cal
            .estimates
            .iter()
            .find(|x| x.members.iter().any(|(n, _)| *n == p))
            .unwrap();
        let tr = truth_of(&e.members, true);
        if 3.0 * e.sigma <= tol {
            assert!((e.estimate - tr).abs() <= tol, "{}: {} vs {tr}", e.name, e.estimate);
            checked += 1;
        } else {
            println!(
                "{}: σ {:.4} is above tol/3 here; error {:+.4}",
                e.name,
                e.sigma,
                e.estimate - tr
            );
        }
    }
    assert!(checked >= 2, "only {checked} tolerances checked");
    // The strips brought together to the floor: within 10 % of what the true system and corrections
    // give (the remaining differences are the navigation noise, which no model removes).
    assert!(
        after.height.rms <= 1.1 * ideal.height.rms,
        "{} vs floor {}",
        after.height.rms,
        ideal.height.rms
    );
}

#[test]
fn a_per_strip_ins_offset_beside_an_along_track_lever_arm_is_reported() {
    // Per-strip INS offsets include each strip's rotation about its cross-track axis, an along-track
    // shift of that strip (height × angle over flat ground); the along-track lever arm is such a
    // shift too (with the sign of the heading). The design cannot separate them: it must say so.
    let d = simulate();
    let err = run(d, &format!("{PARAMS},lever_arm_scanner.x"), Some(MODEL)).unwrap_err();
    println!("{err}");
    match err {
        CalibError::Unobservable { directions, .. } => {
            assert!(directions.iter().any(|dir| {
                dir.parameters.iter().any(|(n, _)| n.contains("lever_arm_scanner.x"))
                    && dir.parameters.iter().any(|(n, _)| n.starts_with("strip"))
            }));
        }
        other => panic!("expected Unobservable, got {other}"),
    }
}

#[test]
fn the_corrected_trajectory_reproduces_the_corrected_points() {
    // docs/calibration.md: the per-strip corrections are applied by writing a corrected trajectory
    // (R_NG ← D R_NG, t_W ← t_W + R_GW g) that the calibrated system georeferences as usual. Check it
    // against the model's own corrected points (Survey::point with the corrections) with large corrections: the two
    // differ by the turn of the local level over the shift (1.6·10⁻⁸ rad per 10 cm, 0.05 mm at 1 km
    // for 3 m) and the interpolation of a correction linear in time between 200 Hz samples (exact for
    // positions, second order for attitude): 1 mm is ample and far below any correction's effect.
    use alscal_calib::report::corrected_trajectory;
    use alscal_calib::TimeVaryingResult;
    use alscal_model::georef::Georeferencer;
    let d = simulate();
    let times: Vec<f64> = d.survey.measurements.iter().map(|m| m.time).collect();
    let req = TvRequest::parse("ins_attitude:linear,gnss_bias:linear", "linear", 10.0).unwrap();
    let mut model = TvModel::new(req, &times, &d.survey.strips, &d.survey.trajectory).unwrap();
    for (i, c) in model.coefficients.iter_mut().enumerate() {
        // Offsets up to 0.3° and 3 m, rates up to 20 °/h and 50 m/h, varied per coefficient.
        *c = [0.3, 20.0, -2.0, 50.0, 0.1, -10.0, 3.0, -30.0][i % 8] * if i % 3 == 0 { -1.0 } else { 1.0 };
    }
    let n = model.len();
    let tv = TimeVaryingResult {
        terms: Vec::new(),
        strips: model.strips.clone(),
        constraints: Vec::new(),
        coefficients: Vec::new(),
        max_abs_correlation_with_system: 0.0,
        covariance_source: "formal",
        covariance: vec![0.0; n * n],
        model: model.clone(),
    };
    let system = &d.sim.nominal_system;
    let samples = corrected_trajectory(d.survey.trajectory.samples(), &tv, 0.0);
    let corrected = Trajectory::new(samples).unwrap();
    let geo = Georeferencer::new(system);
    let mut worst = 0.0f64;
    let mut moved = 0.0f64;
    let mut hint = 0;
    for i in (0..d.survey.len()).step_by(997) {
        let a = d.survey.point(&geo, Some(&model), i, &mut hint);
        let plain = d.survey.point(&geo, None, i, &mut hint);
        let p = geo.point(&corrected, &d.survey.measurements[i]).unwrap();
        let b = d.survey.frame.to_local(&p);
        worst = worst.max((a - b).norm());
        moved = moved.max((a - plain).norm());
    }
    println!("largest difference {worst:.2e} m for corrections moving points by up to {moved:.2} m");
    assert!(moved > 1.0);
    assert!(worst < 1e-3, "{worst}");
}

#[test]
fn per_strip_corrections_with_a_navigation_model_warn_that_their_sigma_is_not_validated() {
    // The sandwich covariance's navigation term is checked by Monte Carlo for the constant model
    // only; with per-strip corrections a ten-seed Monte Carlo found errors up to 5 σ
    // (docs/calibration.md, Limits). The result must say so, and only then.
    use alscal_formats::navnoise::{GaussMarkov, NavigationNoise};
    let d = simulate();
    let settings = Settings {
        navigation: Some(NavigationNoise {
            gnss: Some(GaussMarkov {
                sigma: [0.02, 0.02, 0.03],
                correlation_time: 1200.0,
                white: [0.0; 3],
                white_rate: 0.0,
            }),
            ins: None,
        }),
        ..Settings::default()
    };
    let req = TvRequest::parse(MODEL, "linear", 10.0).unwrap();
    let with_model = calibrate(
        &d.survey,
        &d.sim.nominal_system,
        &ParamChoice::parse(PARAMS).unwrap(),
        Some(&req),
        &[],
        &settings,
    )
    .unwrap();
    let flagged = |c: &Calibration| c.warnings.iter().any(|w| w.contains("are not validated"));
    assert!(flagged(&with_model), "{:?}", with_model.warnings);
    let without = run(d, PARAMS, Some(MODEL)).unwrap();
    assert!(!flagged(&without), "{:?}", without.warnings);
}
