//! Reverse georeferencing: from a ground point, its pulse time, the trajectory and the system,
//! recover the range, scan angle and along-track angle that produced it (the exact inverse of seed
//! eq. 2 as fixed by docs/model.md section 4), and the part of the point that lies off the scan plane.
//!
//! # The inversion
//!
//! docs/model.md section 4 writes
//!
//! ```text
//! P*_W = t_W(t+δt) + R_GW Δ_NED + R_GW · ΔR_NG · R_NG(t+δt) · ( ΔR_LN R_LN · d(α*, ε) · ρ* + a_L* − a_G* )
//! ```
//!
//! Every step is a rotation or a translation, so it is undone in reverse order:
//!
//! ```text
//! b   = R_NGᵀ · ΔR_NGᵀ · ( R_GWᵀ (P_W − t_W) − Δ_NED )      body-frame vector from the IMU origin
//! s   = Ry(−ε) · (ΔR_LN R_LN)ᵀ · ( b − (a_L* − a_G*) )       scanner frame, scan-plane tilt removed
//! ρ*  = |s|     α* = atan2(s_y, √(s_x² + s_z²))     β = atan2(s_x, s_z)     residual = s_x
//! ρ   = (ρ* − Δr) / (1 + s_r)          α = (α* − Δα) / (1 + s_α)
//! ```
//!
//! since `s = ρ* · Ry(β)·(0, sin α*, cos α*) = ρ* (cos α* sin β, sin α*, cos α* cos β)`.
//!
//! with the trajectory (`t_W`, `R_NG`, and `R_GW` at the trajectory point) interpolated at the
//! pulse time plus the time offset, exactly as the forward model does.
//!
//! **The out-of-plane residual** `s_x` is the component of the scanner-frame vector along the
//! scanner's x axis: a planar scanner's beam `d(α*, ε)` has none (after the tilt), so for such a
//! scanner a non-zero `s_x` (equivalently `β ≠ 0`) is what no (range, scan angle) can produce. It is
//! a mounting diagnostic: a boresight or scan-plane error that the system file does not describe
//! shows as a residual growing with range and scan angle. The range is the full scanner-to-point
//! distance `|s|` (what a time-of-flight ranger measures, whatever the mounting).
//!
//! The inversion is exact for every point: georeferencing `(ρ, α, β)` again gives the point back,
//! on the scan plane or off it. Dropping `β` (treating the scanner as planar) puts an off-plane
//! point on the plane at the same range and scan angle, `(0, s_y, √(s_x² + s_z²))` in the scanner
//! frame, `√(s_x² + (√(s_x² + s_z²) − s_z)²)` from the original.
use crate::error::ModelError;
use crate::frames::{Body, Ecef, Scanner, Vector};
use crate::geodesy::geodetic_to_ecef_trig;
use crate::geodesy::r_gw_trig;
use crate::georef::Georeferencer;
use crate::rotation::ry;
use crate::trajectory::{Pose, Trajectory};

/// What reverse georeferencing recovers for one point.
#[derive(Copy, Clone, Debug, PartialEq, Default)]
pub struct Recovered {
    /// The range `ρ` as the scanner recorded it (before range bias and scale), metres.
    pub range: f64,
    /// The scan angle `α` as the scanner recorded it (before offset and scale), radians.
    pub scan_angle: f64,
    /// The along-track angle `β` (after the scan-plane tilt is removed), radians: zero for a point
    /// on the scan plane.
    pub along_angle: f64,
    /// Component of the scanner-frame vector along the scanner x axis (after the tilt is
    /// removed), metres: what no (range, scan angle) can produce.
    pub out_of_plane: f64,
}

/// The body-frame vector `b` from the IMU origin to the point: `R_NGᵀ ΔR_NGᵀ (R_GWᵀ (P − t_W) − Δ_NED)`.
#[inline]
pub fn body_vector_of_point(geo: &Georeferencer, pose: &Pose, point: &Vector<Ecef>) -> Vector<Body> {
    let g = &pose.position;
    let (sl, cl) = g.lat.sin_cos();
    let (so, co) = g.lon.sin_cos();
    let t_w = geodetic_to_ecef_trig(sl, cl, so, co, g.height);
    let r_gw = r_gw_trig(sl, cl, so, co);
    let ned = r_gw.inverse() * (*point - t_w) - geo.gnss_bias;
    pose.attitude.inverse() * (geo.dr_ng.inverse() * ned)
}

/// The scanner-frame vector with the scan-plane tilt removed, `Ry(−ε) R_LN*ᵀ (b − a_L* + a_G*)`.
#[inline]
pub fn scanner_vector_of_body(geo: &Georeferencer, b: &Vector<Body>) -> Vector<Scanner> {
    let s = geo.r_ln.inverse() * (*b - geo.lever);
    Vector::from_raw(ry(-geo.tilt) * s.v)
}

/// Inverts the equation at a known pose (already at `t + δt`).
#[inline]
pub fn recover_at_pose(geo: &Georeferencer, pose: &Pose, point: &Vector<Ecef>) -> Recovered {
    let s = scanner_vector_of_body(geo, &body_vector_of_point(geo, pose, point));
    let range_star = s.norm();
    let angle_star = s.v.y.atan2(s.v.x.hypot(s.v.z));
    Recovered {
        range: (range_star - geo.range_bias) / geo.range_factor,
        scan_angle: (angle_star - geo.angle_offset) / geo.angle_factor,
        along_angle: s.v.x.atan2(s.v.z),
        out_of_plane: s.v.x,
    }
}

/// Inverts the equation for a point observed at pulse time `time`: the trajectory is
/// interpolated at `time + δt`, as in [`Georeferencer::point`]. `hint` is a trajectory segment
/// hint kept between sequential calls (start with 0).
#[inline]
pub fn recover(
    geo: &Georeferencer,
    trajectory: &Trajectory,
    time: f64,
    point: &Vector<Ecef>,
    hint: &mut usize,
) -> Result<Recovered, ModelError> {
    for (field, value) in [("x", point.v.x), ("y", point.v.y), ("z", point.v.z)] {
        if !value.is_finite() {
            return Err(ModelError::NonFinite {
                what: "point",
                index: 0,
                field,
                value,
            });
        }
    }
    let pose = trajectory.interpolate_hinted(time + geo.time_offset, hint)?;
    Ok(recover_at_pose(geo, &pose, point))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geodesy::ecef_to_geodetic;
    use crate::georef::Measurement;
    use crate::params::{ErrorParams, Param};
    use crate::rotation::RollPitchYaw;
    use crate::system::{SystemModel, TrajectoryReference};
    use crate::trajectory::TrajectorySample;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_system(rng: &mut ChaCha8Rng) -> SystemModel {
        let mut errors = ErrorParams::zero();
        for p in Param::ALL {
            // Up to five times the typical value of each error, either sign.
            errors[p] = p.typical() * rng.random_range(-5.0..5.0);
        }
        SystemModel {
            reference: if rng.random_bool(0.5) {
                TrajectoryReference::Imu
            } else {
                TrajectoryReference::Antenna
            },
            lever_arm_scanner: Vector::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
            ),
            lever_arm_antenna: Vector::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-3.0..0.0),
            ),
            mounting: RollPitchYaw::new(
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
                rng.random_range(-3.1..3.1),
            ),
            errors,
        }
    }

    fn random_trajectory(rng: &mut ChaCha8Rng) -> Trajectory {
        let lat0: f64 = rng.random_range(-89.0..89.0f64).to_radians();
        let lon0: f64 = rng.random_range(-180.0..180.0f64).to_radians();
        let samples = (0..11)
            .map(|i| TrajectorySample {
                time: 1000.0 + i as f64 * 0.1,
                lat: lat0 + i as f64 * 1e-6,
                lon: lon0 + i as f64 * 1e-6,
                height: rng.random_range(100.0..7000.0),
                roll: rng.random_range(-0.2..0.2),
                pitch: rng.random_range(-0.2..0.2),
                heading: rng.random_range(-core::f64::consts::PI..core::f64::consts::PI),
            })
            .collect();
        Trajectory::new(samples).unwrap()
    }

    #[test]
    fn round_trip_on_random_configurations_is_sub_tenth_millimetre() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut worst_range: f64 = 0.0;
        let mut worst_point: f64 = 0.0;
        for _ in 0..200 {
            let system = random_system(&mut rng);
            let traj = random_trajectory(&mut rng);
            let geo = Georeferencer::new(&system);
            let (t0, t1) = traj.span();
            for _ in 0..50 {
                // Keep t + δt inside the trajectory.
                // Half the pulses in the scan plane, half off it as a conical scanner's are.
                let along_angle = if rng.random_bool(0.5) {
                    rng.random_range(-25.0f64..25.0).to_radians()
                } else {
                    0.0
                };
                let m = Measurement {
                    time: rng.random_range(t0 + 0.01..t1 - 0.01),
                    range: rng.random_range(50.0..6000.0),
                    scan_angle: rng.random_range(-75.0f64..75.0).to_radians(),
                    along_angle,
                };
                let p = geo.point(&traj, &m).unwrap();
                let mut hint = 0;
                let r = recover(&geo, &traj, m.time, &p, &mut hint).unwrap();
                worst_range = worst_range.max((r.range - m.range).abs());
                // The angle as a distance on the ground: ρ · Δα.
                worst_range = worst_range.max((r.scan_angle - m.scan_angle).abs() * m.range);
                worst_range = worst_range.max((r.along_angle - m.along_angle).abs() * m.range);
                // The residual is the scanner-frame x component, ρ* cos α* sin β.
                let s_x = geo.range(m.range) * geo.scan_angle(m.scan_angle).cos() * m.along_angle.sin();
                worst_range = worst_range.max((r.out_of_plane - s_x).abs());
                let q = geo
                    .point(
                        &traj,
                        &Measurement {
                            time: m.time,
                            range: r.range,
                            scan_angle: r.scan_angle,
                            along_angle: r.along_angle,
                        },
                    )
                    .unwrap();
                worst_point = worst_point.max((q - p).norm());
            }
        }
        // The brief asks for 0.1 mm; double precision at 6 km from ECEF coordinates of 6400 km
        // leaves about 1e-9 m of rounding per operation, so 1e-6 m is generous and still 100x tighter.
        eprintln!("worst range, ρ·Δα, out-of-plane error {worst_range:.3e} m; point {worst_point:.3e} m");
        assert!(
            worst_range < 1e-6,
            "worst range/angle/out-of-plane error {worst_range} m"
        );
        assert!(worst_point < 1e-6, "worst re-georeferenced point error {worst_point} m");
    }

    #[test]
    fn out_of_plane_residual_is_the_along_track_offset() {
        // Level flight north at the equator, scanner aligned with the body: a point displaced
        // 3 m forward (body x) of the beam's point shows a residual of +3 m; its scanner-frame
        // vector is s = (3, 1000 sin 0.3, 1000 cos 0.3), so β = atan2(3, 1000 cos 0.3) and
        // α = atan2(1000 sin 0.3, √(9 + (1000 cos 0.3)²)).
        let traj = Trajectory::new(vec![
            TrajectorySample {
                time: 0.0,
                height: 1000.0,
                ..Default::default()
            },
            TrajectorySample {
                time: 1.0,
                lat: 1e-5,
                height: 1000.0,
                ..Default::default()
            },
        ])
        .unwrap();
        let geo = Georeferencer::new(&SystemModel::default());
        let m = Measurement {
            time: 0.5,
            range: 1000.0,
            scan_angle: 0.3,
            along_angle: 0.0,
        };
        let p = geo.point(&traj, &m).unwrap();
        // Forward along the body x axis = north at the pose.
        let pose = traj.interpolate(m.time).unwrap();
        let north = crate::geodesy::r_gw(pose.position.lat, pose.position.lon) * Vector::new(1.0, 0.0, 0.0);
        let shifted = p + north * 3.0;
        let r = recover(&geo, &traj, m.time, &shifted, &mut 0).unwrap();
        assert!((r.out_of_plane - 3.0).abs() < 1e-6, "{r:?}");
        let (sa, ca) = 0.3f64.sin_cos();
        // 1e-9 rad is 1 µm at 1 km, far below the 1e-6 m geodetic rounding of the shifted point.
        assert!((r.along_angle - 3.0f64.atan2(1000.0 * ca)).abs() < 1e-9, "{r:?}");
        assert!((r.scan_angle - (1000.0 * sa).atan2((9.0 + (1000.0 * ca).powi(2)).sqrt())).abs() < 1e-9);
        assert!((r.range - (1000.0f64.powi(2) + 9.0).sqrt()).abs() < 1e-6);
        // Georeferencing the recovered (ρ, α, β) gives the shifted point back.
        let back = geo
            .point(
                &traj,
                &Measurement {
                    time: m.time,
                    range: r.range,
                    scan_angle: r.scan_angle,
                    along_angle: r.along_angle,
                },
            )
            .unwrap();
        assert!((back - shifted).norm() < 1e-6);
        // The point is where the forward model puts it: ellipsoidal height near 1000 − 1000 cos 0.3.
        let g = ecef_to_geodetic(&p);
        assert!((g.height - 1000.0 * (1.0 - 0.3f64.cos())).abs() < 0.01);
    }

    #[test]
    fn bad_input_is_an_error() {
        let traj = Trajectory::new(vec![
            TrajectorySample {
                time: 0.0,
                ..Default::default()
            },
            TrajectorySample {
                time: 1.0,
                ..Default::default()
            },
        ])
        .unwrap();
        let geo = Georeferencer::new(&SystemModel::default());
        let p = Vector::new(6.4e6, 0.0, 0.0);
        assert!(matches!(
            recover(&geo, &traj, 2.0, &p, &mut 0),
            Err(ModelError::OutsideTrajectory { .. })
        ));
        assert!(matches!(
            recover(&geo, &traj, 0.5, &Vector::new(f64::NAN, 0.0, 0.0), &mut 0),
            Err(ModelError::NonFinite { .. })
        ));
    }
}
