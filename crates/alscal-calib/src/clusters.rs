//! Clusters of observations that may share an error: one strip's pulses within a time block.
//!
//! The navigation errors of a post-processed GNSS/INS trajectory move all pulses of a strip within
//! a short time alike, so those observations are not independent. The robust covariance
//! ([`crate::covariance`]) and the navigation random effects ([`crate::random_effects`]) work on
//! sums per cluster, which the normal equations collect beside their own sums
//! ([`crate::normals`]): per cluster its score `Σ w ã v`, the navigation scores `Σ w ã ∂v/∂e_c`
//! of each component of [`NAV_PARAMS`], optionally its share of the reduced normal matrix
//! `Σ w ã ãᵀ` (its leverage), and the navigation components' own block `Σ w ∂v/∂e ∂v/∂eᵀ` and
//! right-hand side (`ã` the row with the plane eliminated).

use alscal_model::jacobian::PointJacobian;
use alscal_model::params::Param;
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::ops::Range;

/// The slow navigation errors' components, in the order of the navigation scores: the INS
/// attitude error about north, east, down (degrees) and the trajectory position error north,
/// east, down (metres); each enters an observation as the constant parameter of that name does.
pub(crate) const NAV_PARAMS: [Param; 6] = [
    Param::InsAttitudeN,
    Param::InsAttitudeE,
    Param::InsAttitudeD,
    Param::GnssBiasN,
    Param::GnssBiasE,
    Param::GnssBiasD,
];

/// Number of navigation components.
pub(crate) const N_NAV: usize = NAV_PARAMS.len();

/// Offset of the time block in a [`cluster_key`]: blocks from −2⁴³ to 2⁴³ − 1 (negative times
/// occur: adjusted standard GPS time before 2011).
const BLOCK_OFFSET: i64 = 1 << 43;

/// The key of the cluster of an observation of `strip` at `time`: the strip in the high bits, the
/// time block `⌊time / block_seconds⌋` (offset to be non-negative) in the low 44. Keys order
/// clusters by strip, then time.
pub(crate) fn cluster_key(strip: u16, time: f64, block_seconds: f64) -> i64 {
    let block = (time / block_seconds).floor() as i64;
    (i64::from(strip) << 44) | (block + BLOCK_OFFSET).clamp(0, (1 << 44) - 1)
}

/// The strip and the middle time of a [`cluster_key`]'s block.
pub(crate) fn cluster_of(key: i64, block_seconds: f64) -> (u16, f64) {
    let block = (key & ((1 << 44) - 1)) - BLOCK_OFFSET;
    ((key >> 44) as u16, (block as f64 + 0.5) * block_seconds)
}

/// `∂v/∂e_c` of an observation for each navigation component `c` of [`NAV_PARAMS`], times `w`:
/// the residual's sensitivity to that component's error at the pulse (its column in the
/// Jacobian, along the plane normal).
#[inline]
pub(crate) fn nav_sensitivities(pj: &PointJacobian, n_ecef: &Vector3<f64>, w: f64) -> [f64; N_NAV] {
    NAV_PARAMS.map(|p| {
        let c = pj.columns.column(p.index());
        w * (n_ecef.x * c[0] + n_ecef.y * c[1] + n_ecef.z * c[2])
    })
}

/// The layout of one cluster's sums over `k` columns.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) struct ClusterLayout {
    /// Columns of the normal equations.
    pub k: usize,
    /// Whether the cluster's share of the reduced normal matrix is kept (k² numbers: only for the
    /// system unknowns alone, not with per-strip corrections).
    pub leverage: bool,
}

impl ClusterLayout {
    /// Length of an entry: the score `Σ w ã v` (k) first, then the navigation scores, the
    /// leverage if kept, the navigation block and right-hand side.
    pub fn len(&self) -> usize {
        let k = self.k;
        k * (1 + N_NAV) + if self.leverage { k * k } else { 0 } + N_NAV * N_NAV + N_NAV
    }
    /// Start of the navigation scores `Σ w ã ∂v/∂e_c` of component `c` (k each).
    pub fn nav_scores(&self, c: usize) -> usize {
        self.k * (1 + c)
    }
    /// The cluster's share of the reduced normal matrix `Σ w ã ãᵀ` (k × k, row-major), if kept.
    pub fn leverage(&self) -> Option<Range<usize>> {
        let off = self.k * (1 + N_NAV);
        self.leverage.then(|| off..off + self.k * self.k)
    }
    /// Start of the navigation block `Σ w ∂v/∂e ∂v/∂eᵀ` (N_NAV × N_NAV, row-major).
    pub fn nav_normal(&self) -> usize {
        self.k * (1 + N_NAV) + if self.leverage { self.k * self.k } else { 0 }
    }
    /// Start of the navigation right-hand side `−Σ w ∂v/∂e v`, reduced by the planes (N_NAV).
    pub fn nav_rhs(&self) -> usize {
        self.nav_normal() + N_NAV * N_NAV
    }
}

/// The per-cluster sums of a linearisation, in key order (strip, then time).
#[derive(Clone, Debug)]
pub(crate) struct ClusterSums {
    /// Length of a cluster's time block, seconds.
    pub seconds: f64,
    /// The layout of an entry.
    pub layout: ClusterLayout,
    /// Cluster key → its sums.
    pub entries: BTreeMap<i64, Vec<f64>>,
    /// Per pair of clusters sharing planes, `(b, b')`: `−Σ_planes E_bᵀ N_pp⁻¹ E_b'` (N_NAV × N_NAV,
    /// row-major), the navigation block between clusters reduced by the planes.
    pub nav_cross: BTreeMap<(i64, i64), [f64; N_NAV * N_NAV]>,
}

impl ClusterSums {
    /// No clusters yet.
    pub fn new(seconds: f64, layout: ClusterLayout) -> Self {
        Self {
            seconds,
            layout,
            entries: BTreeMap::new(),
            nav_cross: BTreeMap::new(),
        }
    }
    /// Number of clusters.
    pub fn len(&self) -> usize {
        self.entries.len()
    }
    /// The entry of cluster `key`, created at zero.
    #[inline]
    pub fn entry(&mut self, key: i64) -> &mut Vec<f64> {
        let len = self.layout.len();
        self.entries.entry(key).or_insert_with(|| vec![0.0; len])
    }
    /// The keys, in order.
    pub fn keys(&self) -> impl Iterator<Item = i64> + '_ {
        self.entries.keys().copied()
    }
    /// The entries, in key order.
    pub fn values(&self) -> impl Iterator<Item = &Vec<f64>> + '_ {
        self.entries.values()
    }
    /// Adds another part's sums (the same clusters' sums from other planes add up).
    pub fn add(&mut self, other: ClusterSums) {
        for (key, v) in other.entries {
            match self.entries.get_mut(&key) {
                Some(mine) => mine.iter_mut().zip(&v).for_each(|(a, b)| *a += b),
                None => {
                    self.entries.insert(key, v);
                }
            }
        }
        for (key, v) in other.nav_cross {
            let mine = self.nav_cross.entry(key).or_insert([0.0; N_NAV * N_NAV]);
            mine.iter_mut().zip(&v).for_each(|(a, b)| *a += b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cluster_keys_round_trip_negative_and_positive_times() {
        // Adjusted standard GPS time is negative before 2011; week seconds are positive.
        for (strip, t) in [(0u16, -1.5e8), (7, -0.3), (3, 0.0), (65535, 604_799.9), (12, 3.2e8)] {
            let key = cluster_key(strip, t, 2.0);
            let (s, mid) = cluster_of(key, 2.0);
            assert_eq!(s, strip);
            assert!((mid - t).abs() <= 1.0, "{t}: block middle {mid}");
            assert_ne!(key, cluster_key(strip, t + 2.0, 2.0));
            assert_ne!(key, cluster_key(strip.wrapping_add(1), t, 2.0));
        }
    }

    #[test]
    fn cluster_keys_order_by_strip_then_time() {
        let a = cluster_key(1, 100.0, 2.0);
        let b = cluster_key(1, 102.0, 2.0);
        let c = cluster_key(2, -5.0, 2.0);
        assert!(a < b && b < c);
    }
}
