//! End-to-end calibration of 5 million points with 10 system parameters (the target: 60 s or less
//! on a 2-core machine, docs/validation/performance.md). Prints the time of each stage; the survey
//! is generated first (not timed) and written to files, then read, calibrated and reported as
//! `alscal calibrate` does.
//!
//! `cargo bench -p alscal-calib --bench calibrate_5m` (set `ALSCAL_BENCH_PULSES` to change the size).

use alscal_calib::stats::discrepancies;
use alscal_calib::synthetic::{building_grid, Ground, Scene, SyntheticSurvey};
use alscal_calib::{calibrate, Settings};
use alscal_calib::{ParamChoice, Survey};
use alscal_formats::measurements::{Columns, MeasurementReader, MeasurementRecord, MeasurementWriter};
use alscal_formats::system::write_system;
use alscal_formats::trajectory::{read_trajectory, write_trajectory_csv};
use alscal_model::prelude::*;
use std::time::Instant;

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return; // `cargo bench -- --list` / `cargo test --benches`
    }
    let target: f64 = std::env::var("ALSCAL_BENCH_PULSES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5.0e6);
    let mut truth = SystemModel::default();
    for (p, v) in [
        (Param::BoresightRoll, 0.2),
        (Param::BoresightPitch, -0.15),
        (Param::BoresightYaw, 0.25),
        (Param::LeverArmScannerX, 0.05),
        (Param::LeverArmScannerY, -0.08),
        (Param::RangeBias, 0.05),
        (Param::ScanAngleOffset, 0.03),
    ] {
        truth.errors[p] = v;
    }
    // Five strips of 1.2 km at 600 m; the pulse rate gives the requested number of returns.
    let length = 1200.0;
    let rate = target / (5.0 * length / 60.0) * 1.02;
    let s = SyntheticSurvey {
        strips: SyntheticSurvey::standard_flight(600.0, length, rate),
        scene: Scene {
            ground: Ground::Plane { ge: 0.01, gn: 0.0 },
            buildings: building_grid(1600.0, 50.0, 1),
        },
        truth,
        range_noise: 0.02,
        angle_noise: 0.001,
        attitude_oscillation: (1.0, 0.5),
        seed: 1,
    };
    let t = Instant::now();
    let d = s.generate();
    println!(
        "generated {} returns in {:.1} s (not timed)",
        d.measurements.len(),
        t.elapsed().as_secs_f64()
    );
    let dir = tempfile::tempdir().expect("temp dir");
    let traj_path = dir.path().join("trajectory.csv");
    let meas_path = dir.path().join("measurements.alsm");
    let sys_path = dir.path().join("system.toml");
    write_trajectory_csv(&traj_path, d.trajectory.samples()).unwrap();
    let mut w = MeasurementWriter::create(
        &meas_path,
        Columns {
            strip: true,
            ..Columns::default()
        },
    )
    .unwrap();
    let recs: Vec<MeasurementRecord> = d
        .measurements
        .iter()
        .zip(&d.strips)
        .map(|(m, s)| MeasurementRecord {
            time: m.time,
            range: m.range,
            scan_angle_deg: m.scan_angle.to_degrees(),
            strip: *s,
            ..Default::default()
        })
        .collect();
    w.write(&recs).unwrap();
    w.finish().unwrap();
    let nominal = SystemModel::default();
    write_system(&sys_path, &nominal).unwrap();
    drop((d, recs));

    let t0 = Instant::now();
    let trajectory = read_trajectory(&traj_path).unwrap();
    let mut reader = MeasurementReader::open(&meas_path).unwrap();
    let (mut ms, mut strips, mut chunk) = (Vec::new(), Vec::new(), Vec::new());
    while reader.next_chunk(&mut chunk, 1 << 17).unwrap() > 0 {
        for r in &chunk {
            ms.push(r.measurement());
            strips.push(r.strip);
        }
        chunk.clear();
    }
    let system = alscal_formats::system::read_system(&sys_path).unwrap();
    let survey = Survey::new(trajectory, ms, strips, &system).unwrap();
    let t_read = t0.elapsed().as_secs_f64();
    let params = "boresight,range_bias,lever_arm_scanner.x,lever_arm_scanner.y,range_scale_ppm,ins_attitude.n,ins_attitude.e,scan_angle_scale_ppm";
    let cal = calibrate(
        &survey,
        &system,
        &ParamChoice::parse(params).unwrap(),
        None,
        &[],
        &Settings::default(),
    )
    .unwrap();
    let t_cal = t0.elapsed().as_secs_f64() - t_read;
    let before = discrepancies(&survey, &system, None, &cal.patch_set, &[]);
    let after = discrepancies(&survey, &cal.system, None, &cal.patch_set, &[]);
    let doc = alscal_calib::report::CalibrationDocument {
        tool: "bench",
        params: params.into(),
        navigation_noise: None,
        calibration: &cal,
        before: &before,
        after: &after,
    };
    std::fs::write(
        dir.path().join("calibration.json"),
        serde_json::to_string_pretty(&doc).unwrap(),
    )
    .unwrap();
    std::fs::write(dir.path().join("report.html"), alscal_calib::report::html(&doc)).unwrap();
    write_system(dir.path().join("system.calibrated.toml"), &cal.system).unwrap();
    let total = t0.elapsed().as_secs_f64();
    println!(
        "calibrate_5m: {} points, {} parameters, {} observations, {} iterations: read {:.1} s, adjust {:.1} s, \
         total end to end {:.1} s ({:.2} M points/s); height RMS {:.4} -> {:.4} m",
        survey.len(),
        cal.estimates.len(),
        cal.observations,
        cal.iterations.len(),
        t_read,
        t_cal,
        total,
        survey.len() as f64 / total / 1e6,
        before.height.rms,
        after.height.rms
    );
}
