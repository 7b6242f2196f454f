//! The height grid, its georeference and bilinear interpolation.
//!
//! Node `(col, row)` lies at `x = x₀ + col·Δx`, `y = y₀ + row·Δy` in the DEM's coordinate
//! reference system ([`GeoTransform`]; `Δy` is negative for the usual north-up raster). Between
//! nodes the surface is bilinear: with `u, v ∈ [0, 1]` the fractional position in the cell whose
//! top-left node is `(i, j)`,
//!
//! ```text
//! H(u, v) = h₀₀ (1−u)(1−v) + h₁₀ u (1−v) + h₀₁ (1−u) v + h₁₁ u v
//!         = a + b u + c v + e u v,   a = h₀₀, b = h₁₀ − h₀₀, c = h₀₁ − h₀₀, e = h₀₀ − h₁₀ − h₀₁ + h₁₁
//! ```
//!
//! where `h₁₀` is the node to the right (`col + 1`) and `h₀₁` the node below (`row + 1`). A cell with
//! a nodata corner has no surface.

use crate::error::DemError;

/// The coordinate reference system of a DEM's horizontal coordinates.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Crs {
    /// Longitude (x) and latitude (y) in degrees; `epsg` is the geographic CRS's code when the file gives one (4326 for WGS84).
    Geographic {
        /// EPSG code of the geographic CRS, if known.
        epsg: Option<u16>,
    },
    /// Easting (x) and northing (y) in metres of the projected CRS `epsg` (32632 for UTM 32N).
    Projected {
        /// EPSG code of the projected CRS.
        epsg: u16,
    },
}

/// The affine map from grid node indices to CRS coordinates (no rotation terms).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct GeoTransform {
    /// x of node (0, 0).
    pub x0: f64,
    /// y of node (0, 0).
    pub y0: f64,
    /// x step per column.
    pub dx: f64,
    /// y step per row (negative for north-up rasters).
    pub dy: f64,
}

/// Where a DEM's grid lies on the Earth.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Georeference {
    /// The CRS of the node coordinates.
    pub crs: Crs,
    /// Node indices to CRS coordinates.
    pub transform: GeoTransform,
}

/// A regular grid of heights, row-major (row 0 first), nodata held as NaN.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    width: usize,
    height: usize,
    values: Vec<f64>,
}

impl Grid {
    /// A grid of `width` columns and `height` rows; `values` row-major, NaN for nodata.
    pub fn new(width: usize, height: usize, values: Vec<f64>) -> Result<Self, DemError> {
        if width < 2 || height < 2 {
            return Err(DemError::Invalid(format!(
                "a DEM needs at least 2×2 nodes to interpolate, got {width}×{height}"
            )));
        }
        if values.len() != width * height {
            return Err(DemError::Invalid(format!(
                "{width}×{height} grid needs {} values, got {}",
                width * height,
                values.len()
            )));
        }
        if values.iter().any(|v| v.is_infinite()) {
            return Err(DemError::Invalid("a height is infinite".into()));
        }
        Ok(Self { width, height, values })
    }
    /// Number of columns.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Number of rows.
    pub fn height(&self) -> usize {
        self.height
    }
    /// The node heights, row-major, NaN for nodata.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
    /// The height of node `(col, row)` (NaN for nodata).
    #[inline]
    pub fn node(&self, col: usize, row: usize) -> f64 {
        self.values[row * self.width + col]
    }
    /// The four corner heights `[h₀₀, h₁₀, h₀₁, h₁₁]` of the cell whose top-left node is
    /// `(col, row)`, or `None` if the cell is outside the grid or has a nodata corner.
    #[inline]
    pub fn cell(&self, col: usize, row: usize) -> Option<[f64; 4]> {
        if col + 1 >= self.width || row + 1 >= self.height {
            return None;
        }
        let i = row * self.width + col;
        let c = [
            self.values[i],
            self.values[i + 1],
            self.values[i + self.width],
            self.values[i + self.width + 1],
        ];
        if c.iter().any(|v| v.is_nan()) {
            None
        } else {
            Some(c)
        }
    }
    /// The bilinear height at fractional grid position `(col, row)`, `None` outside the grid
    /// or in a cell with a nodata corner.
    #[inline]
    pub fn bilinear(&self, col: f64, row: f64) -> Option<f64> {
        let (i, u) = split(col, self.width)?;
        let (j, v) = split(row, self.height)?;
        let [h00, h10, h01, h11] = self.cell(i, j)?;
        Some(h00 + (h10 - h00) * u + (h01 - h00) * v + (h00 - h10 - h01 + h11) * u * v)
    }
    /// Lowest and highest valid height, `None` if every node is nodata.
    pub fn min_max(&self) -> Option<(f64, f64)> {
        let mut it = self.values.iter().filter(|v| !v.is_nan());
        let first = *it.next()?;
        Some(it.fold((first, first), |(lo, hi), &v| (lo.min(v), hi.max(v))))
    }
    /// Number of nodata nodes.
    pub fn nodata_count(&self) -> usize {
        self.values.iter().filter(|v| v.is_nan()).count()
    }
}

/// Splits a fractional index into the cell index and the position in the cell; the last node
/// belongs to the last cell (`u = 1`).
#[inline]
fn split(x: f64, n: usize) -> Option<(usize, f64)> {
    let last = (n - 1) as f64;
    // Written so that NaN fails.
    if !(x >= 0.0 && x <= last) {
        return None;
    }
    let i = (x.floor() as usize).min(n - 2);
    Some((i, x - i as f64))
}

/// A digital elevation model: heights on a georeferenced grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Dem {
    /// The heights.
    pub grid: Grid,
    /// Where the grid lies.
    pub georeference: Georeference,
}

impl Dem {
    /// A DEM from its grid and georeference.
    pub fn new(grid: Grid, georeference: Georeference) -> Result<Self, DemError> {
        let t = &georeference.transform;
        if !(t.dx.is_finite() && t.dy.is_finite() && t.dx != 0.0 && t.dy != 0.0 && t.x0.is_finite() && t.y0.is_finite())
        {
            return Err(DemError::Invalid(format!("degenerate geotransform {t:?}")));
        }
        Ok(Self { grid, georeference })
    }
    /// Fractional grid position `(col, row)` of CRS coordinates `(x, y)`.
    #[inline]
    pub fn grid_coords(&self, x: f64, y: f64) -> (f64, f64) {
        let t = &self.georeference.transform;
        ((x - t.x0) / t.dx, (y - t.y0) / t.dy)
    }
    /// CRS coordinates of node `(col, row)` (fractional indices allowed).
    #[inline]
    pub fn node_position(&self, col: f64, row: f64) -> (f64, f64) {
        let t = &self.georeference.transform;
        (t.x0 + col * t.dx, t.y0 + row * t.dy)
    }
    /// The bilinear height at CRS coordinates `(x, y)` (longitude, latitude in degrees for a
    /// geographic DEM; easting, northing for a projected one). `None` outside the grid or in a
    /// cell with a nodata corner.
    #[inline]
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        let (c, r) = self.grid_coords(x, y);
        self.grid.bilinear(c, r)
    }
    /// The area covered by nodes: `(x_min, x_max, y_min, y_max)` in CRS coordinates.
    pub fn extent(&self) -> (f64, f64, f64, f64) {
        let (xa, ya) = self.node_position(0.0, 0.0);
        let (xb, yb) = self.node_position((self.grid.width - 1) as f64, (self.grid.height - 1) as f64);
        (xa.min(xb), xa.max(xb), ya.min(yb), ya.max(yb))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn dem() -> Dem {
        // 3×2 nodes: h = 10 + 2·col + 5·row + col·row
        let mut v = Vec::new();
        for r in 0..2 {
            for c in 0..3 {
                v.push(10.0 + 2.0 * c as f64 + 5.0 * r as f64 + (c * r) as f64);
            }
        }
        let grid = Grid::new(3, 2, v).unwrap();
        let georeference = Georeference {
            crs: Crs::Projected { epsg: 32632 },
            transform: GeoTransform {
                x0: 1000.0,
                y0: 2000.0,
                dx: 10.0,
                dy: -10.0,
            },
        };
        Dem::new(grid, georeference).unwrap()
    }

    #[test]
    fn bilinear_reproduces_a_bilinear_function() {
        // The interpolant of samples of a bilinear function is that function (exact up to rounding).
        let d = dem();
        for &(c, r) in &[(0.0, 0.0), (0.25, 0.5), (1.5, 0.75), (2.0, 1.0), (1.0, 0.0)] {
            let (x, y) = d.node_position(c, r);
            let h = d.height_at(x, y).unwrap();
            assert_relative_eq!(h, 10.0 + 2.0 * c + 5.0 * r + c * r, epsilon = 1e-12);
        }
        assert!(d.height_at(999.0, 2000.0).is_none());
        assert!(d.height_at(1000.0, 2000.1).is_none());
        assert!(d.height_at(f64::NAN, 2000.0).is_none());
        assert_eq!(d.extent(), (1000.0, 1020.0, 1990.0, 2000.0));
    }

    #[test]
    fn nodata_corner_removes_the_cell() {
        let mut v = vec![1.0; 9];
        v[4] = f64::NAN; // centre node of 3×3
        let g = Grid::new(3, 3, v).unwrap();
        assert!(g.bilinear(0.5, 0.5).is_none());
        assert!(g.bilinear(1.5, 1.5).is_none());
        assert_eq!(g.nodata_count(), 1);
        assert_eq!(g.min_max(), Some((1.0, 1.0)));
        assert!(Grid::new(1, 3, vec![0.0; 3]).is_err());
        assert!(Grid::new(2, 2, vec![0.0; 3]).is_err());
    }
}
