//! WGS84 geodesy: geodetic ↔ ECEF, the local-level rotations `R_GW` (NED → ECEF) and
//! ECEF → ENU (docs/model.md sections 2, 3 and 5).
//!
//! Latitudes and longitudes are radians in the API; heights are ellipsoidal metres.
//!
//! # References
//! - NIMA TR8350.2, *Department of Defense World Geodetic System 1984*, 3rd ed. (2000):
//!   the ellipsoid constants.
//! - B. R. Bowring (1976), *Transformation from spatial to geographical coordinates*,
//!   Survey Review 23(181): the iteration used by [`ecef_to_geodetic`], here run to
//!   convergence with the robust height formula `h = p cos φ + z sin φ − a √(1 − e² sin² φ)`.

use crate::frames::{Ecef, Enu, Ned, Rotation, Vector};
use nalgebra::Matrix3;

/// WGS84 semi-major axis, metres.
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS84 semi-minor axis, metres.
pub const WGS84_B: f64 = WGS84_A * (1.0 - WGS84_F);
/// WGS84 first eccentricity squared.
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);
/// WGS84 second eccentricity squared.
pub const WGS84_EP2: f64 = WGS84_E2 / (1.0 - WGS84_E2);

/// A position on the WGS84 ellipsoid: latitude and longitude in radians, ellipsoidal height in metres.
#[derive(Copy, Clone, Debug, PartialEq, Default)]
pub struct Geodetic {
    /// Geodetic latitude, radians, positive north.
    pub lat: f64,
    /// Longitude, radians, positive east.
    pub lon: f64,
    /// Height above the WGS84 ellipsoid, metres.
    pub height: f64,
}

impl Geodetic {
    /// From radians and metres.
    pub const fn new(lat: f64, lon: f64, height: f64) -> Self {
        Self { lat, lon, height }
    }
    /// From degrees and metres.
    pub fn from_degrees(lat_deg: f64, lon_deg: f64, height: f64) -> Self {
        Self::new(lat_deg.to_radians(), lon_deg.to_radians(), height)
    }
    /// The ECEF position of this point.
    #[inline]
    pub fn to_ecef(&self) -> Vector<Ecef> {
        geodetic_to_ecef(self)
    }
}

/// Prime-vertical radius of curvature `N(φ) = a / √(1 − e² sin² φ)`.
#[inline]
pub fn prime_vertical_radius(sin_lat: f64) -> f64 {
    WGS84_A / (1.0 - WGS84_E2 * sin_lat * sin_lat).sqrt()
}

/// Geodetic → ECEF: `x = (N + h) cos φ cos λ`, `y = (N + h) cos φ sin λ`, `z = (N(1 − e²) + h) sin φ`.
#[inline]
pub fn geodetic_to_ecef(g: &Geodetic) -> Vector<Ecef> {
    let (sl, cl) = g.lat.sin_cos();
    let (so, co) = g.lon.sin_cos();
    geodetic_to_ecef_trig(sl, cl, so, co, g.height)
}

/// [`geodetic_to_ecef`] from precomputed sines and cosines (the hot loop has them already).
#[inline]
pub fn geodetic_to_ecef_trig(sin_lat: f64, cos_lat: f64, sin_lon: f64, cos_lon: f64, height: f64) -> Vector<Ecef> {
    let n = prime_vertical_radius(sin_lat);
    Vector::new(
        (n + height) * cos_lat * cos_lon,
        (n + height) * cos_lat * sin_lon,
        (n * (1.0 - WGS84_E2) + height) * sin_lat,
    )
}

/// ECEF → geodetic, converged Bowring iteration; sub-micrometre from −1 km to beyond 30 km,
/// at every latitude including the poles (where longitude is returned as `atan2(y, x)`, 0 on the axis).
///
/// ```
/// use alscal_model::geodesy::{ecef_to_geodetic, Geodetic};
/// let g = Geodetic::from_degrees(37.764, -119.024, 6992.0);
/// let back = ecef_to_geodetic(&g.to_ecef());
/// assert!((back.lat - g.lat).abs() < 1e-12 && (back.height - g.height).abs() < 1e-6);
/// ```
pub fn ecef_to_geodetic(p: &Vector<Ecef>) -> Geodetic {
    ecef_to_geodetic_trig(p).0
}

/// [`ecef_to_geodetic`], also returning the sine and cosine of the latitude (for callers
/// that project the point next, such as UTM output).
#[inline]
pub fn ecef_to_geodetic_trig(p: &Vector<Ecef>) -> (Geodetic, f64, f64) {
    let g = ecef_to_geodetic_sincos(p);
    let lat = g.sin_lat.atan2(g.cos_lat);
    let lon = p.v.y.atan2(p.v.x);
    (
        Geodetic {
            lat,
            lon,
            height: g.height,
        },
        g.sin_lat,
        g.cos_lat,
    )
}

/// A geodetic position held as the sines and cosines of latitude and longitude.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct GeodeticSinCos {
    /// sin φ.
    pub sin_lat: f64,
    /// cos φ (≥ 0).
    pub cos_lat: f64,
    /// sin λ.
    pub sin_lon: f64,
    /// cos λ.
    pub cos_lon: f64,
    /// Ellipsoidal height, metres.
    pub height: f64,
}

/// (s, c) / √(s² + c²): the sine and cosine of `atan2(s, c)` without evaluating it.
#[inline]
fn unit(s: f64, c: f64) -> (f64, f64) {
    let h = (s * s + c * c).sqrt();
    if h > 0.0 {
        (s / h, c / h)
    } else {
        (0.0, 1.0)
    }
}

/// ECEF → geodetic as sines and cosines, with no inverse trigonometric function: Bowring's
/// iteration from the parametric latitude `tan β = z / ((1 − f) p)`,
/// `tan φ = (z + e'² b sin³β) / (p − e² a cos³β)`, `tan β = (1 − f) tan φ`, each angle carried
/// as its normalised (sine, cosine) pair. One round is good to 1 μm below 10 km of height (8 μm
/// at 30 km); a second round, taken above 10 km or below −1 km, reaches machine precision. At
/// the poles (p = 0) the longitude is taken as 0.
#[inline]
pub fn ecef_to_geodetic_sincos(p: &Vector<Ecef>) -> GeodeticSinCos {
    let (x, y, z) = (p.v.x, p.v.y, p.v.z);
    let r = (x * x + y * y).sqrt();
    let (sin_lon, cos_lon) = unit(y, x);
    let (mut sb, mut cb) = unit(z, (1.0 - WGS84_F) * r);
    let mut round = 0;
    loop {
        let (sl, cl) = unit(
            z + WGS84_EP2 * WGS84_B * sb * sb * sb,
            r - WGS84_E2 * WGS84_A * cb * cb * cb,
        );
        let height = r * cl + z * sl - WGS84_A * (1.0 - WGS84_E2 * sl * sl).sqrt();
        round += 1;
        if round == 2 || (-1000.0..=10_000.0).contains(&height) {
            return GeodeticSinCos {
                sin_lat: sl,
                cos_lat: cl,
                sin_lon,
                cos_lon,
                height,
            };
        }
        (sb, cb) = unit((1.0 - WGS84_F) * sl, cl);
    }
}

/// `R_GW`: NED at (φ, λ) → ECEF. Its columns are the north, east and down unit vectors
/// `N = (−sinφ cosλ, −sinφ sinλ, cosφ)`, `E = (−sinλ, cosλ, 0)`, `D = (−cosφ cosλ, −cosφ sinλ, −sinφ)`
/// (docs/model.md section 3).
#[inline]
pub fn r_gw(lat: f64, lon: f64) -> Rotation<Ned, Ecef> {
    let (sl, cl) = lat.sin_cos();
    let (so, co) = lon.sin_cos();
    r_gw_trig(sl, cl, so, co)
}

/// [`r_gw`] from precomputed sines and cosines.
#[inline]
pub fn r_gw_trig(sl: f64, cl: f64, so: f64, co: f64) -> Rotation<Ned, Ecef> {
    Rotation::from_matrix(Matrix3::new(
        -sl * co,
        -so,
        -cl * co,
        -sl * so,
        co,
        -cl * so,
        cl,
        0.0,
        -sl,
    ))
}

/// ECEF → local east/north/up at (φ, λ): rows are the east, north and up unit vectors.
#[inline]
pub fn r_ecef_enu(lat: f64, lon: f64) -> Rotation<Ecef, Enu> {
    let (sl, cl) = lat.sin_cos();
    let (so, co) = lon.sin_cos();
    Rotation::from_matrix(Matrix3::new(-so, co, 0.0, -sl * co, -sl * so, cl, cl * co, cl * so, sl))
}

/// A displacement `d` (ECEF components) expressed in east/north/up at the geodetic position `at`.
#[inline]
pub fn ecef_displacement_to_enu(d: &Vector<Ecef>, at: &Geodetic) -> Vector<Enu> {
    r_ecef_enu(at.lat, at.lon) * *d
}

/// Wraps an angle (radians) to (−π, π].
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    let two_pi = core::f64::consts::TAU;
    let mut w = a % two_pi;
    if w > core::f64::consts::PI {
        w -= two_pi;
    } else if w <= -core::f64::consts::PI {
        w += two_pi;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn round_trip_sub_millimetre_everywhere() {
        // Latitudes from pole to pole (both poles exactly), heights −1 km to +30 km.
        let mut worst: f64 = 0.0;
        for i in 0..=180 {
            let lat = (-90.0 + i as f64).to_radians();
            for &h in &[-1000.0, 0.0, 137.5, 6992.0, 15_000.0, 30_000.0] {
                for &lon in &[-179.9f64, -119.024, 0.0, 45.0, 180.0] {
                    let g = Geodetic::new(lat, lon.to_radians(), h);
                    let p = g.to_ecef();
                    let back = ecef_to_geodetic(&p).to_ecef();
                    worst = worst.max((back - p).norm());
                }
            }
        }
        // One Bowring round below 10 km is good to 1 μm, two rounds above: 2 μm bounds both.
        assert!(worst < 2e-6, "worst ECEF round-trip error {worst} m");
    }

    #[test]
    fn known_points() {
        // Equator / prime meridian, and the north pole.
        let p = Geodetic::new(0.0, 0.0, 0.0).to_ecef();
        assert_relative_eq!(p.v.x, WGS84_A, epsilon = 1e-9);
        let p = Geodetic::from_degrees(90.0, 0.0, 0.0).to_ecef();
        assert_relative_eq!(p.v.z, WGS84_B, epsilon = 1e-9);
        assert!(p.v.x.abs() < 1e-9);
        let g = ecef_to_geodetic(&Vector::new(0.0, 0.0, WGS84_B + 100.0));
        assert_relative_eq!(g.lat, core::f64::consts::FRAC_PI_2, epsilon = 1e-15);
        assert_relative_eq!(g.height, 100.0, epsilon = 1e-9);
        let g = ecef_to_geodetic(&Vector::new(0.0, 0.0, -WGS84_B - 5.0));
        assert_relative_eq!(g.lat, -core::f64::consts::FRAC_PI_2, epsilon = 1e-15);
        assert_relative_eq!(g.height, 5.0, epsilon = 1e-9);
    }

    #[test]
    fn r_gw_columns_are_ned_and_orthonormal() {
        let (lat, lon) = (0.659_f64, -2.077_f64);
        let r = r_gw(lat, lon).m;
        assert_relative_eq!(r * r.transpose(), Matrix3::identity(), epsilon = 1e-15);
        assert_relative_eq!(r.determinant(), 1.0, epsilon = 1e-15);
        // Down points from the surface point towards lower height.
        let g = Geodetic::new(lat, lon, 100.0);
        let below = Geodetic::new(lat, lon, 99.0);
        let d = (below.to_ecef() - g.to_ecef()).v;
        assert_relative_eq!(d, r.column(2).into_owned(), epsilon = 1e-8);
        // North: a small step in latitude.
        let n = Geodetic::new(lat + 1e-7, lon, 100.0).to_ecef() - g.to_ecef();
        assert_relative_eq!(n.v.normalize(), r.column(0).into_owned(), epsilon = 1e-6);
        // ENU is NED re-ordered with up = −down.
        let enu = r_ecef_enu(lat, lon).m;
        assert_relative_eq!(enu.row(0).transpose(), r.column(1).into_owned(), epsilon = 1e-15);
        assert_relative_eq!(enu.row(1).transpose(), r.column(0).into_owned(), epsilon = 1e-15);
        assert_relative_eq!(enu.row(2).transpose(), -r.column(2).into_owned(), epsilon = 1e-15);
    }

    #[test]
    fn wrap_pi_range() {
        assert_relative_eq!(
            wrap_pi(3.0 * core::f64::consts::PI),
            core::f64::consts::PI,
            epsilon = 1e-12
        );
        assert_relative_eq!(wrap_pi(-0.1), -0.1);
        assert_relative_eq!(wrap_pi(core::f64::consts::TAU + 0.2), 0.2, epsilon = 1e-12);
    }
}
