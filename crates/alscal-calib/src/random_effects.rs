//! The slow navigation errors as random effects: generalised least squares over the system
//! unknowns, one unknown per navigation component and time block with the navigation error
//! model's prior covariance, and the planes (docs/calibration.md, "Navigation errors as random
//! effects").

use crate::clusters::{cluster_key, cluster_of, NAV_PARAMS, N_NAV};
use crate::normals::{linearize, NormalEquations, GROUP_PATCHES};
use crate::observations::patches::Patch;
use crate::observations::plane::{PlaneState, Row, RowEvaluator};
use crate::observations::{Estimates, Observations};
use crate::robust::Robust;
use crate::settings::{Settings, MAX_UNKNOWNS};
use crate::unknowns::Unknown;
use alscal_formats::navnoise::NavigationNoise;
use alscal_model::system::SystemModel;
use nalgebra::{DMatrix, Matrix3, Vector3};
use rayon::prelude::*;
use std::collections::{BTreeMap, HashMap};

/// Generalised least squares with the navigation errors as random effects
/// (docs/calibration.md, "Navigation errors as random effects"): each navigation component `c`
/// of the model is one unknown per cluster (strip, `random_effects_seconds` block), `u_{c,b}`,
/// with the prior covariance `σ_c² exp(−|t_b − t_b'|/τ_c) + δ_bb' w_c²` (the slow part between
/// blocks; `w_c²` the variance of the white part's mean over a block), estimated jointly with the
/// system unknowns and the planes. From the least-squares solution at which `lin` was made, one
/// Gauss-Newton step of the joint system
///
/// ```text
/// [ S    H          ] [δθ]   [g_θ]
/// [ Hᵀ   S_uu + K⁻¹ ] [ u] = [g_u]
/// ```
///
/// (`H` the reduced θ–u block: the navigation scores `h_{b,c}`; `S_uu` the reduced u–u block;
/// the planes eliminated as in `S`) gives the estimates; its inverse, times σ0², their
/// covariance. For an unknown that carries a navigation component (`ins_attitude.n`, a merged
/// `boresight.yaw+ins_attitude.d`) the quantity is the unknown plus that component's mean over
/// the blocks, as for the least-squares estimate (the truth to compare with is the constant error
/// plus the flight mean). `None` without the clusters' shares (their leverage), with fewer than two
/// clusters, without a modelled component, or when the joint system is larger than
/// [`MAX_RANDOM_EFFECTS`].
pub(crate) fn navigation_gls(
    lin: &NormalEquations,
    unknowns: &[Unknown],
    nav: &NavigationNoise,
    block_seconds: f64,
    sigma0: f64,
) -> Option<NavigationGls> {
    let clusters = lin.clusters.as_ref()?;
    let layout = clusters.layout;
    if !layout.leverage || clusters.len() < 2 {
        return None;
    }
    let k = lin.k;
    let nc = clusters.len();
    // (component, its model, axis)
    let comps: Vec<(usize, alscal_formats::navnoise::GaussMarkov, usize)> = (0..N_NAV)
        .filter_map(|c| {
            let (model, axis) = if c < 3 { (nav.ins, c) } else { (nav.gnss, c - 3) };
            model.and_then(|m| (m.sigma[axis] > 0.0).then_some((c, m, axis)))
        })
        .collect();
    let nu = comps.len() * nc;
    if nu == 0 || nu > MAX_RANDOM_EFFECTS {
        return None;
    }
    let index: HashMap<i64, usize> = clusters.keys().enumerate().map(|(i, key)| (key, i)).collect();
    let times: Vec<f64> = clusters.keys().map(|key| cluster_of(key, block_seconds).1).collect();
    let n = k + nu;
    let col = |ci: usize, b: usize| k + ci * nc + b;
    let mut f = DMatrix::<f64>::zeros(n, n);
    for i in 0..k {
        for j in 0..k {
            f[(i, j)] = lin.s[i * k + j];
        }
    }
    let (qoff, goff) = (layout.nav_normal(), layout.nav_rhs());
    let mut rhs = nalgebra::DVector::<f64>::zeros(n);
    for j in 0..k {
        rhs[j] = lin.g[j];
    }
    for (b, g) in clusters.values().enumerate() {
        for (ci, &(c, _, _)) in comps.iter().enumerate() {
            for j in 0..k {
                let h = g[layout.nav_scores(c) + j];
                f[(j, col(ci, b))] = h;
                f[(col(ci, b), j)] = h;
            }
            for (di, &(d, _, _)) in comps.iter().enumerate() {
                f[(col(ci, b), col(di, b))] += g[qoff + c * N_NAV + d];
            }
            rhs[col(ci, b)] = g[goff + c];
        }
    }
    for ((ka, kb), cell) in &clusters.nav_cross {
        let (Some(&a), Some(&b)) = (index.get(ka), index.get(kb)) else {
            continue;
        };
        for (ci, &(c, _, _)) in comps.iter().enumerate() {
            for (di, &(d, _, _)) in comps.iter().enumerate() {
                f[(col(ci, a), col(di, b))] += cell[c * N_NAV + d];
            }
        }
    }
    // The prior K_c⁻¹, in the normal matrix's units (the data's information is S / σ0²).
    let mut precisions = Vec::with_capacity(comps.len());
    for (ci, &(_, model, axis)) in comps.iter().enumerate() {
        let white = model.white_mean_variance(axis, block_seconds);
        let kc = DMatrix::from_fn(nc, nc, |a, b| {
            model.covariance(axis, times[a] - times[b]) + if a == b { white } else { 0.0 }
        });
        let pc = kc.cholesky()?.inverse();
        for a in 0..nc {
            for b in 0..nc {
                f[(col(ci, a), col(ci, b))] += pc[(a, b)] * sigma0 * sigma0;
            }
        }
        precisions.push(pc);
    }
    // Unit-diagonal scaling (mixed units), then Cholesky; an unknown the data do not see at all
    // (zero diagonal) keeps a zero row.
    let d: Vec<f64> = (0..n)
        .map(|i| if f[(i, i)] > 0.0 { f[(i, i)].sqrt() } else { 0.0 })
        .collect();
    let fs = DMatrix::from_fn(n, n, |i, j| {
        if d[i] > 0.0 && d[j] > 0.0 {
            f[(i, j)] / (d[i] * d[j])
        } else if i == j {
            1.0
        } else {
            0.0
        }
    });
    let chol = fs.cholesky()?;
    let unscale = |mut m: DMatrix<f64>| {
        for (i, di) in d.iter().enumerate() {
            let inv = if *di > 0.0 { 1.0 / di } else { 0.0 };
            m.row_mut(i).iter_mut().for_each(|x| *x *= inv);
        }
        m
    };
    // F⁻¹ x = D⁻¹ Fs⁻¹ D⁻¹ x: solves only (the factor is the cost; no inverse of F).
    let step = unscale(chol.solve(&unscale(DMatrix::from_column_slice(n, 1, rhs.as_slice()))));
    // The quantities reported: l_j = e_j (+ the carried components' block mean).
    let mut l = DMatrix::<f64>::zeros(n, k);
    for (j, u) in unknowns.iter().enumerate() {
        l[(j, j)] = 1.0;
        for (ci, &(c, _, _)) in comps.iter().enumerate() {
            if let Some((_, coef)) = u.members.iter().find(|(q, _)| *q == NAV_PARAMS[c]) {
                for b in 0..nc {
                    l[(col(ci, b), j)] += coef / nc as f64;
                }
            }
        }
    }
    let x = unscale(chol.solve(&unscale(l.clone()))); // F⁻¹ L (n × k)
    let mut e = DMatrix::<f64>::zeros(n, k);
    for j in 0..k {
        e[(j, j)] = 1.0;
    }
    let theta_inverse = unscale(chol.solve(&unscale(e))).rows(0, k).into_owned();
    let covariance = l.transpose() * &x * (sigma0 * sigma0);
    // The prior's share of the sandwich: σ0⁴ Xᵀ K⁻¹ X (the prior's "observations" have covariance K).
    let mut prior = DMatrix::<f64>::zeros(k, k);
    for (ci, pc) in precisions.iter().enumerate() {
        let xc = x.rows(k + ci * nc, nc);
        prior += xc.transpose() * pc * xc;
    }
    prior *= sigma0.powi(4);
    Some(NavigationGls {
        step: (l.transpose() * &step).iter().copied().collect(),
        covariance,
        blocks: nc,
        random_effects: nu,
        solution: step.column(0).iter().copied().collect(),
        x,
        prior,
        components: comps.iter().map(|c| c.0).collect(),
        index,
        theta_inverse,
    })
}

/// Most navigation random effects (components × blocks) the random-effects step solves densely (a
/// Cholesky factor of about 6000², 290 MB and some 10 s): 8 minutes of scanning in 0.5 s blocks
/// with all six components. Longer surveys keep the least-squares estimates with the model's
/// sandwich σ (said in the warnings).
pub const MAX_RANDOM_EFFECTS: usize = 6_000;

/// [`navigation_gls`]'s result.
pub(crate) struct NavigationGls {
    /// Per unknown, the step from the least-squares solution (to the unknown plus the flight mean
    /// of a carried navigation component).
    pub step: Vec<f64>,
    /// Their formal covariance, σ0² Lᵀ F⁻¹ L.
    pub covariance: DMatrix<f64>,
    /// Blocks (strip, time) with observations.
    pub blocks: usize,
    /// Random-effect unknowns.
    pub random_effects: usize,
    /// The joint step [δθ; u] (n).
    pub solution: Vec<f64>,
    /// F⁻¹ L (n × k).
    pub x: DMatrix<f64>,
    /// σ0⁴ Xᵀ K⁻¹ X: the prior's share of the sandwich.
    pub prior: DMatrix<f64>,
    /// The modelled components (indices into [`NAV_PARAMS`]), in column order.
    pub components: Vec<usize>,
    /// Block key → block index.
    pub index: HashMap<i64, usize>,
    /// `(F⁻¹)_θθ`: the system unknowns' block of the joint inverse (its inverse is the normal
    /// matrix of θ with the random effects eliminated).
    pub theta_inverse: DMatrix<f64>,
}

/// The sandwich covariance of the random-effects estimates and the cluster scores behind it, at
/// the joint solution of a [`NavigationGls`].
pub(crate) struct GlsScorer<'a> {
    ev: RowEvaluator<'a>,
    obs: &'a Observations<'a>,
    gls: &'a NavigationGls,
    /// `Xᵀ` (k × n).
    xt: DMatrix<f64>,
    k: usize,
    sigma_hat: f64,
    /// The random effects' block length and the clusters' of the sandwich, seconds.
    block_seconds: f64,
    cluster_seconds: f64,
}

impl<'a> GlsScorer<'a> {
    /// The scorer of `gls`, solved from `obs` at `system` over `unknowns` with robust scale
    /// `sigma_hat`; random effects per `block_seconds`, sandwich clusters of `cluster_seconds`.
    pub fn new(
        obs: &'a Observations<'a>,
        system: &'a SystemModel,
        unknowns: &[Unknown],
        gls: &'a NavigationGls,
        sigma_hat: f64,
        (block_seconds, cluster_seconds): (f64, f64),
    ) -> Self {
        Self {
            ev: RowEvaluator::new(Estimates::system(system), unknowns),
            obs,
            gls,
            xt: gls.x.transpose(),
            k: unknowns.len(),
            sigma_hat,
            block_seconds,
            cluster_seconds,
        }
    }

    /// The sandwich covariance of [`navigation_gls`]'s estimates, `Xᵀ (C/(C − 1) Σ_c s_c s_cᵀ) X +
    /// σ0⁴ Xᵀ K⁻¹ X` with `s_c` cluster `c`'s score over the joint unknowns at the joint solution
    /// (`Settings::cluster_seconds` clusters; residuals `r = v + ã δθ + e u_b − bᵀ N_pp⁻¹ Σ_b' E_b' u_b'`
    /// with the planes re-fitted): the white navigation noise within a block (the INS noise at
    /// 200 Hz moves hundreds of pulses alike) is not in the formal covariance, which assumes
    /// independent observations. The control planes' priors have no score here; the formal
    /// covariance carries them.
    pub fn sandwich(&self, planes: &[PlaneState]) -> DMatrix<f64> {
        let k = self.k;
        let scores = self.cluster_scores(planes);
        let c = scores.len() as f64;
        let mut meat = DMatrix::<f64>::zeros(k, k);
        for t in scores.values() {
            for i in 0..k {
                for j in 0..k {
                    meat[(i, j)] += t[i] * t[j];
                }
            }
        }
        if c > 1.0 {
            meat *= c / (c - 1.0);
        }
        meat + &self.gls.prior
    }

    /// Per cluster (`cluster_seconds` blocks), `tᶜ = Xᵀ s_c`: the cluster's score over the joint
    /// unknowns at the joint solution, projected by `X = F⁻¹ L` ([`Self::sandwich`]); summed
    /// over groups of patches in a fixed order, as the normal equations are.
    pub fn cluster_scores(&self, planes: &[PlaneState]) -> BTreeMap<i64, Vec<f64>> {
        let np = planes.len();
        let groups: Vec<(usize, usize)> = (0..np)
            .step_by(GROUP_PATCHES)
            .map(|a| (a, (a + GROUP_PATCHES).min(np)))
            .collect();
        let parts: Vec<BTreeMap<i64, Vec<f64>>> = groups
            .par_iter()
            .map(|&(a, b)| {
                let mut acc = BTreeMap::new();
                let (mut scratch, mut row) = (Vec::new(), Row::new());
                for (patch, plane) in self.obs.set.patches[a..b].iter().zip(&planes[a..b]) {
                    self.plane(patch, plane, &mut scratch, &mut row, &mut acc);
                }
                acc
            })
            .collect();
        let mut total: BTreeMap<i64, Vec<f64>> = BTreeMap::new();
        for part in parts {
            for (key, v) in part {
                let mine = total.entry(key).or_insert_with(|| vec![0.0; self.k]);
                mine.iter_mut().zip(&v).for_each(|(x, y)| *x += y);
            }
        }
        total
    }

    /// One plane's observations into their clusters' `tᶜ`: the residuals at the joint solution with
    /// the plane re-fitted, `r = v + bᵀ z + ãᵀ δθ + eᵀ u_b`, `z = N_pp⁻¹ (b_p − Σ_b E_b u_b)`, times
    /// `Xᵀ` of the reduced row over θ and u (`ẽ` is `e` at the own block minus `bᵀ N_pp⁻¹ E_b'` at
    /// every block `b'` on the plane).
    fn plane(
        &self,
        patch: &Patch,
        pl: &PlaneState,
        obs: &mut Vec<f64>,
        row: &mut Row,
        acc: &mut BTreeMap<i64, Vec<f64>>,
    ) {
        let (k, gls) = (self.k, self.gls);
        let nc = gls.index.len();
        let ncomp = gls.components.len();
        let survey = self.obs.survey;
        let n_ecef = survey.frame.r.transpose() * pl.n;
        let mut npp = Matrix3::<f64>::zeros();
        let mut bp = Vector3::<f64>::zeros();
        let mut npt = vec![0.0f64; 3 * k];
        // Per block on the plane: index, E_b (3 × ncomp).
        let mut blocks: Vec<(usize, Vec<f64>)> = Vec::new();
        let mut hint = 0usize;
        obs.clear();
        // Per observation: a (k), b (3), e (ncomp), v, w, block slot, cluster key.
        let stride = k + 3 + ncomp + 4;
        for &oi in &self.obs.set.obs[patch.start as usize..patch.end as usize] {
            let Some(o) = self
                .ev
                .observe(self.obs, pl, &n_ecef, oi, self.sigma_hat, &mut hint, row)
            else {
                continue;
            };
            let m = &survey.measurements[oi as usize];
            let strip = survey.strips[oi as usize];
            let Some(&blk) = gls.index.get(&cluster_key(strip, m.time, self.block_seconds)) else {
                continue;
            };
            let (v, w, b) = (o.v, o.w, o.b);
            let slot = match blocks.iter().position(|(i, _)| *i == blk) {
                Some(p) => p,
                None => {
                    blocks.push((blk, vec![0.0; 3 * ncomp]));
                    blocks.len() - 1
                }
            };
            obs.extend_from_slice(&row.val[..k]);
            obs.extend_from_slice(b.as_slice());
            for (q, &c) in gls.components.iter().enumerate() {
                let col = o.jacobian.columns.column(NAV_PARAMS[c].index());
                let e = n_ecef.x * col[0] + n_ecef.y * col[1] + n_ecef.z * col[2];
                obs.push(e);
                for r in 0..3 {
                    blocks[slot].1[r * ncomp + q] += w * b[r] * e;
                }
            }
            obs.push(v);
            obs.push(w);
            obs.push(slot as f64);
            obs.push(f64::from_bits(cluster_key(strip, m.time, self.cluster_seconds) as u64));
            npp += b * b.transpose() * w;
            bp -= b * (w * v);
            for i in 0..k {
                for r in 0..3 {
                    npt[r * k + i] += w * b[r] * row.val[i];
                }
            }
        }
        if let Some(prior) = pl.prior {
            prior.add_to(pl, &mut npp, &mut bp);
        }
        let tr = npp.trace();
        let Some(inv) = (if tr > 0.0 {
            (npp + Matrix3::identity() * (1e-12 * tr)).try_inverse()
        } else {
            None
        }) else {
            return;
        };
        let u = &gls.solution[k..];
        // z = N_pp⁻¹ (b_p − Σ_b E_b u_b), so that the re-fitted plane's step is z − m δθ.
        let mut eu = Vector3::<f64>::zeros();
        for (blk, e) in &blocks {
            for r in 0..3 {
                eu[r] += (0..ncomp).map(|q| e[r * ncomp + q] * u[q * nc + blk]).sum::<f64>();
            }
        }
        let z = inv * (bp - eu);
        let mut mm = vec![0.0f64; 3 * k]; // N_pp⁻¹ N_pθ
        for r in 0..3 {
            for j in 0..k {
                mm[r * k + j] = (0..3).map(|q| inv[(r, q)] * npt[q * k + j]).sum();
            }
        }
        // Per block on the plane: N_pp⁻¹ E_b (3 × ncomp).
        let ne: Vec<Vec<f64>> = blocks
            .iter()
            .map(|(_, e)| {
                let mut out = vec![0.0; 3 * ncomp];
                for r in 0..3 {
                    for q in 0..ncomp {
                        out[r * ncomp + q] = (0..3).map(|p| inv[(r, p)] * e[p * ncomp + q]).sum();
                    }
                }
                out
            })
            .collect();
        for o in obs.chunks_exact(stride) {
            self.score(o, &z, &mm, &blocks, &ne, acc);
        }
    }

    /// One observation's term `w r Xᵀ (ã ⊕ ẽ)` into its cluster's `tᶜ` (`o` as [`Self::plane`]
    /// stores it).
    fn score(
        &self,
        o: &[f64],
        z: &Vector3<f64>,
        mm: &[f64],
        blocks: &[(usize, Vec<f64>)],
        ne: &[Vec<f64>],
        acc: &mut BTreeMap<i64, Vec<f64>>,
    ) {
        let (k, gls, xt) = (self.k, self.gls, &self.xt);
        let nc = gls.index.len();
        let ncomp = gls.components.len();
        let dtheta = &gls.solution[..k];
        let u = &gls.solution[k..];
        let b = Vector3::new(o[k], o[k + 1], o[k + 2]);
        let e = &o[k + 3..k + 3 + ncomp];
        let (v, w, slot) = (o[k + 3 + ncomp], o[k + 4 + ncomp], o[k + 5 + ncomp] as usize);
        let key = o[k + 6 + ncomp].to_bits() as i64;
        let blk = blocks[slot].0;
        let mut red = [0.0f64; MAX_UNKNOWNS];
        let mut r = v + b.dot(z);
        for j in 0..k {
            red[j] = o[j] - (0..3).map(|q| b[q] * mm[q * k + j]).sum::<f64>();
            r += red[j] * dtheta[j];
        }
        for q in 0..ncomp {
            r += e[q] * u[q * nc + blk];
        }
        let wr = w * r;
        let t = acc.entry(key).or_insert_with(|| vec![0.0; k]);
        for i in 0..k {
            let mut acc_i: f64 = (0..k).map(|j| xt[(i, j)] * red[j]).sum();
            for q in 0..ncomp {
                acc_i += xt[(i, k + q * nc + blk)] * e[q];
            }
            for ((bb, _), nb) in blocks.iter().zip(ne) {
                for q in 0..ncomp {
                    let bn = b[0] * nb[q] + b[1] * nb[ncomp + q] + b[2] * nb[2 * ncomp + q];
                    acc_i -= xt[(i, k + q * nc + bb)] * bn;
                }
            }
            t[i] += wr * acc_i;
        }
    }
}

/// The covariance, at unit a-priori variance, that the random-effects estimator
/// ([`navigation_gls`]) would give the unknowns at `at` (equal weights): `None` when it will not
/// be used (no navigation model, per-strip corrections, no block length) or cannot be formed.
pub(crate) fn random_effects_covariance(
    obs: &Observations,
    at: Estimates,
    unknowns: &[Unknown],
    planes: &[PlaneState],
    settings: &Settings,
) -> Option<DMatrix<f64>> {
    let (Some(nav), None, Some(tb)) = (
        settings.navigation.as_ref(),
        at.corrections,
        settings.random_effects_seconds,
    ) else {
        return None;
    };
    // Without robust weights: far from the solution the residuals still hold the systematic errors.
    let obs = obs.with_robust(Robust::None);
    let lin = linearize(&obs, at, unknowns, planes, obs.sigma_p, Some(tb));
    navigation_gls(&lin, unknowns, nav, tb, 1.0).map(|g| g.covariance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::*;
    use nalgebra::DVector;

    #[test]
    fn navigation_random_effects_match_a_dense_solve() {
        use alscal_formats::navnoise::GaussMarkov;
        let f = dense_check();
        let obs = f.obs();
        let nav = NavigationNoise {
            gnss: Some(GaussMarkov {
                sigma: [0.02, 0.02, 0.03],
                correlation_time: 1200.0,
                white: [0.005, 0.005, 0.008],
                white_rate: 2.0,
            }),
            ins: Some(GaussMarkov {
                sigma: [0.0025, 0.0025, 0.005],
                correlation_time: 600.0,
                white: [0.0; 3],
                white_rate: 0.0,
            }),
        };
        let tb = 0.5;
        let lin = linearize(
            &obs,
            Estimates::system(&f.system),
            &f.unknowns,
            &f.planes,
            1.0,
            Some(tb),
        );
        let gls = navigation_gls(&lin, &f.unknowns, &nav, tb, 1.0).expect("solved");
        let k = f.unknowns.len();
        let nobs = f.set.patches.last().unwrap().end as usize;
        // The blocks in the order of the implementation's columns.
        let mut keys: Vec<(i64, usize)> = gls.index.iter().map(|(key, i)| (*key, *i)).collect();
        keys.sort_by_key(|x| x.1);
        let nb = keys.len();
        assert!(nb >= 8, "{nb} blocks");
        let block_of: Vec<usize> = f.set.obs[..nobs]
            .iter()
            .map(|&oi| {
                let key = cluster_key(
                    f.survey.strips[oi as usize],
                    f.survey.measurements[oi as usize].time,
                    tb,
                );
                gls.index[&key]
            })
            .collect();
        let nu = N_NAV * nb;
        let n = k + nu + 3 * f.planes.len();
        let mut v0 = Vec::new();
        obs.residuals(Estimates::system(&f.system), &f.planes, &mut v0);
        let mut jac = DMatrix::<f64>::zeros(nobs, n);
        let (mut vp, mut vm) = (Vec::new(), Vec::new());
        let mut fd = |add: &dyn Fn(&mut SystemModel, f64), h: f64, out: &mut dyn FnMut(usize, f64)| {
            let (mut sp, mut sm) = (f.system.clone(), f.system.clone());
            add(&mut sp, h);
            add(&mut sm, -h);
            obs.residuals(Estimates::system(&sp), &f.planes, &mut vp);
            obs.residuals(Estimates::system(&sm), &f.planes, &mut vm);
            for i in 0..nobs {
                out(i, (vp[i] - vm[i]) / (2.0 * h));
            }
        };
        for (c, u) in f.unknowns.iter().enumerate() {
            fd(&|m, h| u.add(&mut m.errors, h), 1e-4, &mut |i, x| jac[(i, c)] = x);
        }
        for (c, p) in NAV_PARAMS.iter().enumerate() {
            let mut col = vec![0.0; nobs];
            fd(&|m, h| m.errors[*p] += h, 1e-4, &mut |i, x| col[i] = x);
            for i in 0..nobs {
                jac[(i, k + c * nb + block_of[i])] = col[i];
            }
        }
        plane_columns_by_differences(&obs, &f.system, &f.planes, nobs, &mut jac, k + nu);
        let w = 1.0 / (0.05 * 0.05);
        let mut nm = jac.transpose() * &jac * w;
        // The prior over each component's block values (σ0 = 1).
        let times: Vec<f64> = keys.iter().map(|(key, _)| cluster_of(*key, tb).1).collect();
        let mut precisions = Vec::new();
        for (c, _) in NAV_PARAMS.iter().enumerate() {
            let (model, axis) = if c < 3 {
                (nav.ins.unwrap(), c)
            } else {
                (nav.gnss.unwrap(), c - 3)
            };
            let kc = DMatrix::from_fn(nb, nb, |a, b| {
                model.covariance(axis, times[a] - times[b])
                    + if a == b {
                        model.white_mean_variance(axis, tb)
                    } else {
                        0.0
                    }
            });
            let pc = kc.try_inverse().unwrap();
            for a in 0..nb {
                for b in 0..nb {
                    nm[(k + c * nb + a, k + c * nb + b)] += pc[(a, b)];
                }
            }
            precisions.push(pc);
        }
        let v = DVector::from_column_slice(&v0[..nobs]);
        let b = -(jac.transpose() * v) * w;
        let ninv = nm.try_inverse().expect("full rank");
        let x = &ninv * &b;
        for i in 0..k {
            let sigma = ninv[(i, i)].sqrt();
            let dev = (gls.step[i] - x[i]).abs() / sigma;
            println!(
                "δθ[{i}] {:+.6e} vs {:+.6e} (σ {sigma:.3e}, {dev:.2e} σ)",
                gls.step[i], x[i]
            );
            // As for the Schur test: the steps far below σ apart (finite differences ~1e-7 relative).
            assert!(dev < 0.01, "δθ[{i}] {} vs {} (σ {sigma})", gls.step[i], x[i]);
            for j in 0..k {
                let scale = (ninv[(i, i)] * ninv[(j, j)]).sqrt();
                let rel = (gls.covariance[(i, j)] - ninv[(i, j)]).abs() / scale;
                assert!(
                    rel < 1e-4,
                    "cov[{i},{j}] {} vs {}",
                    gls.covariance[(i, j)],
                    ninv[(i, j)]
                );
            }
        }
        // The random effects too (the solution's u part), against their own σ.
        let mut worst = 0.0f64;
        for c in 0..N_NAV {
            for bidx in 0..nb {
                let col = k + c * nb + bidx;
                worst = worst.max((gls.solution[col] - x[col]).abs() / ninv[(col, col)].sqrt());
            }
        }
        println!("random effects: worst {worst:.2e} σ apart");
        assert!(worst < 0.01, "{worst}");
        // The sandwich's score pass (`GlsScorer::cluster_scores`: residuals at the joint solution with the
        // planes re-fitted, reduced rows over θ and u) against the normal equations: at the joint
        // solution the data's scores sum to minus the prior's, Σ_c s_c = −[0; K⁻¹ u], so
        // Σ_c tᶜ = −Xᵀ [0; K⁻¹ u] (σ0 = 1).
        let scores = GlsScorer::new(&obs, &f.system, &f.unknowns, &gls, 1.0, (tb, 2.0)).cluster_scores(&f.planes);
        assert!(scores.len() >= 4, "{} clusters", scores.len());
        let mut pu = DVector::<f64>::zeros(k + nu);
        for (c, pc) in precisions.iter().enumerate() {
            let u = DVector::from_column_slice(&gls.solution[k + c * nb..k + (c + 1) * nb]);
            pu.rows_mut(k + c * nb, nb).copy_from(&(pc * u));
        }
        let expected = -(gls.x.transpose() * pu);
        // And each cluster's score on its own, against a dense one: the residuals at the
        // implementation's joint step with each plane re-fitted from the finite-difference rows,
        // `r = v + J_θu x + J_p δp`, `δp = −N_pp⁻¹ J_pᵀ W (v + J_θu x)`, and the rows reduced by
        // the plane, `J̃ = J_θu − J_p N_pp⁻¹ J_pᵀ W J_θu`; `tᶜ = Xᵀ Σ_c w J̃ᵢ rᵢ`. (The sum above
        // cancels the plane terms; this does not.)
        let nj = k + nu;
        let xs = DVector::from_column_slice(&gls.solution);
        let mut dense: HashMap<i64, DVector<f64>> = HashMap::new();
        for (j, patch) in f.set.patches.iter().enumerate() {
            let rows: Vec<usize> = (patch.start as usize..patch.end as usize).collect();
            let jp = DMatrix::from_fn(rows.len(), 3, |a, q| jac[(rows[a], k + nu + 3 * j + q)]);
            let jt = DMatrix::from_fn(rows.len(), nj, |a, c| jac[(rows[a], c)]);
            let vp = DVector::from_fn(rows.len(), |a, _| v0[rows[a]]);
            let npp_inv = (jp.transpose() * &jp * w).try_inverse().unwrap();
            let pre = &jt * &xs + &vp;
            let dp = -(&npp_inv * (jp.transpose() * &pre * w));
            let r = pre + &jp * dp;
            let red = &jt - &jp * (&npp_inv * (jp.transpose() * &jt * w));
            for (a, &i) in rows.iter().enumerate() {
                let oi = f.set.obs[i] as usize;
                let key = cluster_key(f.survey.strips[oi], f.survey.measurements[oi].time, 2.0);
                let e = dense.entry(key).or_insert_with(|| DVector::zeros(nj));
                *e += red.row(a).transpose() * (w * r[a]);
            }
        }
        let mut worst_cluster = 0.0f64;
        for (key, s_c) in &dense {
            let t_dense = gls.x.transpose() * s_c;
            let t = &scores[key];
            for i in 0..k {
                worst_cluster = worst_cluster.max((t[i] - t_dense[i]).abs() / gls.covariance[(i, i)].sqrt());
            }
        }
        println!("per-cluster scores: worst {worst_cluster:.1e} σ apart from the dense ones");
        assert_eq!(dense.len(), scores.len());
        // As for the steps (0.003σ here: finite-difference rows against analytic ones, and the
        // plane update's second order), 0.01σ; the clusters' terms are 0.3–1.3σ (printed below),
        // and dropping the plane's re-fit from the residuals or flipping the sign of the coupling
        // to the other blocks on a plane puts them 20σ and 1.5σ apart (tried by hand).
        assert!(worst_cluster < 0.01, "{worst_cluster}");
        for i in 0..k {
            let sum: f64 = scores.values().map(|t| t[i]).sum();
            // Xᵀ F = Lᵀ, so an error δ of the solved step moves Σ tᶜ by Lᵀδ: the identity holds to
            // the solve's precision in units of σ (measured: 1e-5σ). A wrong residual, reduced row
            // or plane coupling would leave a fraction of the clusters' terms unbalanced, and
            // those are a good part of σ here (printed): 1e-4σ tells the two apart.
            let sigma = gls.covariance[(i, i)].sqrt();
            let scale = scores.values().map(|t| t[i] * t[i]).sum::<f64>().sqrt();
            println!(
                "Σ tᶜ[{i}] {sum:+.6e} against {:+.6e}: {:.1e} σ (the clusters' terms: {:.2} σ)",
                expected[i],
                (sum - expected[i]).abs() / sigma,
                scale / sigma
            );
            assert!((sum - expected[i]).abs() < 1e-4 * sigma, "{sum} vs {}", expected[i]);
        }
    }
}
