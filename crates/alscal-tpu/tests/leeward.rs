//! Per-point uncertainty on real data: the leeward flight (tests/data/leeward: gadomski/leeward's
//! `data/`, MIT), per-point horizontal and vertical uncertainty with the standard deviations of its
//! `config.toml`, compared with leeward's own TPU model (docs/validation/uncertainty.md, "alscal's
//! TPU agrees with leeward's once the model differences are removed").
//!
//! leeward's tests state no TPU numbers (its `uncertainty` test only calls the function), so its
//! result is recomputed here from its equations, written out independently of alscal's Jacobian:
//! `Σ = J diag(σ²) Jᵀ` over its 14 variables in a projected east/north/up frame, with
//!
//! - GNSS x, y, z: unit columns (σ 0.05, 0.05, 0.10 m);
//! - IMU roll, pitch, yaw of its `rotation_matrix(r, p, y) = Rx(r) Ry(p) Rz(y)`: rotations of the
//!   NED vector aircraft → point about north, `Rx(r) ŷ` and `Rx(r) Ry(p) ẑ`;
//! - boresight roll, pitch, yaw of the same convention at its (−1.54, −1.54, 0) rad: rotations of
//!   the body vector about `x̂`, `Rx(br) ŷ` and `Rx(br) Ry(bp) ẑ`;
//! - range: the beam direction with `σ = √(σ_r² + ρ (γ/4) tan θ)` (its formula: the footprint term
//!   is not squared), θ from the normal (0, 0, 1);
//! - scan angle: `ρ` times the direction of increasing scan angle, `σ = √(σ_α² + (γ/4)²)`;
//! - lever arm x, y, z: the body axes (σ 0.02 m).
//!
//! The measurements (range, scan angle) are recovered from the LAS points by reverse
//! georeferencing (`alscal_model::inverse`), with the mounting fitted to the points
//! (tests/data/leeward/system_fitted.toml, docs/leeward.md) and with the direct mapping of
//! leeward's config (tests/data/leeward/system.toml).
use alscal_formats::las_read::{LasReader, LasRecord};
use alscal_formats::system::read_system;
use alscal_formats::trajectory::read_trajectory;
use alscal_model::geodesy::{geodetic_to_ecef, r_gw};
use alscal_model::inverse::recover;
use alscal_model::prelude::*;
use alscal_model::rotation::{rx, ry};
use alscal_tpu::propagate::Cursor;
use alscal_tpu::{monte_carlo, Propagator, Source, SurfaceNormal, UncertaintyModel};
use nalgebra::{Matrix3, Vector3};
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/leeward")
        .join(name)
}

/// The variants of leeward's model that the comparison steps through.
#[derive(Copy, Clone)]
struct LeewardVariant {
    /// Square the footprint term (leeward adds `ρ γ/4 tan θ` unsquared to `σ_r²`).
    squared_footprint: bool,
    /// Add `(γ/4)²` to the scan-angle variance (leeward does).
    footprint_in_scan_angle: bool,
    /// Boresight about leeward's Euler axes at (−1.54, −1.54, 0) (true) or about body x, y, z.
    leeward_boresight_axes: bool,
}

const LEEWARD: LeewardVariant = LeewardVariant {
    squared_footprint: false,
    footprint_in_scan_angle: true,
    leeward_boresight_axes: true,
};

struct Geometry {
    /// NED vector aircraft → point.
    q: Vector3<f64>,
    /// Body → NED (the SBET attitude).
    r_ng: Matrix3<f64>,
    /// Scanner mounting (scanner → body) of the alscal system file.
    r_ln: Matrix3<f64>,
    /// SBET roll, pitch (rad).
    roll: f64,
    pitch: f64,
}

/// leeward's covariance in ENU (NED → ENU at the aircraft) for one point.
fn leeward_covariance(g: &Geometry, v: LeewardVariant) -> Matrix3<f64> {
    let ned_to_enu = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    let b = g.r_ng.transpose() * g.q; // body vector (zero lever arm)
    let rho = b.norm();
    let u = g.q / rho;
    let mut s = Matrix3::zeros();
    let mut add = |c_ned: Vector3<f64>, sigma: f64| {
        let c = ned_to_enu * c_ned * sigma;
        s += c * c.transpose();
    };
    // GNSS: leeward x = east, y = north, z = up.
    add(Vector3::new(0.0, 1.0, 0.0), 0.05);
    add(Vector3::new(1.0, 0.0, 0.0), 0.05);
    add(Vector3::new(0.0, 0.0, 1.0), 0.10);
    // IMU Euler angles of Rx(r) Ry(p) Rz(y).
    let (r, p) = (g.roll, g.pitch);
    let imu_axes = [Vector3::x(), rx(r) * Vector3::y(), rx(r) * ry(p) * Vector3::z()];
    let imu_sigma = [4.36332313e-5, 4.36332313e-5, 5.235988e-5];
    for (a, sg) in imu_axes.iter().zip(imu_sigma) {
        add(a.cross(&g.q), sg);
    }
    // Boresight.
    let bs_sigma = [1.745329e-5, 1.745329e-5, 6.981317e-5];
    let axes = if v.leeward_boresight_axes {
        let (br, bp) = (-1.54f64, -1.54f64);
        [Vector3::x(), rx(br) * Vector3::y(), rx(br) * ry(bp) * Vector3::z()]
    } else {
        [Vector3::x(), Vector3::y(), Vector3::z()]
    };
    for (a, sg) in axes.iter().zip(bs_sigma) {
        add(g.r_ng * a.cross(&b), sg);
    }
    // Range with the footprint on the level surface (normal (0, 0, 1) = −down).
    let gamma_q = 0.25e-3 / 4.0;
    let cos = u.z.abs().min(1.0); // |u · down|
    let tan = (1.0 - cos * cos).sqrt() / cos;
    let foot = rho * gamma_q * tan;
    let var_r = 0.02f64.powi(2) + if v.squared_footprint { foot * foot } else { foot };
    add(u, var_r.sqrt());
    // Scan angle: ρ × the direction of increasing scan angle (perpendicular to the beam, about the
    // scanner x axis R_LN x̂).
    let axis = g.r_ng * (g.r_ln * Vector3::x());
    let var_a = 1.745329e-5f64.powi(2)
        + if v.footprint_in_scan_angle {
            gamma_q * gamma_q
        } else {
            0.0
        };
    add(axis.cross(&u) * rho, var_a.sqrt());
    // Lever arm.
    for k in 0..3 {
        let mut e = Vector3::zeros();
        e[k] = 1.0;
        add(g.r_ng * e, 0.02);
    }
    s
}

fn h_v(c: &Matrix3<f64>) -> (f64, f64) {
    ((c[(0, 0)] + c[(1, 1)]).sqrt(), c[(2, 2)].sqrt())
}

struct Case {
    measurements: Vec<(Measurement, Geometry)>,
    system: SystemModel,
    trajectory: Trajectory,
}

fn load(system_file: &str) -> Case {
    let trajectory = read_trajectory(data("sbet.out")).unwrap();
    let system = read_system(data(system_file)).unwrap();
    let mut reader = LasReader::open(data("points.las")).unwrap();
    let crs = reader.crs().unwrap();
    let mut pts: Vec<LasRecord> = Vec::new();
    reader.next_chunk(&mut pts, 10_000).unwrap();
    assert_eq!(pts.len(), 1325);
    let geo = Georeferencer::new(&system);
    let mut hint = 0;
    let measurements = pts
        .iter()
        .map(|p| {
            let ecef = crs.to_ecef(p.xyz).unwrap();
            let r = recover(&geo, &trajectory, p.gps_time, &ecef, &mut hint).unwrap();
            let m = Measurement {
                time: p.gps_time,
                range: r.range,
                scan_angle: r.scan_angle,
                along_angle: 0.0,
            };
            // The geometry of the re-georeferenced point (on the scan plane).
            let pose = trajectory.interpolate(m.time).unwrap();
            let pt = geo.point_at_pose(&pose, m.range, m.scan_angle, m.along_angle);
            let t_w = geodetic_to_ecef(&pose.position);
            let q = r_gw(pose.position.lat, pose.position.lon).inverse() * (pt - t_w);
            let rpy = RollPitchYaw::from_matrix(&pose.attitude.m);
            (
                m,
                Geometry {
                    q: q.v,
                    r_ng: pose.attitude.m,
                    r_ln: system.mounting.matrix(),
                    roll: rpy.roll,
                    pitch: rpy.pitch,
                },
            )
        })
        .collect();
    Case {
        measurements,
        system,
        trajectory,
    }
}

fn mean_h_v(covs: impl Iterator<Item = Matrix3<f64>>) -> (f64, f64) {
    let (mut h, mut v, mut n) = (0.0, 0.0, 0.0);
    for c in covs {
        let (a, b) = h_v(&c);
        h += a;
        v += b;
        n += 1.0;
    }
    (h / n, v / n)
}

/// With the mounting fitted to the points (`system_fitted.toml`: the recovered measurements
/// reproduce the LAS points to 0.34 m RMS) and with the direct mapping of leeward's config
/// (`system.toml`: the points the model can produce lie up to 625 m off the LAS points, on the
/// config's scan plane), the same conclusions hold.
#[test]
fn leeward_flight_uncertainty_and_the_model_differences_with_leeward() {
    for system_file in ["system_fitted.toml", "system.toml"] {
        println!("== {system_file}");
        compare(system_file);
    }
}

fn compare(system_file: &str) {
    let case = load(system_file);
    let model = UncertaintyModel::read(&data("uncertainty.toml")).unwrap();
    let prop = Propagator::new(&case.system, model.clone());
    let mut cursor = Cursor::default();
    let alscal: Vec<Matrix3<f64>> = case
        .measurements
        .iter()
        .map(|(m, _)| {
            prop.measurement(&case.trajectory, m, SurfaceNormal::Vertical, &mut cursor)
                .unwrap()
                .covariance
        })
        .collect();
    let (ah, av) = mean_h_v(alscal.iter().copied());
    let range: Vec<f64> = case.measurements.iter().map(|(m, _)| m.range).collect();
    let (rmin, rmax) = range
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), r| (a.min(*r), b.max(*r)));
    println!("leeward flight: {} points, ranges {rmin:.1}–{rmax:.1} m", range.len());
    println!("alscal (docs mapping of config.toml): mean σ_h {ah:.4} m, mean σ_v {av:.4} m");

    // Step from leeward's model to alscal's, one model difference at a time.
    let steps = [
        ("leeward as written", LEEWARD),
        (
            "… footprint term squared",
            LeewardVariant {
                squared_footprint: true,
                ..LEEWARD
            },
        ),
        (
            "… no footprint in the scan angle",
            LeewardVariant {
                squared_footprint: true,
                footprint_in_scan_angle: false,
                ..LEEWARD
            },
        ),
        (
            "… boresight about body x, y, z",
            LeewardVariant {
                squared_footprint: true,
                footprint_in_scan_angle: false,
                leeward_boresight_axes: false,
            },
        ),
    ];
    let mut last = (0.0, 0.0);
    for (name, v) in steps {
        let (h, vv) = mean_h_v(case.measurements.iter().map(|(_, g)| leeward_covariance(g, v)));
        println!("{name:38}: mean σ_h {h:.4} m, mean σ_v {vv:.4} m");
        last = (h, vv);
    }
    // With every model difference removed, leeward's equations and alscal's propagation agree:
    // the remaining differences are leeward's IMU Euler convention (roll about north instead of
    // the body's forward axis: with σ_roll = σ_pitch only the pitch tilt of the axes remains,
    // ≲ 0.1 %), the scanner-frame axis (ENU at the aircraft vs at the point: 7e-4 rad) — a 1 %
    // tolerance bounds them.
    assert!((last.0 / ah - 1.0).abs() < 0.01, "σ_h {} vs {ah}", last.0);
    assert!((last.1 / av - 1.0).abs() < 0.01, "σ_v {} vs {av}", last.1);
    // Per point, too.
    for ((_, g), c) in case.measurements.iter().zip(&alscal) {
        let l = leeward_covariance(g, steps[3].1);
        let (lh, lv) = h_v(&l);
        let (h, v) = h_v(c);
        assert!(
            (lh / h - 1.0).abs() < 0.01 && (lv / v - 1.0).abs() < 0.01,
            "{lh} {h} {lv} {v}"
        );
    }

    // alscal with leeward's model choices (footprint also in the scan angle, boresight σ on
    // leeward's effective axes: roll and yaw both about body x at its near-gimbal-lock mounting,
    // pitch about −z) reproduces leeward's numbers except the unsquared footprint term.
    let mut aligned = model.clone();
    aligned.footprint.in_scan_angle = true;
    aligned.sigma[Source::BoresightRoll] = (1.745329e-5f64.powi(2) + 6.981317e-5f64.powi(2)).sqrt();
    aligned.sigma[Source::BoresightPitch] = 0.0;
    aligned.sigma[Source::BoresightYaw] = 1.745329e-5;
    let prop2 = Propagator::new(&case.system, aligned.clone());
    let (bh, bv) = mean_h_v(case.measurements.iter().map(|(m, _)| {
        prop2
            .measurement(&case.trajectory, m, SurfaceNormal::Vertical, &mut cursor)
            .unwrap()
            .covariance
    }));
    let (lh, lv) = mean_h_v(case.measurements.iter().map(|(_, g)| leeward_covariance(g, steps[1].1)));
    println!("alscal with leeward's choices          : mean σ_h {bh:.4} m, mean σ_v {bv:.4} m (leeward, footprint squared: {lh:.4}, {lv:.4})");
    // The boresight axes are leeward's to 3 % of a 0.004° σ (cos 1.76°, the 0.031 rad by which
    // −1.54 misses −π/2), far below 1 % of the total.
    assert!((bh / lh - 1.0).abs() < 0.01 && (bv / lv - 1.0).abs() < 0.01);

    // Monte Carlo on the real geometry: first, median-range and last point.
    for i in [0, case.measurements.len() / 2, case.measurements.len() - 1] {
        let (m, _) = &case.measurements[i];
        let c = monte_carlo(
            &case.system,
            &model,
            &case.trajectory,
            m,
            SurfaceNormal::Vertical,
            4000,
            i as u64,
        )
        .unwrap();
        println!(
            "Monte Carlo point {i}: σ propagated {:?} sampled {:?}",
            c.sigma_propagated(),
            c.sigma_empirical()
        );
        assert!(c.worst_relative_difference() < 0.05);
    }
}
