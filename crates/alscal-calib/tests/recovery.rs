//! Calibration against known truth: synthetic surveys (ray-cast exactly with the true system,
//! `alscal_calib::synthetic`, independent of the adjustment) with injected errors of an
//! uncalibrated installation (boresight 0.12–0.28°, scanner lever arm 4–8 cm, range bias 5 cm,
//! scan-angle offset 0.03°), two different scenes and flight plans, and an unobservable design.

use alscal_calib::error::CalibError;
use alscal_calib::stats::discrepancies;
use alscal_calib::synthetic::{building_grid, Building, Ground, Scene, SyntheticSurvey};
use alscal_calib::tolerance::ACCEPTANCE;
use alscal_calib::{calibrate, Calibration, Estimate, Settings};
use alscal_calib::{ParamChoice, Survey};
use alscal_design::NominalStrip;
use alscal_model::prelude::*;

fn truth_of(e: &Estimate, truth: &SystemModel) -> f64 {
    e.members.iter().map(|(n, c)| c * truth.errors[*n]).sum()
}

fn estimate_with(cal: &Calibration, p: Param) -> &Estimate {
    cal.estimates
        .iter()
        .find(|e| e.members.iter().any(|(n, _)| *n == p))
        .unwrap_or_else(|| {
            panic!(
                "{p} not estimated: {:?}",
                cal.estimates.iter().map(|e| &e.name).collect::<Vec<_>>()
            )
        })
}

fn run(s: &SyntheticSurvey, start: &SystemModel, params: &str) -> (Survey, Result<Calibration, CalibError>) {
    let d = s.generate();
    let survey = Survey::new(d.trajectory, d.measurements, d.strips, start).unwrap();
    let cal = calibrate(
        &survey,
        start,
        &ParamChoice::parse(params).unwrap(),
        None,
        &[],
        &Settings::default(),
    );
    (survey, cal)
}

/// Checks every estimate against the truth (3σ) and prints the table.
fn check_within_3_sigma(cal: &Calibration, truth: &SystemModel) {
    for e in &cal.estimates {
        let t = truth_of(e, truth);
        println!(
            "{:45} est {:+.6} ± {:.6} truth {:+.6} ({:+.2}σ)",
            e.name,
            e.estimate,
            e.sigma,
            t,
            (e.estimate - t) / e.sigma
        );
    }
    for e in &cal.estimates {
        let t = truth_of(e, truth);
        assert!(e.sigma.is_finite() && e.sigma > 0.0, "{}: σ {}", e.name, e.sigma);
        assert!(
            (e.estimate - t).abs() <= 3.0 * e.sigma,
            "{}: estimate {} truth {} σ {}",
            e.name,
            e.estimate,
            t,
            e.sigma
        );
    }
}

/// The acceptance tolerances (`alscal_calib::tolerance`) on the combined rotations, range bias and
/// horizontal lever arms, and the strip-to-strip height RMS at the noise level.
fn check_acceptance_tolerances(survey: &Survey, cal: &Calibration, truth: &SystemModel, start: &SystemModel) {
    for (p, tol) in ACCEPTANCE {
        let e = estimate_with(cal, p);
        let t = truth_of(e, truth);
        assert!(
            (e.estimate - t).abs() <= tol,
            "{}: {} vs truth {} (tolerance {tol})",
            e.name,
            e.estimate,
            t
        );
    }
    let set = &cal.patch_set;
    let before = discrepancies(survey, start, None, set, &[]);
    let after = discrepancies(survey, &cal.system, None, set, &[]);
    let ideal = discrepancies(survey, truth, None, set, &[]);
    println!(
        "height RMS before {:.4} after {:.4} with the true system {:.4}; noise {:.4}; planimetric pair RMS before {:.4} after {:.4}",
        before.height.rms, after.height.rms, ideal.height.rms, after.noise_rms, before.planimetric_rms, after.planimetric_rms
    );
    // "Down to the noise level": within 5 % of what the true system gives on the same pulses (the
    // noise of the points and of the fitted planes; 5 % allows the estimates' own uncertainty).
    assert!(
        after.height.rms <= 1.05 * ideal.height.rms,
        "{} vs {}",
        after.height.rms,
        ideal.height.rms
    );
    assert!(before.height.rms > 5.0 * after.height.rms);
}

fn injected() -> SystemModel {
    let mut t = SystemModel::default();
    t.errors[Param::BoresightRoll] = 0.2;
    t.errors[Param::BoresightPitch] = -0.15;
    t.errors[Param::BoresightYaw] = 0.25;
    t.errors[Param::LeverArmScannerX] = 0.05;
    t.errors[Param::LeverArmScannerY] = -0.08;
    t.errors[Param::LeverArmScannerZ] = 0.04;
    t.errors[Param::RangeBias] = 0.05;
    t.errors[Param::ScanAngleOffset] = 0.03;
    t
}

#[test]
fn auto_calibration_recovers_injected_errors_over_flat_ground_and_gable_roofs() {
    let truth = injected();
    let s = SyntheticSurvey {
        strips: SyntheticSurvey::standard_flight(500.0, 600.0, 10_000.0),
        scene: Scene {
            ground: Ground::Plane { ge: 0.0, gn: 0.0 },
            buildings: building_grid(900.0, 45.0, 7),
        },
        truth: truth.clone(),
        range_noise: 0.02,
        angle_noise: 0.001,
        attitude_oscillation: (1.0, 0.5),
        seed: 42,
    };
    let start = SystemModel::default();
    let (survey, cal) = run(&s, &start, "auto");
    let cal = cal.unwrap();
    assert!(cal.converged, "{:?}", cal.warnings);
    // docs/model.md section 7: the identical pairs are one estimate each, never split.
    let names: Vec<&str> = cal.estimates.iter().map(|e| e.name.as_str()).collect();
    assert!(names.contains(&"boresight.roll-scan_angle_offset"), "{names:?}");
    assert!(names.contains(&"boresight.pitch+scan_plane_tilt"), "{names:?}");
    assert!(names.contains(&"lever_arm_scanner.x-lever_arm_antenna.x"), "{names:?}");
    assert!(!names.contains(&"scan_angle_offset"));
    // Level flight with 1° of roll: yaw and the INS heading error are one rotation here.
    assert!(names.contains(&"boresight.yaw+ins_attitude.d"), "{names:?}");
    // Not determinable from strips alone: left out, with reasons.
    let sel = cal.selection.as_ref().unwrap();
    assert!(sel.excluded.iter().any(|e| e.name == "gnss_bias_ned.d"));
    assert!(sel.excluded.iter().all(|e| !e.reason.is_empty()));
    check_within_3_sigma(&cal, &truth);
    check_acceptance_tolerances(&survey, &cal, &truth, &start);
}

#[test]
fn listed_parameters_are_recovered_over_faceted_terrain_with_another_flight_plan() {
    // Another terrain (tilted facets of up to 12 % with break lines), sparser buildings in other
    // orientations, a lower flight (350 m) in a cross pattern with a second altitude, other errors,
    // and a non-zero scan-plane tilt; the starting system is not zero either.
    let mut truth = SystemModel::default();
    truth.errors[Param::BoresightRoll] = -0.12;
    truth.errors[Param::BoresightPitch] = 0.28;
    truth.errors[Param::BoresightYaw] = -0.18;
    truth.errors[Param::LeverArmScannerX] = -0.07;
    truth.errors[Param::LeverArmScannerY] = 0.04;
    truth.errors[Param::RangeBias] = 0.05;
    truth.errors[Param::ScanAngleOffset] = -0.03;
    truth.errors[Param::ScanPlaneTilt] = 0.02;
    let base = NominalStrip {
        flying_height: 350.0,
        length: 500.0,
        pulse_rate: 8_000.0,
        scan_rate: 30.0,
        fov: 50.0,
        lat: -33.9,
        lon: 18.4,
        ground_height: 120.0,
        ..Default::default()
    };
    let strips = vec![
        NominalStrip {
            heading: 60.0,
            cross_offset: -80.0,
            ..base
        },
        NominalStrip {
            heading: 240.0,
            cross_offset: 80.0,
            ..base
        },
        NominalStrip { heading: 150.0, ..base },
        NominalStrip {
            heading: 330.0,
            cross_offset: 60.0,
            ..base
        },
        NominalStrip {
            heading: 60.0,
            flying_height: 700.0,
            ..base
        },
    ];
    let buildings: Vec<Building> = building_grid(600.0, 70.0, 11)
        .into_iter()
        .map(|mut b| {
            b.azimuth += 20.0;
            b
        })
        .collect();
    let s = SyntheticSurvey {
        strips,
        scene: Scene {
            ground: Ground::Facets {
                cell: 60.0,
                max_gradient: 0.12,
                seed: 5,
            },
            buildings,
        },
        truth: truth.clone(),
        range_noise: 0.015,
        angle_noise: 0.001,
        attitude_oscillation: (2.0, 1.0),
        seed: 7,
    };
    let mut start = SystemModel::default();
    start.errors[Param::BoresightRoll] = 0.05;
    start.errors[Param::LeverArmScannerY] = 0.02;
    let (survey, cal) = run(
        &s,
        &start,
        "boresight,range_bias,scan_angle_offset,scan_plane_tilt,lever_arm_scanner.x,lever_arm_scanner.y",
    );
    let cal = cal.unwrap();
    assert!(cal.converged, "{:?}", cal.warnings);
    assert_eq!(
        cal.estimates.len(),
        6,
        "roll/offset and pitch/tilt are one parameter each"
    );
    check_within_3_sigma(&cal, &truth);
    check_acceptance_tolerances(&survey, &cal, &truth, &start);
    // The combined parameter's estimate went to the first member asked for; the other kept its
    // starting value (no invented split).
    assert_eq!(
        cal.system.errors[Param::ScanAngleOffset],
        start.errors[Param::ScanAngleOffset]
    );
}

#[test]
fn flat_ground_flown_in_one_direction_is_reported_unobservable() {
    let truth = injected();
    let base = NominalStrip {
        flying_height: 500.0,
        length: 400.0,
        pulse_rate: 5_000.0,
        scan_rate: 25.0,
        ..Default::default()
    };
    let s = SyntheticSurvey {
        strips: vec![
            NominalStrip {
                cross_offset: -150.0,
                ..base
            },
            NominalStrip {
                cross_offset: 150.0,
                ..base
            },
        ],
        scene: Scene {
            ground: Ground::Plane { ge: 0.0, gn: 0.0 },
            buildings: Vec::new(),
        },
        truth,
        range_noise: 0.02,
        angle_noise: 0.001,
        attitude_oscillation: (0.0, 0.0),
        seed: 3,
    };
    let (_, cal) = run(&s, &SystemModel::default(), "boresight,range_bias");
    match cal {
        Err(CalibError::Unobservable { directions, advice }) => {
            let text: Vec<String> = directions.iter().map(|d| d.to_string()).collect();
            println!("{text:?}\n{advice}");
            // Over flat ground boresight pitch and yaw move points only horizontally: not seen.
            let named = |n: &str| {
                directions
                    .iter()
                    .any(|d| d.parameters.iter().any(|(m, _)| m.contains(n)))
            };
            assert!(named("boresight.pitch"), "{text:?}");
            assert!(named("boresight.yaw"), "{text:?}");
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(c) => panic!("solved an unobservable design: {:?}", c.estimates),
    }
}

#[test]
fn control_points_determine_the_vertical_gnss_bias_that_strips_cannot() {
    use alscal_calib::read_control;
    let mut truth = injected();
    truth.errors[Param::LeverArmScannerZ] = 0.0;
    truth.errors[Param::GnssBiasD] = 0.10;
    let s = SyntheticSurvey {
        strips: SyntheticSurvey::standard_flight(500.0, 500.0, 6_000.0),
        scene: Scene {
            ground: Ground::Plane { ge: 0.0, gn: 0.0 },
            buildings: building_grid(800.0, 60.0, 9),
        },
        truth: truth.clone(),
        range_noise: 0.02,
        angle_noise: 0.001,
        attitude_oscillation: (1.0, 0.5),
        seed: 11,
    };
    let d = s.generate();
    let start = SystemModel::default();
    // Control points on the open ground between the buildings (z = 0 in the scene frame), in ECEF.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("control.csv");
    let mut text = String::from("id,x,y,z,sigma\n");
    let mut n = 0;
    for i in -4..=4 {
        for j in -4..=4 {
            let (e, nn) = (i as f64 * 60.0 + 30.0, j as f64 * 60.0 + 30.0);
            if s.scene
                .buildings
                .iter()
                .any(|b| (b.east - e).hypot(b.north - nn) < 25.0)
            {
                continue;
            }
            let p = d.frame.to_ecef(&nalgebra::Vector3::new(e, nn, 0.0));
            text.push_str(&format!("cp{n},{:.4},{:.4},{:.4},0.02\n", p.v.x, p.v.y, p.v.z));
            n += 1;
        }
    }
    std::fs::write(&path, text).unwrap();
    let survey = Survey::new(d.trajectory, d.measurements, d.strips, &start).unwrap();
    let control = read_control(&path, "ecef", &survey.frame).unwrap();
    assert!(control.len() > 20);
    // Without control the vertical bias is absorbed by the planes: reported, not solved.
    let err = calibrate(
        &survey,
        &start,
        &ParamChoice::parse("boresight,gnss_bias_ned.d").unwrap(),
        None,
        &[],
        &Settings::default(),
    )
    .unwrap_err();
    assert!(matches!(err, CalibError::Unobservable { .. }), "{err}");
    assert!(err.to_string().contains("gnss_bias_ned.d"), "{err}");
    let cal = calibrate(
        &survey,
        &start,
        &ParamChoice::parse("boresight,range_bias,lever_arm_scanner.x,lever_arm_scanner.y,gnss_bias_ned.d").unwrap(),
        None,
        &control,
        &Settings::default(),
    )
    .unwrap();
    assert!(cal.control_targets > 20);
    check_within_3_sigma(&cal, &truth);
    let e = estimate_with(&cal, Param::GnssBiasD);
    assert!((e.estimate - 0.10).abs() < 0.01, "{}", e.estimate);
    let before = discrepancies(&survey, &start, None, &cal.patch_set, &control);
    let after = discrepancies(&survey, &cal.system, None, &cal.patch_set, &control);
    println!(
        "control residual RMS {:.4} -> {:.4} ({} residuals)",
        before.control_summary.rms, after.control_summary.rms, after.control_summary.count
    );
    // Before: the boresight tilt and the 10 cm bias (decimetres); after: the noise of a local plane
    // fit over some 40 points of 2 cm noise (a few mm), well below 2 cm.
    assert!(before.control_summary.rms > 0.08);
    assert!(after.control_summary.rms < 0.02);
}
