//! The linearised system: normal equations with the plane unknowns eliminated plane by plane.
//!
//! With `A` the rows over the unknowns θ (system parameters, then per-strip corrections), `B_j`
//! those over plane `j` and `W` the weights:
//!
//! ```text
//! [ N_θθ   N_θp ] [δθ]   [b_θ]        S  = N_θθ − Σ_j N_θj N_jj⁻¹ N_jθ
//! [ N_pθ   N_pp ] [δp] = [b_p]   →    g  = b_θ − Σ_j N_θj N_jj⁻¹ b_j,     S δθ = g
//!                                     δp_j = N_jj⁻¹ (b_j − N_jθ δθ)
//! ```
//!
//! `N_pp` is block diagonal (one 3 × 3 block per plane), so the reduction costs one 3 × 3 inverse
//! per plane and the dense system is only as large as the number of θ. A plane's block is kept
//! over the columns its observations touch (all system columns, and the basis functions of the
//! strips' corrections active on it), so per-strip corrections keep it small.
//!
//! # Contributions summed in a fixed order
//!
//! A plane's observations touch only that plane, so the system is a sum of contributions, one per
//! plane, each with its plane already eliminated. The patches are taken in groups of
//! [`GROUP_PATCHES`] consecutive ones; each group's contribution (its part of `S` and `g`, its
//! planes' back-substitution blocks, its clusters' sums, [`crate::clusters`]) is computed on its
//! own, in parallel, and the contributions are added in group order. The result therefore does not
//! depend on where a group was computed (which thread, how many threads), bit for bit, and a
//! survey processed in parts gives the same system as one processed whole when its parts are
//! the same groups.

use crate::clusters::{cluster_key, nav_sensitivities, ClusterLayout, ClusterSums, N_NAV};
use crate::observations::patches::Patch;
use crate::observations::plane::{PlaneState, Row, RowEvaluator};
use crate::observations::{Estimates, Observations};
use crate::unknowns::Unknown;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// Patches per contribution.
pub(crate) const GROUP_PATCHES: usize = 32;

/// Memory for the contributions held at once before they are added, bytes (a contribution holds a
/// k × k matrix: with a thousand per-strip unknowns, 8 MB).
const BATCH_BYTES: usize = 1 << 28;

/// The reduced normal equations, or one contribution to them.
pub(crate) struct NormalEquations {
    /// Columns: the system unknowns, then the per-strip corrections.
    pub k: usize,
    /// Reduced normal matrix S (k × k, row-major).
    pub s: Vec<f64>,
    /// Reduced right-hand side g.
    pub g: Vec<f64>,
    /// Diagonal of N_θθ before the reduction.
    pub diag: Vec<f64>,
    /// Σ w v² (weights with 1/σ_p²), the planes' priors included.
    pub wvv: f64,
    /// Observations with non-zero weight.
    pub used: usize,
    /// Per plane, what the back-substitution needs.
    pub planes: PlaneBlocks,
    /// Per cluster of observations, when asked for.
    pub clusters: Option<ClusterSums>,
}

impl NormalEquations {
    fn zeros(k: usize, clusters: Option<ClusterSums>) -> Self {
        Self {
            k,
            s: vec![0.0; k * k],
            g: vec![0.0; k],
            diag: vec![0.0; k],
            wvv: 0.0,
            used: 0,
            planes: PlaneBlocks::default(),
            clusters,
        }
    }

    /// Adds a contribution of other planes.
    fn add(&mut self, other: NormalEquations) {
        self.s.iter_mut().zip(&other.s).for_each(|(a, b)| *a += b);
        self.g.iter_mut().zip(&other.g).for_each(|(a, b)| *a += b);
        self.diag.iter_mut().zip(&other.diag).for_each(|(a, b)| *a += b);
        self.wvv += other.wvv;
        self.used += other.used;
        self.planes.append(other.planes);
        if let (Some(mine), Some(theirs)) = (self.clusters.as_mut(), other.clusters) {
            mine.add(theirs);
        }
    }

    /// The cluster sums (present when the linearisation was asked for them).
    pub fn clusters(&self) -> &ClusterSums {
        self.clusters.as_ref().expect("linearised with clusters")
    }

    /// Number of clusters (zero without cluster sums).
    pub fn cluster_count(&self) -> usize {
        self.clusters.as_ref().map_or(0, ClusterSums::len)
    }

    /// The plane steps `δp_j = N_jj⁻¹ (b_j − N_jθ δθ)` for every plane.
    pub fn plane_steps(&self, dtheta: &[f64]) -> Vec<[f64; 3]> {
        self.planes.steps(dtheta)
    }
}

/// Per plane: N_pp⁻¹ (9, column-major), b_p (3) and N_pθ over the plane's columns (3 per column)
/// in `data`, the plane's global columns in `cols`.
#[derive(Default)]
pub(crate) struct PlaneBlocks {
    /// Per plane: offset into `data`, offset into `cols`, number of columns.
    index: Vec<(usize, usize, usize)>,
    data: Vec<f64>,
    cols: Vec<u32>,
}

impl PlaneBlocks {
    /// A plane's block; `None` for a plane the observations do not determine (its step is zero).
    fn push(&mut self, inverse: Option<&Matrix3<f64>>, bp: &Vector3<f64>, npt: &[f64], cols: &[u32]) {
        self.index.push((self.data.len(), self.cols.len(), cols.len()));
        match inverse {
            Some(inv) => {
                self.data.extend_from_slice(inv.as_slice());
                self.data.extend_from_slice(bp.as_slice());
                self.data.extend_from_slice(npt);
            }
            None => self.data.extend(std::iter::repeat_n(0.0, 12 + npt.len())),
        }
        self.cols.extend_from_slice(cols);
    }

    fn append(&mut self, other: PlaneBlocks) {
        let (d0, c0) = (self.data.len(), self.cols.len());
        self.index
            .extend(other.index.iter().map(|(d, c, n)| (d + d0, c + c0, *n)));
        self.data.extend_from_slice(&other.data);
        self.cols.extend_from_slice(&other.cols);
    }

    fn steps(&self, dtheta: &[f64]) -> Vec<[f64; 3]> {
        self.index
            .par_iter()
            .map(|&(d, c, n)| {
                let inv = Matrix3::from_column_slice(&self.data[d..d + 9]);
                let mut rhs = Vector3::from_column_slice(&self.data[d + 9..d + 12]);
                let npt = &self.data[d + 12..d + 12 + 3 * n];
                let cols = &self.cols[c..c + n];
                for r in 0..3 {
                    rhs[r] -= cols
                        .iter()
                        .enumerate()
                        .map(|(l, &col)| npt[3 * l + r] * dtheta[col as usize])
                        .sum::<f64>();
                }
                (inv * rhs).into()
            })
            .collect()
    }
}

/// The reduced normal equations of `obs` at `at` over `unknowns` (then the corrections' columns,
/// when `at` has them), with robust weights at scale `sigma_hat`; with `cluster_seconds`, also the
/// sums per cluster of observations (one strip's pulses within a block of that many seconds).
pub(crate) fn linearize(
    obs: &Observations,
    at: Estimates,
    unknowns: &[Unknown],
    planes: &[PlaneState],
    sigma_hat: f64,
    cluster_seconds: Option<f64>,
) -> NormalEquations {
    let ev = RowEvaluator::new(at, unknowns);
    let k = ev.columns();
    let layout = ClusterLayout {
        k,
        leverage: at.corrections.is_none(),
    };
    let np = planes.len();
    let groups: Vec<(usize, usize)> = (0..np)
        .step_by(GROUP_PATCHES)
        .map(|a| (a, (a + GROUP_PATCHES).min(np)))
        .collect();
    let per_batch = (BATCH_BYTES / (8 * k * k).max(1)).clamp(1, groups.len().max(1));
    let mut total = NormalEquations::zeros(k, cluster_seconds.map(|s| ClusterSums::new(s, layout)));
    for batch in groups.chunks(per_batch) {
        let parts: Vec<NormalEquations> = batch
            .par_iter()
            .map(|&(a, b)| {
                let mut part = NormalEquations::zeros(k, cluster_seconds.map(|s| ClusterSums::new(s, layout)));
                let mut work = PlaneWork::new(k, ev.system_columns());
                for (patch, plane) in obs.set.patches[a..b].iter().zip(&planes[a..b]) {
                    work.accumulate(&ev, obs, patch, plane, sigma_hat, &mut part);
                    work.eliminate(&mut part);
                }
                part
            })
            .collect();
        for part in parts {
            total.add(part);
        }
    }
    total
}

/// One plane's sums over its own columns (the system columns first, then the per-strip
/// corrections its observations touch), reused from plane to plane.
struct PlaneWork {
    /// System columns (always the plane's first local columns).
    ks: usize,
    npp: Matrix3<f64>,
    bp: Vector3<f64>,
    /// Global column of each local column.
    active: Vec<u32>,
    /// Local column of each global column (`u32::MAX`: not touched by this plane).
    local: Vec<u32>,
    /// N_pθ, 3 per local column.
    npt: Vec<f64>,
    /// N_pp⁻¹ N_pθ, 3 per local column.
    mcol: Vec<f64>,
    /// When clustering, per observation: n, (local column, value) × n, b (3), w·v,
    /// w ∂v/∂e (N_NAV), cluster key, w.
    scratch: Vec<f64>,
    /// A reduced row over the local columns.
    red: Vec<f64>,
    /// Per cluster on the plane: key, `Σ w b bᵀ`, `Σ w b v` (then the leave-cluster-out step).
    on_plane: Vec<(i64, Matrix3<f64>, Vector3<f64>)>,
    /// Beside `on_plane`: `E_c = Σ w b ∂v/∂eᵀ` (3 × N_NAV, row-major).
    on_plane_e: Vec<[f64; 3 * N_NAV]>,
    row: Row,
}

impl PlaneWork {
    fn new(k: usize, ks: usize) -> Self {
        Self {
            ks,
            npp: Matrix3::zeros(),
            bp: Vector3::zeros(),
            active: Vec::with_capacity(128),
            local: vec![u32::MAX; k],
            npt: Vec::with_capacity(3 * 128),
            mcol: Vec::with_capacity(3 * 128),
            scratch: Vec::new(),
            red: Vec::with_capacity(128),
            on_plane: Vec::new(),
            on_plane_e: Vec::new(),
            row: Row::new(),
        }
    }

    #[inline]
    fn local_of(&mut self, col: usize) -> usize {
        let mut l = self.local[col];
        if l == u32::MAX {
            l = self.active.len() as u32;
            self.local[col] = l;
            self.active.push(col as u32);
            self.npt.extend_from_slice(&[0.0; 3]);
        }
        l as usize
    }

    /// The plane's observations (and its prior) into its block and into `out`'s `N_θθ`, `b_θ`.
    fn accumulate(
        &mut self,
        ev: &RowEvaluator,
        obs: &Observations,
        patch: &Patch,
        pl: &PlaneState,
        sigma_hat: f64,
        out: &mut NormalEquations,
    ) {
        let k = out.k;
        self.npp = Matrix3::zeros();
        self.bp = Vector3::zeros();
        self.active.clear();
        self.npt.clear();
        self.scratch.clear();
        for j in 0..self.ks {
            self.local_of(j);
        }
        let clustering = out.clusters.as_ref().map(|c| c.seconds);
        let survey = obs.survey;
        let n_ecef = survey.frame.r.transpose() * pl.n;
        let mut hint = 0usize;
        let mut row = std::mem::replace(&mut self.row, Row::new());
        for &oi in &obs.set.obs[patch.start as usize..patch.end as usize] {
            let Some(o) = ev.observe(obs, pl, &n_ecef, oi, sigma_hat, &mut hint, &mut row) else {
                continue;
            };
            let (v, w, b) = (o.v, o.w, o.b);
            for p in 0..row.n {
                let (gi, ap) = (row.idx[p] as usize, row.val[p]);
                let wa = w * ap;
                out.diag[gi] += wa * ap;
                out.g[gi] -= wa * v;
                let srow = &mut out.s[gi * k..(gi + 1) * k];
                for q in 0..row.n {
                    srow[row.idx[q] as usize] += wa * row.val[q];
                }
                let l = self.local_of(gi);
                for r in 0..3 {
                    self.npt[3 * l + r] += w * b[r] * ap;
                }
            }
            self.npp += b * b.transpose() * w;
            self.bp -= b * (w * v);
            if let Some(tc) = clustering {
                self.scratch.push(row.n as f64);
                for p in 0..row.n {
                    self.scratch.push(self.local[row.idx[p] as usize] as f64);
                    self.scratch.push(row.val[p]);
                }
                self.scratch.extend_from_slice(b.as_slice());
                self.scratch.push(w * v);
                self.scratch
                    .extend_from_slice(&nav_sensitivities(&o.jacobian, &n_ecef, w));
                let key = cluster_key(survey.strips[oi as usize], survey.measurements[oi as usize].time, tc);
                self.scratch.push(f64::from_bits(key as u64));
                self.scratch.push(w);
            }
            out.wvv += w * v * v;
            out.used += 1;
        }
        self.row = row;
        if let Some(prior) = pl.prior {
            out.wvv += prior.add_to(pl, &mut self.npp, &mut self.bp);
        }
    }

    /// Eliminates the plane: `S −= N_θp N_pp⁻¹ N_pθ`, `g −= N_θp N_pp⁻¹ b_p` over its columns, its
    /// back-substitution block, and its clusters' sums.
    fn eliminate(&mut self, out: &mut NormalEquations) {
        let k = out.k;
        let nl = self.active.len();
        let tr = self.npp.trace();
        let inv = if tr > 0.0 {
            (self.npp + Matrix3::identity() * (1e-12 * tr)).try_inverse()
        } else {
            None
        };
        out.planes.push(inv.as_ref(), &self.bp, &self.npt, &self.active);
        if let Some(inv) = inv {
            self.mcol.clear();
            for l in 0..nl {
                let col = Vector3::new(self.npt[3 * l], self.npt[3 * l + 1], self.npt[3 * l + 2]);
                self.mcol.extend_from_slice((inv * col).as_slice());
            }
            let ib = inv * self.bp;
            for li in 0..nl {
                let gi = self.active[li] as usize;
                let ni = &self.npt[3 * li..3 * li + 3];
                out.g[gi] -= ni[0] * ib[0] + ni[1] * ib[1] + ni[2] * ib[2];
                let srow = &mut out.s[gi * k..(gi + 1) * k];
                for lj in 0..nl {
                    let mj = &self.mcol[3 * lj..3 * lj + 3];
                    srow[self.active[lj] as usize] -= ni[0] * mj[0] + ni[1] * mj[1] + ni[2] * mj[2];
                }
            }
            if let Some(clusters) = out.clusters.as_mut() {
                self.cluster_sums(&inv, clusters);
            }
        }
        for &c in &self.active {
            self.local[c as usize] = u32::MAX;
        }
    }

    /// The plane's observations into their clusters' sums, with the rows reduced by the plane,
    /// `ã = a − (N_pp⁻¹ N_pθ)ᵀ b`.
    ///
    /// Leave-cluster-out planes: a plane seen by few clusters absorbs part of each one's common
    /// error (a GNSS position error shifts a whole block), so the residuals at the joint fit
    /// understate it and the sandwich with them is optimistic (by about 1.7× on a 7-strip design
    /// with white GNSS noise). A cluster's scores use its residuals about the plane fitted without
    /// it: `v_i + b_iᵀ δp₋c`, `δp₋c = (N_pp − N_c)⁻¹ (b_p + r_c)` with `N_c = Σ_c w b bᵀ`,
    /// `r_c = Σ_c w b v` (the cluster jackknife of the planes, CR3 for the nuisance unknowns; the
    /// unknowns' own leverage is in [`crate::covariance`]).
    fn cluster_sums(&mut self, inv: &Matrix3<f64>, clusters: &mut ClusterSums) {
        self.collect_on_plane();
        self.nav_blocks(inv, clusters);
        let many = self.on_plane.len() > 1;
        let npp = self.npp;
        let bp = self.bp;
        for e in self.on_plane.iter_mut() {
            // Reused as the step δp₋c (zero where the others alone cannot fix the plane).
            let rest = npp - e.1;
            let ok = many && rest.symmetric_eigenvalues().min() > 1e-9 * npp.trace();
            e.2 = match (ok, rest.try_inverse()) {
                (true, Some(ri)) => ri * (bp + e.2),
                _ => Vector3::zeros(),
            };
        }
        let layout = clusters.layout;
        let k = layout.k;
        let nl = self.active.len();
        let sc = std::mem::take(&mut self.scratch);
        for Stored {
            entries,
            b,
            wv: wv0,
            wg,
            key,
            w,
        } in stored(&sc)
        {
            let step = self
                .on_plane
                .iter()
                .find(|e| e.0 == key)
                .map_or(Vector3::zeros(), |e| e.2);
            let wv = wv0 + w * b.dot(&step);
            self.red.clear();
            for l in 0..nl {
                let mj = &self.mcol[3 * l..3 * l + 3];
                self.red.push(-(0..3).map(|r| b[r] * mj[r]).sum::<f64>());
            }
            for e in entries.chunks_exact(2) {
                self.red[e[0] as usize] += e[1];
            }
            let entry = clusters.entry(key);
            for (l, &col) in self.active.iter().enumerate() {
                let (col, red) = (col as usize, self.red[l]);
                entry[col] += red * wv;
                for (c, g) in wg.iter().enumerate() {
                    entry[layout.nav_scores(c) + col] += red * g;
                }
            }
            // The cluster's share of S, Σ_c w ã ãᵀ: its leverage on the system unknowns.
            if let Some(range) = layout.leverage() {
                let lev = &mut entry[range];
                for (i, &ci) in self.active.iter().enumerate() {
                    let wr = w * self.red[i];
                    for (j, &cj) in self.active.iter().enumerate() {
                        lev[ci as usize * k + cj as usize] += wr * self.red[j];
                    }
                }
            }
            // Σ w ∂v/∂e ∂v/∂eᵀ and −Σ w ∂v/∂e v (the random effects' blocks).
            let (q0, g0) = (layout.nav_normal(), layout.nav_rhs());
            for c in 0..N_NAV {
                for d in 0..N_NAV {
                    entry[q0 + c * N_NAV + d] += wg[c] * wg[d] / w;
                }
                entry[g0 + c] -= wg[c] * wv0 / w;
            }
        }
        self.scratch = sc;
    }

    /// Per cluster on the plane: `N_c`, `r_c` and `E_c` from the observations in `scratch`.
    fn collect_on_plane(&mut self) {
        self.on_plane.clear();
        self.on_plane_e.clear();
        for Stored { b, wv, wg, key, w, .. } in stored(&self.scratch) {
            let pos = match self.on_plane.iter().position(|e| e.0 == key) {
                Some(p) => p,
                None => {
                    self.on_plane.push((key, Matrix3::zeros(), Vector3::zeros()));
                    self.on_plane_e.push([0.0; 3 * N_NAV]);
                    self.on_plane.len() - 1
                }
            };
            let e = &mut self.on_plane[pos];
            e.1 += b * b.transpose() * w;
            e.2 += b * wv;
            let ee = &mut self.on_plane_e[pos];
            for r in 0..3 {
                for c in 0..N_NAV {
                    ee[r * N_NAV + c] += b[r] * wg[c];
                }
            }
        }
    }

    /// The navigation errors' blocks over this plane's clusters, reduced by the plane: between
    /// clusters `−E_bᵀ N_pp⁻¹ E_b'`, and each cluster's right-hand side `−E_aᵀ N_pp⁻¹ b_p`.
    fn nav_blocks(&self, inv: &Matrix3<f64>, clusters: &mut ClusterSums) {
        let ib = inv * self.bp;
        let g0 = clusters.layout.nav_rhs();
        for (ia, ea) in self.on_plane_e.iter().enumerate() {
            let mut ne = [0.0f64; 3 * N_NAV]; // N_pp⁻¹ E_a
            for r in 0..3 {
                for c in 0..N_NAV {
                    ne[r * N_NAV + c] = (0..3).map(|q| inv[(r, q)] * ea[q * N_NAV + c]).sum();
                }
            }
            let entry = clusters.entry(self.on_plane[ia].0);
            for c in 0..N_NAV {
                entry[g0 + c] -= (0..3).map(|r| ea[r * N_NAV + c] * ib[r]).sum::<f64>();
            }
            for (ib_, eb) in self.on_plane_e.iter().enumerate() {
                let cell = clusters
                    .nav_cross
                    .entry((self.on_plane[ib_].0, self.on_plane[ia].0))
                    .or_insert([0.0; N_NAV * N_NAV]);
                for c in 0..N_NAV {
                    for d in 0..N_NAV {
                        cell[c * N_NAV + d] -= (0..3).map(|r| eb[r * N_NAV + c] * ne[r * N_NAV + d]).sum::<f64>();
                    }
                }
            }
        }
    }
}

/// One observation as [`PlaneWork`]'s scratch holds it.
struct Stored<'s> {
    /// (local column, value) pairs of its row.
    entries: &'s [f64],
    b: Vector3<f64>,
    /// w·v.
    wv: f64,
    /// w ∂v/∂e (N_NAV).
    wg: &'s [f64],
    key: i64,
    w: f64,
}

/// The observations stored in a scratch buffer, in order.
fn stored(sc: &[f64]) -> impl Iterator<Item = Stored<'_>> {
    let mut o = 0;
    std::iter::from_fn(move || {
        if o >= sc.len() {
            return None;
        }
        let n = sc[o] as usize;
        let r = &sc[o + 1..o + 7 + 2 * n + N_NAV];
        o += 7 + 2 * n + N_NAV;
        let x = &r[2 * n..];
        Some(Stored {
            entries: &r[..2 * n],
            b: Vector3::new(x[0], x[1], x[2]),
            wv: x[3],
            wg: &x[4..4 + N_NAV],
            key: x[4 + N_NAV].to_bits() as i64,
            w: x[5 + N_NAV],
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::Columns;
    use crate::test_support::*;
    use nalgebra::{DMatrix, DVector};

    /// The Schur-reduced normal equations against a dense solve built from central finite
    /// differences of the residuals (independent of the analytic rows and of the reduction):
    /// `S = (N⁻¹)_θθ⁻¹` and `S⁻¹ g = (N⁻¹ b)_θ` for the full normal matrix `N = JᵀWJ`, `b = −JᵀWv`.
    #[test]
    fn schur_reduction_matches_a_dense_finite_difference_solve() {
        let f = dense_check();
        let obs = f.obs();
        let lin = linearize(&obs, Estimates::system(&f.system), &f.unknowns, &f.planes, 1.0, None);
        let k = f.unknowns.len();
        let nobs = f.set.patches.last().unwrap().end as usize;
        let nu = k + 3 * f.planes.len();
        let mut v0 = Vec::new();
        obs.residuals(Estimates::system(&f.system), &f.planes, &mut v0);
        // Central differences: 1e-4 deg / 1e-4 m / 1e-6 rad / 1e-4 m steps; the residuals are
        // affine in the range bias and nearly so in small rotations (truncation ~h²·ρ ≈ 1e-10 m).
        let mut jac = DMatrix::<f64>::zeros(nobs, nu);
        let (mut vp, mut vm) = (Vec::new(), Vec::new());
        for (c, u) in f.unknowns.iter().enumerate() {
            let h = 1e-4;
            let (mut sp, mut sm) = (f.system.clone(), f.system.clone());
            u.add(&mut sp.errors, h);
            u.add(&mut sm.errors, -h);
            obs.residuals(Estimates::system(&sp), &f.planes, &mut vp);
            obs.residuals(Estimates::system(&sm), &f.planes, &mut vm);
            for i in 0..nobs {
                jac[(i, c)] = (vp[i] - vm[i]) / (2.0 * h);
            }
        }
        plane_columns_by_differences(&obs, &f.system, &f.planes, nobs, &mut jac, k);
        let w = 1.0 / (0.05 * 0.05);
        let n = jac.transpose() * &jac * w;
        let v = DVector::from_column_slice(&v0[..nobs]);
        let b = -(jac.transpose() * v) * w;
        let ninv = n.clone().try_inverse().expect("full rank");
        let s_dense = ninv.view((0, 0), (k, k)).into_owned().try_inverse().unwrap();
        let x_dense = &ninv * &b;
        let s_schur = DMatrix::from_row_slice(k, k, &lin.s);
        let sol = Columns::of(&f.unknowns, None).solve(&lin);
        let x_schur = &sol.inverse * DVector::from_column_slice(&lin.g);
        for i in 0..k {
            for j in 0..k {
                let scale = (s_dense[(i, i)] * s_dense[(j, j)]).abs().sqrt().max(1e-300);
                let rel = (s_schur[(i, j)] - s_dense[(i, j)]).abs() / scale;
                // Finite differences carry ~1e-7 relative error here (rounding of 6·10⁶ m ECEF
                // coordinates over steps of 1e-4): 1e-4 relative is ample and still catches any
                // sign, scale or reduction error.
                assert!(rel < 1e-4, "S[{i},{j}] {} vs {}", s_schur[(i, j)], s_dense[(i, j)]);
            }
            // The step against its own standard deviation (the system is correlated, so relative
            // errors of the steps are amplified; what matters is that they are far below σ).
            let sigma = ninv[(i, i)].sqrt();
            let dev = (x_schur[i] - x_dense[i]).abs() / sigma;
            println!("δθ[{i}] {} vs {} (σ {sigma:.3e}, {dev:.2e} σ)", x_schur[i], x_dense[i]);
            assert!(dev < 0.01, "δθ[{i}] {} vs {} (σ {sigma})", x_schur[i], x_dense[i]);
        }
    }

    /// The navigation random effects' joint step and covariance (`navigation_gls`: the planes
    /// eliminated from the u–u block and the right-hand side, the prior added) against a dense
    /// solve over all unknowns, system, random effects and planes, with the rows from central
    /// finite differences of the residuals (a navigation error of one block enters that block's
    /// observations through the constant parameter of the same name, as the model says).

    #[test]
    fn the_sum_does_not_depend_on_the_number_of_threads() {
        // The same linearisation on one thread and on four: the contributions are added in group
        // order, so the reduced system and the cluster sums agree bit for bit.
        let f = dense_check();
        let obs = f.obs();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                linearize(
                    &obs,
                    Estimates::system(&f.system),
                    &f.unknowns,
                    &f.planes,
                    1.0,
                    Some(2.0),
                )
            })
        };
        let (a, b) = (run(1), run(4));
        assert_eq!(a.s, b.s);
        assert_eq!(a.g, b.g);
        assert_eq!(a.wvv, b.wvv);
        let (ca, cb) = (a.clusters(), b.clusters());
        assert!(ca.len() >= 2);
        assert_eq!(ca.entries, cb.entries);
        assert_eq!(ca.nav_cross, cb.nav_cross);
        assert_eq!(a.plane_steps(&[1e-3, 1e-3, 1e-3]), b.plane_steps(&[1e-3, 1e-3, 1e-3]));
    }
}
