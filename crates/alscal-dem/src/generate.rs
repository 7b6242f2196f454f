//! Generated terrains on a geographic grid: flat, a plane slope, or smooth hills.
//!
//! The grid is centred on `(lat₀, lon₀)` with cells of about `cell` metres: `Δlat = cell / M(φ₀)`,
//! `Δlon = cell / (N(φ₀) cos φ₀)` (meridian and prime-vertical radii of WGS84). Heights are a function
//! of the local east/north distances from the centre, `e = (λ − λ₀) N(φ₀) cos φ₀`,
//! `n = (φ − φ₀) M(φ₀)`, sampled at the nodes; between nodes the surface is, like any DEM's, the
//! bilinear interpolation of the nodes.

use crate::error::DemError;
use crate::grid::{Crs, Dem, GeoTransform, Georeference, Grid};
use alscal_model::geodesy::{WGS84_A, WGS84_E2};

/// The shape of a generated terrain (heights in metres, ellipsoidal in the simulator).
#[derive(Copy, Clone, Debug, PartialEq)]
pub enum TerrainSpec {
    /// `h = height`.
    Flat {
        /// The height.
        height: f64,
    },
    /// `h = height + gradient_east · e + gradient_north · n`.
    Slope {
        /// Height at the centre.
        height: f64,
        /// dh/de (m per m).
        gradient_east: f64,
        /// dh/dn (m per m).
        gradient_north: f64,
    },
    /// Smooth rolling hills: a fixed sum of three sinusoids of about `wavelength` metres with a
    /// peak-to-peak range of about `2 · amplitude` around `height`.
    Hills {
        /// Mean height.
        height: f64,
        /// Half the typical peak-to-peak relief.
        amplitude: f64,
        /// Typical distance between hill tops, metres.
        wavelength: f64,
    },
}

impl TerrainSpec {
    /// The height at local east/north distances `(e, n)` metres from the centre.
    pub fn height(&self, e: f64, n: f64) -> f64 {
        match *self {
            TerrainSpec::Flat { height } => height,
            TerrainSpec::Slope {
                height,
                gradient_east,
                gradient_north,
            } => height + gradient_east * e + gradient_north * n,
            TerrainSpec::Hills {
                height,
                amplitude,
                wavelength,
            } => {
                let k = core::f64::consts::TAU / wavelength;
                height
                    + amplitude
                        * (0.55 * (k * e + 0.3).sin() * (0.8 * k * n + 1.1).cos()
                            + 0.30 * (1.7 * k * (0.6 * e + 0.8 * n) + 2.0).sin()
                            + 0.15 * (2.9 * k * (0.9 * e - 0.45 * n) + 0.7).cos())
            }
        }
    }
}

/// Meridian radius `M` and prime-vertical radius `N` of WGS84 at latitude `lat` (radians).
pub fn radii(lat: f64) -> (f64, f64) {
    let s2 = lat.sin().powi(2);
    let w = (1.0 - WGS84_E2 * s2).sqrt();
    (WGS84_A * (1.0 - WGS84_E2) / (w * w * w), WGS84_A / w)
}

/// A geographic (WGS84, EPSG:4326) DEM centred on `(lat0_deg, lon0_deg)` covering at least
/// `size = [east, north]` metres with cells of about `cell` metres.
pub fn generate(spec: &TerrainSpec, lat0_deg: f64, lon0_deg: f64, size: [f64; 2], cell: f64) -> Result<Dem, DemError> {
    if !(cell > 0.0 && size[0] > 0.0 && size[1] > 0.0 && lat0_deg.abs() < 89.0) {
        return Err(DemError::Invalid(format!(
            "generated terrain needs positive size and cell and |lat| < 89°, got size {size:?}, cell {cell}, lat {lat0_deg}"
        )));
    }
    let phi0 = lat0_deg.to_radians();
    let (m, n) = radii(phi0);
    let dlat = (cell / m).to_degrees();
    let dlon = (cell / (n * phi0.cos())).to_degrees();
    let half_cols = (0.5 * size[0] / cell).ceil() as usize;
    let half_rows = (0.5 * size[1] / cell).ceil() as usize;
    let (w, h) = (2 * half_cols + 1, 2 * half_rows + 1);
    if w * h > 200_000_000 {
        return Err(DemError::Invalid(format!(
            "generated terrain of {w}×{h} nodes is too large"
        )));
    }
    let x0 = lon0_deg - half_cols as f64 * dlon;
    let y0 = lat0_deg + half_rows as f64 * dlat;
    let mut values = Vec::with_capacity(w * h);
    for r in 0..h {
        let lat = y0 - r as f64 * dlat;
        let nn = (lat - lat0_deg).to_radians() * m;
        for c in 0..w {
            let lon = x0 + c as f64 * dlon;
            let e = (lon - lon0_deg).to_radians() * n * phi0.cos();
            values.push(spec.height(e, nn));
        }
    }
    Dem::new(
        Grid::new(w, h, values)?,
        Georeference {
            crs: Crs::Geographic { epsg: Some(4326) },
            transform: GeoTransform {
                x0,
                y0,
                dx: dlon,
                dy: -dlat,
            },
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn slope_is_planar_in_local_metres() {
        let spec = TerrainSpec::Slope {
            height: 200.0,
            gradient_east: 0.05,
            gradient_north: -0.02,
        };
        let d = generate(&spec, 49.4, 8.7, [2000.0, 1000.0], 5.0).unwrap();
        // 100 m east and 50 m north of the centre: 200 + 5 − 1 = 204 m. The node spacing is
        // exactly 5 m in e and n, and the function is linear, so bilinear interpolation is exact.
        let (m, n) = radii(49.4f64.to_radians());
        let lon = 8.7 + (100.0 / (n * 49.4f64.to_radians().cos())).to_degrees();
        let lat = 49.4 + (50.0 / m).to_degrees();
        assert_relative_eq!(d.height_at(lon, lat).unwrap(), 204.0, epsilon = 1e-6);
        let (x0, x1, y0, y1) = d.extent();
        assert!(x0 < 8.7 && x1 > 8.7 && y0 < 49.4 && y1 > 49.4);
        assert!(d.grid.width() >= 401 && d.grid.height() >= 201);
    }

    #[test]
    fn hills_have_the_asked_relief() {
        let spec = TerrainSpec::Hills {
            height: 300.0,
            amplitude: 40.0,
            wavelength: 600.0,
        };
        let d = generate(&spec, 10.0, 20.0, [3000.0, 3000.0], 10.0).unwrap();
        let (lo, hi) = d.grid.min_max().unwrap();
        // |sum of sinusoid weights| ≤ 1, so the relief is within ±amplitude, and the random-free
        // mixture reaches well beyond half of it over 5 wavelengths.
        assert!(lo >= 260.0 && hi <= 340.0, "{lo} {hi}");
        assert!(hi - lo > 40.0, "{lo} {hi}");
        assert!(generate(&spec, 10.0, 20.0, [0.0, 1.0], 1.0).is_err());
    }
}
