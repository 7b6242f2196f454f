//! The GNSS/INS trajectory and its interpolation to pulse times (docs/model.md section 3; the
//! seed's section 2.2 on interpolation errors).
//!
//! # Method
//!
//! A trajectory is a list of epochs with strictly increasing time, each with a geodetic
//! position of the reference point (IMU or antenna) and the body attitude (roll, pitch,
//! heading: `R_NG = Rz(heading) Ry(pitch) Rx(roll)`). At a time `t` between epochs `i` and
//! `i+1`, with `u = (t − tᵢ)/(tᵢ₊₁ − tᵢ)`:
//!
//! - **position**: latitude, longitude and ellipsoidal height are interpolated linearly in
//!   `u`; the longitude difference is taken modulo 2π, so a segment across the ±180° meridian
//!   interpolates the short way;
//! - **attitude**: the unit quaternions of `R_NG` are interpolated by spherical linear
//!   interpolation (slerp): `q(u) = qᵢ ⊗ exp(u · log(qᵢ⁻¹ ⊗ qᵢ₊₁))`, the rotation at
//!   constant body angular rate between the two epochs. The shorter of the two quaternion
//!   arcs is used, so a heading going 359° → 1° turns 2°, not 358°, and roll/pitch/heading are
//!   never interpolated as numbers.
//!
//! A time before the first or after the last epoch is an error ([`ModelError::OutsideTrajectory`]),
//! never an extrapolation. Linear position interpolation between 200 Hz INS epochs at 60 m/s and
//! 1 g of acceleration is off by at most `a Δt²/8 ≈ 3 μm`; at sparser epochs the interpolation error
//! is real and is what the seed's section 2.2 calls interpolation error (the simulator measures it).

use crate::error::ModelError;
use crate::frames::{Body, Ned, Rotation};
use crate::geodesy::{wrap_pi, Geodetic};
use crate::rotation::RollPitchYaw;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// One trajectory epoch: time (s), position of the reference point, attitude (radians).
#[derive(Copy, Clone, Debug, PartialEq, Default)]
pub struct TrajectorySample {
    /// Time, seconds (GPS seconds of the week or adjusted standard GPS time: the measurements' time scale).
    pub time: f64,
    /// Geodetic latitude, radians.
    pub lat: f64,
    /// Longitude, radians.
    pub lon: f64,
    /// Ellipsoidal height, metres.
    pub height: f64,
    /// Roll, radians.
    pub roll: f64,
    /// Pitch, radians.
    pub pitch: f64,
    /// True heading, radians clockwise from north.
    pub heading: f64,
}

impl TrajectorySample {
    /// The attitude as roll, pitch, yaw (= heading).
    pub fn attitude(&self) -> RollPitchYaw {
        RollPitchYaw::new(self.roll, self.pitch, self.heading)
    }
}

/// The interpolated state at one time.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Pose {
    /// The time.
    pub time: f64,
    /// Position of the trajectory's reference point.
    pub position: Geodetic,
    /// `R_NG`: body → NED.
    pub attitude: Rotation<Body, Ned>,
}

/// The time derivative of the interpolated state within one segment (constant there).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct PoseRate {
    /// d(lat)/dt, rad/s.
    pub lat: f64,
    /// d(lon)/dt, rad/s.
    pub lon: f64,
    /// d(height)/dt, m/s.
    pub height: f64,
    /// Body angular rate ω (rad/s, body axes): `dR_NG/dt = R_NG [ω]×`.
    pub omega_body: Vector3<f64>,
}

/// A validated trajectory, ready for interpolation.
#[derive(Clone, Debug)]
pub struct Trajectory {
    samples: Vec<TrajectorySample>,
    quats: Vec<UnitQuaternion<f64>>,
}

impl Trajectory {
    /// Validates the samples (at least two, every value finite, times strictly increasing).
    pub fn new(samples: Vec<TrajectorySample>) -> Result<Self, ModelError> {
        if samples.len() < 2 {
            return Err(ModelError::TooFewRecords(samples.len()));
        }
        for (i, s) in samples.iter().enumerate() {
            for (field, value) in [
                ("time", s.time),
                ("latitude", s.lat),
                ("longitude", s.lon),
                ("height", s.height),
                ("roll", s.roll),
                ("pitch", s.pitch),
                ("heading", s.heading),
            ] {
                if !value.is_finite() {
                    return Err(ModelError::NonFinite {
                        what: "trajectory record",
                        index: i,
                        field,
                        value,
                    });
                }
            }
            if i > 0 && s.time <= samples[i - 1].time {
                return Err(ModelError::NonIncreasingTime {
                    index: i,
                    previous: samples[i - 1].time,
                    time: s.time,
                });
            }
        }
        let mut quats: Vec<UnitQuaternion<f64>> = Vec::with_capacity(samples.len());
        for s in &samples {
            let mut q = s.attitude().quaternion();
            // Keep consecutive quaternions on the same hemisphere: the short arc.
            if let Some(prev) = quats.last() {
                if prev.coords.dot(&q.coords) < 0.0 {
                    q = UnitQuaternion::new_unchecked(-q.into_inner());
                }
            }
            quats.push(q);
        }
        Ok(Self { samples, quats })
    }

    /// The epochs.
    pub fn samples(&self) -> &[TrajectorySample] {
        &self.samples
    }
    /// Number of epochs.
    pub fn len(&self) -> usize {
        self.samples.len()
    }
    /// Never true: a trajectory has at least two epochs.
    pub fn is_empty(&self) -> bool {
        false
    }
    /// First and last epoch times.
    pub fn span(&self) -> (f64, f64) {
        (self.samples[0].time, self.samples[self.samples.len() - 1].time)
    }

    /// The segment `i` with `tᵢ ≤ t ≤ tᵢ₊₁`, trying `hint` and its successor before a binary search.
    #[inline]
    pub fn segment(&self, t: f64, hint: usize) -> Result<usize, ModelError> {
        let s = &self.samples;
        let n = s.len();
        // Written so that NaN fails the test and reports as outside.
        if !(t >= s[0].time && t <= s[n - 1].time) {
            let (start, end) = self.span();
            return Err(ModelError::OutsideTrajectory { time: t, start, end });
        }
        if hint + 1 < n && s[hint].time <= t && t <= s[hint + 1].time {
            return Ok(hint);
        }
        if hint + 2 < n && s[hint + 1].time <= t && t <= s[hint + 2].time {
            return Ok(hint + 1);
        }
        let i = s.partition_point(|x| x.time <= t);
        Ok(i.saturating_sub(1).min(n - 2))
    }

    /// The pose at time `t`.
    #[inline]
    pub fn interpolate(&self, t: f64) -> Result<Pose, ModelError> {
        let mut hint = 0;
        self.interpolate_hinted(t, &mut hint)
    }

    /// The pose at time `t`, with a segment hint that sequential callers keep between calls.
    #[inline]
    pub fn interpolate_hinted(&self, t: f64, hint: &mut usize) -> Result<Pose, ModelError> {
        let i = self.segment(t, *hint)?;
        *hint = i;
        Ok(self.interpolate_in(i, t))
    }

    #[inline]
    fn interpolate_in(&self, i: usize, t: f64) -> Pose {
        let (a, b) = (&self.samples[i], &self.samples[i + 1]);
        let u = (t - a.time) / (b.time - a.time);
        let position = Geodetic {
            lat: a.lat + u * (b.lat - a.lat),
            lon: a.lon + u * wrap_pi(b.lon - a.lon),
            height: a.height + u * (b.height - a.height),
        };
        let (q0, q1) = (&self.quats[i], &self.quats[i + 1]);
        let rel = q0.inverse() * q1; // body-frame rotation from epoch i to i+1
        let r = rel.into_inner();
        let vn = r.imag().norm();
        let q = if vn < 1e-300 {
            *q0
        } else {
            let half = vn.atan2(r.w);
            let (s, c) = (u * half).sin_cos();
            let axis = r.imag() / vn;
            q0 * UnitQuaternion::new_unchecked(Quaternion::from_parts(c, axis * s))
        };
        Pose {
            time: t,
            position,
            attitude: Rotation::from_matrix(quat_matrix(&q)),
        }
    }

    /// The pose's time derivative within the segment containing `t` (the interpolation's
    /// own derivative: constant velocity in lat/lon/height and constant body angular rate).
    pub fn rate(&self, t: f64) -> Result<PoseRate, ModelError> {
        let i = self.segment(t, 0)?;
        let (a, b) = (&self.samples[i], &self.samples[i + 1]);
        let dt = b.time - a.time;
        let rel = self.quats[i].inverse() * self.quats[i + 1];
        let omega_body = rel.scaled_axis() / dt;
        Ok(PoseRate {
            lat: (b.lat - a.lat) / dt,
            lon: wrap_pi(b.lon - a.lon) / dt,
            height: (b.height - a.height) / dt,
            omega_body,
        })
    }
}

impl Trajectory {
    /// The pose's time derivative as the secant between the epochs about `t ± half_window`, never
    /// closer than one epoch outside the segment that contains `t`.
    ///
    /// For a recorded trajectory with epoch-to-epoch (white) noise this is the rate to put in the
    /// time offset's derivative ([`crate::jacobian`]): the segment's own derivative carries the
    /// derivative of that noise, which is large (0.002° at 200 Hz: 0.6°/s) and correlated with the
    /// noise of a point inside the segment, so an adjustment that uses it as the regressor of the
    /// time offset is biased (errors in variables), most where the scan sweeps always the same way
    /// (a polygon scanner). The secant's end epochs carry independent noise, divided by the wider
    /// span. Near the ends the window is cut to the trajectory.
    pub fn rate_over(&self, t: f64, half_window: f64) -> Result<PoseRate, ModelError> {
        let k = self.segment(t, 0)?;
        let n = self.samples.len();
        let (start, end) = self.span();
        let lo = self.segment((t - half_window).max(start), k)?.min(k.saturating_sub(1));
        let hi = (self.segment((t + half_window).min(end), k)? + 1).max((k + 2).min(n - 1));
        let (a, b) = (&self.samples[lo], &self.samples[hi]);
        let dt = b.time - a.time;
        let rel = self.quats[lo].inverse() * self.quats[hi];
        Ok(PoseRate {
            lat: (b.lat - a.lat) / dt,
            lon: wrap_pi(b.lon - a.lon) / dt,
            height: (b.height - a.height) / dt,
            omega_body: rel.scaled_axis() / dt,
        })
    }
}

/// Rotation matrix of a unit quaternion, written out (the hot loop calls it per point).
#[inline]
fn quat_matrix(q: &UnitQuaternion<f64>) -> Matrix3<f64> {
    let q = q.quaternion();
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let (xx, yy, zz) = (x * x, y * y, z * z);
    let (xy, xz, yz) = (x * y, x * z, y * z);
    let (wx, wy, wz) = (w * x, w * y, w * z);
    Matrix3::new(
        1.0 - 2.0 * (yy + zz),
        2.0 * (xy - wz),
        2.0 * (xz + wy),
        2.0 * (xy + wz),
        1.0 - 2.0 * (xx + zz),
        2.0 * (yz - wx),
        2.0 * (xz - wy),
        2.0 * (yz + wx),
        1.0 - 2.0 * (xx + yy),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn sample(time: f64, heading_deg: f64) -> TrajectorySample {
        TrajectorySample {
            time,
            lat: 0.5,
            lon: 0.1,
            height: 1000.0 + time,
            roll: 0.01,
            pitch: -0.02,
            heading: heading_deg.to_radians(),
        }
    }

    #[test]
    fn heading_wraps_through_north() {
        let t = Trajectory::new(vec![sample(0.0, 359.0), sample(1.0, 1.0)]).unwrap();
        let p = t.interpolate(0.5).unwrap();
        let a = RollPitchYaw::from_matrix(&p.attitude.m);
        assert_relative_eq!(a.yaw, 0.0, epsilon = 1e-4); // halfway between 359° and 1° is 0°
        let p = t.interpolate(0.25).unwrap();
        let a = RollPitchYaw::from_matrix(&p.attitude.m);
        assert_relative_eq!(a.yaw.to_degrees(), -0.5, epsilon = 1e-3);
    }

    #[test]
    fn the_windowed_rate_is_the_secant_and_skips_the_own_segment() {
        // 200 Hz, heading turning at 2°/s, with an alternating ±0.002° heading "noise": the
        // segment's own rate is off by 0.004°/5 ms = 0.8°/s, the secant over ±0.05 s (21 epochs,
        // ends of opposite sign) by 0.004°/0.105 s = 0.038°/s.
        let noise = |i: usize| if i.is_multiple_of(2) { 0.002 } else { -0.002 };
        let t = Trajectory::new(
            (0..400)
                .map(|i| sample(i as f64 * 0.005, 2.0 * i as f64 * 0.005 + noise(i)))
                .collect(),
        )
        .unwrap();
        let tc = 1.0012;
        let own = t.rate(tc).unwrap();
        let win = t.rate_over(tc, 0.05).unwrap();
        // ω_body about z is the heading rate here up to the roll/pitch tilt (cos of 0.02 rad).
        let off = |r: &PoseRate| (r.omega_body.z.to_degrees() - 2.0).abs();
        assert!((off(&own) - 0.8).abs() < 0.01, "{}", off(&own));
        assert!((off(&win) - 0.004 / 0.105).abs() < 0.002, "{}", off(&win));
        assert_relative_eq!(win.height, 1.0, epsilon = 1e-9);
        // The end epochs are never the own segment's, even with a window shorter than an epoch:
        // then the secant over the three segments around it (0.004°/0.015 s = 0.27°/s off).
        let narrow = t.rate_over(tc, 1e-4).unwrap();
        assert!((off(&narrow) - 0.004 / 0.015).abs() < 0.005, "{}", off(&narrow));
        // Cut at the ends of the trajectory.
        assert!(t.rate_over(0.001, 0.05).is_ok() && t.rate_over(1.994, 0.05).is_ok());
        assert!(t.rate_over(2.5, 0.05).is_err());
    }

    #[test]
    fn exact_at_epochs_and_linear_between() {
        let t = Trajectory::new(vec![sample(10.0, 30.0), sample(11.0, 40.0), sample(12.0, 45.0)]).unwrap();
        for s in t.samples() {
            let p = t.interpolate(s.time).unwrap();
            assert_relative_eq!(p.position.height, s.height, epsilon = 1e-9);
            assert_relative_eq!(p.attitude.m, s.attitude().matrix(), epsilon = 1e-12);
        }
        let p = t.interpolate(11.5).unwrap();
        assert_relative_eq!(p.position.height, 1011.5, epsilon = 1e-9);
    }

    #[test]
    fn outside_and_bad_input_are_errors() {
        let t = Trajectory::new(vec![sample(10.0, 0.0), sample(11.0, 0.0)]).unwrap();
        assert!(matches!(
            t.interpolate(9.999),
            Err(ModelError::OutsideTrajectory { .. })
        ));
        assert!(matches!(
            t.interpolate(11.001),
            Err(ModelError::OutsideTrajectory { .. })
        ));
        assert!(matches!(
            t.interpolate(f64::NAN),
            Err(ModelError::OutsideTrajectory { .. })
        ));
        assert!(matches!(
            Trajectory::new(vec![sample(10.0, 0.0), sample(10.0, 0.0)]),
            Err(ModelError::NonIncreasingTime { index: 1, .. })
        ));
        let mut s = sample(11.0, 0.0);
        s.lat = f64::NAN;
        assert!(matches!(
            Trajectory::new(vec![sample(10.0, 0.0), s]),
            Err(ModelError::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            Trajectory::new(vec![sample(10.0, 0.0)]),
            Err(ModelError::TooFewRecords(1))
        ));
    }

    #[test]
    fn rate_matches_finite_difference_of_interpolation() {
        let mut b = sample(1.0, 50.0);
        b.roll = 0.2;
        b.pitch = 0.1;
        b.lon = 0.1001;
        let t = Trajectory::new(vec![sample(0.0, 40.0), b]).unwrap();
        let (tc, h) = (0.4, 1e-5);
        let r = t.rate(tc).unwrap();
        let (p0, p1, pc) = (
            t.interpolate(tc - h).unwrap(),
            t.interpolate(tc + h).unwrap(),
            t.interpolate(tc).unwrap(),
        );
        let dr = (p1.attitude.m - p0.attitude.m) / (2.0 * h);
        let expected = pc.attitude.m * r.omega_body.cross_matrix();
        assert_relative_eq!(dr, expected, epsilon = 1e-8);
        assert_relative_eq!(r.lon, (p1.position.lon - p0.position.lon) / (2.0 * h), epsilon = 1e-10);
    }

    #[test]
    fn longitude_interpolates_across_antimeridian() {
        let mut a = sample(0.0, 90.0);
        let mut b = sample(1.0, 90.0);
        a.lon = 179.9f64.to_radians();
        b.lon = (-179.9f64).to_radians();
        let t = Trajectory::new(vec![a, b]).unwrap();
        let p = t.interpolate(0.5).unwrap();
        assert_relative_eq!(wrap_pi(p.position.lon).abs(), core::f64::consts::PI, epsilon = 1e-12);
    }
}
