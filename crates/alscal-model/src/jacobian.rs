//! Analytic partial derivatives of the ground point `P*_W` with respect to every error
//! parameter component (docs/model.md sections 4 and 5, the seed's section 4 and Table 5).
//!
//! # The equation and its factors
//!
//! ```text
//! P*_W = t_W(τ) + R_GW(τ) · ( Δ_NED + ΔR_NG · R_NG(τ) · b ),          τ = t + δt
//!    b = R_LN* · d(α*, ε) · ρ* + a_L* − a_G*                            (body frame)
//! R_LN* = ΔR_LN · R_LN,    ΔR_LN = Rz(ψ_b) Ry(θ_b) Rx(φ_b),    ΔR_NG = Rz(δD) Ry(δE) Rx(δN)
//!    ρ* = ρ(1 + s_r) + Δr,     α* = α(1 + s_α) + Δα,     d = Ry(ε) · (0, sin α*, cos α*)
//! ```
//!
//! With `M = R_GW ΔR_NG R_NG` (body → ECEF with the INS error), the derivatives, evaluated at the
//! **current** values of every parameter (not only at zero: calibration iterates at non-zero
//! estimates), are
//!
//! | parameter | `∂P*_W / ∂p` (SI) |
//! |---|---|
//! | `range_bias` Δr | `M R_LN* d` |
//! | `range_scale_ppm` s_r | `M R_LN* d · ρ` |
//! | `scan_angle_offset` Δα | `M R_LN* ∂d/∂α* · ρ*`, `∂d/∂α* = Ry(ε)(0, cos α*, −sin α*)` |
//! | `scan_angle_scale_ppm` s_α | the same times `α` |
//! | `scan_plane_tilt` ε | `M R_LN* (cos α* cos ε, 0, −cos α* sin ε) · ρ*` |
//! | `boresight.roll/pitch/yaw` | `M · (∂ΔR_LN/∂θ_k) R_LN d ρ*`, `∂ΔR_LN/∂φ_b = Rz Ry dRx` etc. |
//! | `ins_attitude.n/e/d` | `R_GW · (∂ΔR_NG/∂δ_k) · R_NG b` |
//! | `lever_arm_scanner.x/y/z` | `M e_k` |
//! | `lever_arm_antenna.x/y/z` | `−M e_k` |
//! | `gnss_bias_ned.n/e/d` | `R_GW e_k` |
//! | `time_offset` δt | `dP/dτ = J_geo · (φ̇, λ̇, ḣ) + R_GW (Ω × q) + M (ω × b)` |
//!
//! For the time offset, `J_geo` is the Jacobian of geodetic → ECEF (`∂t_W/∂φ = (M_φ + h) n̂`,
//! `∂t_W/∂λ = (N + h) cos φ ê`, `∂t_W/∂h = û`, with the meridian radius `M_φ = a(1−e²)/W³` and
//! the prime-vertical radius `N = a/W`), `Ω = (λ̇ cos φ, −φ̇, −λ̇ sin φ)` the rotation rate of the
//! local NED frame (`dR_GW/dτ = R_GW [Ω]×`), `q = Δ_NED + ΔR_NG R_NG b` and `ω` the body angular
//! rate (`dR_NG/dτ = R_NG [ω]×`), all from [`Trajectory::rate`], the exact derivative of the
//! interpolation within the segment.
//!
//! At zero errors these reduce to the first-order forms of docs/model.md section 5 (the seed's
//! Table 5 with its `δR_NG`/`δR_LN` typo corrected); the tests check both those forms and
//! central finite differences of the full equation ([`Georeferencer`]).
//!
//! # Units
//!
//! [`PointJacobian::column`] gives the derivative per unit of the parameter's written unit
//! (metres per metre, metres per ppm, metres per degree, metres per second);
//! [`PointJacobian::column_si`] per SI unit (per radian, per unit ratio).
//!
//! # Example
//!
//! ```
//! use alscal_model::jacobian::JacobianEvaluator;
//! use alscal_model::prelude::*;
//!
//! // Level flight due north at 1000 m; the nadir pulse.
//! let trajectory = Trajectory::new(vec![
//!     TrajectorySample { time: 0.0, lat: 0.6, height: 1000.0, ..Default::default() },
//!     TrajectorySample { time: 1.0, lat: 0.6 + 1e-5, height: 1000.0, ..Default::default() },
//! ])?;
//! let nadir = Measurement { time: 0.5, range: 1000.0, scan_angle: 0.0, along_angle: 0.0 };
//! let jac = JacobianEvaluator::new(&SystemModel::default()).evaluate(&trajectory, &nadir)?;
//! // A boresight roll of 1° moves the nadir point 1000 m × 1° = 17.45 m sideways (to port: west).
//! let up = alscal_model::geodesy::ecef_to_geodetic(&jac.point);
//! let d = alscal_model::geodesy::ecef_displacement_to_enu(&jac.column(Param::BoresightRoll), &up);
//! assert!((d.v.x + 1000.0 * 1f64.to_radians()).abs() < 1e-6);
//! // Per radian it is 1000 m.
//! assert!((jac.column_si(Param::BoresightRoll).norm() - 1000.0).abs() < 1e-6);
//! # Ok::<(), alscal_model::ModelError>(())
//! ```
//!
//! # Adding a parameter
//!
//! [`JacobianEvaluator::at_pose`] fills the columns with one exhaustive `match` over [`Param`]
//! with no catch-all arm: a new parameter does not compile until its derivative is written here.

use crate::error::ModelError;
use crate::frames::{Ecef, Ned, Rotation, Vector};
use crate::geodesy::{geodetic_to_ecef_trig, prime_vertical_radius, r_gw_trig, WGS84_E2};
use crate::georef::{Georeferencer, Measurement};
use crate::params::{Param, N_PARAMS};
use crate::rotation::{drx, dry, drz, rx, ry, rz};
use crate::system::SystemModel;
use crate::trajectory::{Pose, PoseRate, Trajectory};
use nalgebra::{Matrix3, SMatrix, Vector3};

/// The 3 × 21 matrix of partial derivatives of one ground point, ECEF metres per written unit.
pub type JacobianMatrix = SMatrix<f64, 3, N_PARAMS>;

/// The ground point of one pulse and its partial derivatives with respect to every parameter.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct PointJacobian {
    /// `P*_W` at the current parameter values.
    pub point: Vector<Ecef>,
    /// `∂P*_W/∂p`, one column per [`Param`] (in [`Param::ALL`] order), metres per written unit.
    pub columns: JacobianMatrix,
}

impl PointJacobian {
    /// `∂P*_W/∂p` per unit of `p`'s written unit (m/m, m/ppm, m/deg, m/s).
    #[inline]
    pub fn column(&self, p: Param) -> Vector<Ecef> {
        Vector::from_raw(self.columns.column(p.index()).into_owned())
    }
    /// `∂P*_W/∂p` per SI unit (m/m, m per unit ratio, m/rad, m/s).
    #[inline]
    pub fn column_si(&self, p: Param) -> Vector<Ecef> {
        Vector::from_raw(self.columns.column(p.index()) / p.unit().to_si())
    }
    /// The first-order displacement `J · δp` for parameter changes `δp` in written units.
    #[inline]
    pub fn displacement(&self, dp: &[f64; N_PARAMS]) -> Vector<Ecef> {
        let mut d = Vector3::zeros();
        for (i, v) in dp.iter().enumerate() {
            if *v != 0.0 {
                d += self.columns.column(i) * *v;
            }
        }
        Vector::from_raw(d)
    }
}

/// The intermediate factors of one evaluation, for callers that reuse them (the sensitivity kernel).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct PointFactors {
    /// `R_GW` at the trajectory point (NED → ECEF).
    pub r_gw: Matrix3<f64>,
    /// `R_NG` (body → NED).
    pub r_ng: Matrix3<f64>,
    /// `M = R_GW ΔR_NG R_NG` (body → ECEF with the INS error).
    pub m: Matrix3<f64>,
    /// The beam `d(α*, ε)`, scanner frame.
    pub beam: Vector3<f64>,
    /// `ρ*`, metres.
    pub range: f64,
    /// The body vector `b = R_LN* d ρ* + a_L* − a_G*`.
    pub body: Vector3<f64>,
    /// `R_NG b`.
    pub r_ng_body: Vector3<f64>,
}

/// The multi-sensor equation's derivatives for one system, with the constant factors folded
/// (the analogue of [`Georeferencer`], which it contains).
#[derive(Copy, Clone, Debug)]
pub struct JacobianEvaluator {
    geo: Georeferencer,
    /// `∂ΔR_LN/∂(roll, pitch, yaw) · R_LN` (constant per system).
    d_boresight: [Matrix3<f64>; 3],
    /// `∂ΔR_NG/∂(δN, δE, δD)` (constant per system).
    d_ins: [Matrix3<f64>; 3],
    /// Factor from each parameter's written unit to SI, in [`Param`] order.
    to_si: [f64; N_PARAMS],
}

impl JacobianEvaluator {
    /// Folds a system's installation and current error values.
    pub fn new(system: &SystemModel) -> Self {
        let geo = Georeferencer::new(system);
        let e = &system.errors;
        let [r, p, y] = e.si3(Param::BoresightRoll);
        let r_ln = system.mounting.matrix();
        let d_boresight = [
            rz(y) * ry(p) * drx(r) * r_ln,
            rz(y) * dry(p) * rx(r) * r_ln,
            drz(y) * ry(p) * rx(r) * r_ln,
        ];
        let [n, ea, d] = e.si3(Param::InsAttitudeN);
        let d_ins = [
            rz(d) * ry(ea) * drx(n),
            rz(d) * dry(ea) * rx(n),
            drz(d) * ry(ea) * rx(n),
        ];
        Self {
            geo,
            d_boresight,
            d_ins,
            to_si: Param::ALL.map(|p| p.unit().to_si()),
        }
    }

    /// The georeferencer of the same system (its [`Georeferencer::point_at_pose`] gives the same point).
    pub fn georeferencer(&self) -> &Georeferencer {
        &self.geo
    }

    /// The point and all 21 derivatives for a pulse whose pose and pose rate at `t + δt` are known.
    ///
    /// `rate` must be the trajectory's rate in the segment containing `pose.time`
    /// ([`Trajectory::rate`]); it is used only by the `time_offset` column.
    #[inline]
    pub fn at_pose(
        &self,
        pose: &Pose,
        rate: &PoseRate,
        range: f64,
        scan_angle: f64,
        along_angle: f64,
    ) -> PointJacobian {
        self.at_pose_with_factors(pose, rate, range, scan_angle, along_angle).0
    }

    /// As [`JacobianEvaluator::at_pose`], also returning the intermediate factors.
    #[inline]
    pub fn at_pose_with_factors(
        &self,
        pose: &Pose,
        rate: &PoseRate,
        range: f64,
        scan_angle: f64,
        along_angle: f64,
    ) -> (PointJacobian, PointFactors) {
        let g = &self.geo;
        let pos = &pose.position;
        let (sl, cl) = pos.lat.sin_cos();
        let (so, co) = pos.lon.sin_cos();
        let t_w = geodetic_to_ecef_trig(sl, cl, so, co, pos.height);
        let r_gw: Rotation<Ned, Ecef> = r_gw_trig(sl, cl, so, co);
        let r_ng = pose.attitude.m;
        // M = R_GW ΔR_NG R_NG: body → ECEF.
        let a_ng = g.dr_ng.m * r_ng;
        let m = r_gw.m * a_ng;

        // Scanner factors.
        let rho = g.range(range);
        let alpha = g.scan_angle(scan_angle);
        let (sa, ca) = alpha.sin_cos();
        // d = Ry(ε + β)·(0, sin α*, cos α*): the tilt and the along-track angle add.
        let (st, ct) = (g.tilt + along_angle).sin_cos();
        let d = Vector3::new(ca * st, sa, ca * ct);
        let dd_dalpha = Vector3::new(-sa * st, ca, -sa * ct);
        let dd_dtilt = Vector3::new(ca * ct, 0.0, -ca * st);
        let r_ln = g.r_ln.m;
        let beam_body = r_ln * d; // R_LN* d
        let b = beam_body * rho + g.lever.v; // body vector
        let beam_w = m * beam_body; // M R_LN* d

        // The ground point.
        let r_ng_b = r_ng * b;
        let q = g.gnss_bias.v + g.dr_ng.m * r_ng_b; // NED
        let point = t_w + Vector::from_raw(r_gw.m * q);

        // Time-offset factors: dP/dτ = J_geo·rate + R_GW (Ω × q) + M (ω × b).
        let n_rad = prime_vertical_radius(sl);
        let w2 = 1.0 - WGS84_E2 * sl * sl;
        let m_rad = n_rad * (1.0 - WGS84_E2) / w2;
        let north = r_gw.m.column(0).into_owned();
        let east = r_gw.m.column(1).into_owned();
        let down = r_gw.m.column(2).into_owned();
        let v_pos = north * ((m_rad + pos.height) * rate.lat) + east * ((n_rad + pos.height) * cl * rate.lon)
            - down * rate.height;
        let omega_ned = Vector3::new(rate.lon * cl, -rate.lat, -rate.lon * sl);
        let dp_dt = v_pos + r_gw.m * omega_ned.cross(&q) + m * rate.omega_body.cross(&b);

        let v_l = d * rho; // d ρ*, scanner frame (R_LN is folded into d_boresight)
        let mut columns = JacobianMatrix::zeros();
        for p in Param::ALL {
            // One arm per parameter, no catch-all: a new parameter must get its derivative here.
            let c: Vector3<f64> = match p {
                Param::RangeBias => beam_w,
                Param::RangeScalePpm => beam_w * range,
                Param::ScanAngleOffset => m * (r_ln * dd_dalpha) * rho,
                Param::ScanAngleScalePpm => m * (r_ln * dd_dalpha) * (rho * scan_angle),
                Param::ScanPlaneTilt => m * (r_ln * dd_dtilt) * rho,
                Param::BoresightRoll => m * (self.d_boresight[0] * v_l),
                Param::BoresightPitch => m * (self.d_boresight[1] * v_l),
                Param::BoresightYaw => m * (self.d_boresight[2] * v_l),
                Param::InsAttitudeN => r_gw.m * (self.d_ins[0] * r_ng_b),
                Param::InsAttitudeE => r_gw.m * (self.d_ins[1] * r_ng_b),
                Param::InsAttitudeD => r_gw.m * (self.d_ins[2] * r_ng_b),
                Param::LeverArmScannerX => m.column(0).into_owned(),
                Param::LeverArmScannerY => m.column(1).into_owned(),
                Param::LeverArmScannerZ => m.column(2).into_owned(),
                Param::LeverArmAntennaX => -m.column(0),
                Param::LeverArmAntennaY => -m.column(1),
                Param::LeverArmAntennaZ => -m.column(2),
                Param::GnssBiasN => north,
                Param::GnssBiasE => east,
                Param::GnssBiasD => down,
                Param::TimeOffset => dp_dt,
            };
            columns.set_column(p.index(), &(c * self.to_si[p.index()]));
        }
        let factors = PointFactors {
            r_gw: r_gw.m,
            r_ng,
            m,
            beam: d,
            range: rho,
            body: b,
            r_ng_body: r_ng_b,
        };
        (PointJacobian { point, columns }, factors)
    }

    /// The point and its derivatives for one measurement: the trajectory is interpolated at `t + δt`.
    pub fn evaluate(&self, trajectory: &Trajectory, m: &Measurement) -> Result<PointJacobian, ModelError> {
        let t = m.time + self.geo.time_offset;
        let pose = trajectory.interpolate(t)?;
        let rate = trajectory.rate(t)?;
        Ok(self.at_pose(&pose, &rate, m.range, m.scan_angle, m.along_angle))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geodesy::{ecef_displacement_to_enu, ecef_to_geodetic, Geodetic};
    use crate::params::ErrorParams;
    use crate::rotation::RollPitchYaw;
    use crate::system::TrajectoryReference;
    use crate::trajectory::TrajectorySample;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn skew(v: Vector3<f64>) -> Matrix3<f64> {
        v.cross_matrix()
    }

    /// A random system: every error non-zero (a few times its typical size), non-zero mounting
    /// and lever arms, either trajectory reference.
    fn random_system(rng: &mut ChaCha8Rng) -> SystemModel {
        let mut errors = ErrorParams::zero();
        for p in Param::ALL {
            errors[p] = p.typical() * rng.random_range(-3.0..3.0);
        }
        let rv = |rng: &mut ChaCha8Rng, s: f64| {
            Vector::new(
                rng.random_range(-s..s),
                rng.random_range(-s..s),
                rng.random_range(-s..s),
            )
        };
        SystemModel {
            reference: if rng.random_bool(0.5) {
                TrajectoryReference::Imu
            } else {
                TrajectoryReference::Antenna
            },
            lever_arm_scanner: rv(rng, 1.5),
            lever_arm_antenna: rv(rng, 2.0),
            mounting: RollPitchYaw::from_degrees(
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
                rng.random_range(-180.0..180.0),
            ),
            errors,
        }
    }

    /// A random two-segment trajectory (0.5 s epochs): any latitude up to ±89°, any heading,
    /// roll and pitch up to 10°, angular rates up to a few degrees per second, speed up to 80 m/s.
    fn random_trajectory(rng: &mut ChaCha8Rng) -> Trajectory {
        let lat = rng.random_range(-89.0f64..89.0).to_radians();
        let lon = rng.random_range(-180.0f64..180.0).to_radians();
        let h = rng.random_range(200.0..6000.0);
        let heading: f64 = rng.random_range(-3.1..3.1);
        let v = rng.random_range(20.0..80.0);
        let samples = (0..3)
            .map(|i| {
                let t = 100.0 + 0.5 * i as f64;
                let s = t - 100.0;
                let dn = v * s * heading.cos();
                let de = v * s * heading.sin();
                TrajectorySample {
                    time: t,
                    lat: lat + dn / 6.37e6 + rng.random_range(-1e-7..1e-7),
                    lon: lon + de / (6.37e6 * lat.cos()) + rng.random_range(-1e-7..1e-7),
                    height: h + rng.random_range(-2.0..2.0),
                    roll: rng.random_range(-0.17..0.17),
                    pitch: rng.random_range(-0.17..0.17),
                    heading: heading + rng.random_range(-0.05..0.05),
                }
            })
            .collect();
        Trajectory::new(samples).unwrap()
    }

    /// Central finite-difference step per parameter, in SI units, and the resulting tolerance.
    ///
    /// The ground point is an ECEF coordinate of about 6.4·10⁶ m, rounded to ~1·10⁻⁹ m, so a
    /// central difference carries a rounding error of about `1e-9 / h`; the truncation error is
    /// `h² |P'''| / 6`. Angles: `h = 1e-6 rad` (rounding 1e-3 m/rad against derivatives of
    /// range ≈ 50–6000 m/rad; truncation ≈ 1e-12·ρ, negligible). Scale factors: `h = 1e-6`
    /// (the same). Metres: `h = 1e-3 m` (the equation is linear in them: only rounding,
    /// 1e-6 m/m). Time: `h = 1e-5 s` (rounding 1e-4 m/s against ≥ 20 m/s; truncation from
    /// the slerp's and the geodesy's curvature ≈ h²·ω²·|v| ≈ 1e-10). The test allows
    /// 1e-6 relative plus four times the rounding bound, absolute.
    fn step_si(p: Param) -> f64 {
        match p.unit() {
            crate::params::Unit::Degree | crate::params::Unit::Ppm => 1e-6,
            crate::params::Unit::Metre => 1e-3,
            crate::params::Unit::Second => 1e-5,
        }
    }

    fn point_with(system: &SystemModel, trajectory: &Trajectory, m: &Measurement) -> Vector<Ecef> {
        Georeferencer::new(system).point(trajectory, m).unwrap()
    }

    #[test]
    fn every_derivative_matches_central_differences_on_random_configurations() {
        let mut rng = ChaCha8Rng::seed_from_u64(20261213);
        let mut worst_rel = [0.0f64; N_PARAMS];
        for _case in 0..300 {
            let system = random_system(&mut rng);
            let trajectory = random_trajectory(&mut rng);
            // Pulse times well inside a segment, so t + δt ± h stays in it.
            let time = 100.0 + 0.5 * rng.random_range(0..2) as f64 + rng.random_range(0.1..0.4);
            // Along-track angles as a conical scanner's (±25°) in half the cases, in-plane otherwise.
            let along_angle = if rng.random_bool(0.5) {
                rng.random_range(-25.0f64..25.0).to_radians()
            } else {
                0.0
            };
            let m = Measurement {
                time,
                range: rng.random_range(50.0..6000.0),
                scan_angle: rng.random_range(-75.0f64..75.0).to_radians(),
                along_angle,
            };
            let jac = JacobianEvaluator::new(&system).evaluate(&trajectory, &m).unwrap();
            let p0 = point_with(&system, &trajectory, &m);
            assert!((jac.point - p0).norm() < 1e-9, "point differs from Georeferencer");
            for p in Param::ALL {
                let h = step_si(p);
                let hw = h / p.unit().to_si();
                let mut plus = system.clone();
                plus.errors[p] += hw;
                let mut minus = system.clone();
                minus.errors[p] -= hw;
                let fd = (point_with(&plus, &trajectory, &m) - point_with(&minus, &trajectory, &m)).v / (2.0 * h);
                let an = jac.column_si(p).v;
                let err = (fd - an).norm();
                let rounding = 1e-9 / h;
                let tol = 1e-6 * an.norm() + 4.0 * rounding;
                assert!(
                    err <= tol,
                    "{p}: analytic {an:?} finite difference {fd:?} error {err:e} tolerance {tol:e}"
                );
                // Written units are SI scaled by the unit factor.
                let w = jac.column(p).v;
                assert!((w - an * p.unit().to_si()).norm() <= 1e-12 * an.norm().max(1.0));
                if an.norm() > 1e-3 {
                    worst_rel[p.index()] = worst_rel[p.index()].max(err / an.norm());
                }
            }
        }
        let worst = worst_rel.iter().cloned().fold(0.0, f64::max);
        println!("worst finite-difference relative error over 300 random configurations: {worst:e}");
        for p in Param::ALL {
            println!("  {:22} {:e}", p.name(), worst_rel[p.index()]);
        }
    }

    /// docs/model.md section 5, written out independently at zero errors (`δR ≈ [θ]×`).
    #[test]
    fn zero_error_derivatives_are_the_first_order_forms_of_model_md_section_5() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..50 {
            let mut system = random_system(&mut rng);
            system.errors = ErrorParams::zero();
            let trajectory = random_trajectory(&mut rng);
            let m = Measurement {
                time: 100.2,
                range: rng.random_range(50.0..6000.0),
                scan_angle: rng.random_range(-1.3..1.3),
                along_angle: 0.0,
            };
            let pose = trajectory.interpolate(m.time).unwrap();
            let r_gw = crate::geodesy::r_gw(pose.position.lat, pose.position.lon).m;
            let r_ng = pose.attitude.m;
            let r_ln = system.mounting.matrix();
            let d = Vector3::new(0.0, m.scan_angle.sin(), m.scan_angle.cos());
            let rho = m.range;
            let lever = system.lever_arm_scanner.v
                - match system.reference {
                    TrajectoryReference::Imu => Vector3::zeros(),
                    TrajectoryReference::Antenna => system.lever_arm_antenna.v,
                };
            let jac = JacobianEvaluator::new(&system).evaluate(&trajectory, &m).unwrap();
            let e = [Vector3::x(), Vector3::y(), Vector3::z()];
            let expect = |p: Param, v: Vector3<f64>| {
                let got = jac.column_si(p).v;
                assert!((got - v).norm() <= 1e-9 * v.norm().max(1.0), "{p}: {got:?} vs {v:?}");
            };
            // Δr: R_GW R_NG R_LN d.
            expect(Param::RangeBias, r_gw * r_ng * r_ln * d);
            expect(Param::RangeScalePpm, r_gw * r_ng * r_ln * d * rho);
            // ΔR_0L: α → α + Δα is Rx(−Δα) of the beam; ε is Ry(ε).
            expect(Param::ScanAngleOffset, r_gw * r_ng * r_ln * (-skew(e[0])) * d * rho);
            expect(
                Param::ScanAngleScalePpm,
                r_gw * r_ng * r_ln * (-skew(e[0])) * d * rho * m.scan_angle,
            );
            expect(Param::ScanPlaneTilt, r_gw * r_ng * r_ln * skew(e[1]) * d * rho);
            // ΔR_LN: R_GW R_NG δR_LN R_LN d ρ.
            for (k, p) in [Param::BoresightRoll, Param::BoresightPitch, Param::BoresightYaw]
                .into_iter()
                .enumerate()
            {
                expect(p, r_gw * r_ng * skew(e[k]) * r_ln * d * rho);
            }
            // ΔR_NG: R_GW δR_NG R_NG (R_LN d ρ + a_L − a_G).
            for (k, p) in [Param::InsAttitudeN, Param::InsAttitudeE, Param::InsAttitudeD]
                .into_iter()
                .enumerate()
            {
                expect(p, r_gw * skew(e[k]) * r_ng * (r_ln * d * rho + lever));
            }
            for (k, ek) in e.iter().enumerate() {
                expect(Param::ALL[Param::LeverArmScannerX.index() + k], r_gw * r_ng * ek);
                expect(Param::ALL[Param::LeverArmAntennaX.index() + k], -(r_gw * r_ng * ek));
                expect(Param::ALL[Param::GnssBiasN.index() + k], r_gw * ek);
            }
        }
    }

    fn level_north(heading: f64) -> Trajectory {
        let s = |t: f64| TrajectorySample {
            time: t,
            lat: 0.6 + 1e-6 * t * heading.cos(),
            lon: 0.2 + 1e-6 * t * heading.sin() / 0.6f64.cos(),
            height: 1000.0,
            heading,
            ..Default::default()
        };
        Trajectory::new(vec![s(0.0), s(1.0)]).unwrap()
    }

    fn enu(jac: &PointJacobian, p: Param) -> Vector3<f64> {
        let g = ecef_to_geodetic(&jac.point);
        ecef_displacement_to_enu(&jac.column(p), &g).v
    }

    #[test]
    fn boresight_roll_at_nadir_moves_the_point_sideways_by_range_times_angle() {
        let system = SystemModel::default();
        let trajectory = level_north(0.0);
        let m = Measurement {
            time: 0.5,
            range: 1000.0,
            scan_angle: 0.0,
            along_angle: 0.0,
        };
        let jac = JacobianEvaluator::new(&system).evaluate(&trajectory, &m).unwrap();
        let d = enu(&jac, Param::BoresightRoll); // metres per degree
                                                 // Rx(+roll) turns the beam to port: west when heading north; 1000 m × 1° = 17.45 m.
        let expected = 1000.0 * 1f64.to_radians();
        assert!((d.x + expected).abs() < 1e-6 * expected, "east {}", d.x);
        assert!(d.y.abs() < 1e-6 && d.z.abs() < 1e-6, "{d:?}");
        // The exact displacement of a 0.3° roll: range × tan(angle) sideways (flat-Earth to 1 mm).
        let mut s = system.clone();
        s.errors[Param::BoresightRoll] = 0.3;
        let p = Georeferencer::new(&s).point(&trajectory, &m).unwrap();
        let dd = ecef_displacement_to_enu(&(p - jac.point), &ecef_to_geodetic(&jac.point)).v;
        assert!((dd.x + 1000.0 * 0.3f64.to_radians().sin()).abs() < 1e-3, "{dd:?}");
    }

    #[test]
    fn range_bias_at_nadir_moves_the_point_vertically_by_the_bias() {
        let trajectory = level_north(0.7);
        let m = Measurement {
            time: 0.3,
            range: 987.0,
            scan_angle: 0.0,
            along_angle: 0.0,
        };
        let jac = JacobianEvaluator::new(&SystemModel::default())
            .evaluate(&trajectory, &m)
            .unwrap();
        let d = enu(&jac, Param::RangeBias);
        // The beam points down the local vertical at the aircraft, which differs from the vertical
        // at the ground point by ~1000 m / 6.4e6 m of arc in latitude only through the ellipsoid
        // (no tilt at nadir): 1e-9 is rounding.
        assert!(
            (d.z + 1.0).abs() < 1e-9 && d.x.abs() < 1e-9 && d.y.abs() < 1e-9,
            "{d:?}"
        );
    }

    #[test]
    fn gnss_bias_passes_through_unchanged() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let system = random_system(&mut rng);
        let trajectory = random_trajectory(&mut rng);
        let m = Measurement {
            time: 100.3,
            range: 2000.0,
            scan_angle: 0.4,
            along_angle: 0.0,
        };
        let jac = JacobianEvaluator::new(&system).evaluate(&trajectory, &m).unwrap();
        let pose = trajectory
            .interpolate(m.time + system.errors.si(Param::TimeOffset))
            .unwrap();
        // In the NED frame of the trajectory point the bias's columns are the unit vectors.
        let r_wg = crate::geodesy::r_gw(pose.position.lat, pose.position.lon).inverse();
        for (k, p) in [Param::GnssBiasN, Param::GnssBiasE, Param::GnssBiasD]
            .into_iter()
            .enumerate()
        {
            let ned = (r_wg * jac.column(p)).v;
            let mut unit = Vector3::zeros();
            unit[k] = 1.0;
            assert!((ned - unit).norm() < 1e-12, "{p}: {ned:?}");
        }
    }

    #[test]
    fn lever_arm_error_turns_with_the_heading() {
        for heading_deg in [0.0f64, 30.0, 90.0, 180.0, 250.0] {
            let h = heading_deg.to_radians();
            let trajectory = level_north(h);
            let m = Measurement {
                time: 0.5,
                range: 800.0,
                scan_angle: 0.2,
                along_angle: 0.0,
            };
            let jac = JacobianEvaluator::new(&SystemModel::default())
                .evaluate(&trajectory, &m)
                .unwrap();
            // A forward (body x) lever-arm error moves the point along the heading, starboard (y) to its right.
            let pose = trajectory.interpolate(0.5).unwrap();
            let g: Geodetic = pose.position;
            let fwd = ecef_displacement_to_enu(&jac.column(Param::LeverArmScannerX), &g).v;
            let stb = ecef_displacement_to_enu(&jac.column(Param::LeverArmScannerY), &g).v;
            assert!(
                (fwd - Vector3::new(h.sin(), h.cos(), 0.0)).norm() < 1e-12,
                "{heading_deg}: {fwd:?}"
            );
            assert!(
                (stb - Vector3::new(h.cos(), -h.sin(), 0.0)).norm() < 1e-12,
                "{heading_deg}: {stb:?}"
            );
        }
    }

    #[test]
    fn section_7_identities_hold_for_the_usual_installation() {
        let mut rng = ChaCha8Rng::seed_from_u64(77);
        let trajectory = random_trajectory(&mut rng);
        let system = SystemModel::default();
        let m = Measurement {
            time: 100.6,
            range: 1500.0,
            scan_angle: -0.5,
            along_angle: 0.0,
        };
        let jac = JacobianEvaluator::new(&system).evaluate(&trajectory, &m).unwrap();
        let c = |p| jac.column(p).v;
        assert!((c(Param::BoresightRoll) + c(Param::ScanAngleOffset)).norm() < 1e-9);
        assert!((c(Param::BoresightPitch) - c(Param::ScanPlaneTilt)).norm() < 1e-9);
        assert!((c(Param::LeverArmScannerZ) + c(Param::LeverArmAntennaZ)).norm() < 1e-15);
    }
}
