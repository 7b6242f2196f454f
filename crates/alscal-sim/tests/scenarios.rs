//! The default scenario is worth calibrating; a GeoTIFF DEM works; time-varying errors and noise
//! move the points by what they should; observed points show the injected errors.

use alscal_model::frames::{Ecef, Vector};
use alscal_model::geodesy::ecef_to_geodetic;
use alscal_model::georef::{Georeferencer, Measurement};
use alscal_model::trajectory::Trajectory;
use alscal_sim::scenario::{DriftModel, NoiseConfig, RoofKind, Scenario, TerrainKind};
use alscal_sim::simulate::SurfaceClass;
use alscal_sim::{PulseRecord, Simulation};
use nalgebra::Vector3;
use std::collections::BTreeSet;

#[test]
fn default_scenario_is_worth_calibrating() {
    let sim = Simulation::prepare(&Scenario::default()).unwrap();
    let strips = &sim.flight.strips;
    let parallel: Vec<_> = strips.iter().filter(|s| !s.strip.cross).collect();
    assert!(parallel.len() >= 4, "{}", parallel.len());
    // Both directions: some strips head north, some south.
    let dirs: BTreeSet<i64> = parallel
        .iter()
        .map(|s| s.strip.direction()[1].signum() as i64)
        .collect();
    assert_eq!(dirs.len(), 2);
    // Two altitudes, each flown in both directions (what separates the along-track lever arm from
    // boresight pitch: docs/model.md section 7).
    // (Ellipsoidal heights: above the mean ground under each strip, which varies by metres.)
    let (lo, hi) = parallel.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
        (a.min(s.strip.height), b.max(s.strip.height))
    });
    assert!(hi - lo > 500.0, "{lo} {hi}");
    for high in [false, true] {
        let at: Vec<_> = parallel
            .iter()
            .filter(|s| (s.strip.height > 0.5 * (lo + hi)) == high)
            .collect();
        assert!(at
            .iter()
            .all(|s| (s.strip.height - if high { hi } else { lo }).abs() < 50.0));
        let dirs: BTreeSet<i64> = at.iter().map(|s| s.strip.direction()[1].signum() as i64).collect();
        assert_eq!(dirs.len(), 2, "high {high}");
    }
    // Cross strips, both ways, at a third height.
    let cross: Vec<_> = strips.iter().filter(|s| s.strip.cross).collect();
    assert!(cross.len() >= 2);
    assert!(cross[0].strip.direction()[0] * cross[1].strip.direction()[0] < 0.0);
    assert!((cross[0].strip.height - parallel[0].strip.height).abs() > 100.0);
    // Neighbouring parallel strips overlap: spacing below the swath.
    let swath = 2.0 * 300.0 * 30f64.to_radians().tan();
    let spacing = (parallel[1].strip.start[0] - parallel[0].strip.start[0]).abs();
    assert!(spacing < swath * 0.9, "{spacing} {swath}");
    // 1 to 5 million pulses.
    let n = sim.pulse_slots();
    assert!((1_000_000..=5_000_000).contains(&n), "{n}");
    // Sloped roofs of several orientations.
    let sloped: Vec<_> = sim
        .scene
        .buildings
        .iter()
        .filter(|b| b.spec.roof != RoofKind::Flat)
        .collect();
    assert!(sloped.iter().any(|b| b.spec.roof == RoofKind::Gabled));
    assert!(sloped.iter().any(|b| b.spec.roof == RoofKind::Hipped));
    let orientations: BTreeSet<i64> = sloped.iter().map(|b| (b.spec.azimuth / 30.0) as i64).collect();
    assert!(orientations.len() >= 4, "{orientations:?}");
    // Every constant error is non-zero.
    assert!(sim.truth_system.errors.0.iter().all(|v| *v != 0.0));
}

fn small() -> Scenario {
    let mut s = Scenario::default();
    s.flight.speed = 100.0;
    s.flight.area.length = 100.0;
    s.flight.area.width = 60.0;
    s.flight.height = 250.0;
    s.flight.area.cross_strips = 0;
    s.flight.altitudes.clear();
    s.flight.run_in = 100.0;
    s.buildings.count = 6;
    s.buildings.area = [150.0, 150.0];
    s.scanner.pulse_rate = 10_000.0;
    s.noise = NoiseConfig::default();
    s
}

fn run(s: &Scenario) -> (Simulation, Vec<PulseRecord>) {
    let sim = Simulation::prepare(s).unwrap();
    let mut r = Vec::new();
    sim.run(&mut r, &mut |_| {}).unwrap();
    (sim, r)
}

fn errors_against_truth(sim: &Simulation, traj: &Trajectory, records: &[PulseRecord]) -> Vec<f64> {
    let g = Georeferencer::new(&sim.truth_system);
    records
        .iter()
        .map(|r| {
            let p = g
                .point(
                    traj,
                    &Measurement {
                        time: r.time,
                        range: r.range,
                        scan_angle: r.scan_angle,
                        along_angle: r.along_angle,
                    },
                )
                .unwrap();
            (p.v - Vector3::from(r.truth)).norm()
        })
        .collect()
}

#[test]
fn geotiff_dem_scene_hits_the_interpolated_dem() {
    let mut s = small();
    s.terrain.kind = TerrainKind::Geotiff;
    s.terrain.path = Some(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/dem/dem-hills.tiff").into());
    // Random buildings over an area larger than the DEM (2.6 × 2.2 km, with nodata): those outside
    // or on nodata are left out and counted, not an error.
    s.buildings.count = 60;
    s.buildings.area = [3600.0, 3200.0];
    let (sim, records) = run(&s);
    assert_eq!(sim.scene.buildings.len() + sim.buildings_skipped, 60);
    assert!(
        sim.buildings_skipped > 0 && !sim.scene.buildings.is_empty(),
        "{}",
        sim.buildings_skipped
    );
    // The origin defaults to the DEM's centre (README: origin −87.509, 39.432, 333 × 218 cells of ~9 m).
    let [lat, lon] = sim.scenario.terrain.origin.unwrap();
    assert!(
        (lat - 39.422).abs() < 0.01 && (lon + 87.494).abs() < 0.01,
        "{lat} {lon}"
    );
    assert!(records.len() > 10_000);
    let mut worst: f64 = 0.0;
    for r in records.iter().filter(|r| r.surface == SurfaceClass::Ground) {
        let g = ecef_to_geodetic(&Vector::<Ecef>::from_raw(Vector3::from(r.truth)));
        let h = sim.scene.terrain.height(g.lat, g.lon).unwrap();
        assert!((138.0..=168.5).contains(&h));
        worst = worst.max((g.height - h).abs());
    }
    assert!(worst < 1e-3, "{worst}");
}

#[test]
fn observed_points_show_the_injected_errors() {
    let (_, records) = run(&small());
    // Default errors: 0.05–0.08° boresight at 250 m is 0.2–0.35 m, plus lever arms, bias, range bias.
    let mean: f64 = records
        .iter()
        .map(|r| (Vector3::from(r.observed) - Vector3::from(r.truth)).norm())
        .sum::<f64>()
        / records.len() as f64;
    assert!(mean > 0.1 && mean < 2.0, "{mean}");
}

#[test]
fn linear_ins_drift_and_strip_gnss_bias_are_in_the_recorded_trajectory_only() {
    let mut s = small();
    s.navigation.ins_rate = s.navigation.truth_rate;
    s.time_varying.ins_drift = DriftModel::Linear;
    s.time_varying.ins_drift_rate = [0.0, 0.0, 36.0]; // 0.01°/s about down
    let (sim, records) = run(&s);
    // The truth-rate trajectory (constant errors only) is still consistent.
    let truth_nav = Trajectory::new(sim.navigation.truth_rate.clone().unwrap()).unwrap();
    assert!(errors_against_truth(&sim, &truth_nav, &records)
        .iter()
        .all(|e| *e < 1e-3));
    // Through the recorded trajectory, a yaw drift δ(t) = 0.01°/s · (t − t_strip) moves a point
    // at horizontal distance d from the nadir by about d · δ: check the strip's last pulses.
    let e = errors_against_truth(&sim, &sim.navigation.recorded, &records);
    let strip = &sim.flight.strips[0];
    let t0 = sim.flight.trajectory.span().0;
    let dt = sim.truth_system.errors.si(alscal_model::params::Param::TimeOffset);
    let late: Vec<(f64, f64, f64)> = records
        .iter()
        .zip(&e)
        .filter(|(r, _)| r.strip == strip.strip.id && r.time > strip.end_time - 0.1)
        .map(|(r, e)| {
            // Horizontal distance from the IMU (the rotation axis) to the point, and the drift
            // angle then: the first strip's drift runs from the start of the flight.
            let pose = sim.flight.trajectory.interpolate(r.time + dt).unwrap();
            let imu = alscal_model::geodesy::geodetic_to_ecef(&pose.position).v;
            let v = Vector3::from(r.truth) - imu;
            let (la, lo) = (pose.position.lat, pose.position.lon);
            let up = Vector3::new(la.cos() * lo.cos(), la.cos() * lo.sin(), la.sin()); // ellipsoid normal
            let delta = (0.01 * (r.time + dt - t0)).to_radians();
            ((v - up * v.dot(&up)).norm(), delta, *e)
        })
        .collect();
    for (d, delta, err) in &late {
        // A rotation δ about the local vertical through the IMU moves the point by 2 d sin(δ/2);
        // the vertical's tilt from the body's z (attitude) adds < 1 %.
        let expected = 2.0 * d * (0.5 * delta).sin();
        assert!((err - expected).abs() < 0.01 * expected + 1e-4, "{err} vs {expected}");
    }
    assert!(late.len() > 100);

    let mut s = small();
    s.navigation.ins_rate = s.navigation.truth_rate;
    s.time_varying.gnss_bias_per_strip = [0.0, 0.0, 0.2];
    let (sim, records) = run(&s);
    let e = errors_against_truth(&sim, &sim.navigation.recorded, &records);
    for (r, err) in records.iter().zip(&e) {
        let b = sim.navigation.strip_gnss_bias[(r.strip - 1) as usize];
        // A down bias moves every point of the strip by exactly |b| (a translation).
        assert!((err - b[2].abs()).abs() < 1e-4, "{err} vs {b:?}");
    }
    assert!(sim.navigation.strip_gnss_bias.iter().all(|b| b[2] != 0.0));
}

#[test]
fn random_walk_and_gauss_markov_drifts_and_noise_run_and_perturb() {
    for model in [DriftModel::RandomWalk, DriftModel::GaussMarkov] {
        let mut s = small();
        s.time_varying.ins_drift = model;
        s.time_varying.ins_drift_sigma = [0.05, 0.05, 0.05];
        s.time_varying.ins_drift_tau = 60.0;
        s.noise = NoiseConfig::default_scenario();
        let (sim, records) = run(&s);
        let e = errors_against_truth(&sim, &sim.navigation.recorded, &records);
        let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
        // Noise of centimetres plus drift: clearly above the noise-free consistency, below metres.
        assert!(rms > 0.01 && rms < 3.0, "{model:?} rms {rms}");
    }
}

#[test]
fn projected_utm_dem_scene_hits_the_interpolated_dem() {
    // The HELIOS++ Heidelberg DEM: UTM 32N, 25 m cells, 34–581 m.
    let mut s = small();
    s.terrain.kind = TerrainKind::Geotiff;
    s.terrain.path = Some(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/helios/dem_hd.tif").into());
    s.buildings.count = 3;
    let (sim, records) = run(&s);
    let [lat, lon] = sim.scenario.terrain.origin.unwrap();
    assert!((lat - 49.4).abs() < 0.2 && (lon - 8.7).abs() < 0.3, "{lat} {lon}");
    assert!(records.len() > 10_000);
    let mut worst: f64 = 0.0;
    for r in records.iter().filter(|r| r.surface == SurfaceClass::Ground) {
        let g = ecef_to_geodetic(&Vector::<Ecef>::from_raw(Vector3::from(r.truth)));
        let h = sim.scene.terrain.height(g.lat, g.lon).unwrap();
        worst = worst.max((g.height - h).abs());
    }
    assert!(worst < 1e-3, "{worst}");
}

#[test]
fn misses_are_counted_not_dropped_silently() {
    // 250 m above ground with a 60° field of view: slant ranges reach 289 m; a 270 m maximum
    // range loses the swath edges.
    let mut s = small();
    s.scanner.max_range = 270.0;
    let sim = Simulation::prepare(&s).unwrap();
    let mut records = Vec::new();
    let summary = sim.run(&mut records, &mut |_| {}).unwrap();
    assert!(summary.misses > 1000, "{}", summary.misses);
    assert_eq!(summary.pulses, summary.hits + summary.misses);
    assert_eq!(summary.hits as usize, records.len());
    assert!(records.iter().all(|r| r.range < 270.0));
    let per_strip: u64 = summary.strips.iter().map(|s| s.pulses - s.hits).sum();
    assert_eq!(per_strip, summary.misses);
}

#[test]
fn range_and_scan_angle_noise_have_the_configured_sigma() {
    // Only range noise: the truth-consistent georeferencing errs along the beam by the noise
    // (times 1 + s_r, 15 ppm): its RMS is σ within the sampling error (≈ 0.5 % for 20,000 returns).
    let mut s = small();
    s.noise.range = 0.05;
    let (sim, records) = run(&s);
    let traj = Trajectory::new(sim.navigation.truth_rate.clone().unwrap()).unwrap();
    let e = errors_against_truth(&sim, &traj, &records);
    let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
    assert!((rms / 0.05 - 1.0).abs() < 0.03, "range noise rms {rms}");
    // Only scan-angle noise: the point moves across the beam by ρ·δα.
    let mut s = small();
    s.noise.scan_angle = 0.01;
    let (sim, records) = run(&s);
    let traj = Trajectory::new(sim.navigation.truth_rate.clone().unwrap()).unwrap();
    let e = errors_against_truth(&sim, &traj, &records);
    let rms = (e.iter().zip(&records).map(|(x, r)| (x / r.range).powi(2)).sum::<f64>() / e.len() as f64).sqrt();
    assert!(
        (rms / 0.01f64.to_radians() - 1.0).abs() < 0.03,
        "scan angle noise rms {rms}"
    );
}

#[test]
fn gnss_position_noise_has_the_configured_sigma() {
    // Only GNSS noise, at 20 Hz, interpolated linearly: at a fraction f between two epochs the
    // error's variance is σ²((1 − f)² + f²), 2σ²/3 on average. With σ = 5 cm on each axis the
    // point errs by √(2/3 · 3) · 5 cm = 7.1 cm RMS. The strips last 2 s: about 40 epochs × 3
    // axes, so the sample RMS is within about 3 × 1/√(2 · 120) ≈ 20 % of it.
    let mut s = small();
    s.navigation.gnss_rate = 20.0;
    s.noise.gnss_position = [0.05, 0.05, 0.05];
    let (sim, records) = run(&s);
    let e = errors_against_truth(&sim, &sim.navigation.recorded, &records);
    let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
    let expected = (2.0f64 / 3.0 * 3.0).sqrt() * 0.05;
    eprintln!("GNSS noise rms {rms:.4} m, expected {expected:.4} m");
    assert!(
        (rms / expected - 1.0).abs() < 0.2,
        "GNSS noise rms {rms}, expected {expected}"
    );
}

#[test]
fn ins_attitude_noise_has_the_configured_sigma() {
    // Only roll noise, white at the 200 Hz INS epochs; between epochs the pulse sees the slerp of
    // two independent draws, variance 2σ²/3 on average. A roll error δ turns the beam (nearly
    // perpendicular to the roll axis) by δ, moving the point by ρ·δ: RMS(error/ρ) = √(2/3) σ.
    // About 2 s of strips at 200 Hz: 400 draws, sampling error ≈ 1/√800 ≈ 4 %.
    let mut s = small();
    s.noise.ins_attitude = [0.02, 0.0, 0.0];
    let (sim, records) = run(&s);
    let e = errors_against_truth(&sim, &sim.navigation.recorded, &records);
    let rms = (e.iter().zip(&records).map(|(x, r)| (x / r.range).powi(2)).sum::<f64>() / e.len() as f64).sqrt();
    let expected = (2.0f64 / 3.0).sqrt() * 0.02f64.to_radians();
    eprintln!("roll noise: rms {rms:.3e} rad, expected {expected:.3e}");
    assert!(
        (rms / expected - 1.0).abs() < 0.15,
        "roll noise rms {rms}, expected {expected}"
    );
}

#[test]
fn correlated_navigation_errors_are_gauss_markov_and_in_the_recorded_trajectory() {
    // Only the correlated parts: GNSS (σ 5 cm, τ 0.5 s, sampled at 20 Hz GNSS epochs) and an INS
    // heading tilt (σ 0.02°, τ 0.5 s). A first-order Gauss–Markov process has variance σ² and
    // lag-k correlation exp(−k Δt / τ). About 50 s of flight (a 3 km strip at 100 m/s and the
    // run-in), 100 correlation times per axis: the sample σ is within about 8 % of σ at one
    // standard error (10 Hz samples correlated 0.82), so 35 % is over four; the lag correlation
    // within 0.1 likewise.
    let mut s = small();
    s.flight.area.length = 3000.0;
    s.navigation.gnss_rate = 20.0;
    s.noise.gnss_position_correlated = [0.05, 0.05, 0.05];
    s.noise.gnss_correlation_time = 0.5;
    s.noise.ins_attitude_correlated = [0.0, 0.0, 0.02];
    s.noise.ins_correlation_time = 0.5;
    let sim = Simulation::prepare(&s).unwrap();
    let v = &sim.navigation.varying;
    assert!(v.len() > 200, "{}", v.len());
    let dt = v[1].time - v[0].time;
    let check = |x: &[f64], sigma: f64, what: &str| {
        let var = x.iter().map(|a| a * a).sum::<f64>() / x.len() as f64;
        let lag = x.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (x.len() - 1) as f64 / var;
        let expected_lag = (-dt / 0.5f64).exp();
        eprintln!(
            "{what}: σ {:.4} (expected {sigma:.4}), lag correlation {lag:.3} (expected {expected_lag:.3})",
            var.sqrt()
        );
        assert!((var.sqrt() / sigma - 1.0).abs() < 0.35, "{what}");
        assert!((lag - expected_lag).abs() < 0.1, "{what}");
    };
    for k in 0..3 {
        let x: Vec<f64> = v.iter().map(|e| e.gnss_bias[k]).collect();
        check(&x, 0.05, "GNSS");
    }
    let x: Vec<f64> = v.iter().map(|e| e.ins_attitude[2]).collect();
    check(&x, 0.02f64.to_radians(), "INS heading");
    // The recorded trajectory carries exactly these errors: against the truth-rate navigation
    // trajectory (constant errors only) its position differs by −Δ (north, east, down) and its
    // heading by −δ_D (a tilt about down, to first order at the few-degree attitudes here).
    let truth_nav = Trajectory::new(sim.navigation.truth_rate.clone().unwrap()).unwrap();
    let r = 6_378_137.0;
    for e in v.iter().step_by(7) {
        let a = sim.navigation.recorded.interpolate(e.time).unwrap();
        let b = truth_nav.interpolate(e.time).unwrap();
        let dn = (a.position.lat - b.position.lat) * r;
        let de = (a.position.lon - b.position.lon) * r * b.position.lat.cos();
        let dd = -(a.position.height - b.position.height);
        // 1 mm: the spherical metres-per-radian above are good to 0.7 % of a 0.2 m error.
        for (got, want) in [(dn, -e.gnss_bias[0]), (de, -e.gnss_bias[1]), (dd, -e.gnss_bias[2])] {
            assert!((got - want).abs() < 1e-3, "{got} vs {want}");
        }
        let ha = alscal_model::rotation::RollPitchYaw::from_matrix(&a.attitude.m).yaw;
        let hb = alscal_model::rotation::RollPitchYaw::from_matrix(&b.attitude.m).yaw;
        let dh = alscal_model::geodesy::wrap_pi(ha - hb);
        // 1e-6 rad: second-order terms of 0.06° tilts at a few degrees of roll and pitch.
        assert!((dh + e.ins_attitude[2]).abs() < 1e-6, "{dh} vs {}", e.ins_attitude[2]);
    }
}
