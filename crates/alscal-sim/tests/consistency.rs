//! The simulator's contract: with noise and time-varying errors off, the measurements, the
//! truth-rate navigation trajectory and the truth system reproduce the true points (1 mm); the
//! true points lie on the scene; the same seed gives the same bytes whatever the thread count.

use alscal_model::frames::{Ecef, Vector};
use alscal_model::geodesy::ecef_to_geodetic;
use alscal_model::georef::{Georeferencer, Measurement};
use alscal_model::trajectory::Trajectory;
use alscal_sim::scenario::{NoiseConfig, Reference};
use alscal_sim::scene::FaceKind;
use alscal_sim::simulate::SurfaceClass;
use alscal_sim::{PulseRecord, Scenario, Simulation};
use nalgebra::Vector3;

/// A small survey: two 100 m strips in opposite directions and a cross strip at another
/// height, over hills with 12 buildings, every constant error non-zero (about 35,000 pulses:
/// the suite runs in debug builds).
fn small() -> Scenario {
    let mut s = Scenario::default();
    s.flight.speed = 100.0;
    s.flight.area.length = 100.0;
    s.flight.area.width = 80.0;
    s.flight.height = 250.0;
    s.flight.area.cross_height = Some(350.0);
    s.flight.run_in = 100.0;
    s.buildings.count = 12;
    s.buildings.area = [160.0, 160.0];
    s.scanner.pulse_rate = 10_000.0;
    s.noise = NoiseConfig::default();
    s
}

fn run(s: &Scenario) -> (Simulation, Vec<PulseRecord>) {
    let sim = Simulation::prepare(s).unwrap();
    let mut records = Vec::new();
    let summary = sim.run(&mut records, &mut |_| {}).unwrap();
    assert_eq!(summary.hits as usize, records.len());
    assert_eq!(summary.pulses, summary.hits + summary.misses);
    (sim, records)
}

fn worst_error(traj: &Trajectory, sim: &Simulation, records: &[PulseRecord]) -> f64 {
    let g = Georeferencer::new(&sim.truth_system);
    let mut hint = 0;
    records
        .iter()
        .map(|r| {
            let p = g
                .point_hinted(
                    traj,
                    &Measurement {
                        time: r.time,
                        range: r.range,
                        scan_angle: r.scan_angle,
                        along_angle: r.along_angle,
                    },
                    &mut hint,
                )
                .unwrap();
            (p.v - Vector3::from(r.truth)).norm()
        })
        .fold(0.0, f64::max)
}

#[test]
fn measurements_truth_trajectory_and_truth_system_reproduce_the_truth() {
    for reference in [Reference::Imu, Reference::Antenna] {
        let mut s = small();
        s.system.reference = reference;
        let (sim, records) = run(&s);
        assert!(records.len() > 20_000, "{}", records.len());
        let traj = Trajectory::new(sim.navigation.truth_rate.clone().unwrap()).unwrap();
        let worst = worst_error(&traj, &sim, &records);
        // The inversion is exact; what remains is rounding (µm). 1 mm is the contract.
        assert!(worst < 1e-3, "{reference:?}: worst consistency error {worst} m");
        eprintln!(
            "{reference:?}: worst consistency error {:.3e} m over {} returns",
            worst,
            records.len()
        );
    }
}

#[test]
fn a_palmer_scanner_is_consistent_and_sees_each_point_forward_and_backward() {
    // The conical (elliptical) pattern: every pulse has an along-track angle β, which the
    // measurements carry; with it, the truth system reproduces the true points as for a planar
    // scanner. The scan-plane tilt (an error of β) and the boresight act on the cone as well.
    for reference in [Reference::Imu, Reference::Antenna] {
        let mut s = small();
        s.system.reference = reference;
        s.scanner.pattern = alscal_sim::scenario::ScanPattern::Palmer;
        s.scanner.fov = 40.0;
        s.scanner.along_fov = 28.0;
        s.scanner.scan_rate = 20.0;
        let (sim, records) = run(&s);
        assert!(records.len() > 20_000, "{}", records.len());
        let traj = Trajectory::new(sim.navigation.truth_rate.clone().unwrap()).unwrap();
        let worst = worst_error(&traj, &sim, &records);
        // As above: the inversion is exact, 1 mm is the contract.
        assert!(worst < 1e-3, "{reference:?}: Palmer worst consistency error {worst} m");
        // The recorded along-track angles span the cone: ±14° (the 28° along-track field of view).
        let (lo, hi) = records.iter().fold((f64::MAX, f64::MIN), |(lo, hi), r| {
            (lo.min(r.along_angle), hi.max(r.along_angle))
        });
        let half = 14f64.to_radians();
        // Within 0.2° of the edge: the 10 kHz pulses sample the 20 Hz ellipse every 0.72°.
        assert!(
            (hi - half).abs() < 0.2f64.to_radians() && (lo + half).abs() < 0.2f64.to_radians(),
            "{lo} {hi}"
        );
        let forward = records.iter().filter(|r| r.along_angle > 0.0).count() as f64 / records.len() as f64;
        assert!((forward - 0.5).abs() < 0.05, "forward share {forward}");
        eprintln!(
            "{reference:?} Palmer: worst consistency error {worst:.3e} m over {} returns, β {:.2}..{:.2}°",
            records.len(),
            lo.to_degrees(),
            hi.to_degrees()
        );
    }
}

#[test]
fn large_errors_and_a_rotated_mounting_are_inverted_exactly_too() {
    // Errors far beyond calibration size (0.5° boresight, 2 ms clock offset, 1 m GNSS bias, 500 ppm)
    // and a mounting with every angle non-zero: any first-order shortcut in the inversion would
    // show as centimetres to metres here.
    let mut s = small();
    s.system.reference = Reference::Antenna;
    s.system.mounting = [1.5, -2.0, 3.0];
    s.errors = alscal_sim::scenario::ErrorsConfig::default_scenario();
    let e = &mut s.errors.0;
    use alscal_model::params::Param;
    e[Param::BoresightRoll] = 0.5;
    e[Param::BoresightPitch] = -0.4;
    e[Param::BoresightYaw] = 0.6;
    e[Param::InsAttitudeD] = 0.2;
    e[Param::TimeOffset] = 0.002;
    e[Param::GnssBiasD] = 1.0;
    e[Param::RangeScalePpm] = 500.0;
    e[Param::ScanAngleScalePpm] = -800.0;
    e[Param::ScanPlaneTilt] = 0.1;
    let (sim, records) = run(&s);
    let traj = Trajectory::new(sim.navigation.truth_rate.clone().unwrap()).unwrap();
    let worst = worst_error(&traj, &sim, &records);
    assert!(worst < 1e-3, "worst consistency error {worst} m");
    eprintln!(
        "large errors: worst consistency error {worst:.3e} m over {} returns",
        records.len()
    );
}

#[test]
fn recorded_trajectory_at_the_truth_rate_reproduces_the_truth_and_sparser_rates_show_interpolation_error() {
    let mut s = small();
    s.navigation.ins_rate = s.navigation.truth_rate;
    let (sim, records) = run(&s);
    let worst = worst_error(&sim.navigation.recorded, &sim, &records);
    assert!(worst < 1e-3, "recorded at truth rate: {worst} m");
    // At 2 Hz GNSS positions (seed section 2.2) the interpolation error appears: it is the only
    // difference, so it must be well above rounding and below the turbulence's metres.
    let mut s = small();
    s.navigation.position_source = alscal_sim::scenario::PositionSource::Gnss;
    let (sim, records) = run(&s);
    let worst = worst_error(&sim.navigation.recorded, &sim, &records);
    eprintln!("2 Hz GNSS positions: worst interpolation error {worst:.4} m");
    assert!(worst > 1e-3 && worst < 2.0, "{worst}");
}

#[test]
fn true_points_lie_on_the_dem_and_on_roof_planes() {
    let (sim, records) = run(&small());
    let mut worst_dem: f64 = 0.0;
    let mut worst_roof: f64 = 0.0;
    let (mut ground, mut roofs) = (0, 0);
    for r in &records {
        let p = Vector3::from(r.truth);
        match r.surface {
            SurfaceClass::Ground => {
                ground += 1;
                let g = ecef_to_geodetic(&Vector::<Ecef>::from_raw(p));
                let h = sim.scene.terrain.height(g.lat, g.lon).unwrap();
                worst_dem = worst_dem.max((g.height - h).abs());
            }
            SurfaceClass::Roof => {
                roofs += 1;
                let b = r.building.unwrap();
                let local = sim.scene.frame.to_local(&p);
                let d = sim
                    .scene
                    .faces
                    .iter()
                    .filter(|f| f.building == b && f.kind == FaceKind::Roof)
                    .map(|f| (f.normal.dot(&local) - f.offset).abs())
                    .fold(f64::INFINITY, f64::min);
                worst_roof = worst_roof.max(d);
            }
            SurfaceClass::Wall => {}
        }
    }
    assert!(ground > 10_000 && roofs > 500, "{ground} {roofs}");
    assert!(worst_dem < 1e-3, "worst |h − DEM| {worst_dem} m");
    assert!(worst_roof < 1e-3, "worst roof-plane distance {worst_roof} m");
}

fn digest(records: &[PulseRecord]) -> u64 {
    // FNV-1a over every field's bytes.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |b: &[u8]| {
        for x in b {
            h ^= *x as u64;
            h = h.wrapping_mul(0x100_0000_01b3);
        }
    };
    for r in records {
        for v in [r.time, r.range, r.scan_angle, r.incidence]
            .iter()
            .chain(r.truth.iter())
            .chain(r.observed.iter())
        {
            eat(&v.to_le_bytes());
        }
        eat(&r.strip.to_le_bytes());
    }
    h
}

#[test]
fn same_seed_same_bytes_whatever_the_thread_count() {
    let mut s = small();
    s.noise = NoiseConfig::default_scenario();
    s.scanner.divergence = 0.5;
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let (_, a) = one.install(|| run(&s));
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let (_, b) = two.install(|| run(&s));
    assert_eq!(a.len(), b.len());
    assert_eq!(digest(&a), digest(&b));
    s.seed += 1;
    let (_, c) = run(&s);
    assert_ne!(digest(&a), digest(&c));
}
