//! The multi-sensor equation against a second, independent implementation of docs/model.md
//! sections 3 and 4, written here from the text with different building blocks: rotations
//! from nalgebra's axis–angle constructor (not `rotation::rx/ry/rz`), attitude interpolation
//! by nalgebra's `UnitQuaternion::slerp` (not the crate's own), geodetic → ECEF and the NED
//! axes from the ellipsoid normal written out again.
//!
//! Random cases over what the model must handle: every error parameter non-zero, ranges 50 m–6 km,
//! scan angles ±75°, latitudes from the equator to 89°, headings crossing north, non-zero
//! lever arms and mounting, both trajectory references.

use alscal_model::prelude::*;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rot(axis: Vector3<f64>, deg: f64) -> Matrix3<f64> {
    Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), deg.to_radians()).into_inner()
}
/// Rz(yaw) Ry(pitch) Rx(roll), angles in degrees.
fn rpy(r: f64, p: f64, y: f64) -> Matrix3<f64> {
    rot(Vector3::z(), y) * rot(Vector3::y(), p) * rot(Vector3::x(), r)
}

fn ecef(lat_deg: f64, lon_deg: f64, h: f64) -> Vector3<f64> {
    let a = 6378137.0;
    let f = 1.0 / 298.257223563;
    let e2 = f * (2.0 - f);
    let (lat, lon) = (lat_deg.to_radians(), lon_deg.to_radians());
    let n = a / (1.0 - e2 * lat.sin().powi(2)).sqrt();
    Vector3::new(
        (n + h) * lat.cos() * lon.cos(),
        (n + h) * lat.cos() * lon.sin(),
        (n * (1.0 - e2) + h) * lat.sin(),
    )
}

/// NED → ECEF from the geometry: up is the ellipsoid normal, east is z × up, north is up × east.
fn ned_to_ecef(lat_deg: f64, lon_deg: f64) -> Matrix3<f64> {
    let (lat, lon) = (lat_deg.to_radians(), lon_deg.to_radians());
    let up = Vector3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin());
    let east = Vector3::z().cross(&up).normalize();
    let north = up.cross(&east);
    Matrix3::from_columns(&[north, east, -up])
}

struct Case {
    epochs: [(f64, f64, f64, f64, f64, f64, f64); 2], // time, lat, lon (deg), h, roll, pitch, heading (deg)
    mounting: [f64; 3],
    a_l: [f64; 3],
    a_g: [f64; 3],
    antenna: bool,
    e: ErrorParams,
    t: f64,
    range: f64,
    angle_deg: f64,
}

/// The reference: docs/model.md section 4's P*_W, evaluated directly.
fn reference(c: &Case) -> Vector3<f64> {
    let e = &c.e;
    let tq = c.t + e[Param::TimeOffset];
    let [a, b] = c.epochs;
    let u = (tq - a.0) / (b.0 - a.0);
    let lat = a.1 + u * (b.1 - a.1);
    let mut dlon = b.2 - a.2;
    if dlon > 180.0 {
        dlon -= 360.0;
    }
    if dlon < -180.0 {
        dlon += 360.0;
    }
    let lon = a.2 + u * dlon;
    let h = a.3 + u * (b.3 - a.3);
    let qa = UnitQuaternion::from_matrix(&rpy(a.4, a.5, a.6));
    let mut qb = UnitQuaternion::from_matrix(&rpy(b.4, b.5, b.6));
    if qa.coords.dot(&qb.coords) < 0.0 {
        qb = UnitQuaternion::new_unchecked(-qb.into_inner());
    }
    let r_ng = qa.slerp(&qb, u).to_rotation_matrix().into_inner();
    let r_gw = ned_to_ecef(lat, lon);
    let rho = c.range * (1.0 + e[Param::RangeScalePpm] * 1e-6) + e[Param::RangeBias];
    let alpha = c.angle_deg * (1.0 + e[Param::ScanAngleScalePpm] * 1e-6) + e[Param::ScanAngleOffset];
    let d = rot(Vector3::y(), e[Param::ScanPlaneTilt])
        * Vector3::new(0.0, alpha.to_radians().sin(), alpha.to_radians().cos());
    let dr_ln = rpy(
        e[Param::BoresightRoll],
        e[Param::BoresightPitch],
        e[Param::BoresightYaw],
    );
    let r_ln = rpy(c.mounting[0], c.mounting[1], c.mounting[2]);
    let dr_ng = rpy(e[Param::InsAttitudeN], e[Param::InsAttitudeE], e[Param::InsAttitudeD]);
    let a_l = Vector3::from(c.a_l)
        + Vector3::new(
            e[Param::LeverArmScannerX],
            e[Param::LeverArmScannerY],
            e[Param::LeverArmScannerZ],
        );
    let a_g_nom = if c.antenna {
        Vector3::from(c.a_g)
    } else {
        Vector3::zeros()
    };
    let a_g = a_g_nom
        + Vector3::new(
            e[Param::LeverArmAntennaX],
            e[Param::LeverArmAntennaY],
            e[Param::LeverArmAntennaZ],
        );
    let bias = Vector3::new(e[Param::GnssBiasN], e[Param::GnssBiasE], e[Param::GnssBiasD]);
    ecef(lat, lon, h) + r_gw * bias + r_gw * dr_ng * r_ng * (dr_ln * r_ln * d * rho + a_l - a_g)
}

fn random_case(rng: &mut ChaCha8Rng) -> Case {
    let lat = rng.random_range(0.0..89.0) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let lon = rng.random_range(-180.0..180.0);
    let heading = rng.random_range(-5.0..5.0) + if rng.random_bool(0.5) { 0.0 } else { 360.0 }; // near north
    let t0 = rng.random_range(0.0..600_000.0);
    let dt: f64 = rng.random_range(0.002..1.0);
    let dh = rng.random_range(-3.0..3.0);
    let epochs = [
        (
            t0,
            lat,
            lon,
            rng.random_range(100.0..7000.0),
            rng.random_range(-10.0..10.0),
            rng.random_range(-8.0..8.0),
            heading,
        ),
        (
            t0 + dt,
            lat + rng.random_range(-1e-3..1e-3),
            lon + rng.random_range(-1e-3..1e-3),
            1000.0 + dh,
            rng.random_range(-10.0..10.0),
            rng.random_range(-8.0..8.0),
            heading + rng.random_range(-10.0..10.0),
        ),
    ];
    let mut e = ErrorParams::zero();
    for p in Param::ALL {
        // Each error at up to three times its typical size, either sign, never zero.
        let s = p.typical() * rng.random_range(0.2..3.0) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        e[p] = s;
    }
    e[Param::TimeOffset] = rng.random_range(-0.001..0.001) * dt.min(0.5);
    let r3 = |rng: &mut ChaCha8Rng, s: f64| {
        [
            rng.random_range(-s..s),
            rng.random_range(-s..s),
            rng.random_range(-s..s),
        ]
    };
    Case {
        epochs,
        mounting: r3(rng, 5.0),
        a_l: r3(rng, 2.0),
        a_g: r3(rng, 2.0),
        antenna: rng.random_bool(0.5),
        e,
        t: t0 + dt * rng.random_range(0.01..0.99),
        range: rng.random_range(50.0..6000.0),
        angle_deg: rng.random_range(-75.0..75.0),
    }
}

fn alscal(c: &Case) -> Vector<Ecef> {
    let samples = c
        .epochs
        .iter()
        .map(|&(time, lat, lon, height, roll, pitch, heading)| TrajectorySample {
            time,
            lat: lat.to_radians(),
            lon: lon.to_radians(),
            height,
            roll: roll.to_radians(),
            pitch: pitch.to_radians(),
            heading: heading.to_radians(),
        })
        .collect();
    let trajectory = Trajectory::new(samples).unwrap();
    let system = SystemModel {
        reference: if c.antenna {
            TrajectoryReference::Antenna
        } else {
            TrajectoryReference::Imu
        },
        lever_arm_scanner: Vector::from_array(c.a_l),
        lever_arm_antenna: Vector::from_array(c.a_g),
        mounting: RollPitchYaw::from_degrees(c.mounting[0], c.mounting[1], c.mounting[2]),
        errors: c.e,
    };
    let m = Measurement {
        time: c.t,
        range: c.range,
        scan_angle: c.angle_deg.to_radians(),
        along_angle: 0.0,
    };
    Georeferencer::new(&system).point(&trajectory, &m).unwrap()
}

#[test]
fn agrees_with_independent_implementation_on_random_cases() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut worst: f64 = 0.0;
    for _ in 0..5_000 {
        let c = random_case(&mut rng);
        let d = (alscal(&c).v - reference(&c)).norm();
        worst = worst.max(d);
    }
    // Both evaluate the same equation in f64 at ECEF magnitudes (6.4e6 m, ulp 1e-9 m); what remains
    // is rounding in different operation orders, far below the 1 mm contract. 1e-6 m leaves room for
    // the trigonometry of different rotation constructions while catching any modelling difference
    // (the smallest parameter effect tested, 0.2 ppm of 50 m, is 1e-5 m).
    assert!(worst < 1e-6, "worst disagreement {worst} m");
}

#[test]
fn level_flight_at_the_equator_heading_north() {
    // Over (0°, 0°) at 1000 m heading north, mounting identity: nadir is straight below,
    // +30° scan goes east (starboard) by 1000·tan 30° on flat ground seen as a sphere tangent.
    let s = |t: f64, lat: f64| TrajectorySample {
        time: t,
        lat,
        height: 1000.0,
        ..Default::default()
    };
    let tr = Trajectory::new(vec![s(0.0, 0.0), s(1.0, 1e-5)]).unwrap();
    let geo = Georeferencer::new(&SystemModel::default());
    let p = geo
        .point(
            &tr,
            &Measurement {
                time: 0.0,
                range: 1000.0,
                scan_angle: 0.0,
                along_angle: 0.0,
            },
        )
        .unwrap();
    assert!((p.v - nalgebra::Vector3::new(6378137.0, 0.0, 0.0)).norm() < 1e-9);
    let range = 1000.0 / 30f64.to_radians().cos();
    let p = geo
        .point(
            &tr,
            &Measurement {
                time: 0.0,
                range,
                scan_angle: 30f64.to_radians(),
                along_angle: 0.0,
            },
        )
        .unwrap();
    // At the equator, east is +y in ECEF and down is −x.
    assert!((p.v.y - 1000.0 * 30f64.to_radians().tan()).abs() < 1e-9);
    assert!((p.v.x - 6378137.0).abs() < 1e-9);
}

#[test]
fn level_flight_near_the_pole_heading_east() {
    // At 89.9° N heading east (90°), a positive scan angle points south (starboard of east).
    let lat = 89.9f64.to_radians();
    let s = |t: f64, lon: f64| TrajectorySample {
        time: t,
        lat,
        lon,
        height: 500.0,
        heading: 90f64.to_radians(),
        ..Default::default()
    };
    let tr = Trajectory::new(vec![s(0.0, 0.0), s(1.0, 1e-4)]).unwrap();
    let geo = Georeferencer::new(&SystemModel::default());
    let m = Measurement {
        time: 0.0,
        range: 100.0,
        scan_angle: 90f64.to_radians(),
        along_angle: 0.0,
    };
    let p = geo.point(&tr, &m).unwrap();
    let origin = Geodetic::new(lat, 0.0, 500.0);
    let d = ecef_displacement_to_enu(&(p - origin.to_ecef()), &origin);
    assert!(
        (d.v.y + 100.0).abs() < 1e-9 && d.v.x.abs() < 1e-9 && d.v.z.abs() < 1e-9,
        "{d:?}"
    );
}

#[test]
fn antenna_lever_arm_sign_follows_model_md() {
    // Trajectory at the antenna, 1 m above the IMU (a_G = (0, 0, −1) in FRD): with zero range the
    // "ground point" is the scanner origin = IMU, 1 m below the antenna position.
    let s = |t: f64| TrajectorySample {
        time: t,
        lat: 0.3,
        lon: 0.2,
        height: 800.0,
        ..Default::default()
    };
    let tr = Trajectory::new(vec![s(0.0), s(1.0)]).unwrap();
    let system = SystemModel {
        reference: TrajectoryReference::Antenna,
        lever_arm_antenna: Vector::new(0.0, 0.0, -1.0),
        ..Default::default()
    };
    let p = Georeferencer::new(&system)
        .point(
            &tr,
            &Measurement {
                time: 0.5,
                range: 0.0,
                scan_angle: 0.0,
                along_angle: 0.0,
            },
        )
        .unwrap();
    assert!((ecef_to_geodetic(&p).height - 799.0).abs() < 1e-9);
}
