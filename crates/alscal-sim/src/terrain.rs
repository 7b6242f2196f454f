//! First hit of a ray with the DEM surface, exact in WGS84 geodesy.
//!
//! # The surface
//!
//! The terrain is the bilinear interpolation of the DEM nodes in the DEM's horizontal
//! coordinates — (longitude, latitude), or WGS 84 / UTM (easting, northing) — with ellipsoidal
//! heights ([`alscal_dem::grid`]). A point `P` (ECEF) is on it when `h(P) = H(x(P), y(P))`, with
//! `(φ, λ, h)` the exact geodetic coordinates of `P` and `(x, y)` their map coordinates.
//!
//! # Method
//!
//! A ray `P(s) = O + s·u` (ECEF, `u` unit) is not straight in (λ, φ, h): the Earth's curvature
//! bends it by `s_h²/(2R)` in height (8 cm over 1 km horizontal). The intersection therefore
//! works on the ray's exact geodetic image:
//!
//! 1. **Slab.** With the local east/north/up components `(e, n, u_up)` of `u` at `O`,
//!    `h(s) ≈ h₀ + u_up s + s² (e²/(N+h₀) + n²/(M+h₀))/2` (second order; its error over 3 km is
//!    below 1 mm). The ray is clipped to where this lies within the DEM's height range widened
//!    by 1 m (a margin a thousand times the approximation error).
//! 2. **Path.** The clipped part, in pieces of at most 1.5 km, is mapped through exact
//!    ECEF→geodetic (→ UTM) at its ends and middle, and each of (column, row, h) is interpolated by the
//!    quadratic through these three nodes. The quadratic's error is third order,
//!    `≈ 0.2 L³/R²` = 16 µm for `L` = 1.5 km. A piece shorter than 100 m (the usual case: the
//!    slab of a DEM with tens of metres of relief) uses the straight line between its exact ends,
//!    whose error is at most `L²/(8R)` = 0.2 mm, before the refinement.
//! 3. **Cells.** The cells under the path are visited in order (a 2-D DDA along the path's chord);
//!    in each, the path is the straight segment between its entry and exit points and
//!    `f(t) = z(t) − H(u(t), v(t))` is a quadratic in `t` (the bilinear patch's `uv` term), whose
//!    first root in `[0, 1]` is the first crossing. A cell with a nodata corner has no surface.
//!    Within a 5–25 m cell, the segment departs from the exact path by `l²/(8R)`, under 0.02 mm.
//! 4. **Refinement.** Newton's method on the exact `g(s) = h(P(s)) − H(λ(P(s)), φ(P(s)))` (exact
//!    geodesy and the DEM's own interpolation, slope from the cell's quadratic) until
//!    `|g| < 10 µm`. The returned point therefore lies on the interpolated DEM to 10 µm by
//!    construction, which the tests check independently by converting the hit back.
//!
//! The cells are those under the chord of each piece's (column, row) path; the quadratic departs
//! from its chord sideways by at most `L² tan φ / (8R)` (5 cm for a 1.5 km piece at 49°, under 1 mm for
//! the usual sub-100 m pieces), so a crossing within that distance of a cell border may be found
//! on the neighbouring cell's patch extended by that much; the refinement then puts the hit on the
//! true surface. The first hit can therefore differ from the exact one only for rays that graze the
//! surface or a cell border within that margin.

use alscal_dem::generate::radii;
use alscal_dem::{Crs, Dem};
use alscal_model::frames::{Ecef, Vector};
use alscal_model::geodesy::{ecef_to_geodetic, Geodetic};
use alscal_model::utm::{from_utm, to_utm, UtmZone};
use nalgebra::Vector3;

/// Margin added above and below the DEM's height range when clipping the ray, metres.
const SLAB_MARGIN: f64 = 1.0;
/// Longest piece of ray mapped by one quadratic, metres.
const PIECE: f64 = 1500.0;
/// Pieces shorter than this are mapped by the straight line between their exact ends, metres.
const LINEAR_PIECE: f64 = 100.0;
/// Newton stops when the ray point is this close to the surface in height, metres.
const REFINE_TOL: f64 = 1e-5;

/// How the DEM's horizontal coordinates follow from latitude and longitude.
#[derive(Copy, Clone, Debug, PartialEq)]
pub enum Horizontal {
    /// Longitude, latitude in degrees.
    Geographic,
    /// WGS 84 / UTM easting, northing (Krüger series, `alscal_model::utm`).
    Utm(UtmZone),
}

/// A DEM (geographic, or projected in WGS 84 / UTM) prepared for ray casting.
#[derive(Clone, Debug)]
pub struct Terrain {
    dem: Dem,
    horizontal: Horizontal,
    h_min: f64,
    h_max: f64,
}

/// A terrain hit.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct TerrainHit {
    /// Distance along the ray, metres.
    pub s: f64,
    /// `h − H` at the returned point (the refinement's final residual), metres.
    pub residual: f64,
}

impl Terrain {
    /// Prepares a DEM: geographic (longitude/latitude degrees), or projected in WGS 84 / UTM
    /// (EPSG 32601–32660, 32701–32760); it must have valid heights.
    pub fn new(dem: Dem) -> Result<Self, String> {
        let horizontal = match dem.georeference.crs {
            Crs::Geographic { .. } => Horizontal::Geographic,
            Crs::Projected { epsg } => Horizontal::Utm(UtmZone::from_epsg(epsg as u32).ok_or_else(|| {
                format!("the simulator reads geographic or WGS 84 / UTM DEMs; this one is projected in EPSG:{epsg}")
            })?),
        };
        let (h_min, h_max) = dem.grid.min_max().ok_or("the DEM has no valid height")?;
        Ok(Self {
            dem,
            horizontal,
            h_min,
            h_max,
        })
    }
    /// The DEM's horizontal coordinates of geodetic latitude and longitude (radians).
    #[inline]
    pub fn map_coordinates(&self, lat: f64, lon: f64) -> (f64, f64) {
        match self.horizontal {
            Horizontal::Geographic => (lon.to_degrees(), lat.to_degrees()),
            Horizontal::Utm(z) => to_utm(lat, lon, z),
        }
    }
    /// Geodetic latitude and longitude (radians) of the DEM's horizontal coordinates.
    pub fn geodetic_of(&self, x: f64, y: f64) -> (f64, f64) {
        match self.horizontal {
            Horizontal::Geographic => (y.to_radians(), x.to_radians()),
            Horizontal::Utm(z) => from_utm(x, y, z),
        }
    }
    /// The DEM.
    pub fn dem(&self) -> &Dem {
        &self.dem
    }
    /// Lowest and highest DEM height.
    pub fn height_range(&self) -> (f64, f64) {
        (self.h_min, self.h_max)
    }
    /// The interpolated height at geodetic latitude and longitude (radians).
    #[inline]
    pub fn height(&self, lat: f64, lon: f64) -> Option<f64> {
        let (x, y) = self.map_coordinates(lat, lon);
        self.dem.height_at(x, y)
    }

    /// The first hit of `P(s) = o + s·u` (ECEF, `u` unit) with the surface for `s` in
    /// `[s_min, s_max]`, or `None`.
    pub fn intersect(&self, o: &Vector3<f64>, u: &Vector3<f64>, s_min: f64, s_max: f64) -> Option<TerrainHit> {
        let g0 = ecef_to_geodetic(&Vector::<Ecef>::from_raw(*o));
        self.intersect_from(o, u, s_min, s_max, &g0, 0.0)
    }

    /// As [`Terrain::intersect`], with the geodetic position `near` of a point within `distance`
    /// metres of `o` (the IMU for a scanner origin): the slab is computed from it and widened by
    /// `distance`, which saves one exact conversion per pulse. The hit itself is unchanged: the
    /// path nodes and the refinement use exact conversions of the ray's own points.
    pub fn intersect_from(
        &self,
        o: &Vector3<f64>,
        u: &Vector3<f64>,
        s_min: f64,
        s_max: f64,
        near: &Geodetic,
        distance: f64,
    ) -> Option<TerrainHit> {
        let g0 = *near;
        let (sl, cl) = g0.lat.sin_cos();
        let (so, co) = g0.lon.sin_cos();
        let up = Vector3::new(cl * co, cl * so, sl);
        let east = Vector3::new(-so, co, 0.0);
        let north = Vector3::new(-sl * co, -sl * so, cl);
        let (du, de, dn) = (u.dot(&up), u.dot(&east), u.dot(&north));
        let (m, n) = radii(g0.lat);
        let k = 0.5 * (de * de / (n + g0.height) + dn * dn / (m + g0.height));
        let h_top = self.h_max + SLAB_MARGIN + distance;
        let h_bot = self.h_min - SLAB_MARGIN - distance;
        // h(s) = h0 + du s + k s² (k ≥ 0): first s where it reaches `level`.
        let first_root = |level: f64| -> Option<f64> { first_positive_root(k, du, g0.height - level) };
        let s_a = if g0.height <= h_top { 0.0 } else { first_root(h_top)? };
        let s_b = match first_root(h_bot) {
            Some(s) => s,
            None => {
                // The ray turns up before reaching the lowest terrain: it leaves the slab upwards.
                let c = g0.height - h_top;
                if k > 0.0 {
                    let disc = du * du - 4.0 * k * c;
                    if disc >= 0.0 {
                        (-du + disc.sqrt()) / (2.0 * k)
                    } else {
                        s_max
                    }
                } else {
                    s_max
                }
            }
        };
        let s_a = s_a.max(s_min);
        let s_b = s_b.min(s_max);
        if !(s_a < s_b) {
            return None;
        }
        let pieces = ((s_b - s_a) / PIECE).ceil().max(1.0) as usize;
        let len = (s_b - s_a) / pieces as f64;
        let mut prev = None;
        for p in 0..pieces {
            let sa = s_a + p as f64 * len;
            let sb = sa + len;
            let n0 = match prev {
                Some(n) => n,
                None => self.grid_point(o, u, sa),
            };
            let n1 = self.grid_point(o, u, sb);
            // Over a piece shorter than LINEAR_PIECE the straight line between its exact ends
            // departs from the exact path by at most L²/(8R) < 0.2 mm (the refinement removes it
            // from the hit); longer pieces take the exact middle node and the quadratic.
            let nh = if len < LINEAR_PIECE {
                [0.5 * (n0[0] + n1[0]), 0.5 * (n0[1] + n1[1]), 0.5 * (n0[2] + n1[2])]
            } else {
                self.grid_point(o, u, 0.5 * (sa + sb))
            };
            prev = Some(n1);
            let path = QuadPath::new(n0, nh, n1);
            if let Some((t, slope_t)) = self.first_crossing(&path) {
                let s = sa + t * len;
                return Some(self.refine(o, u, s, slope_t / len));
            }
        }
        None
    }

    /// (column, row, height) of the ray point at `s`.
    #[inline]
    fn grid_point(&self, o: &Vector3<f64>, u: &Vector3<f64>, s: f64) -> [f64; 3] {
        let g = ecef_to_geodetic(&Vector::<Ecef>::from_raw(o + u * s));
        let (x, y) = self.map_coordinates(g.lat, g.lon);
        let (c, r) = self.dem.grid_coords(x, y);
        [c, r, g.height]
    }

    /// The first crossing of the quadratic path with the surface: path parameter `τ ∈ [0, 1]`
    /// and `df/dτ` there (height above the surface per unit τ).
    fn first_crossing(&self, path: &QuadPath) -> Option<(f64, f64)> {
        let grid = &self.dem.grid;
        let (w, h) = (grid.width() as f64, grid.height() as f64);
        let p0 = path.at(0.0);
        let p1 = path.at(1.0);
        let (c0, r0) = (p0[0], p0[1]);
        let (dc, dr) = (p1[0] - c0, p1[1] - r0);
        // Clip the chord to the node box [0, w−1] × [0, h−1].
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (start, delta, hi) in [(c0, dc, w - 1.0), (r0, dr, h - 1.0)] {
            if delta.abs() < 1e-300 {
                if !(start >= 0.0 && start <= hi) {
                    return None;
                }
            } else {
                let (ta, tb) = ((0.0 - start) / delta, (hi - start) / delta);
                let (lo, up) = if ta < tb { (ta, tb) } else { (tb, ta) };
                t0 = t0.max(lo);
                t1 = t1.min(up);
            }
        }
        if !(t0 <= t1) {
            return None;
        }
        let max_i = grid.width() as i64 - 2;
        let max_j = grid.height() as i64 - 2;
        let cell_of = |x: f64, max: i64| (x.floor() as i64).clamp(0, max);
        let mut i = cell_of(c0 + dc * t0, max_i);
        let mut j = cell_of(r0 + dr * t0, max_j);
        let step_i: i64 = if dc > 0.0 { 1 } else { -1 };
        let step_j: i64 = if dr > 0.0 { 1 } else { -1 };
        let next_boundary = |idx: i64, start: f64, delta: f64| -> f64 {
            if delta > 0.0 {
                ((idx + 1) as f64 - start) / delta
            } else if delta < 0.0 {
                (idx as f64 - start) / delta
            } else {
                f64::INFINITY
            }
        };
        let mut tmax_i = next_boundary(i, c0, dc);
        let mut tmax_j = next_boundary(j, r0, dr);
        let tdelta_i = if dc != 0.0 { (1.0 / dc).abs() } else { f64::INFINITY };
        let tdelta_j = if dr != 0.0 { (1.0 / dr).abs() } else { f64::INFINITY };
        let mut t = t0;
        loop {
            let t_next = tmax_i.min(tmax_j).min(t1);
            if t_next > t {
                if let Some(corners) = grid.cell(i as usize, j as usize) {
                    let a = path.at(t);
                    let b = path.at(t_next);
                    if let Some((tl, slope)) = cell_crossing(&corners, i as f64, j as f64, &a, &b) {
                        let span = t_next - t;
                        return Some((t + tl * span, slope / span));
                    }
                }
            }
            if t_next >= t1 {
                return None;
            }
            t = t_next;
            if tmax_i <= tmax_j {
                i += step_i;
                tmax_i += tdelta_i;
            } else {
                j += step_j;
                tmax_j += tdelta_j;
            }
            if i < 0 || i > max_i || j < 0 || j > max_j {
                return None;
            }
        }
    }

    /// Newton on the exact `g(s) = h(P(s)) − H(P(s))`, starting from `s` with slope `dg/ds ≈ slope`.
    fn refine(&self, o: &Vector3<f64>, u: &Vector3<f64>, s0: f64, slope: f64) -> TerrainHit {
        let mut s = s0;
        let mut best = TerrainHit {
            s,
            residual: f64::INFINITY,
        };
        for _ in 0..6 {
            let g = ecef_to_geodetic(&Vector::<Ecef>::from_raw(o + u * s));
            let Some(hd) = self.height(g.lat, g.lon) else { break };
            let r = g.height - hd;
            if r.abs() < best.residual.abs() {
                best = TerrainHit { s, residual: r };
            }
            if r.abs() < REFINE_TOL || slope.abs() < 1e-9 {
                break;
            }
            let step = r / slope;
            if step.abs() > 5.0 {
                break;
            }
            s -= step;
        }
        best
    }
}

/// The smallest `s ≥ 0` with `k s² + b s + c = 0` (`k ≥ 0`), if any.
#[inline]
fn first_positive_root(k: f64, b: f64, c: f64) -> Option<f64> {
    if c <= 0.0 {
        return Some(0.0);
    }
    if k.abs() < 1e-300 {
        return (b < 0.0).then(|| -c / b);
    }
    let disc = b * b - 4.0 * k * c;
    if disc < 0.0 {
        return None;
    }
    // c > 0 and k > 0: both roots have the sign of −b.
    if b >= 0.0 {
        return None;
    }
    let q = -0.5 * (b - disc.sqrt()); // b < 0: q > 0, no cancellation
    let r1 = c / q;
    let r2 = q / k;
    Some(r1.min(r2))
}

/// Quadratic interpolation of (column, row, height) along a piece of ray, parameter τ ∈ [0, 1].
struct QuadPath {
    a: [f64; 3],
    b: [f64; 3],
    c: [f64; 3],
}

impl QuadPath {
    fn new(f0: [f64; 3], fh: [f64; 3], f1: [f64; 3]) -> Self {
        let mut s = Self {
            a: f0,
            b: [0.0; 3],
            c: [0.0; 3],
        };
        for k in 0..3 {
            s.b[k] = 4.0 * fh[k] - 3.0 * f0[k] - f1[k];
            s.c[k] = 2.0 * f0[k] - 4.0 * fh[k] + 2.0 * f1[k];
        }
        s
    }
    #[inline]
    fn at(&self, t: f64) -> [f64; 3] {
        [
            self.a[0] + t * (self.b[0] + t * self.c[0]),
            self.a[1] + t * (self.b[1] + t * self.c[1]),
            self.a[2] + t * (self.b[2] + t * self.c[2]),
        ]
    }
}

/// First crossing in `[0, 1]` of the segment `a → b` (column, row, height) with the bilinear patch
/// of cell `(i, j)`, and `df/dt` there, where `f = z − H`.
#[inline]
fn cell_crossing(corners: &[f64; 4], i: f64, j: f64, a: &[f64; 3], b: &[f64; 3]) -> Option<(f64, f64)> {
    let [h00, h10, h01, h11] = *corners;
    let (pb, pc, pe) = (h10 - h00, h01 - h00, h00 - h10 - h01 + h11);
    let (u0, v0) = (a[0] - i, a[1] - j);
    let (du, dv, dz) = (b[0] - a[0], b[1] - a[1], b[2] - a[2]);
    // Quick reject: the segment stays above the cell's highest corner.
    let top = h00.max(h10).max(h01).max(h11);
    if a[2].min(b[2]) > top {
        return None;
    }
    let f0 = a[2] - (h00 + pb * u0 + pc * v0 + pe * u0 * v0);
    let f1 = dz - pb * du - pc * dv - pe * (u0 * dv + v0 * du);
    let f2 = -pe * du * dv;
    if f0 <= 0.0 {
        return Some((0.0, f1));
    }
    let root = if f2.abs() <= 1e-12 * (f1.abs() + f0.abs()) {
        if f1 < 0.0 {
            Some(-f0 / f1)
        } else {
            None
        }
    } else {
        let disc = f1 * f1 - 4.0 * f2 * f0;
        if disc < 0.0 {
            None
        } else {
            let q = -0.5 * (f1 + f1.signum() * disc.sqrt());
            let (r1, r2) = (q / f2, if q != 0.0 { f0 / q } else { f64::INFINITY });
            let (lo, hi) = if r1 < r2 { (r1, r2) } else { (r2, r1) };
            if lo >= 0.0 {
                Some(lo)
            } else if hi >= 0.0 {
                Some(hi)
            } else {
                None
            }
        }
    };
    let t = root.filter(|t| *t <= 1.0)?;
    Some((t, f1 + 2.0 * f2 * t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use alscal_dem::generate::{generate, TerrainSpec};
    use alscal_model::geodesy::{geodetic_to_ecef, Geodetic};
    use rand::{Rng, SeedableRng};

    fn hills() -> Terrain {
        let spec = TerrainSpec::Hills {
            height: 200.0,
            amplitude: 30.0,
            wavelength: 300.0,
        };
        Terrain::new(generate(&spec, 47.0, 8.0, [3000.0, 3000.0], 10.0).unwrap()).unwrap()
    }

    /// An independent first hit: march along the ray in 0.25 m steps with exact geodesy and the
    /// DEM lookup, then bisect the first sign change to 1 µm.
    fn brute_force(t: &Terrain, o: &Vector3<f64>, u: &Vector3<f64>, s_max: f64) -> Option<f64> {
        let g = |s: f64| -> Option<f64> {
            let p = ecef_to_geodetic(&Vector::<Ecef>::from_raw(o + u * s));
            t.height(p.lat, p.lon).map(|h| p.height - h)
        };
        let mut s = 0.0;
        let mut prev = g(0.0);
        while s < s_max {
            let s1 = s + 0.25;
            let cur = g(s1);
            if let (Some(a), Some(b)) = (prev, cur) {
                if a > 0.0 && b <= 0.0 {
                    let (mut lo, mut hi) = (s, s1);
                    while hi - lo > 1e-6 {
                        let mid = 0.5 * (lo + hi);
                        if g(mid).unwrap_or(1.0) > 0.0 {
                            lo = mid
                        } else {
                            hi = mid
                        }
                    }
                    return Some(hi);
                }
            }
            prev = cur;
            s = s1;
        }
        None
    }

    #[test]
    fn hits_lie_on_the_interpolated_dem_and_are_the_first_crossing() {
        let t = hills();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut worst_residual: f64 = 0.0;
        let mut worst_vs_brute: f64 = 0.0;
        let mut hits = 0;
        for _ in 0..60 {
            // Sensors 300–1500 m above the terrain, beams up to 70° off nadir in any azimuth:
            // long slant rays over hills, where curvature (cm) and first-hit order matter.
            let lat = 47.0 + rng.random_range(-0.008..0.008);
            let lon = 8.0 + rng.random_range(-0.01..0.01);
            let h = 200.0 + rng.random_range(300.0..1500.0);
            let o = geodetic_to_ecef(&Geodetic::from_degrees(lat, lon, h)).v;
            let (sl, cl) = lat.to_radians().sin_cos();
            let (so, co) = lon.to_radians().sin_cos();
            let up = Vector3::new(cl * co, cl * so, sl);
            let east = Vector3::new(-so, co, 0.0);
            let north = Vector3::new(-sl * co, -sl * so, cl);
            let off: f64 = rng.random_range(0.0f64..70.0).to_radians();
            let az: f64 = rng.random_range(0.0f64..360.0).to_radians();
            let u = (-up * off.cos() + (east * az.sin() + north * az.cos()) * off.sin()).normalize();
            let got = t.intersect(&o, &u, 0.0, 6000.0);
            let reference = brute_force(&t, &o, &u, 6000.0);
            match (got, reference) {
                (Some(hit), Some(s_ref)) => {
                    hits += 1;
                    let p = ecef_to_geodetic(&Vector::<Ecef>::from_raw(o + u * hit.s));
                    let r = p.height - t.height(p.lat, p.lon).unwrap();
                    worst_residual = worst_residual.max(r.abs());
                    worst_vs_brute = worst_vs_brute.max((hit.s - s_ref).abs());
                }
                (None, None) => {}
                (a, b) => panic!("intersect {a:?} but marching {b:?}"),
            }
        }
        assert!(hits > 40, "{hits}");
        // On the surface to 1 mm (the refinement aims at 10 µm).
        assert!(worst_residual < 1e-3, "worst |h − DEM| {worst_residual} m");
        // The same crossing as the independent march: along-ray agreement to 1 mm bounds
        // the position difference by 1 mm (unit direction).
        assert!(worst_vs_brute < 1e-3, "worst |s − s_ref| {worst_vs_brute} m");
    }

    #[test]
    fn curvature_is_accounted_for_on_a_flat_ellipsoidal_surface() {
        // Flat terrain at h = 0 over ±5 km: a 60° slant ray from 1000 m travels 1.73 km
        // horizontally, where a straight-line-in-(lat, lon, h) model would be 23 cm off.
        let spec = TerrainSpec::Flat { height: 0.0 };
        let t = Terrain::new(generate(&spec, 0.0, 0.0, [10_000.0, 10_000.0], 25.0).unwrap()).unwrap();
        let o = geodetic_to_ecef(&Geodetic::from_degrees(0.0, 0.0, 1000.0)).v;
        let off = 60f64.to_radians();
        // At (0, 0): up = x, east = y.
        let u = Vector3::new(-off.cos(), off.sin(), 0.0);
        let hit = t.intersect(&o, &u, 0.0, 5000.0).unwrap();
        let p = ecef_to_geodetic(&Vector::<Ecef>::from_raw(o + u * hit.s));
        assert!(p.height.abs() < 1e-4, "{}", p.height);
        // Sanity: the slant range exceeds the flat-Earth 2000 m because the surface curves away.
        assert!(hit.s > 2000.0 && hit.s < 2001.0, "{}", hit.s);
    }

    #[test]
    fn rays_that_leave_the_dem_or_point_up_miss() {
        let t = hills();
        let o = geodetic_to_ecef(&Geodetic::from_degrees(47.0, 8.0, 1000.0)).v;
        let up = o.normalize();
        assert!(t.intersect(&o, &up, 0.0, 5000.0).is_none());
        // Far outside the DEM.
        let o2 = geodetic_to_ecef(&Geodetic::from_degrees(48.0, 8.0, 1000.0)).v;
        assert!(t.intersect(&o2, &(-o2.normalize()), 0.0, 5000.0).is_none());
        // Too short a range.
        assert!(t.intersect(&o, &(-up), 0.0, 100.0).is_none());
    }
}
