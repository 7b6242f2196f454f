//! Elementary rotations and the project's one Euler convention (docs/model.md section 3).
//!
//! Every "roll, pitch, yaw" triple in alscal means `Rz(yaw) · Ry(pitch) · Rx(roll)`, with
//!
//! ```text
//! Rx(a) = [[1,0,0],[0,cos a,−sin a],[0,sin a,cos a]]
//! Ry(a) = [[cos a,0,sin a],[0,1,0],[−sin a,0,cos a]]
//! Rz(a) = [[cos a,−sin a,0],[sin a,cos a,0],[0,0,1]]
//! ```
//!
//! Angles here are radians; degrees exist only at the edges (files, the command line).

use nalgebra::{Matrix3, UnitQuaternion};

/// `Rx(a)`, a right-handed rotation by `a` radians about x.
#[inline]
pub fn rx(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// `Ry(a)`, a right-handed rotation by `a` radians about y.
#[inline]
pub fn ry(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// `Rz(a)`, a right-handed rotation by `a` radians about z.
#[inline]
pub fn rz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Derivative of [`rx`] with respect to its angle.
#[inline]
pub fn drx(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(0.0, 0.0, 0.0, 0.0, -s, -c, 0.0, c, -s)
}

/// Derivative of [`ry`] with respect to its angle.
#[inline]
pub fn dry(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(-s, 0.0, c, 0.0, 0.0, 0.0, -c, 0.0, -s)
}

/// Derivative of [`rz`] with respect to its angle.
#[inline]
pub fn drz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(-s, -c, 0.0, c, -s, 0.0, 0.0, 0.0, 0.0)
}

/// Roll, pitch and yaw in radians, composed as `Rz(yaw) · Ry(pitch) · Rx(roll)`.
///
/// The same type serves the body attitude (roll, pitch, heading), the nominal mounting
/// `R_LN`, the boresight `ΔR_LN` and (with roll, pitch, yaw read as the rotations about
/// north, east, down) the INS attitude error `ΔR_NG`.
#[derive(Copy, Clone, Debug, PartialEq, Default)]
pub struct RollPitchYaw {
    /// Rotation about x, radians.
    pub roll: f64,
    /// Rotation about y, radians.
    pub pitch: f64,
    /// Rotation about z, radians.
    pub yaw: f64,
}

impl RollPitchYaw {
    /// From radians.
    pub const fn new(roll: f64, pitch: f64, yaw: f64) -> Self {
        Self { roll, pitch, yaw }
    }
    /// From degrees.
    pub fn from_degrees(roll: f64, pitch: f64, yaw: f64) -> Self {
        Self::new(roll.to_radians(), pitch.to_radians(), yaw.to_radians())
    }
    /// The matrix `Rz(yaw) · Ry(pitch) · Rx(roll)`.
    ///
    /// ```
    /// use alscal_model::rotation::{rx, ry, rz, RollPitchYaw};
    /// let a = RollPitchYaw::from_degrees(10.0, -20.0, 165.0);
    /// let expected = rz(a.yaw) * ry(a.pitch) * rx(a.roll);
    /// assert!((a.matrix() - expected).norm() < 1e-15);
    /// ```
    #[inline]
    pub fn matrix(&self) -> Matrix3<f64> {
        let (sr, cr) = self.roll.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        let (sy, cy) = self.yaw.sin_cos();
        Matrix3::new(
            cy * cp,
            cy * sp * sr - sy * cr,
            cy * sp * cr + sy * sr,
            sy * cp,
            sy * sp * sr + cy * cr,
            sy * sp * cr - cy * sr,
            -sp,
            cp * sr,
            cp * cr,
        )
    }
    /// The same rotation as a unit quaternion.
    #[inline]
    pub fn quaternion(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_euler_angles(self.roll, self.pitch, self.yaw)
    }
    /// Recovers roll, pitch, yaw (radians, yaw in (−π, π]) from a rotation matrix built as
    /// `Rz Ry Rx`. Pitch is in [−π/2, π/2].
    pub fn from_matrix(m: &Matrix3<f64>) -> Self {
        let pitch = (-m[(2, 0)]).clamp(-1.0, 1.0).asin();
        let roll = m[(2, 1)].atan2(m[(2, 2)]);
        let yaw = m[(1, 0)].atan2(m[(0, 0)]);
        Self { roll, pitch, yaw }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn composed_matrix_matches_product_of_elementary_rotations() {
        for &(r, p, y) in &[(0.1, 0.2, 0.3), (-1.54, -1.54, 0.0), (3.0, -1.2, -2.9)] {
            let a = RollPitchYaw::new(r, p, y);
            assert_relative_eq!(a.matrix(), rz(y) * ry(p) * rx(r), epsilon = 1e-15);
            // nalgebra's from_euler_angles uses the same Rz·Ry·Rx order.
            assert_relative_eq!(
                a.quaternion().to_rotation_matrix().into_inner(),
                a.matrix(),
                epsilon = 1e-14
            );
        }
    }

    #[test]
    fn elementary_rotations_follow_model_md() {
        // Rx(90°) takes y to z; Ry(90°) takes z to x; Rz(90°) takes x to y.
        let q = core::f64::consts::FRAC_PI_2;
        let y = nalgebra::Vector3::y();
        assert_relative_eq!(rx(q) * y, nalgebra::Vector3::z(), epsilon = 1e-15);
        assert_relative_eq!(ry(q) * nalgebra::Vector3::z(), nalgebra::Vector3::x(), epsilon = 1e-15);
        assert_relative_eq!(rz(q) * nalgebra::Vector3::x(), y, epsilon = 1e-15);
    }

    #[test]
    fn derivatives_match_central_differences() {
        let h = 1e-6;
        for &a in &[0.0, 0.3, -2.0] {
            for (f, df) in [(rx as fn(f64) -> _, drx as fn(f64) -> _), (ry, dry), (rz, drz)] {
                let fd = (f(a + h) - f(a - h)) / (2.0 * h);
                assert_relative_eq!(fd, df(a), epsilon = 1e-9);
            }
        }
    }

    #[test]
    fn matrix_round_trips_through_angles() {
        let a = RollPitchYaw::new(0.4, -0.7, 2.5);
        let b = RollPitchYaw::from_matrix(&a.matrix());
        assert_relative_eq!(a.roll, b.roll, epsilon = 1e-12);
        assert_relative_eq!(a.pitch, b.pitch, epsilon = 1e-12);
        assert_relative_eq!(a.yaw, b.yaw, epsilon = 1e-12);
    }
}
