//! The covariance of the estimates (the marginals after the solve): the formal one, `σ0² S⁻¹`,
//! and the cluster-robust sandwich `S⁻¹ B S⁻¹`, whose meat `B` covers the observations' correlation
//! within a cluster (empirically, with the cluster jackknife) and, with a navigation error model,
//! the slow navigation errors' correlation between clusters (from the model).

use crate::clusters::{cluster_of, ClusterSums, NAV_PARAMS};
use crate::normals::{linearize, NormalEquations};
use crate::observations::plane::PlaneState;
use crate::observations::{Estimates, Observations};
use crate::settings::Settings;
use crate::solve::{Columns, Solution};
use crate::timevarying::TvModel;
use crate::unknowns::Unknown;
use alscal_model::params::Param;
use nalgebra::DMatrix;
use std::collections::{BTreeMap, HashMap};

pub(crate) fn sandwich_meat(
    lin: &NormalEquations,
    set: &[usize],
    inverse: &DMatrix<f64>,
    unknowns: &[Unknown],
    tv: Option<&TvModel>,
    settings: &Settings,
) -> Meat {
    let m = set.len();
    let k = lin.k;
    let nc = lin.cluster_count();
    let mut meat = DMatrix::<f64>::zeros(m, m);
    let mut navigation = Vec::new();
    if nc < 2 {
        return Meat {
            empirical: meat,
            navigation,
        };
    }
    let clusters: &ClusterSums = lin.clusters();
    let layout = clusters.layout;
    let entries: Vec<&Vec<f64>> = clusters.values().collect();
    let mut jackknifed = 0usize;
    for g in &entries {
        let mut u = nalgebra::DVector::from_fn(m, |i, _| g[set[i]]);
        if let Some(lev) = layout.leverage() {
            // The cluster jackknife of the system unknowns (CR3): leaving cluster c out moves
            // them by S⁻¹ u_c with u_c = (I − M_c S⁻¹)⁻¹ g_c, M_c = Σ_c w ã ãᵀ its share of S.
            // With few clusters carrying a parameter, g_c alone understates the spread (the fit
            // has leant towards each of them).
            let mc = DMatrix::from_fn(m, m, |i, j| g[lev.start + set[i] * k + set[j]]);
            let lhs = DMatrix::<f64>::identity(m, m) - mc * inverse;
            if let Some(x) = lhs.lu().solve(&u).filter(|x| x.iter().all(|v| v.is_finite())) {
                u = x;
                jackknifed += 1;
            }
        }
        for i in 0..m {
            if u[i] == 0.0 {
                continue;
            }
            for j in 0..m {
                meat[(i, j)] += u[i] * u[j];
            }
        }
    }
    // CR3's factor (C − 1)/C where every cluster was jackknifed, CR1's C/(C − 1) otherwise.
    meat *= if layout.leverage && jackknifed == nc {
        (nc as f64 - 1.0) / nc as f64
    } else {
        nc as f64 / (nc as f64 - 1.0)
    };
    let Some(nav) = settings.navigation.as_ref() else {
        return Meat {
            empirical: meat,
            navigation,
        };
    };
    let tc = clusters.seconds;
    let (strips, times): (Vec<u16>, Vec<f64>) = clusters.keys().map(|key| cluster_of(key, tc)).unzip();
    let ks = unknowns.len();
    for (c, p) in NAV_PARAMS.iter().enumerate() {
        let (model, axis) = if c < 3 { (nav.ins, c) } else { (nav.gnss, c - 3) };
        let Some(model) = model else { continue };
        if model.sigma[axis] == 0.0 {
            continue;
        }
        let in_tv = tv.is_some_and(|tv| {
            tv.request.terms.iter().zip(&tv.request.axes).any(|((kind, _), axes)| {
                let base = kind.param().index();
                (base..base + 3).contains(&p.index()) && axes[p.index() - base]
            })
        });
        let carried = set
            .iter()
            .any(|&j| j < ks && unknowns[j].members.iter().any(|(q, _)| q == p));
        // h (m × C), centred as described (with h centred, Σ h_a C(a, b) h_bᵀ is the sum with the
        // covariance of the error about its mean).
        let mut h = DMatrix::<f64>::from_fn(m, nc, |i, b| entries[b][layout.nav_scores(c) + set[i]]);
        if in_tv || carried {
            let mut members: HashMap<u16, Vec<usize>> = HashMap::new();
            for (b, strip) in strips.iter().enumerate() {
                members.entry(if in_tv { *strip } else { 0 }).or_default().push(b);
            }
            for blocks in members.values() {
                let n = blocks.len() as f64;
                for i in 0..m {
                    let mean = blocks.iter().map(|&b| h[(i, b)]).sum::<f64>() / n;
                    blocks.iter().for_each(|&b| h[(i, b)] -= mean);
                }
            }
        }
        navigation.push((
            *p,
            exp_kernel_quadratic(&h, &times, model.sigma[axis].powi(2), model.correlation_time),
        ));
    }
    Meat {
        empirical: meat,
        navigation,
    }
}

/// The meat of the sandwich by part: the empirical one within clusters, and each slow navigation
/// error's between clusters ([`sandwich_meat`]).
pub(crate) struct Meat {
    /// Within clusters, empirical.
    pub empirical: DMatrix<f64>,
    /// Between clusters, per slow navigation error, from the model.
    pub navigation: Vec<(Param, DMatrix<f64>)>,
}

impl Meat {
    pub fn total(&self) -> DMatrix<f64> {
        self.navigation
            .iter()
            .fold(self.empirical.clone(), |acc, (_, m)| acc + m)
    }
}

/// `Σ_{a,b} h_a h_bᵀ σ² exp(−|t_a − t_b|/τ)` over the columns `h_a` of `h` (m × C) at times `t_a`,
/// in O(C m²) time and O(m) extra memory instead of the C × C covariance: the exponential kernel
/// is Markov, so in time order `s_a = Σ_{t_b < t_a} exp(−(t_a − t_b)/τ) h_b` follows from
/// `s_a = exp(−(t_a − t_{a−1})/τ) (s_{a−1} + h_{a−1})`, and the sum is
/// `σ² Σ_a (h_a h_aᵀ + h_a s_aᵀ + s_a h_aᵀ)` (a survey of hours has thousands of 2 s blocks).
fn exp_kernel_quadratic(h: &DMatrix<f64>, times: &[f64], sigma2: f64, tau: f64) -> DMatrix<f64> {
    let m = h.nrows();
    let mut order: Vec<usize> = (0..h.ncols()).collect();
    order.sort_by(|a, b| times[*a].total_cmp(&times[*b]));
    let mut out = DMatrix::<f64>::zeros(m, m);
    let mut s = nalgebra::DVector::<f64>::zeros(m);
    let mut prev: Option<usize> = None;
    for &a in &order {
        if let Some(p) = prev {
            let rho = (-(times[a] - times[p]) / tau).exp();
            s += h.column(p);
            s *= rho;
        }
        let ha = h.column(a);
        for i in 0..m {
            for j in 0..m {
                out[(i, j)] += ha[i] * ha[j] + ha[i] * s[j] + s[i] * ha[j];
            }
        }
        prev = Some(a);
    }
    out * sigma2
}

/// The covariance of the estimates at a state: formal and cluster-robust.
pub(crate) struct Covariance {
    /// The linearisation with cluster sums.
    pub lin: NormalEquations,
    /// Its solution.
    pub sol: Solution,
    /// A-posteriori standard deviation of unit weight.
    pub sigma0: f64,
    /// σ0 √(S⁻¹)ᵢᵢ.
    pub sig_formal: Vec<f64>,
    /// The sandwich's σ.
    pub sig_cluster: Vec<f64>,
    /// The larger of the two.
    pub sig: Vec<f64>,
    /// Per unknown: the σ each slow navigation error alone gives (with a navigation model).
    pub nav_parts: Vec<std::collections::BTreeMap<String, f64>>,
    /// σ0² S⁻¹.
    pub formal: DMatrix<f64>,
    /// The sandwich (NaN with fewer than two clusters).
    pub sandwich: DMatrix<f64>,
}

/// The covariance of the estimates at `at`: the linearisation with cluster sums, its solution,
/// σ0, the formal and the cluster-robust covariance and σ (the larger of the two), and each slow
/// navigation error's share.
pub(crate) fn covariance(
    obs: &Observations,
    at: Estimates,
    unknowns: &[Unknown],
    planes: &[PlaneState],
    sigma_hat: f64,
    settings: &Settings,
) -> Covariance {
    let tv = at.corrections;
    let lin = linearize(obs, at, unknowns, planes, sigma_hat, Some(settings.cluster_seconds));
    let columns = Columns::of(unknowns, tv);
    let sol = columns.solve(&lin);
    let k = lin.k;
    // Cluster-robust (sandwich) covariance S⁻¹ (Σ_c g_c g_cᵀ) S⁻¹ · C/(C − 1): navigation errors
    // correlated along the flight make the formal σ optimistic; this one does not assume
    // independent observations within a strip's time block.
    let nc = lin.cluster_count();
    let all: Vec<usize> = (0..k).collect();
    let parts = sandwich_meat(&lin, &all, &sol.inverse, unknowns, tv, settings);
    let meat = parts.total();
    // Each slow navigation error's share of each σ: the sandwich with that error's part alone.
    let mut nav_parts: Vec<BTreeMap<String, f64>> = vec![Default::default(); k];
    for (p, m) in &parts.navigation {
        let part = &sol.inverse * m * &sol.inverse;
        for (i, shares) in nav_parts.iter_mut().enumerate() {
            shares.insert(p.name().to_string(), part[(i, i)].max(0.0).sqrt());
        }
    }
    let mut sandwich = if nc > 1 {
        &sol.inverse * meat * &sol.inverse
    } else {
        DMatrix::from_element(k, k, f64::NAN)
    };
    if let Some(tv) = tv {
        let factor = small_sample_factors(&lin, unknowns.len(), tv);
        for i in 0..k {
            for j in 0..k {
                sandwich[(i, j)] *= (factor[i] * factor[j]).sqrt();
            }
        }
    }
    let n_unknowns = k + 3 * planes.len() - columns.constraint_count();
    let redundancy = lin.used.saturating_sub(n_unknowns).max(1);
    let sigma0 = (lin.wvv / redundancy as f64).sqrt();
    let sig_formal: Vec<f64> = (0..k).map(|i| sol.inverse[(i, i)].max(0.0).sqrt() * sigma0).collect();
    let sig_cluster: Vec<f64> = (0..k).map(|i| sandwich[(i, i)].max(0.0).sqrt()).collect();
    let sig: Vec<f64> = (0..k)
        .map(|i| {
            if sig_cluster[i].is_finite() {
                sig_formal[i].max(sig_cluster[i])
            } else {
                sig_formal[i]
            }
        })
        .collect();
    let formal = &sol.inverse * (sigma0 * sigma0);
    Covariance {
        lin,
        sol,
        sigma0,
        sig_formal,
        sig_cluster,
        sig,
        nav_parts,
        formal,
        sandwich,
    }
}

/// With per-strip corrections: a strip's own coefficients are informed by that strip's few
/// clusters, so the small-sample factor `C_s/(C_s − p_s)` (`C_s` clusters of strip `s`, `p_s` its
/// coefficients; the cluster analogue of `n/(n − p)`) scales their variances, and σ is not
/// optimistic when `C_s` is small (about 8 two-second blocks for a 17 s strip). The system columns
/// keep `C/(C − 1)` (factor 1 here).
fn small_sample_factors(lin: &NormalEquations, ks: usize, tv: &TvModel) -> Vec<f64> {
    let described = tv.describe();
    let mut count = vec![0usize; tv.strips.len()];
    if let Some(clusters) = &lin.clusters {
        for key in clusters.keys() {
            if let Some(i) = tv.strip_of(cluster_of(key, clusters.seconds).0) {
                count[i] += 1;
            }
        }
    }
    let mut per = vec![0usize; tv.strips.len()];
    for u in &described {
        per[tv.strip_of(u.strip).expect("strip in model")] += 1;
    }
    (0..lin.k)
        .map(|i| {
            if i < ks {
                return 1.0;
            }
            let si = tv.strip_of(described[i - ks].strip).expect("strip in model");
            let (c, p) = (count[si] as f64, per[si] as f64);
            if c > p + 1.0 {
                c / (c - p)
            } else {
                c.max(1.0)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_kernel_recursion_equals_the_dense_sum() {
        // Random columns at unsorted times with a tie: the O(C m²) recursion against the C × C sum.
        let (m, c) = (4, 37);
        let mut x = 0.3f64;
        let mut next = || {
            x = (x * 3.7 + 0.11).fract();
            x - 0.5
        };
        let h = DMatrix::<f64>::from_fn(m, c, |_, _| next());
        let mut times: Vec<f64> = (0..c).map(|_| 1000.0 * (next() + 0.5)).collect();
        times[5] = times[9];
        let (sigma2, tau) = (0.03f64.powi(2), 120.0);
        let cov = DMatrix::<f64>::from_fn(c, c, |a, b| sigma2 * (-(times[a] - times[b]).abs() / tau).exp());
        let dense = &h * cov * h.transpose();
        let fast = exp_kernel_quadratic(&h, &times, sigma2, tau);
        let scale = dense.amax();
        assert!(
            (dense - fast).amax() <= 1e-12 * scale,
            "relative difference above 1e-12"
        );
    }
}
