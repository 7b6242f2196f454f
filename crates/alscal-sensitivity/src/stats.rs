//! Statistics of displacements over points: RMS and maximum horizontal (`√(dE² + dN²)`),
//! vertical (`dU`) and 3D, for the exact and the first-order displacement (docs/model.md section 5).

use crate::kernel::PointDisplacements;
use alscal_model::params::N_PARAMS;
use serde::Serialize;

/// Running sums for one displacement kind of one component.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct Accumulator {
    n: u64,
    sum_h2: f64,
    max_h: f64,
    sum_u2: f64,
    max_u: f64,
    sum_3d2: f64,
    max_3d: f64,
}

impl Accumulator {
    /// Adds one displacement (east, north, up metres).
    #[inline]
    pub fn add(&mut self, d: &[f64; 3]) {
        let h2 = d[0] * d[0] + d[1] * d[1];
        let u2 = d[2] * d[2];
        self.n += 1;
        self.sum_h2 += h2;
        self.sum_u2 += u2;
        self.sum_3d2 += h2 + u2;
        // Squares are kept; the square roots are taken once, in `summary`.
        self.max_h = self.max_h.max(h2);
        self.max_u = self.max_u.max(u2);
        self.max_3d = self.max_3d.max(h2 + u2);
    }
    /// Combines two accumulators.
    pub fn merge(&mut self, o: &Self) {
        self.n += o.n;
        self.sum_h2 += o.sum_h2;
        self.sum_u2 += o.sum_u2;
        self.sum_3d2 += o.sum_3d2;
        self.max_h = self.max_h.max(o.max_h);
        self.max_u = self.max_u.max(o.max_u);
        self.max_3d = self.max_3d.max(o.max_3d);
    }
    /// The summary figures.
    pub fn summary(&self) -> Summary {
        let n = self.n.max(1) as f64;
        Summary {
            rms_horizontal: (self.sum_h2 / n).sqrt(),
            max_horizontal: self.max_h.sqrt(),
            rms_vertical: (self.sum_u2 / n).sqrt(),
            max_vertical: self.max_u.sqrt(),
            rms_3d: (self.sum_3d2 / n).sqrt(),
            max_3d: self.max_3d.sqrt(),
        }
    }
    /// Number of points added.
    pub fn count(&self) -> u64 {
        self.n
    }
}

/// RMS and maximum displacements, metres (the maximum vertical is of `|dU|`).
#[derive(Copy, Clone, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    /// RMS of the horizontal displacement.
    pub rms_horizontal: f64,
    /// Largest horizontal displacement.
    pub max_horizontal: f64,
    /// RMS of the vertical displacement.
    pub rms_vertical: f64,
    /// Largest absolute vertical displacement.
    pub max_vertical: f64,
    /// RMS of the 3D displacement.
    pub rms_3d: f64,
    /// Largest 3D displacement.
    pub max_3d: f64,
}

/// Exact, first-order and linearisation-error accumulators for every component.
#[derive(Clone, Debug, PartialEq)]
pub struct DisplacementStats {
    /// Exact displacement `P*(p_typ) − P`.
    pub exact: [Accumulator; N_PARAMS],
    /// First-order displacement `J p_typ`.
    pub first_order: [Accumulator; N_PARAMS],
    /// Their difference: sum of squares and maximum of its 3D length.
    pub linearisation: [(f64, f64); N_PARAMS],
}

impl Default for DisplacementStats {
    fn default() -> Self {
        Self {
            exact: [Accumulator::default(); N_PARAMS],
            first_order: [Accumulator::default(); N_PARAMS],
            linearisation: [(0.0, 0.0); N_PARAMS],
        }
    }
}

impl DisplacementStats {
    /// Adds one point.
    #[inline]
    pub fn add(&mut self, d: &PointDisplacements) {
        for k in 0..N_PARAMS {
            let (e, f) = (&d.exact[k], &d.first_order[k]);
            self.exact[k].add(e);
            self.first_order[k].add(f);
            let (a, b, c) = (e[0] - f[0], e[1] - f[1], e[2] - f[2]);
            let l2 = a * a + b * b + c * c;
            let lin = &mut self.linearisation[k];
            lin.0 += l2;
            lin.1 = lin.1.max(l2);
        }
    }
    /// Combines two sets.
    pub fn merge(&mut self, o: &Self) {
        for k in 0..N_PARAMS {
            self.exact[k].merge(&o.exact[k]);
            self.first_order[k].merge(&o.first_order[k]);
            self.linearisation[k].0 += o.linearisation[k].0;
            self.linearisation[k].1 = self.linearisation[k].1.max(o.linearisation[k].1);
        }
    }
    /// Number of points.
    pub fn count(&self) -> u64 {
        self.exact[0].count()
    }
    /// RMS and maximum of the 3D difference between exact and first order, component `k`, metres.
    pub fn linearisation(&self, k: usize) -> (f64, f64) {
        let n = self.count().max(1) as f64;
        ((self.linearisation[k].0 / n).sqrt(), self.linearisation[k].1.sqrt())
    }
}

/// Width of a scan-angle bin of the profile, degrees.
pub const PROFILE_BIN_DEG: f64 = 1.0;
const PROFILE_BINS: usize = 180;

/// Mean horizontal and mean signed vertical exact displacement per 1° scan-angle bin
/// (−90° to +90°), for the report's displacement-against-scan-angle plots.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanAngleProfile {
    n: Vec<u64>,
    sum_h: Vec<[f64; N_PARAMS]>,
    sum_u: Vec<[f64; N_PARAMS]>,
}

impl Default for ScanAngleProfile {
    fn default() -> Self {
        Self {
            n: vec![0; PROFILE_BINS],
            sum_h: vec![[0.0; N_PARAMS]; PROFILE_BINS],
            sum_u: vec![[0.0; N_PARAMS]; PROFILE_BINS],
        }
    }
}

/// One bin of the scan-angle profile.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ProfileBin {
    /// Bin centre, degrees.
    pub scan_angle_deg: f64,
    /// Points in the bin.
    pub points: u64,
    /// Mean horizontal displacement per component, metres, in [`alscal_model::params::Param::ALL`] order.
    pub mean_horizontal: Vec<f64>,
    /// Mean signed vertical displacement per component, metres.
    pub mean_vertical: Vec<f64>,
}

impl ScanAngleProfile {
    /// Adds one point measured at `scan_angle` (radians).
    #[inline]
    pub fn add(&mut self, scan_angle: f64, d: &PointDisplacements) {
        let deg = scan_angle.to_degrees();
        let i = ((deg + 90.0) / PROFILE_BIN_DEG).floor();
        if !(0.0..PROFILE_BINS as f64).contains(&i) {
            return;
        }
        let i = i as usize;
        self.n[i] += 1;
        for k in 0..N_PARAMS {
            let e = &d.exact[k];
            self.sum_h[i][k] += (e[0] * e[0] + e[1] * e[1]).sqrt();
            self.sum_u[i][k] += e[2];
        }
    }
    /// Combines two profiles.
    pub fn merge(&mut self, o: &Self) {
        for i in 0..PROFILE_BINS {
            self.n[i] += o.n[i];
            for k in 0..N_PARAMS {
                self.sum_h[i][k] += o.sum_h[i][k];
                self.sum_u[i][k] += o.sum_u[i][k];
            }
        }
    }
    /// The non-empty bins.
    pub fn bins(&self) -> Vec<ProfileBin> {
        (0..PROFILE_BINS)
            .filter(|&i| self.n[i] > 0)
            .map(|i| {
                let n = self.n[i] as f64;
                ProfileBin {
                    scan_angle_deg: -90.0 + (i as f64 + 0.5) * PROFILE_BIN_DEG,
                    points: self.n[i],
                    mean_horizontal: self.sum_h[i].iter().map(|s| s / n).collect(),
                    mean_vertical: self.sum_u[i].iter().map(|s| s / n).collect(),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accumulator_rms_and_max_by_hand() {
        let mut a = Accumulator::default();
        a.add(&[3.0, 4.0, -1.0]);
        let mut b = Accumulator::default();
        b.add(&[0.0, 0.0, 2.0]);
        a.merge(&b);
        let s = a.summary();
        // Horizontal 5 and 0: RMS √(25/2); vertical −1 and 2: RMS √(5/2), max |2|; 3D √26 and 2.
        assert!((s.rms_horizontal - 12.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(s.max_horizontal, 5.0);
        assert!((s.rms_vertical - 2.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(s.max_vertical, 2.0);
        assert!((s.rms_3d - 15.0f64.sqrt()).abs() < 1e-15);
        assert!((s.max_3d - 26f64.sqrt()).abs() < 1e-15);
    }
}
