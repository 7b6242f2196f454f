//! Universal Transverse Mercator on WGS84, by Krüger's series to sixth order in the third
//! flattening `n` (accurate to about 5 nm within 3900 km of the central meridian).
//!
//! # References
//! - C. F. F. Karney (2011), *Transverse Mercator with an accuracy of a few nanometers*,
//!   J. Geodesy 85(8), 475–485, eqs. (7)–(11), (35)–(36): the series and coefficients.
//! - NGA.SIG.0012 (2014), *The Universal Grids*: zones, k₀ = 0.9996, false easting 500 km,
//!   false northing 10 000 km in the south.

use crate::geodesy::{WGS84_A, WGS84_E2, WGS84_F};

/// A UTM zone (1–60) and hemisphere.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct UtmZone {
    /// Zone number, 1–60.
    pub zone: u8,
    /// True for the northern hemisphere (false northing 0).
    pub north: bool,
}

impl UtmZone {
    /// The standard zone of a longitude (degrees) and latitude (degrees), without the
    /// Norway/Svalbard exceptions.
    pub fn from_lon_lat(lon_deg: f64, lat_deg: f64) -> Self {
        let l = (lon_deg + 180.0).rem_euclid(360.0);
        let zone = ((l / 6.0).floor() as u8).min(59) + 1;
        Self {
            zone,
            north: lat_deg >= 0.0,
        }
    }
    /// Central meridian, radians.
    pub fn central_meridian(&self) -> f64 {
        (-183.0 + 6.0 * self.zone as f64).to_radians()
    }
    /// The EPSG code of WGS 84 / UTM in this zone (326zz north, 327zz south).
    pub fn epsg(&self) -> u32 {
        (if self.north { 32600 } else { 32700 }) + self.zone as u32
    }
    /// From an EPSG code 32601–32660 or 32701–32760.
    pub fn from_epsg(code: u32) -> Option<Self> {
        match code {
            32601..=32660 => Some(Self {
                zone: (code - 32600) as u8,
                north: true,
            }),
            32701..=32760 => Some(Self {
                zone: (code - 32700) as u8,
                north: false,
            }),
            _ => None,
        }
    }
}

const K0: f64 = 0.9996;
const FALSE_EASTING: f64 = 500_000.0;
const FALSE_NORTHING_SOUTH: f64 = 10_000_000.0;

struct Series {
    a_rect: f64,
    alpha: [f64; 6],
    beta: [f64; 6],
    e: f64,
}

static SERIES: std::sync::LazyLock<Series> = std::sync::LazyLock::new(series);

fn series() -> Series {
    let n = WGS84_F / (2.0 - WGS84_F);
    let (n2, n3) = (n * n, n * n * n);
    let (n4, n5, n6) = (n2 * n2, n2 * n3, n3 * n3);
    Series {
        a_rect: WGS84_A / (1.0 + n) * (1.0 + n2 / 4.0 + n4 / 64.0 + n6 / 256.0),
        alpha: [
            n / 2.0 - 2.0 * n2 / 3.0 + 5.0 * n3 / 16.0 + 41.0 * n4 / 180.0 - 127.0 * n5 / 288.0 + 7891.0 * n6 / 37800.0,
            13.0 * n2 / 48.0 - 3.0 * n3 / 5.0 + 557.0 * n4 / 1440.0 + 281.0 * n5 / 630.0 - 1983433.0 * n6 / 1935360.0,
            61.0 * n3 / 240.0 - 103.0 * n4 / 140.0 + 15061.0 * n5 / 26880.0 + 167603.0 * n6 / 181440.0,
            49561.0 * n4 / 161280.0 - 179.0 * n5 / 168.0 + 6601661.0 * n6 / 7257600.0,
            34729.0 * n5 / 80640.0 - 3418889.0 * n6 / 1995840.0,
            212378941.0 * n6 / 319334400.0,
        ],
        beta: [
            n / 2.0 - 2.0 * n2 / 3.0 + 37.0 * n3 / 96.0 - n4 / 360.0 - 81.0 * n5 / 512.0 + 96199.0 * n6 / 604800.0,
            n2 / 48.0 + n3 / 15.0 - 437.0 * n4 / 1440.0 + 46.0 * n5 / 105.0 - 1118711.0 * n6 / 3870720.0,
            17.0 * n3 / 480.0 - 37.0 * n4 / 840.0 - 209.0 * n5 / 4480.0 + 5569.0 * n6 / 90720.0,
            4397.0 * n4 / 161280.0 - 11.0 * n5 / 504.0 - 830251.0 * n6 / 7257600.0,
            4583.0 * n5 / 161280.0 - 108847.0 * n6 / 3991680.0,
            20648693.0 * n6 / 638668800.0,
        ],
        e: WGS84_E2.sqrt(),
    }
}

/// `ζ + sign · Σⱼ cⱼ sin(2jζ)` for complex `ζ = x + iy`, returned as (real, imaginary).
#[inline]
fn clenshaw_add(x: f64, y: f64, c: &[f64; 6], sign: f64) -> (f64, f64) {
    let (s2x, c2x) = (2.0 * x).sin_cos();
    let e = (2.0 * y).exp();
    let (sh, ch) = ((e - 1.0 / e) / 2.0, (e + 1.0 / e) / 2.0);
    // cos θ and sin θ for θ = 2ζ.
    let (cr, ci) = (c2x * ch, -s2x * sh);
    let (sr, si) = (s2x * ch, c2x * sh);
    let (mut b1r, mut b1i, mut b2r, mut b2i) = (0.0, 0.0, 0.0, 0.0);
    for a in c.iter().rev() {
        // b₀ = a + 2 cos θ · b₁ − b₂
        let b0r = a + 2.0 * (cr * b1r - ci * b1i) - b2r;
        let b0i = 2.0 * (cr * b1i + ci * b1r) - b2i;
        (b2r, b2i, b1r, b1i) = (b1r, b1i, b0r, b0i);
    }
    // Σ = sin θ · b₁
    (x + sign * (sr * b1r - si * b1i), y + sign * (sr * b1i + si * b1r))
}

/// Geodetic latitude and longitude (radians) → UTM easting and northing (metres) in `zone`.
pub fn to_utm(lat: f64, lon: f64, zone: UtmZone) -> (f64, f64) {
    let (sl, cl) = lat.sin_cos();
    to_utm_trig(sl, cl, lon, zone)
}

/// [`to_utm`] from the latitude's sine and cosine (see `geodesy::ecef_to_geodetic_trig`).
#[inline]
pub fn to_utm_trig(sin_lat: f64, cos_lat: f64, lon: f64, zone: UtmZone) -> (f64, f64) {
    let (sdl, cdl) = crate::geodesy::wrap_pi(lon - zone.central_meridian()).sin_cos();
    to_utm_sincos(sin_lat, cos_lat, sdl, cdl, zone)
}

/// ECEF → UTM easting, northing and ellipsoidal height, with trigonometry only where the
/// projection needs it (`geodesy::ecef_to_geodetic_sincos` gives latitude and longitude as
/// sines and cosines; the longitude from the central meridian follows by the difference formulas).
#[inline]
pub fn ecef_to_utm(p: &crate::frames::Vector<crate::frames::Ecef>, zone: UtmZone) -> [f64; 3] {
    let g = crate::geodesy::ecef_to_geodetic_sincos(p);
    let (s0, c0) = zone.central_meridian().sin_cos();
    let sdl = g.sin_lon * c0 - g.cos_lon * s0;
    let cdl = g.cos_lon * c0 + g.sin_lon * s0;
    let (e, n) = to_utm_sincos(g.sin_lat, g.cos_lat, sdl, cdl, zone);
    [e, n, g.height]
}

/// The projection from sin φ, cos φ and the sine and cosine of the longitude from the central meridian.
#[inline]
pub fn to_utm_sincos(sin_lat: f64, cos_lat: f64, sin_dlon: f64, cos_dlon: f64, zone: UtmZone) -> (f64, f64) {
    let s = &*SERIES;
    let (sdl, cdl) = (sin_dlon, cos_dlon);
    // Conformal latitude via τ' = tan χ (Karney eqs. 7–9), with τ = tan φ = sin φ / cos φ;
    // at the poles τ is infinite and so is τ', which gives ξ' = ±π/2 as it should.
    let tau = sin_lat / cos_lat;
    let es = s.e * sin_lat; // e·sin φ = e·τ/√(1+τ²)
    let sigma = (s.e * 0.5 * ((1.0 + es) / (1.0 - es)).ln()).sinh();
    let hyp = (1.0 + tau * tau).sqrt();
    let tau_p = tau * (1.0 + sigma * sigma).sqrt() - sigma * hyp;
    let xi_p = tau_p.atan2(cdl);
    let eta_p = (sdl / (tau_p * tau_p + cdl * cdl).sqrt()).asinh();
    // ζ = ζ' + Σ αⱼ sin(2jζ') with ζ' = ξ' + iη', summed by Clenshaw's recurrence in complex
    // arithmetic (Karney 2011, section 7): one sin/cos and one exp instead of twelve of each.
    let (xi, eta) = clenshaw_add(xi_p, eta_p, &s.alpha, 1.0);
    let easting = FALSE_EASTING + K0 * s.a_rect * eta;
    let northing = K0 * s.a_rect * xi + if zone.north { 0.0 } else { FALSE_NORTHING_SOUTH };
    (easting, northing)
}

/// UTM easting and northing (metres) in `zone` → geodetic latitude and longitude (radians).
pub fn from_utm(easting: f64, northing: f64, zone: UtmZone) -> (f64, f64) {
    let s = &*SERIES;
    let xi = (northing - if zone.north { 0.0 } else { FALSE_NORTHING_SOUTH }) / (K0 * s.a_rect);
    let eta = (easting - FALSE_EASTING) / (K0 * s.a_rect);
    let (xi_p, eta_p) = clenshaw_add(xi, eta, &s.beta, -1.0);
    let (sx, cx) = xi_p.sin_cos();
    let sh = eta_p.sinh();
    let tau_p = sx / (sh * sh + cx * cx).sqrt();
    let dl = sh.atan2(cx);
    // Newton on τ(τ') (Karney eqs. 19–21).
    let e2m = 1.0 - WGS84_E2;
    let mut tau = tau_p / e2m;
    for _ in 0..6 {
        let sigma = (s.e * (s.e * tau / (1.0 + tau * tau).sqrt()).atanh()).sinh();
        let tp = tau * (1.0 + sigma * sigma).sqrt() - sigma * (1.0 + tau * tau).sqrt();
        let d = (tau_p - tp) / (1.0 + tp * tp).sqrt() * (1.0 + e2m * tau * tau) / (e2m * (1.0 + tau * tau).sqrt());
        tau += d;
        if d.abs() < 1e-15 * tau.abs().max(1.0) {
            break;
        }
    }
    (tau.atan(), crate::geodesy::wrap_pi(dl + zone.central_meridian()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_sub_micrometre() {
        for zone in [
            UtmZone { zone: 11, north: true },
            UtmZone { zone: 32, north: true },
            UtmZone { zone: 56, north: false },
        ] {
            for dlat in [-80.0f64, -45.0, -1.0, 0.0, 1.0, 37.764, 60.0, 84.0] {
                if (dlat >= 0.0) != zone.north {
                    continue;
                }
                for dlon in [-3.5f64, -1.0, 0.0, 2.9] {
                    let lat = dlat.to_radians();
                    let lon = zone.central_meridian() + dlon.to_radians();
                    let (e, n) = to_utm(lat, lon, zone);
                    let (lat2, lon2) = from_utm(e, n, zone);
                    // 1e-13 rad is 0.6 μm on the ground.
                    assert!(
                        (lat2 - lat).abs() < 1e-13 && (lon2 - lon).abs() < 1e-13,
                        "{dlat} {dlon}"
                    );
                }
            }
        }
    }

    #[test]
    fn zone_selection() {
        assert_eq!(UtmZone::from_lon_lat(-119.024, 37.7), UtmZone { zone: 11, north: true });
        assert_eq!(UtmZone::from_lon_lat(8.7, 49.4).epsg(), 32632);
        assert_eq!(UtmZone::from_lon_lat(180.0, -10.0).zone, 1);
        assert_eq!(UtmZone::from_epsg(32711), Some(UtmZone { zone: 11, north: false }));
    }
}
