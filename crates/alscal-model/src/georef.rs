//! The multi-sensor equation with every systematic error (seed eq. 2, docs/model.md section 4):
//!
//! ```text
//! P*_W = t_W(t+δt) + R_GW Δ_NED + R_GW · ΔR_NG · R_NG(t+δt) · ( ΔR_LN R_LN · d(α*, ε) · ρ* + a_L* − a_G* )
//!
//! ρ* = ρ(1 + s_r) + Δr            α* = α(1 + s_α) + Δα            d = Ry(ε + β) · (0, sin α*, cos α*)
//! a_L* = a_L + Δa_L               a_G* = a_G + Δa_G  (a_G = 0 for an IMU trajectory; Δa_G always applies)
//! ```
//!
//! With every error zero this is the seed's eq. (1), with the lever-arm sign corrected
//! (`− a_G`: docs/model.md section 3, "The seed's sign").
//!
//! `β` is the pulse's **along-track angle**, a measured rotation of the beam about the scanner's
//! y axis (positive tilts the beam forward, towards +x). It is zero for the seed's scanners, whose
//! beam stays in the scan plane (oscillating mirror, rotating polygon); a conical (Palmer) scanner
//! sweeps the beam out of that plane and records both angles of each pulse: any beam direction
//! `(u_x, u_y, u_z)` with `u_z > 0` is `Ry(β)·(0, sin α, cos α)` with `α = asin u_y` and
//! `β = atan2(u_x, u_z)`. It enters where docs/model.md's scan-plane tilt `ε` does, so the tilt is a
//! constant error of the along-track angle exactly as `Δα` is of the scan angle.
//!
//! [`Georeferencer::new`] folds the constant factors (`ΔR_LN R_LN`, `ΔR_NG`, `a_L* − a_G*`)
//! once per system; [`Georeferencer::point_at_pose`] evaluates the rest per pulse.

use crate::error::ModelError;
use crate::frames::{Body, Ecef, Ned, Rotation, Scanner, Vector};
use crate::geodesy::{geodetic_to_ecef_trig, r_gw_trig};
use crate::params::Param;
use crate::rotation::RollPitchYaw;
use crate::system::{SystemModel, TrajectoryReference};
use crate::trajectory::{Pose, Trajectory};

/// One laser measurement.
#[derive(Copy, Clone, Debug, PartialEq, Default)]
pub struct Measurement {
    /// Pulse time, seconds, on the trajectory's time scale.
    pub time: f64,
    /// Range `ρ`, metres.
    pub range: f64,
    /// Scan angle `α`, radians; positive points the beam to starboard.
    pub scan_angle: f64,
    /// Along-track angle `β`, radians: the beam's rotation about the scanner y axis, positive
    /// forward; zero for a scanner whose beam stays in the scan plane.
    pub along_angle: f64,
}

impl Measurement {
    /// A pulse of a scanner whose beam stays in the scan plane (`β = 0`).
    #[inline]
    pub fn in_plane(time: f64, range: f64, scan_angle: f64) -> Self {
        Self {
            time,
            range,
            scan_angle,
            along_angle: 0.0,
        }
    }

    /// Checks that the range and both angles are finite, naming the first that is not (range,
    /// scan angle, along-track angle). The time needs no check here: a NaN time is outside every
    /// trajectory ([`ModelError::OutsideTrajectory`]).
    #[inline]
    pub fn check_finite(&self) -> Result<(), ModelError> {
        let field = if !self.range.is_finite() {
            ("range", self.range)
        } else if !self.scan_angle.is_finite() {
            ("scan_angle", self.scan_angle)
        } else if !self.along_angle.is_finite() {
            ("along_angle", self.along_angle)
        } else {
            return Ok(());
        };
        Err(ModelError::NonFinite {
            what: "measurement",
            index: 0,
            field: field.0,
            value: field.1,
        })
    }
}

/// The beam direction in the scanner frame: `d(α, ε) = Ry(ε) · (0, sin α, cos α)`.
#[inline]
pub fn beam_direction(scan_angle: f64, tilt: f64) -> Vector<Scanner> {
    let (sa, ca) = scan_angle.sin_cos();
    let (st, ct) = tilt.sin_cos();
    // Ry(ε)·(0, s, c) = (c·sin ε, s, c·cos ε)
    Vector::new(ca * st, sa, ca * ct)
}

/// The multi-sensor equation for one system, with its constant factors folded.
#[derive(Copy, Clone, Debug)]
pub struct Georeferencer {
    /// `R_LN* = ΔR_LN · R_LN`.
    pub r_ln: Rotation<Scanner, Body>,
    /// `ΔR_NG`.
    pub dr_ng: Rotation<Ned, Ned>,
    /// `a_L* − a_G*`, body frame.
    pub lever: Vector<Body>,
    /// `Δ_NED`.
    pub gnss_bias: Vector<Ned>,
    /// `1 + s_r`.
    pub range_factor: f64,
    /// `Δr`, metres.
    pub range_bias: f64,
    /// `1 + s_α`.
    pub angle_factor: f64,
    /// `Δα`, radians.
    pub angle_offset: f64,
    /// `ε`, radians.
    pub tilt: f64,
    /// `δt`, seconds.
    pub time_offset: f64,
}

impl Georeferencer {
    /// Folds a system's nominal installation and errors.
    pub fn new(system: &SystemModel) -> Self {
        let e = &system.errors;
        let [br, bp, by] = e.si3(Param::BoresightRoll);
        let [dn, de, dd] = e.si3(Param::InsAttitudeN);
        let dr_ln = RollPitchYaw::new(br, bp, by).matrix();
        let r_ln = Rotation::from_matrix(dr_ln * system.mounting.matrix());
        let dr_ng = Rotation::from_matrix(RollPitchYaw::new(dn, de, dd).matrix());
        let a_l = system.lever_arm_scanner + Vector::from_array(e.si3(Param::LeverArmScannerX));
        let a_g_nominal = match system.reference {
            TrajectoryReference::Imu => Vector::zeros(),
            TrajectoryReference::Antenna => system.lever_arm_antenna,
        };
        let a_g = a_g_nominal + Vector::from_array(e.si3(Param::LeverArmAntennaX));
        Self {
            r_ln,
            dr_ng,
            lever: a_l - a_g,
            gnss_bias: Vector::from_array(e.si3(Param::GnssBiasN)),
            range_factor: 1.0 + e.si(Param::RangeScalePpm),
            range_bias: e.si(Param::RangeBias),
            angle_factor: 1.0 + e.si(Param::ScanAngleScalePpm),
            angle_offset: e.si(Param::ScanAngleOffset),
            tilt: e.si(Param::ScanPlaneTilt),
            time_offset: e.si(Param::TimeOffset),
        }
    }

    /// `ρ*`, the corrected range.
    #[inline]
    pub fn range(&self, range: f64) -> f64 {
        range * self.range_factor + self.range_bias
    }
    /// `α*`, the corrected scan angle (radians).
    #[inline]
    pub fn scan_angle(&self, scan_angle: f64) -> f64 {
        scan_angle * self.angle_factor + self.angle_offset
    }
    /// The beam direction `d(α*, ε + β)` in the scanner frame.
    #[inline]
    pub fn beam(&self, scan_angle: f64, along_angle: f64) -> Vector<Scanner> {
        beam_direction(self.scan_angle(scan_angle), self.tilt + along_angle)
    }
    /// The body-frame vector from the IMU origin to the ground point,
    /// `ΔR_LN R_LN d(α*, ε + β) ρ* + a_L* − a_G*`.
    #[inline]
    pub fn body_vector(&self, range: f64, scan_angle: f64, along_angle: f64) -> Vector<Body> {
        self.r_ln * self.beam(scan_angle, along_angle) * self.range(range) + self.lever
    }

    /// The ground point for a pulse (range `ρ`, scan angle `α` and along-track angle `β`, radians)
    /// whose pose (already at `t + δt`) is known.
    #[inline]
    pub fn point_at_pose(&self, pose: &Pose, range: f64, scan_angle: f64, along_angle: f64) -> Vector<Ecef> {
        let g = &pose.position;
        let (sl, cl) = g.lat.sin_cos();
        let (so, co) = g.lon.sin_cos();
        let t_w = geodetic_to_ecef_trig(sl, cl, so, co, g.height);
        let r_gw = r_gw_trig(sl, cl, so, co);
        let r_ng = pose.attitude;
        // P*_W = t_W + R_GW Δ_NED + R_GW ΔR_NG R_NG (ΔR_LN R_LN d ρ* + a_L* − a_G*)
        t_w + r_gw * (self.gnss_bias + self.dr_ng * (r_ng * self.body_vector(range, scan_angle, along_angle)))
    }

    /// The ground point of one measurement: the trajectory is interpolated at `t + δt`.
    #[inline]
    pub fn point(&self, trajectory: &Trajectory, m: &Measurement) -> Result<Vector<Ecef>, ModelError> {
        m.check_finite()?;
        let pose = trajectory.interpolate(m.time + self.time_offset)?;
        Ok(self.point_at_pose(&pose, m.range, m.scan_angle, m.along_angle))
    }

    /// As [`Georeferencer::point`], with a segment hint kept between sequential calls.
    #[inline]
    pub fn point_hinted(
        &self,
        trajectory: &Trajectory,
        m: &Measurement,
        hint: &mut usize,
    ) -> Result<Vector<Ecef>, ModelError> {
        m.check_finite()?;
        let pose = trajectory.interpolate_hinted(m.time + self.time_offset, hint)?;
        Ok(self.point_at_pose(&pose, m.range, m.scan_angle, m.along_angle))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::TrajectorySample;

    /// Level flight due north at 1000 m over the equator.
    fn level_flight() -> Trajectory {
        let at = |time: f64, lat: f64| TrajectorySample {
            time,
            lat,
            height: 1000.0,
            ..Default::default()
        };
        Trajectory::new(vec![at(0.0, 0.0), at(1.0, 1e-5)]).unwrap()
    }

    #[test]
    fn a_non_finite_range_or_angle_is_rejected_by_name() {
        let good = Measurement {
            time: 0.5,
            range: 1000.0,
            scan_angle: 0.1,
            along_angle: 0.02,
        };
        assert!(good.check_finite().is_ok());
        let geo = Georeferencer::new(&SystemModel::default());
        let traj = level_flight();
        for (m, field) in [
            (
                Measurement {
                    range: f64::NAN,
                    ..good
                },
                "range",
            ),
            (
                Measurement {
                    scan_angle: f64::INFINITY,
                    ..good
                },
                "scan_angle",
            ),
            (
                Measurement {
                    along_angle: f64::NAN,
                    ..good
                },
                "along_angle",
            ),
            // The first bad field is the one named.
            (
                Measurement {
                    range: f64::NAN,
                    along_angle: f64::NAN,
                    ..good
                },
                "range",
            ),
        ] {
            let e = m.check_finite().unwrap_err();
            assert!(matches!(e, ModelError::NonFinite { field: f, .. } if f == field), "{e}");
            assert_eq!(
                e.to_string(),
                format!(
                    "measurement 0: {field} is not finite ({})",
                    if field == "scan_angle" { "inf" } else { "NaN" }
                )
            );
            // Both georeferencing paths refuse it rather than return a NaN point.
            assert!(geo.point(&traj, &m).is_err());
            assert!(geo.point_hinted(&traj, &m, &mut 0).is_err());
        }
        // A NaN time is outside the trajectory.
        let e = geo.point(&traj, &Measurement { time: f64::NAN, ..good }).unwrap_err();
        assert!(matches!(e, ModelError::OutsideTrajectory { .. }), "{e}");
    }
}
