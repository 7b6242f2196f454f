//! The adjustment: Gauss-Newton with step control over the chosen system parameters and the
//! plane unknowns, robust weights by iteratively reweighted least squares, the plane unknowns
//! eliminated by a Schur complement, inside an outer loop that finds the patches again at the
//! current estimates (docs/calibration.md).
//!
//! # Observation equation
//!
//! For a point `i` of any strip on patch `j` with plane `n_j · (x − c_j) = s_j` (local frame,
//! `c_j` fixed, `n_j` unit):
//!
//! ```text
//! v_i = n_j · (x_i(θ) − c_j) − s_j,       x_i(θ) = R_ENU (P*_W(θ) − O)
//! ∂v/∂θ_k = n_jᵀ R_ENU ∂P*_W/∂p_k / c_k     (analytic, alscal_model::jacobian, at the current θ)
//! ∂v/∂(a, b, s) = (t₁ · (x − c), t₂ · (x − c), −1)    (n ← normalise(n + a t₁ + b t₂), s ← s + δs)
//! ```
//!
//! `θ_k` is a (possibly combined) parameter whose change moves member `p_k` with coefficient `c_k`
//! ([`crate::unknowns`]).
//!
//! # Normal equations and the Schur complement
//!
//! With `A` the rows over θ and `B_j` those over plane `j`, `W` the weights:
//!
//! ```text
//! [ N_θθ   N_θp ] [δθ]   [b_θ]        S  = N_θθ − Σ_j N_θj N_jj⁻¹ N_jθ
//! [ N_pθ   N_pp ] [δp] = [b_p]   →    g  = b_θ − Σ_j N_θj N_jj⁻¹ b_j,     S δθ = g
//!                                     δp_j = N_jj⁻¹ (b_j − N_jθ δθ)
//! ```
//!
//! `N_pp` is block diagonal (one 3 × 3 block per plane), so the reduction costs one 3 × 3 inverse
//! per plane and the dense system is only as large as the number of system parameters. Each plane's
//! block is accumulated and reduced by one rayon task; nothing is allocated per observation.
//!
//! # Robust weights
//!
//! `w_i = ψ(v_i/σ̂)/(v_i/σ̂) / σ_p²`, `σ̂ = 1.4826 · median |v|` (recomputed after every step),
//! Tukey's biweight (`c = 4.685`, zero weight beyond: counted as outliers) or Huber's (`k = 1.345`);
//! `σ_p` is the a-priori point noise across a plane (median RMS of the seed fits).

use crate::error::{CalibError, NullDirection};
use crate::patches::{find_patches, PatchSet, PatchSettings, StripTrees};
use crate::survey::{corrected, Survey};
use crate::timevarying::{GlobalSpan, StripTime, TvModel, TvRequest, TvUnknown};
use crate::unknowns::{exact_groups, resolve_list, ParamChoice, Unknown, LEVEL_FLIGHT_PAIRS};
use alscal_formats::navnoise::NavigationNoise;
use alscal_model::georef::Georeferencer;
use alscal_model::jacobian::JacobianEvaluator;
use alscal_model::params::{Param, N_PARAMS};
use alscal_model::system::SystemModel;
use alscal_sensitivity::correlation::{analyse_design, CorrelationReport, DesignNormals, NormalMatrix};
use nalgebra::{DMatrix, Matrix3, Vector3};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::HashMap;

/// Most system unknowns in one adjustment.
pub const MAX_UNKNOWNS: usize = 32;

/// The robust weight function.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Robust {
    /// Plain least squares.
    None,
    /// Huber, k = 1.345.
    Huber,
    /// Tukey's biweight, c = 4.685.
    Tukey,
    /// Least squares with Tukey's rejection: weight one within 4.685 σ̂, zero beyond (the
    /// navigation random effects' step, `Settings::random_effects_seconds`).
    Rejection,
}

impl Robust {
    /// `(weight, ρ)` for a standardised residual `e = v/σ̂`.
    #[inline]
    pub fn weight_rho(self, e: f64) -> (f64, f64) {
        match self {
            Robust::None => (1.0, 0.5 * e * e),
            Robust::Huber => {
                const K: f64 = 1.345;
                let a = e.abs();
                if a <= K {
                    (1.0, 0.5 * e * e)
                } else {
                    (K / a, K * a - 0.5 * K * K)
                }
            }
            Robust::Tukey => {
                const C: f64 = 4.685;
                let u = e / C;
                if u.abs() >= 1.0 {
                    (0.0, C * C / 6.0)
                } else {
                    let t = 1.0 - u * u;
                    (t * t, C * C / 6.0 * (1.0 - t * t * t))
                }
            }
            Robust::Rejection => {
                const C: f64 = 4.685;
                if e.abs() >= C {
                    (0.0, 0.5 * C * C)
                } else {
                    (1.0, 0.5 * e * e)
                }
            }
        }
    }
}

/// Standardised residual beyond which an observation is counted as an outlier.
pub const OUTLIER_LIMIT: f64 = 4.685;

/// Settings of the adjustment.
#[derive(Copy, Clone, Debug, PartialEq, Serialize)]
pub struct Settings {
    /// Robust weights.
    pub robust: Robust,
    /// Most observations (strip-to-strip); beyond it every k-th patch is kept.
    pub max_observations: usize,
    /// Most outer (patch-finding) iterations.
    pub max_outer: usize,
    /// Most Gauss-Newton iterations per outer iteration.
    pub max_inner: usize,
    /// The patch search.
    pub patches: PatchSettings,
    /// Gate across the plane in the first outer iteration, metres.
    pub initial_gate: f64,
    /// Narrowest gate, metres.
    pub min_gate: f64,
    /// A parameter is taken as determined while its standard deviation is at most this times its
    /// typical size (auto choice and level-flight merges).
    pub max_sigma_ratio: f64,
    /// A requested parameter whose standard deviation exceeds this times its typical size makes the
    /// design unobservable.
    pub unobservable_sigma_ratio: f64,
    /// Length of the time blocks (per strip) within which observations may be correlated, for
    /// the cluster-robust standard deviations, seconds.
    pub cluster_seconds: f64,
    /// With a navigation error model: the length of the blocks (per strip) over which each
    /// navigation error is one random effect, seconds (the GNSS epoch interval of a 2 Hz
    /// solution, so that the white part is one value per block); `None`: least squares with the
    /// model's sandwich σ only (docs/calibration.md, "Navigation errors as random effects").
    pub random_effects_seconds: Option<f64>,
    /// Inner iterations stop when every step is below this fraction of its standard deviation.
    pub step_tolerance: f64,
    /// Outer iterations stop when the estimates moved less than this fraction of their standard
    /// deviations over one outer iteration (patches found again select other pulses, so two
    /// outer solutions differ by a fraction of σ even at convergence).
    pub outer_tolerance: f64,
    /// Either loop also stops when every change is below this fraction of the parameter's typical
    /// size (real data with time-correlated navigation errors gives optimistic σ, so the σ test
    /// alone may never be met; a change of 1 % of the typical size matters to no one).
    pub typical_tolerance: f64,
    /// The slow navigation errors' model (first-order Gauss–Markov per axis), if known: the
    /// covariance of the estimates then carries their correlation between time blocks and strips
    /// (docs/calibration.md, "Time-correlated navigation errors"). `None`: only the empirical
    /// within-block correlation is covered.
    pub navigation: Option<NavigationNoise>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            robust: Robust::Tukey,
            max_observations: 400_000,
            max_outer: 6,
            max_inner: 6,
            patches: PatchSettings::default(),
            initial_gate: 5.0,
            min_gate: 0.3,
            max_sigma_ratio: 0.3,
            unobservable_sigma_ratio: 3.0,
            cluster_seconds: 2.0,
            random_effects_seconds: Some(0.5),
            step_tolerance: 0.02,
            outer_tolerance: 1.0,
            typical_tolerance: 1e-2,
            navigation: None,
        }
    }
}

/// A control point or plane in the local frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlTarget {
    /// Its id.
    pub id: String,
    /// Position, local frame (for a plane: the centroid of its points).
    pub position: Vector3<f64>,
    /// Standard deviation of its height across the surface, metres.
    pub sigma: f64,
    /// For a control plane: its normal and extent (metres); the normal is then held (with a prior).
    pub plane: Option<(Vector3<f64>, f64)>,
    /// For a control plane: its points in file order, the outline of the surveyed face (local
    /// frame); only strip points inside it observe the plane. Empty for a control point.
    pub outline: Vec<Vector3<f64>>,
}

/// True if `q` projects inside the polygon `outline` on the plane of normal `n` (even-odd rule).
fn inside_outline(outline: &[Vector3<f64>], n: &Vector3<f64>, q: &Vector3<f64>) -> bool {
    let helper = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let e1 = n.cross(&helper).normalize();
    let e2 = n.cross(&e1);
    let (qx, qy) = (e1.dot(q), e2.dot(q));
    let mut inside = false;
    let m = outline.len();
    for i in 0..m {
        let (a, b) = (&outline[i], &outline[(i + 1) % m]);
        let (ax, ay, bx, by) = (e1.dot(a), e2.dot(a), e1.dot(b), e2.dot(b));
        if (ay > qy) != (by > qy) && qx < ax + (qy - ay) * (bx - ax) / (by - ay) {
            inside = !inside;
        }
    }
    inside
}

/// A control target's prior on its plane: σ of the offset, and optionally the target normal with the
/// σ of the tilt (radians).
type ControlPrior = (f64, Option<(Vector3<f64>, f64)>);

/// The state of one plane unknown.
#[derive(Copy, Clone, Debug, PartialEq)]
pub(crate) struct PlaneState {
    pub n: Vector3<f64>,
    pub c: Vector3<f64>,
    pub s: f64,
    t1: Vector3<f64>,
    t2: Vector3<f64>,
    /// `(σ of s, optional (target normal, σ of the tilt in radians))` for a control.
    prior: Option<ControlPrior>,
}

impl PlaneState {
    fn new(n: Vector3<f64>, c: Vector3<f64>) -> Self {
        let n = n.normalize();
        let helper = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let t1 = n.cross(&helper).normalize();
        let t2 = n.cross(&t1);
        Self {
            n,
            c,
            s: 0.0,
            t1,
            t2,
            prior: None,
        }
    }
    fn updated(&self, a: f64, b: f64, ds: f64) -> Self {
        let mut p = PlaneState::new(self.n + self.t1 * a + self.t2 * b, self.c);
        p.s = self.s + ds;
        p.prior = self.prior;
        p
    }
}

/// One logged iteration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IterationLog {
    /// Outer iteration (patches found again).
    pub outer: usize,
    /// Gauss-Newton iteration within it.
    pub inner: usize,
    /// Patches.
    pub patches: usize,
    /// Observations.
    pub observations: usize,
    /// Gate, metres.
    pub gate: f64,
    /// Robust residual scale after the step, metres.
    pub sigma_robust: f64,
    /// Outliers after the step.
    pub outliers: usize,
    /// Step length used (1 = full Gauss-Newton step).
    pub step: f64,
    /// Largest step over its standard deviation.
    pub max_step_sigma: f64,
}

/// One estimated parameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// The unknown (component or combination).
    pub name: String,
    /// Members and coefficients.
    pub members: Vec<(String, f64)>,
    /// The member the estimate was applied to in the calibrated system.
    pub applied_to: String,
    /// Unit.
    pub unit: String,
    /// Value before (from the input system), in `unit`.
    pub initial: f64,
    /// Estimated value.
    pub estimate: f64,
    /// Its standard deviation: with the navigation errors as random effects
    /// ([`Calibration::navigation_effects`]) the joint estimator's; otherwise the larger of
    /// `sigma_formal` and `sigma_cluster`.
    pub sigma: f64,
    /// With the navigation random effects: what the least-squares estimate (before the step) had,
    /// the larger of `sigma_formal` and `sigma_cluster`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_least_squares: Option<f64>,
    /// Formal standard deviation, σ0 √(S⁻¹)ᵢᵢ (independent observations).
    pub sigma_formal: f64,
    /// Cluster-robust standard deviation (observations of one strip within
    /// `Settings::cluster_seconds` may be correlated, e.g. by navigation errors) and, with a
    /// navigation error model (`Settings::navigation`), the slow errors' correlation between
    /// blocks and strips.
    pub sigma_cluster: f64,
    /// With a navigation error model: the standard deviation that each slow navigation error
    /// (`ins_attitude.n` … `gnss_bias_ned.d`) alone contributes to the least-squares estimate
    /// (their squares add to the model's share of `sigma_cluster`²), to show which one limits it.
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub sigma_navigation: std::collections::BTreeMap<String, f64>,
    /// Typical size.
    pub typical: f64,
    /// Why members were merged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub merged_because: Option<String>,
}

/// The result of a calibration.
#[derive(Clone, Debug, Serialize)]
pub struct Calibration {
    /// The estimates.
    pub estimates: Vec<Estimate>,
    /// Correlation of the estimates (rows and columns as `estimates`).
    pub correlation: Vec<Vec<f64>>,
    /// A-posteriori standard deviation of unit weight.
    pub sigma0: f64,
    /// A-priori point noise across a plane, metres.
    pub sigma_point_apriori: f64,
    /// A-posteriori point noise across a plane (σ0 · σ_p), metres.
    pub sigma_point: f64,
    /// The iterations.
    pub iterations: Vec<IterationLog>,
    /// Observations in the final adjustment.
    pub observations: usize,
    /// Strip-to-strip patches (plane unknowns) in the final adjustment.
    pub patches: usize,
    /// Control targets used.
    pub control_targets: usize,
    /// Outliers (|v| > 4.685 σ̂) in the final adjustment.
    pub outliers: usize,
    /// Condition number of the reduced normal matrix (parameters scaled to unit diagonal).
    pub condition_number: f64,
    /// Redundancy (observations − unknowns).
    pub redundancy: usize,
    /// True if the outer loop converged before its limit.
    pub converged: bool,
    /// Merges decided from the design (level flight), in words.
    pub design_merges: Vec<String>,
    /// Warnings.
    pub warnings: Vec<String>,
    /// The sensitivity analysis's recommendation when `--params auto`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub selection: Option<CorrelationReport>,
    /// Per-strip time-varying trajectory corrections, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_varying: Option<TimeVaryingResult>,
    /// The calibrated system.
    #[serde(skip)]
    pub system: SystemModel,
    /// The final patches (for discrepancy statistics).
    #[serde(skip)]
    pub patch_set: PatchSet,
    /// The unknowns as estimated.
    #[serde(skip)]
    pub(crate) unknowns: Vec<Unknown>,
    /// The planes at the solution.
    #[serde(skip)]
    pub(crate) planes: Vec<PlaneState>,
    /// The robust residual scale at the solution.
    #[serde(skip)]
    pub(crate) sigma_hat: f64,
    /// σ0² S⁻¹ over the estimates (rows and columns as `estimates`).
    #[serde(skip)]
    pub covariance_formal: DMatrix<f64>,
    /// The cluster-robust covariance over the estimates (NaN with fewer than two clusters).
    /// With the navigation random effects, both are the joint estimator's covariance.
    #[serde(skip)]
    pub covariance_cluster: DMatrix<f64>,
    /// The navigation errors estimated as random effects (a navigation error model was given and
    /// no `--time-varying` terms), or `None` (least squares).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub navigation_effects: Option<NavigationEffects>,
}

/// The navigation random effects of a calibration (docs/calibration.md, "Navigation errors as
/// random effects").
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NavigationEffects {
    /// Length of a random effect's block within a strip, seconds.
    pub block_seconds: f64,
    /// Blocks (strip, time) with observations.
    pub blocks: usize,
    /// Random-effect unknowns (modelled components × blocks).
    pub random_effects: usize,
}

impl Calibration {
    /// A linear combination `Σ c_i θ_i` of the estimates (`(index into estimates, c_i)`): its value
    /// and standard deviation, the larger of the formal and the cluster-robust one, as for each
    /// estimate's `sigma`.
    pub fn combination(&self, coefficients: &[(usize, f64)]) -> (f64, f64) {
        let value = coefficients.iter().map(|&(i, c)| c * self.estimates[i].estimate).sum();
        let form = |m: &DMatrix<f64>| -> f64 {
            let mut v = 0.0;
            for &(i, a) in coefficients {
                for &(j, b) in coefficients {
                    v += a * b * m[(i, j)];
                }
            }
            v
        };
        let formal = form(&self.covariance_formal).max(0.0);
        let cluster = form(&self.covariance_cluster);
        let var = if cluster.is_finite() {
            formal.max(cluster)
        } else {
            formal
        };
        (value, var.sqrt())
    }
}

/// Everything the linearisation reads.
struct Ctx<'a> {
    survey: &'a Survey,
    set: &'a PatchSet,
    sigma_p: f64,
    robust: Robust,
}

/// One observation of a plane at the current system: the pulse's Jacobian, its offset `d` from
/// the plane's centre (local frame), the residual `v` along the normal and the weight `w` (robust
/// weight / σ_p²); `None` for a pulse outside the trajectory or with weight zero.
#[inline]
fn plane_observation(
    ctx: &Ctx,
    jac: &JacobianEvaluator,
    dt: f64,
    pl: &PlaneState,
    oi: u32,
    sigma_hat: f64,
    hint: &mut usize,
) -> Option<(alscal_model::jacobian::PointJacobian, Vector3<f64>, f64, f64)> {
    let survey = ctx.survey;
    let m = &survey.measurements[oi as usize];
    let t = m.time + dt;
    let pose = survey.trajectory.interpolate_hinted(t, hint).ok()?;
    let rate = survey.trajectory.rate_over(t, RATE_WINDOW).ok()?;
    let pj = jac.at_pose(&pose, &rate, m.range, m.scan_angle, m.along_angle);
    let d = survey.frame.to_local(&pj.point) - pl.c;
    let v = pl.n.dot(&d) - pl.s;
    let (rw, _) = ctx.robust.weight_rho(v / sigma_hat);
    let w = rw / (ctx.sigma_p * ctx.sigma_p);
    (w > 0.0).then_some((pj, d, v, w))
}

/// Unknown columns: index into the Jacobian and the factor 1/c.
fn columns(unknowns: &[Unknown]) -> Vec<(usize, f64)> {
    unknowns
        .iter()
        .map(|u| (u.apply_to.index(), 1.0 / u.apply_coefficient()))
        .collect()
}

/// The slow navigation errors' components, in the order of the navigation scores: the INS
/// attitude error about north, east, down (degrees) and the trajectory position error north,
/// east, down (metres); each enters an observation as the constant parameter of that name does.
const NAV_PARAMS: [Param; 6] = [
    Param::InsAttitudeN,
    Param::InsAttitudeE,
    Param::InsAttitudeD,
    Param::GnssBiasN,
    Param::GnssBiasE,
    Param::GnssBiasD,
];
const N_NAV: usize = NAV_PARAMS.len();

/// Appends `w ∂v/∂e_c` for each navigation component `c` of [`NAV_PARAMS`]: the residual's
/// sensitivity to that component's error at the pulse (its column in the Jacobian, along the
/// plane normal).
#[inline]
fn push_nav_sensitivities(
    out: &mut Vec<f64>,
    pj: &alscal_model::jacobian::PointJacobian,
    n_ecef: &Vector3<f64>,
    w: f64,
) {
    for p in NAV_PARAMS {
        let c = pj.columns.column(p.index());
        out.push(w * (n_ecef.x * c[0] + n_ecef.y * c[1] + n_ecef.z * c[2]));
    }
}

/// The meat `B` of the sandwich covariance `S⁻¹ B S⁻¹` over the columns `set` of a linearisation
/// made with clusters (`linearize_*` with `cluster_seconds`).
///
/// Two parts:
/// - **within a cluster** (one strip's time block), empirical: `(C − 1)/C Σ_b u_b u_bᵀ` with
///   `u_b = (I − M_b S⁻¹)⁻¹ g_b` (the cluster jackknife, CR3: `M_b = Σ_{i∈b} w_i ã_i ã_iᵀ`, `S⁻¹`
///   the `inverse` over `set`), `g_b = Σ_{i∈b} w_i ã_i v_i` the block's score (ã the row with the
///   planes eliminated); `C/(C − 1) Σ_b g_b g_bᵀ` (CR1) where the shares `M_b` are not kept (the
///   time-varying path);
/// - **between clusters**, from the navigation error model when it is given: the estimates'
///   error from a slow error `e_c(t)` is `S⁻¹ Σ_b h_{b,c} e_c(t_b)` with `h_{b,c} = Σ_{i∈b} w_i ã_i
///   ∂v_i/∂e_c`, so its covariance adds `Σ_c Σ_{b,b'} h_{b,c} h_{b',c}ᵀ σ_c² exp(−|t_b − t_b'|/τ_c)`.
///   The pairs `b = b'` are also in the empirical part: that slow error's share within a block is
///   counted twice, which errs on the safe side (leaving them out of either part can make the
///   sum smaller than the truth: the empirical scores are taken at the solution, which has
///   absorbed part of the error, so they do not hold its full within-block share).
///
/// A component that an estimated unknown carries (it is one of its members, or a time-varying
/// term) is estimated *with* the flight's realised mean of the slow error, so for it the error
/// is taken about that mean: `h_{b,c}` minus its mean over the blocks (per strip for a
/// time-varying term, whose per-strip offsets carry each strip's mean). The truth to compare such
/// an estimate with is then the constant error plus the realised mean over the scanning time
/// (the simulator's `navigation_error_mean`).
fn sandwich_meat(
    lin: &Linearized,
    set: &[usize],
    inverse: &DMatrix<f64>,
    unknowns: &[Unknown],
    tv: Option<&TvModel>,
    settings: &Settings,
) -> Meat {
    let m = set.len();
    let k = lin.k;
    let nc = lin.clusters.len();
    let mut meat = DMatrix::<f64>::zeros(m, m);
    let mut navigation = Vec::new();
    if nc < 2 {
        return Meat {
            empirical: meat,
            navigation,
        };
    }
    let mut jackknifed = 0usize;
    for g in &lin.clusters {
        let mut u = nalgebra::DVector::from_fn(m, |i, _| g[set[i]]);
        if lin.leverage {
            // The cluster jackknife of the system unknowns (CR3): leaving cluster c out moves
            // them by S⁻¹ u_c with u_c = (I − M_c S⁻¹)⁻¹ g_c, M_c = Σ_c w ã ãᵀ its share of S.
            // With few clusters carrying a parameter, g_c alone understates the spread (the fit
            // has leant towards each of them).
            let off = k * (1 + N_NAV);
            let mc = DMatrix::from_fn(m, m, |i, j| g[off + set[i] * k + set[j]]);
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
    meat *= if lin.leverage && jackknifed == nc {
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
    let tc = settings.cluster_seconds;
    let (strips, times): (Vec<u16>, Vec<f64>) = lin.cluster_keys.iter().map(|key| cluster_of(*key, tc)).unzip();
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
        let mut h = DMatrix::<f64>::from_fn(m, nc, |i, b| lin.clusters[b][k * (1 + c) + set[i]]);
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
/// plus the flight mean). `None` without the clusters' shares (`lin.leverage`), with fewer than two
/// clusters, without a modelled component, or when the joint system is larger than
/// [`MAX_RANDOM_EFFECTS`].
fn navigation_gls(
    lin: &Linearized,
    unknowns: &[Unknown],
    nav: &NavigationNoise,
    block_seconds: f64,
    sigma0: f64,
) -> Option<NavigationGls> {
    if !lin.leverage || lin.clusters.len() < 2 {
        return None;
    }
    let k = lin.k;
    let nc = lin.clusters.len();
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
    let index: HashMap<i64, usize> = lin.cluster_keys.iter().enumerate().map(|(i, key)| (*key, i)).collect();
    let times: Vec<f64> = lin
        .cluster_keys
        .iter()
        .map(|key| cluster_of(*key, block_seconds).1)
        .collect();
    let n = k + nu;
    let col = |ci: usize, b: usize| k + ci * nc + b;
    let mut f = DMatrix::<f64>::zeros(n, n);
    for i in 0..k {
        for j in 0..k {
            f[(i, j)] = lin.s[i * k + j];
        }
    }
    let qoff = k * (1 + N_NAV) + k * k;
    let goff = qoff + N_NAV * N_NAV;
    let mut rhs = nalgebra::DVector::<f64>::zeros(n);
    for j in 0..k {
        rhs[j] = lin.g[j];
    }
    for (b, g) in lin.clusters.iter().enumerate() {
        for (ci, &(c, _, _)) in comps.iter().enumerate() {
            for j in 0..k {
                let h = g[k * (1 + c) + j];
                f[(j, col(ci, b))] = h;
                f[(col(ci, b), j)] = h;
            }
            for (di, &(d, _, _)) in comps.iter().enumerate() {
                f[(col(ci, b), col(di, b))] += g[qoff + c * N_NAV + d];
            }
            rhs[col(ci, b)] = g[goff + c];
        }
    }
    for ((ka, kb), cell) in &lin.nav_cross {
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
struct NavigationGls {
    /// Per unknown, the step from the least-squares solution (to the unknown plus the flight mean
    /// of a carried navigation component).
    step: Vec<f64>,
    /// Their formal covariance, σ0² Lᵀ F⁻¹ L.
    covariance: DMatrix<f64>,
    /// Blocks (strip, time) with observations.
    blocks: usize,
    /// Random-effect unknowns.
    random_effects: usize,
    /// The joint step [δθ; u] (n).
    solution: Vec<f64>,
    /// F⁻¹ L (n × k).
    x: DMatrix<f64>,
    /// σ0⁴ Xᵀ K⁻¹ X: the prior's share of the sandwich.
    prior: DMatrix<f64>,
    /// The modelled components (indices into [`NAV_PARAMS`]), in column order.
    components: Vec<usize>,
    /// Block key → block index.
    index: HashMap<i64, usize>,
    /// `(F⁻¹)_θθ`: the system unknowns' block of the joint inverse (its inverse is the normal
    /// matrix of θ with the random effects eliminated).
    theta_inverse: DMatrix<f64>,
}

/// The sandwich covariance of [`navigation_gls`]'s estimates, `Xᵀ (C/(C − 1) Σ_c s_c s_cᵀ) X +
/// σ0⁴ Xᵀ K⁻¹ X` with `s_c` cluster `c`'s score over the joint unknowns at the joint solution
/// (`Settings::cluster_seconds` clusters; residuals `r = v + ã δθ + e u_b − bᵀ N_pp⁻¹ Σ_b' E_b' u_b'`
/// with the planes re-fitted): the white navigation noise within a block (the INS noise at
/// 200 Hz moves hundreds of pulses alike) is not in the formal covariance, which assumes
/// independent observations. The control planes' priors have no score here; the formal
/// covariance carries them.
#[allow(clippy::too_many_arguments)]
fn navigation_gls_sandwich(
    ctx: &Ctx,
    system: &SystemModel,
    unknowns: &[Unknown],
    planes: &[PlaneState],
    sigma_hat: f64,
    gls: &NavigationGls,
    block_seconds: f64,
    cluster_seconds: f64,
) -> DMatrix<f64> {
    let k = unknowns.len();
    let scores = gls_cluster_scores(
        ctx,
        system,
        unknowns,
        planes,
        sigma_hat,
        gls,
        block_seconds,
        cluster_seconds,
    );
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
    meat + &gls.prior
}

/// Per cluster (`cluster_seconds` blocks), `tᶜ = Xᵀ s_c`: the cluster's score over the joint
/// unknowns at the joint solution, projected by `X = F⁻¹ L` ([`navigation_gls_sandwich`]).
#[allow(clippy::too_many_arguments)]
fn gls_cluster_scores(
    ctx: &Ctx,
    system: &SystemModel,
    unknowns: &[Unknown],
    planes: &[PlaneState],
    sigma_hat: f64,
    gls: &NavigationGls,
    block_seconds: f64,
    cluster_seconds: f64,
) -> HashMap<i64, Vec<f64>> {
    let k = unknowns.len();
    let nc = gls.index.len();
    let ncomp = gls.components.len();
    let cols = columns(unknowns);
    let jac = JacobianEvaluator::new(system);
    let dt = jac.georeferencer().time_offset;
    let survey = ctx.survey;
    let frame = &survey.frame;
    let dtheta = &gls.solution[..k];
    let u = &gls.solution[k..];
    // Per cluster: tᶜ = Xᵀ s_c (k), summed over its observations (Xᵀ is k × n).
    let xt = gls.x.transpose();
    ctx.set
        .patches
        .par_iter()
        .zip(planes.par_iter())
        .fold(
            || (HashMap::<i64, Vec<f64>>::new(), Vec::<f64>::new()),
            |(mut acc, mut obs), (patch, pl)| {
                let n_ecef = frame.r.transpose() * pl.n;
                let mut npp = Matrix3::<f64>::zeros();
                let mut bp = Vector3::<f64>::zeros();
                let mut npt = vec![0.0f64; 3 * k];
                // Per block on the plane: index, E_b (3 × ncomp).
                let mut blocks: Vec<(usize, Vec<f64>)> = Vec::new();
                let mut a = [0.0f64; MAX_UNKNOWNS];
                let mut hint = 0usize;
                obs.clear();
                // Per observation: a (k), b (3), e (ncomp), v, w, block slot, cluster key.
                let stride = k + 3 + ncomp + 4;
                for &oi in &ctx.set.obs[patch.start as usize..patch.end as usize] {
                    let Some((pj, d, v, w)) = plane_observation(ctx, &jac, dt, pl, oi, sigma_hat, &mut hint) else {
                        continue;
                    };
                    let m = &survey.measurements[oi as usize];
                    let strip = survey.strips[oi as usize];
                    let Some(&blk) = gls.index.get(&cluster_key(strip, m.time, block_seconds)) else {
                        continue;
                    };
                    for (j, (ci, f)) in cols.iter().enumerate() {
                        let c = pj.columns.column(*ci);
                        a[j] = (n_ecef.x * c[0] + n_ecef.y * c[1] + n_ecef.z * c[2]) * f;
                    }
                    let b = Vector3::new(pl.t1.dot(&d), pl.t2.dot(&d), -1.0);
                    let slot = match blocks.iter().position(|(i, _)| *i == blk) {
                        Some(p) => p,
                        None => {
                            blocks.push((blk, vec![0.0; 3 * ncomp]));
                            blocks.len() - 1
                        }
                    };
                    obs.extend_from_slice(&a[..k]);
                    obs.extend_from_slice(b.as_slice());
                    for (q, &c) in gls.components.iter().enumerate() {
                        let col = pj.columns.column(NAV_PARAMS[c].index());
                        let e = n_ecef.x * col[0] + n_ecef.y * col[1] + n_ecef.z * col[2];
                        obs.push(e);
                        for r in 0..3 {
                            blocks[slot].1[r * ncomp + q] += w * b[r] * e;
                        }
                    }
                    obs.push(v);
                    obs.push(w);
                    obs.push(slot as f64);
                    obs.push(f64::from_bits(cluster_key(strip, m.time, cluster_seconds) as u64));
                    npp += b * b.transpose() * w;
                    bp -= b * (w * v);
                    for i in 0..k {
                        for r in 0..3 {
                            npt[r * k + i] += w * b[r] * a[i];
                        }
                    }
                }
                if let Some((sig_s, tilt)) = pl.prior {
                    let ws = 1.0 / (sig_s * sig_s);
                    npp[(2, 2)] += ws;
                    bp[2] -= ws * pl.s;
                    if let Some((target, sig_t)) = tilt {
                        let wt = 1.0 / (sig_t * sig_t);
                        npp[(0, 0)] += wt;
                        npp[(1, 1)] += wt;
                        bp[0] -= wt * -pl.t1.dot(&target);
                        bp[1] -= wt * -pl.t2.dot(&target);
                    }
                }
                let tr = npp.trace();
                let Some(inv) = (if tr > 0.0 {
                    (npp + Matrix3::identity() * (1e-12 * tr)).try_inverse()
                } else {
                    None
                }) else {
                    return (acc, obs);
                };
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
                    let b = Vector3::new(o[k], o[k + 1], o[k + 2]);
                    let e = &o[k + 3..k + 3 + ncomp];
                    let (v, w, slot) = (o[k + 3 + ncomp], o[k + 4 + ncomp], o[k + 5 + ncomp] as usize);
                    let key = o[k + 6 + ncomp].to_bits() as i64;
                    let blk = blocks[slot].0;
                    let mut red = [0.0f64; MAX_UNKNOWNS];
                    let mut r = v + b.dot(&z);
                    for j in 0..k {
                        red[j] = o[j] - (0..3).map(|q| b[q] * mm[q * k + j]).sum::<f64>();
                        r += red[j] * dtheta[j];
                    }
                    for q in 0..ncomp {
                        r += e[q] * u[q * nc + blk];
                    }
                    let wr = w * r;
                    let t = acc.entry(key).or_insert_with(|| vec![0.0; k]);
                    // tᶜ += Xᵀ (w r ã ⊕ w r ẽ): ẽ is e at the own block minus bᵀ N_pp⁻¹ E_b' at every
                    // block b' on the plane.
                    for i in 0..k {
                        let mut acc_i: f64 = (0..k).map(|j| xt[(i, j)] * red[j]).sum();
                        for q in 0..ncomp {
                            acc_i += xt[(i, k + q * nc + blk)] * e[q];
                        }
                        for ((bb, _), nb) in blocks.iter().zip(&ne) {
                            for q in 0..ncomp {
                                let bn = b[0] * nb[q] + b[1] * nb[ncomp + q] + b[2] * nb[2 * ncomp + q];
                                acc_i -= xt[(i, k + q * nc + bb)] * bn;
                            }
                        }
                        t[i] += wr * acc_i;
                    }
                }
                (acc, obs)
            },
        )
        .map(|(acc, _)| acc)
        .reduce(HashMap::new, |mut a, b| {
            for (key, v) in b {
                let mine = a.entry(key).or_insert_with(|| vec![0.0; k]);
                mine.iter_mut().zip(&v).for_each(|(x, y)| *x += y);
            }
            a
        })
}

/// The meat of the sandwich by part: the empirical one within clusters, and each slow navigation
/// error's between clusters ([`sandwich_meat`]).
struct Meat {
    empirical: DMatrix<f64>,
    navigation: Vec<(Param, DMatrix<f64>)>,
}

impl Meat {
    fn total(&self) -> DMatrix<f64> {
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

/// Offset of the time block in a [`cluster_key`]: blocks from −2⁴³ to 2⁴³ − 1 (negative times
/// occur: adjusted standard GPS time before 2011).
const BLOCK_OFFSET: i64 = 1 << 43;

/// The key of the cluster of an observation of `strip` at `time`: the strip in the high bits, the
/// time block `⌊time / block_seconds⌋` (offset to be non-negative) in the low 44.
fn cluster_key(strip: u16, time: f64, block_seconds: f64) -> i64 {
    let block = (time / block_seconds).floor() as i64;
    (i64::from(strip) << 44) | (block + BLOCK_OFFSET).clamp(0, (1 << 44) - 1)
}

/// The strip and the middle time of a [`cluster_key`]'s block.
fn cluster_of(key: i64, block_seconds: f64) -> (u16, f64) {
    let block = (key & ((1 << 44) - 1)) - BLOCK_OFFSET;
    ((key >> 44) as u16, (block as f64 + 0.5) * block_seconds)
}

/// The reduced normal equations.
struct Linearized {
    k: usize,
    /// Reduced normal matrix S (k × k, row-major).
    s: Vec<f64>,
    /// Reduced right-hand side.
    g: Vec<f64>,
    /// Diagonal of N_θθ before the reduction.
    diag: Vec<f64>,
    /// Per plane: N_pp⁻¹ (9), N_pθ (3k), b_p (3).
    blocks: Vec<f64>,
    /// Σ w v² (weights with 1/σ_p²).
    wvv: f64,
    /// Observations with non-zero weight.
    used: usize,
    /// Per cluster, when asked for: the score sums `Σ w ã v` (k), the navigation scores
    /// `Σ w ã ∂v/∂e_c` (k per component of [`NAV_PARAMS`]) and, when `leverage`, the cluster's
    /// share of S, `Σ w ã ãᵀ` (k × k, row-major): [`cluster_len`].
    clusters: Vec<Vec<f64>>,
    /// Whether `clusters` holds each cluster's share of S (the constant-parameter path).
    leverage: bool,
    /// The navigation errors' normal-matrix blocks between clusters reduced by the planes
    /// (constant path with clusters; [`efficient_sigma`]).
    nav_cross: HashMap<(i64, i64), [f64; N_NAV * N_NAV]>,
    /// The strip of each cluster (time-varying case only; empty otherwise).
    cluster_strips: Vec<u16>,
    /// The key of each cluster ([`cluster_key`]).
    cluster_keys: Vec<i64>,
    /// With time-varying unknowns: the per-plane blocks over the plane's own columns (`blocks` is
    /// then empty).
    sparse: Option<SparseBlocks>,
}

/// Per-plane blocks over the columns a plane's observations touch: N_pp⁻¹ (9), b_p (3) and N_pθ
/// (3 × n, row-major) in `data`, the n global columns in `cols`.
#[derive(Default)]
struct SparseBlocks {
    /// Per plane: offset into `data`, offset into `cols`, n.
    index: Vec<(usize, usize, usize)>,
    data: Vec<f64>,
    cols: Vec<u32>,
}

/// Length of a cluster's entry in [`Linearized::clusters`] on the constant-parameter path.
fn cluster_len(k: usize) -> usize {
    k * (1 + N_NAV) + k * k + N_NAV * N_NAV + N_NAV
}

fn block_len(k: usize) -> usize {
    12 + 3 * k
}

#[derive(Clone)]
struct Acc {
    s: Vec<f64>,
    g: Vec<f64>,
    diag: Vec<f64>,
    wvv: f64,
    used: usize,
    /// Per observation of the current plane (when clustering): a (k), b (3), w·v, navigation
    /// sensitivities, cluster key, w.
    scratch: Vec<f64>,
    /// Per cluster on the current plane: key, `Σ w b bᵀ`, `Σ w b v` (leave-cluster-out planes).
    on_plane: Vec<(i64, Matrix3<f64>, Vector3<f64>)>,
    /// Beside `on_plane`: `Σ w b ∂v/∂eᵀ` (3 × N_NAV, row-major), for [`efficient_sigma`].
    on_plane_e: Vec<[f64; 3 * N_NAV]>,
    /// Score sums `Σ w ã v` per cluster (strip, time block).
    clusters: HashMap<i64, Vec<f64>>,
    /// Per pair of clusters sharing planes: `−Σ_planes E_bᵀ N_pp⁻¹ E_b'` (N_NAV × N_NAV).
    nav_cross: HashMap<(i64, i64), [f64; N_NAV * N_NAV]>,
}

impl Acc {
    fn new(k: usize) -> Self {
        Self {
            s: vec![0.0; k * k],
            g: vec![0.0; k],
            diag: vec![0.0; k],
            wvv: 0.0,
            used: 0,
            scratch: Vec::new(),
            on_plane: Vec::new(),
            on_plane_e: Vec::new(),
            clusters: HashMap::new(),
            nav_cross: HashMap::new(),
        }
    }
    fn merge(mut self, o: Acc) -> Acc {
        for (key, v) in o.nav_cross {
            let mine = self.nav_cross.entry(key).or_insert([0.0; N_NAV * N_NAV]);
            mine.iter_mut().zip(&v).for_each(|(a, b)| *a += b);
        }
        for (key, v) in o.clusters {
            match self.clusters.get_mut(&key) {
                Some(mine) => mine.iter_mut().zip(&v).for_each(|(a, b)| *a += b),
                None => {
                    self.clusters.insert(key, v);
                }
            }
        }
        for (a, b) in self.s.iter_mut().zip(&o.s) {
            *a += b;
        }
        for (a, b) in self.g.iter_mut().zip(&o.g) {
            *a += b;
        }
        for (a, b) in self.diag.iter_mut().zip(&o.diag) {
            *a += b;
        }
        self.wvv += o.wvv;
        self.used += o.used;
        self
    }
}

fn linearize(
    ctx: &Ctx,
    system: &SystemModel,
    unknowns: &[Unknown],
    planes: &[PlaneState],
    sigma_hat: f64,
) -> Linearized {
    linearize_clustered(ctx, system, unknowns, planes, sigma_hat, None)
}

/// [`linearize`] or, with time-varying unknowns, [`linearize_tv`].
fn linearize_any(
    ctx: &Ctx,
    system: &SystemModel,
    unknowns: &[Unknown],
    tv: Option<&TvModel>,
    planes: &[PlaneState],
    sigma_hat: f64,
    cluster_seconds: Option<f64>,
) -> Linearized {
    match tv {
        Some(tv) => linearize_tv(ctx, system, unknowns, tv, planes, sigma_hat, cluster_seconds),
        None => linearize_clustered(ctx, system, unknowns, planes, sigma_hat, cluster_seconds),
    }
}

/// As [`linearize`]; with `cluster_seconds`, also the score sums per cluster of observations
/// (same strip, same time block) for the cluster-robust covariance.
fn linearize_clustered(
    ctx: &Ctx,
    system: &SystemModel,
    unknowns: &[Unknown],
    planes: &[PlaneState],
    sigma_hat: f64,
    cluster_seconds: Option<f64>,
) -> Linearized {
    let k = unknowns.len();
    assert!(k <= MAX_UNKNOWNS);
    let cols = columns(unknowns);
    let jac = JacobianEvaluator::new(system);
    let dt = jac.georeferencer().time_offset;
    let survey = ctx.survey;
    let frame = &survey.frame;
    let bl = block_len(k);
    let mut blocks = vec![0.0; planes.len() * bl];
    let acc = ctx
        .set
        .patches
        .par_iter()
        .zip(planes.par_iter())
        .zip(blocks.par_chunks_mut(bl))
        .fold(
            || Acc::new(k),
            |mut acc, ((patch, pl), blk)| {
                let n_ecef = frame.r.transpose() * pl.n;
                let mut npp = Matrix3::<f64>::zeros();
                let mut bp = Vector3::<f64>::zeros();
                let (npt, rest) = blk[9..].split_at_mut(3 * k);
                npt.iter_mut().for_each(|x| *x = 0.0);
                let mut a = [0.0f64; MAX_UNKNOWNS];
                let mut hint = 0usize;
                acc.scratch.clear();
                for &oi in &ctx.set.obs[patch.start as usize..patch.end as usize] {
                    let Some((pj, d, v, w)) = plane_observation(ctx, &jac, dt, pl, oi, sigma_hat, &mut hint) else {
                        continue;
                    };
                    let m = &survey.measurements[oi as usize];
                    for (j, (ci, f)) in cols.iter().enumerate() {
                        let c = pj.columns.column(*ci);
                        a[j] = (n_ecef.x * c[0] + n_ecef.y * c[1] + n_ecef.z * c[2]) * f;
                    }
                    let b = Vector3::new(pl.t1.dot(&d), pl.t2.dot(&d), -1.0);
                    for i in 0..k {
                        let wai = w * a[i];
                        acc.diag[i] += wai * a[i];
                        acc.g[i] -= wai * v;
                        let row = &mut acc.s[i * k..(i + 1) * k];
                        for j in 0..k {
                            row[j] += wai * a[j];
                        }
                        for r in 0..3 {
                            npt[r * k + i] += w * b[r] * a[i];
                        }
                    }
                    npp += b * b.transpose() * w;
                    bp -= b * (w * v);
                    if let Some(tc) = cluster_seconds {
                        acc.scratch.extend_from_slice(&a[..k]);
                        acc.scratch.extend_from_slice(b.as_slice());
                        acc.scratch.push(w * v);
                        push_nav_sensitivities(&mut acc.scratch, &pj, &n_ecef, w);
                        let key = cluster_key(survey.strips[oi as usize], m.time, tc);
                        acc.scratch.push(f64::from_bits(key as u64));
                        acc.scratch.push(w);
                    }
                    acc.wvv += w * v * v;
                    acc.used += 1;
                }
                // Control priors on the plane: s = 0 (σ_s), and the normal (σ_tilt).
                if let Some((sig_s, tilt)) = pl.prior {
                    let ws = 1.0 / (sig_s * sig_s);
                    npp[(2, 2)] += ws;
                    bp[2] -= ws * pl.s;
                    acc.wvv += ws * pl.s * pl.s;
                    if let Some((target, sig_t)) = tilt {
                        let wt = 1.0 / (sig_t * sig_t);
                        let (ea, eb) = (-pl.t1.dot(&target), -pl.t2.dot(&target));
                        npp[(0, 0)] += wt;
                        npp[(1, 1)] += wt;
                        bp[0] -= wt * ea;
                        bp[1] -= wt * eb;
                        acc.wvv += wt * (ea * ea + eb * eb);
                    }
                }
                let tr = npp.trace();
                let inv = if tr > 0.0 {
                    (npp + Matrix3::identity() * (1e-12 * tr)).try_inverse()
                } else {
                    None
                };
                let Some(inv) = inv else {
                    blk.iter_mut().for_each(|x| *x = 0.0);
                    return acc;
                };
                // Schur: S −= N_θp N_pp⁻¹ N_pθ, g −= N_θp N_pp⁻¹ b_p.
                let mut m = [0.0f64; 3 * MAX_UNKNOWNS]; // N_pp⁻¹ N_pθ (3 × k)
                for r in 0..3 {
                    for j in 0..k {
                        m[r * k + j] = (0..3).map(|q| inv[(r, q)] * npt[q * k + j]).sum();
                    }
                }
                let ib = inv * bp;
                for i in 0..k {
                    for j in 0..k {
                        acc.s[i * k + j] -= (0..3).map(|r| npt[r * k + i] * m[r * k + j]).sum::<f64>();
                    }
                    acc.g[i] -= (0..3).map(|r| npt[r * k + i] * ib[r]).sum::<f64>();
                }
                if cluster_seconds.is_some() {
                    // Reduced rows ã = a − (N_pp⁻¹ N_pθ)ᵀ b, scores w ã v, summed per cluster; beside
                    // them the navigation scores w ã ∂v/∂e_c (see `push_nav_sensitivities`).
                    let stride = k + 6 + N_NAV;
                    let scratch = std::mem::take(&mut acc.scratch);
                    // Leave-cluster-out planes: a plane seen by few clusters absorbs part of each
                    // one's common error (a GNSS position error shifts a whole block), so the
                    // residuals at the joint fit understate it and the sandwich with them is
                    // optimistic (by about 1.7× on a 7-strip design with white GNSS noise). A
                    // cluster's scores use its residuals about the plane fitted without it:
                    // `v_i + b_iᵀ δp₋c`, `δp₋c = (N_pp − N_c)⁻¹ (b_p + r_c)` with `N_c = Σ_c w b bᵀ`,
                    // `r_c = Σ_c w b v` (the cluster jackknife of the planes, CR3 for the nuisance
                    // unknowns; the few system unknowns' own leverage is left).
                    acc.on_plane.clear();
                    acc.on_plane_e.clear();
                    for o in scratch.chunks_exact(stride) {
                        let key = o[k + 4 + N_NAV].to_bits() as i64;
                        let b = Vector3::new(o[k], o[k + 1], o[k + 2]);
                        let w = o[k + 5 + N_NAV];
                        let pos = match acc.on_plane.iter().position(|e| e.0 == key) {
                            Some(p) => p,
                            None => {
                                acc.on_plane.push((key, Matrix3::zeros(), Vector3::zeros()));
                                acc.on_plane_e.push([0.0; 3 * N_NAV]);
                                acc.on_plane.len() - 1
                            }
                        };
                        let e = &mut acc.on_plane[pos];
                        e.1 += b * b.transpose() * w;
                        e.2 += b * o[k + 3];
                        let wg = &o[k + 4..k + 4 + N_NAV];
                        let ee = &mut acc.on_plane_e[pos];
                        for r in 0..3 {
                            for c in 0..N_NAV {
                                ee[r * N_NAV + c] += b[r] * wg[c];
                            }
                        }
                    }
                    // The navigation errors' block over this plane's clusters, reduced by the plane
                    // (`efficient_sigma`): −E_bᵀ N_pp⁻¹ E_b', and the right-hand side's −E_aᵀ N_pp⁻¹ b_p.
                    let ib = inv * bp;
                    for (ia, ea) in acc.on_plane_e.iter().enumerate() {
                        let mut ne = [0.0f64; 3 * N_NAV]; // N_pp⁻¹ E_a
                        for r in 0..3 {
                            for c in 0..N_NAV {
                                ne[r * N_NAV + c] = (0..3).map(|q| inv[(r, q)] * ea[q * N_NAV + c]).sum();
                            }
                        }
                        let entry = acc
                            .clusters
                            .entry(acc.on_plane[ia].0)
                            .or_insert_with(|| vec![0.0; cluster_len(k)]);
                        let goff = k * (1 + N_NAV) + k * k + N_NAV * N_NAV;
                        for c in 0..N_NAV {
                            entry[goff + c] -= (0..3).map(|r| ea[r * N_NAV + c] * ib[r]).sum::<f64>();
                        }
                        for (ib, eb) in acc.on_plane_e.iter().enumerate() {
                            let cell = acc
                                .nav_cross
                                .entry((acc.on_plane[ib].0, acc.on_plane[ia].0))
                                .or_insert([0.0; N_NAV * N_NAV]);
                            for c in 0..N_NAV {
                                for d in 0..N_NAV {
                                    cell[c * N_NAV + d] -=
                                        (0..3).map(|r| eb[r * N_NAV + c] * ne[r * N_NAV + d]).sum::<f64>();
                                }
                            }
                        }
                    }
                    let many = acc.on_plane.len() > 1;
                    for e in acc.on_plane.iter_mut() {
                        // Reused as the step δp₋c (zero where the others alone cannot fix the plane).
                        let rest = npp - e.1;
                        let ok = many && rest.symmetric_eigenvalues().min() > 1e-9 * npp.trace();
                        e.2 = match (ok, rest.try_inverse()) {
                            (true, Some(ri)) => ri * (bp + e.2),
                            _ => Vector3::zeros(),
                        };
                    }
                    for o in scratch.chunks_exact(stride) {
                        let key = o[k + 4 + N_NAV].to_bits() as i64;
                        let step = acc
                            .on_plane
                            .iter()
                            .find(|e| e.0 == key)
                            .map_or(Vector3::zeros(), |e| e.2);
                        let b = Vector3::new(o[k], o[k + 1], o[k + 2]);
                        let w = o[k + 5 + N_NAV];
                        let wv = o[k + 3] + w * b.dot(&step);
                        let wg = &o[k + 4..k + 4 + N_NAV];
                        let entry = acc.clusters.entry(key).or_insert_with(|| vec![0.0; cluster_len(k)]);
                        let mut red = [0.0f64; MAX_UNKNOWNS];
                        for j in 0..k {
                            red[j] = o[j] - (0..3).map(|r| o[k + r] * m[r * k + j]).sum::<f64>();
                            entry[j] += red[j] * wv;
                            for (c, g) in wg.iter().enumerate() {
                                entry[k * (1 + c) + j] += red[j] * g;
                            }
                        }
                        // The cluster's share of S, Σ_c w ã ãᵀ: its leverage on the system
                        // unknowns (`sandwich_meat`).
                        let (lev, q) = entry[k * (1 + N_NAV)..].split_at_mut(k * k);
                        for i in 0..k {
                            let wr = w * red[i];
                            for j in 0..k {
                                lev[i * k + j] += wr * red[j];
                            }
                        }
                        // Σ w ∂v/∂e ∂v/∂eᵀ and −Σ w ∂v/∂e v (`efficient_sigma`).
                        let (q, gu) = q.split_at_mut(N_NAV * N_NAV);
                        for c in 0..N_NAV {
                            for d in 0..N_NAV {
                                q[c * N_NAV + d] += wg[c] * wg[d] / w;
                            }
                            gu[c] -= wg[c] * o[k + 3] / w;
                        }
                    }
                    acc.scratch = scratch;
                }
                rest[..3].copy_from_slice(bp.as_slice());
                blk[..9].copy_from_slice(inv.as_slice());
                acc
            },
        )
        .reduce(|| Acc::new(k), Acc::merge);
    Linearized {
        k,
        sparse: None,
        leverage: cluster_seconds.is_some(),
        nav_cross: acc.nav_cross,
        cluster_strips: Vec::new(),
        cluster_keys: acc.clusters.keys().copied().collect(),
        clusters: acc.clusters.into_values().collect(),
        s: acc.s,
        g: acc.g,
        diag: acc.diag,
        blocks,
        wvv: acc.wvv,
        used: acc.used,
    }
}

/// Per-task accumulator of [`linearize_tv`] (one per rayon task, reused over its planes).
struct TvAcc {
    s: Vec<f64>,
    g: Vec<f64>,
    diag: Vec<f64>,
    wvv: f64,
    used: usize,
    clusters: HashMap<i64, Vec<f64>>,
    blocks: SparseBlocks,
    /// Global column → local column of the current plane (`u32::MAX` if not touched).
    loc: Vec<u32>,
    /// The current plane's global columns.
    active: Vec<u32>,
    /// The current plane's N_pθ, 3 × local columns (column-interleaved: 3 per local column).
    npt: Vec<f64>,
    /// Per observation of the current plane (when clustering): n, (column, value) × n, b (3), w·v, key.
    scratch: Vec<f64>,
    /// N_pp⁻¹ N_pθ of the current plane, 3 per local column.
    mcol: Vec<f64>,
}

/// Most non-zero columns of one observation row: the system unknowns and, per time-varying term
/// and axis, at most four basis functions.
const MAX_ROW: usize = MAX_UNKNOWNS + 24;

/// The reduced normal equations with per-strip time-varying unknowns ([`crate::timevarying`]):
/// as [`linearize_clustered`], but the rows are sparse (an observation of strip `k` touches the
/// system columns and strip `k`'s basis functions active at its time), the per-plane blocks are
/// kept over the columns the plane touches, and the dense `S` over all columns is accumulated
/// per task. The corrected point uses the current corrections exactly; the system columns are
/// the analytic ones without the correction (their change is of the order of the correction,
/// ~10⁻³ relative, which slows no Gauss-Newton step measurably and leaves the fixed point exact).
fn linearize_tv(
    ctx: &Ctx,
    system: &SystemModel,
    unknowns: &[Unknown],
    tv: &TvModel,
    planes: &[PlaneState],
    sigma_hat: f64,
    cluster_seconds: Option<f64>,
) -> Linearized {
    let ks = unknowns.len();
    assert!(ks <= MAX_UNKNOWNS);
    let k = ks + tv.len();
    let cols = columns(unknowns);
    let jac = JacobianEvaluator::new(system);
    let geo = *jac.georeferencer();
    let dt = geo.time_offset;
    let survey = ctx.survey;
    let frame = &survey.frame;
    let inv_sp2 = 1.0 / (ctx.sigma_p * ctx.sigma_p);
    let kinds: Vec<usize> = tv.request.terms.iter().map(|(kind, _)| kind.param().index()).collect();
    let np = planes.len();
    let ntask = (rayon::current_num_threads() * 4).clamp(1, np.max(1));
    let per = np.div_ceil(ntask).max(1);
    let ranges: Vec<(usize, usize)> = (0..ntask).map(|t| (t * per, ((t + 1) * per).min(np))).collect();
    let tasks: Vec<TvAcc> = ranges
        .into_par_iter()
        .map(|(p0, p1)| {
            let mut acc = TvAcc {
                s: vec![0.0; k * k],
                g: vec![0.0; k],
                diag: vec![0.0; k],
                wvv: 0.0,
                used: 0,
                clusters: HashMap::new(),
                blocks: SparseBlocks::default(),
                loc: vec![u32::MAX; k],
                active: Vec::with_capacity(128),
                npt: Vec::with_capacity(3 * 128),
                scratch: Vec::new(),
                mcol: Vec::with_capacity(3 * 128),
            };
            let mut idx = [0u32; MAX_ROW];
            let mut val = [0.0f64; MAX_ROW];
            let mut act = [(0u8, 0u8, 0u32, 0.0f64); 24];
            for (patch, pl) in ctx.set.patches[p0..p1].iter().zip(&planes[p0..p1]) {
                let n_ecef = frame.r.transpose() * pl.n;
                let mut npp = Matrix3::<f64>::zeros();
                let mut bp = Vector3::<f64>::zeros();
                acc.active.clear();
                acc.npt.clear();
                acc.scratch.clear();
                // The system columns are always the plane's first local columns.
                for j in 0..ks {
                    acc.loc[j] = j as u32;
                    acc.active.push(j as u32);
                    acc.npt.extend_from_slice(&[0.0; 3]);
                }
                let mut hint = 0usize;
                for &oi in &ctx.set.obs[patch.start as usize..patch.end as usize] {
                    let m = &survey.measurements[oi as usize];
                    let t = m.time + dt;
                    let (Ok(pose), Ok(rate)) = (
                        survey.trajectory.interpolate_hinted(t, &mut hint),
                        survey.trajectory.rate_over(t, RATE_WINDOW),
                    ) else {
                        continue;
                    };
                    let strip = tv.strip_of(survey.strips[oi as usize]);
                    let pj = jac.at_pose(&pose, &rate, m.range, m.scan_angle, m.along_angle);
                    let (point, nact) = match strip {
                        Some(si) => {
                            let (ins, gnss) = tv.correction(si, m.time);
                            let g = corrected(&geo, &ins, &gnss);
                            (
                                g.point_at_pose(&pose, m.range, m.scan_angle, m.along_angle),
                                tv.active(si, m.time, &mut act),
                            )
                        }
                        None => (pj.point, 0),
                    };
                    let x = frame.to_local(&point);
                    let d = x - pl.c;
                    let v = pl.n.dot(&d) - pl.s;
                    let (rw, _) = ctx.robust.weight_rho(v / sigma_hat);
                    let w = rw * inv_sp2;
                    if w <= 0.0 {
                        continue;
                    }
                    let mut n = 0;
                    for (j, (ci, f)) in cols.iter().enumerate() {
                        let c = pj.columns.column(*ci);
                        idx[n] = j as u32;
                        val[n] = (n_ecef.x * c[0] + n_ecef.y * c[1] + n_ecef.z * c[2]) * f;
                        n += 1;
                    }
                    for &(term, axis, col, basis) in &act[..nact] {
                        let c = pj.columns.column(kinds[term as usize] + axis as usize);
                        idx[n] = ks as u32 + col;
                        val[n] = (n_ecef.x * c[0] + n_ecef.y * c[1] + n_ecef.z * c[2]) * basis;
                        n += 1;
                    }
                    let b = Vector3::new(pl.t1.dot(&d), pl.t2.dot(&d), -1.0);
                    for p in 0..n {
                        let (gi, ap) = (idx[p] as usize, val[p]);
                        let wa = w * ap;
                        acc.g[gi] -= wa * v;
                        acc.diag[gi] += wa * ap;
                        let row = &mut acc.s[gi * k..(gi + 1) * k];
                        for q in 0..n {
                            row[idx[q] as usize] += wa * val[q];
                        }
                        let mut l = acc.loc[gi];
                        if l == u32::MAX {
                            l = acc.active.len() as u32;
                            acc.loc[gi] = l;
                            acc.active.push(gi as u32);
                            acc.npt.extend_from_slice(&[0.0; 3]);
                        }
                        let l = l as usize;
                        for r in 0..3 {
                            acc.npt[3 * l + r] += w * b[r] * ap;
                        }
                    }
                    npp += b * b.transpose() * w;
                    bp -= b * (w * v);
                    if let Some(tc) = cluster_seconds {
                        acc.scratch.push(n as f64);
                        for p in 0..n {
                            acc.scratch.push(f64::from(idx[p]));
                            acc.scratch.push(val[p]);
                        }
                        acc.scratch.extend_from_slice(b.as_slice());
                        acc.scratch.push(w * v);
                        push_nav_sensitivities(&mut acc.scratch, &pj, &n_ecef, w);
                        let key = cluster_key(survey.strips[oi as usize], m.time, tc);
                        acc.scratch.push(f64::from_bits(key as u64));
                    }
                    acc.wvv += w * v * v;
                    acc.used += 1;
                }
                if let Some((sig_s, tilt)) = pl.prior {
                    let ws = 1.0 / (sig_s * sig_s);
                    npp[(2, 2)] += ws;
                    bp[2] -= ws * pl.s;
                    acc.wvv += ws * pl.s * pl.s;
                    if let Some((target, sig_t)) = tilt {
                        let wt = 1.0 / (sig_t * sig_t);
                        let (ea, eb) = (-pl.t1.dot(&target), -pl.t2.dot(&target));
                        npp[(0, 0)] += wt;
                        npp[(1, 1)] += wt;
                        bp[0] -= wt * ea;
                        bp[1] -= wt * eb;
                        acc.wvv += wt * (ea * ea + eb * eb);
                    }
                }
                let nl = acc.active.len();
                let tr = npp.trace();
                let inv = if tr > 0.0 {
                    (npp + Matrix3::identity() * (1e-12 * tr)).try_inverse()
                } else {
                    None
                };
                let data_off = acc.blocks.data.len();
                let cols_off = acc.blocks.cols.len();
                match inv {
                    None => {
                        acc.blocks.data.extend_from_slice(&[0.0; 12]);
                        acc.blocks.data.extend(std::iter::repeat_n(0.0, 3 * nl));
                    }
                    Some(inv) => {
                        // m = N_pp⁻¹ N_pθ over the local columns, stored after the block's N_pθ.
                        acc.blocks.data.extend_from_slice(inv.as_slice());
                        acc.blocks.data.extend_from_slice(bp.as_slice());
                        acc.blocks.data.extend_from_slice(&acc.npt);
                        let ib = inv * bp;
                        // Schur: S −= N_θp N_pp⁻¹ N_pθ, g −= N_θp N_pp⁻¹ b_p, over the local columns.
                        let mut mcol = std::mem::take(&mut acc.mcol);
                        mcol.clear();
                        for l in 0..nl {
                            let col = Vector3::new(acc.npt[3 * l], acc.npt[3 * l + 1], acc.npt[3 * l + 2]);
                            let mv = inv * col;
                            mcol.extend_from_slice(mv.as_slice());
                        }
                        for li in 0..nl {
                            let gi = acc.active[li] as usize;
                            let ni = [acc.npt[3 * li], acc.npt[3 * li + 1], acc.npt[3 * li + 2]];
                            acc.g[gi] -= ni[0] * ib[0] + ni[1] * ib[1] + ni[2] * ib[2];
                            let row = &mut acc.s[gi * k..(gi + 1) * k];
                            for lj in 0..nl {
                                let mj = &mcol[3 * lj..3 * lj + 3];
                                row[acc.active[lj] as usize] -= ni[0] * mj[0] + ni[1] * mj[1] + ni[2] * mj[2];
                            }
                        }
                        if cluster_seconds.is_some() {
                            // Reduced rows ã = a − (N_pp⁻¹ N_pθ)ᵀ b over the plane's columns, scores w ã v.
                            let mut o = 0;
                            let sc = &acc.scratch;
                            while o < sc.len() {
                                let n = sc[o] as usize;
                                let entries = &sc[o + 1..o + 1 + 2 * n];
                                let b = &sc[o + 1 + 2 * n..o + 4 + 2 * n];
                                let wv = sc[o + 4 + 2 * n];
                                let wg = &sc[o + 5 + 2 * n..o + 5 + 2 * n + N_NAV];
                                let key = sc[o + 5 + 2 * n + N_NAV].to_bits() as i64;
                                o += 6 + 2 * n + N_NAV;
                                let entry = acc.clusters.entry(key).or_insert_with(|| vec![0.0; k * (1 + N_NAV)]);
                                for l in 0..nl {
                                    let mj = &mcol[3 * l..3 * l + 3];
                                    let col = acc.active[l] as usize;
                                    let bm = b[0] * mj[0] + b[1] * mj[1] + b[2] * mj[2];
                                    entry[col] -= bm * wv;
                                    for (c, g) in wg.iter().enumerate() {
                                        entry[k * (1 + c) + col] -= bm * g;
                                    }
                                }
                                for e in entries.chunks_exact(2) {
                                    entry[e[0] as usize] += e[1] * wv;
                                    for (c, g) in wg.iter().enumerate() {
                                        entry[k * (1 + c) + e[0] as usize] += e[1] * g;
                                    }
                                }
                            }
                        }
                        acc.mcol = mcol;
                    }
                }
                acc.blocks.cols.extend_from_slice(&acc.active);
                acc.blocks.index.push((data_off, cols_off, nl));
                for &c in &acc.active {
                    acc.loc[c as usize] = u32::MAX;
                }
            }
            acc
        })
        .collect();
    let mut s = vec![0.0; k * k];
    let mut g = vec![0.0; k];
    let mut diag = vec![0.0; k];
    let (mut wvv, mut used) = (0.0, 0);
    let mut clusters: HashMap<i64, Vec<f64>> = HashMap::new();
    let mut blocks = SparseBlocks::default();
    for t in tasks {
        s.iter_mut().zip(&t.s).for_each(|(a, b)| *a += b);
        g.iter_mut().zip(&t.g).for_each(|(a, b)| *a += b);
        diag.iter_mut().zip(&t.diag).for_each(|(a, b)| *a += b);
        wvv += t.wvv;
        used += t.used;
        for (key, v) in t.clusters {
            match clusters.get_mut(&key) {
                Some(mine) => mine.iter_mut().zip(&v).for_each(|(a, b)| *a += b),
                None => {
                    clusters.insert(key, v);
                }
            }
        }
        let (d0, c0) = (blocks.data.len(), blocks.cols.len());
        blocks
            .index
            .extend(t.blocks.index.iter().map(|(d, c, n)| (d + d0, c + c0, *n)));
        blocks.data.extend_from_slice(&t.blocks.data);
        blocks.cols.extend_from_slice(&t.blocks.cols);
    }
    Linearized {
        k,
        s,
        g,
        diag,
        blocks: Vec::new(),
        wvv,
        used,
        leverage: false,
        nav_cross: HashMap::new(),
        cluster_strips: clusters.keys().map(|key| cluster_of(*key, 1.0).0).collect(),
        cluster_keys: clusters.keys().copied().collect(),
        clusters: clusters.into_values().collect(),
        sparse: Some(blocks),
    }
}

/// The plane steps `δp_j = N_jj⁻¹ (b_j − N_jθ δθ)` for every plane.
fn plane_steps(lin: &Linearized, dtheta: &[f64]) -> Vec<[f64; 3]> {
    let k = lin.k;
    match &lin.sparse {
        None => {
            let bl = block_len(k);
            lin.blocks
                .par_chunks(bl)
                .map(|blk| {
                    let inv = Matrix3::from_column_slice(&blk[..9]);
                    let npt = &blk[9..9 + 3 * k];
                    let bp = Vector3::from_column_slice(&blk[9 + 3 * k..]);
                    let mut rhs = bp;
                    for r in 0..3 {
                        rhs[r] -= (0..k).map(|j| npt[r * k + j] * dtheta[j]).sum::<f64>();
                    }
                    (inv * rhs).into()
                })
                .collect()
        }
        Some(sp) => sp
            .index
            .par_iter()
            .map(|&(d, c, n)| {
                let inv = Matrix3::from_column_slice(&sp.data[d..d + 9]);
                let mut rhs = Vector3::from_column_slice(&sp.data[d + 9..d + 12]);
                let npt = &sp.data[d + 12..d + 12 + 3 * n];
                for (l, &col) in sp.cols[c..c + n].iter().enumerate() {
                    for r in 0..3 {
                        rhs[r] -= npt[3 * l + r] * dtheta[col as usize];
                    }
                }
                (inv * rhs).into()
            })
            .collect(),
    }
}

/// Residuals of every observation at a state, in parallel (into `out`).
fn residuals(ctx: &Ctx, system: &SystemModel, planes: &[PlaneState], out: &mut Vec<f64>) {
    residuals_tv(ctx, system, None, planes, out)
}

/// [`residuals`] with the per-strip corrections of `tv`.
fn residuals_tv(ctx: &Ctx, system: &SystemModel, tv: Option<&TvModel>, planes: &[PlaneState], out: &mut Vec<f64>) {
    let geo = Georeferencer::new(system);
    let survey = ctx.survey;
    out.resize(ctx.set.obs.len(), 0.0);
    let set = ctx.set;
    // Split `out` by patch ranges (patches are contiguous and in order).
    let mut slices: Vec<&mut [f64]> = Vec::with_capacity(set.patches.len());
    let mut rest: &mut [f64] = out.as_mut_slice();
    for p in &set.patches {
        let (a, b) = rest.split_at_mut((p.end - p.start) as usize);
        slices.push(a);
        rest = b;
    }
    slices
        .into_par_iter()
        .zip(set.patches.par_iter())
        .zip(planes.par_iter())
        .for_each(|((o, patch), pl)| {
            let mut hint = 0;
            for (v, &oi) in o.iter_mut().zip(&set.obs[patch.start as usize..patch.end as usize]) {
                let x = survey.point_tv(&geo, tv, oi as usize, &mut hint);
                *v = pl.n.dot(&(x - pl.c)) - pl.s;
            }
        });
}

/// 1.4826 · median |v| over the finite residuals (`scratch` reused).
fn robust_scale(v: &[f64], scratch: &mut Vec<f64>) -> f64 {
    scratch.clear();
    scratch.extend(v.iter().filter(|x| x.is_finite()).map(|x| x.abs()));
    if scratch.is_empty() {
        return f64::NAN;
    }
    let mid = scratch.len() / 2;
    let (_, m, _) = scratch.select_nth_unstable_by(mid, f64::total_cmp);
    (1.4826 * *m).max(1e-6)
}

fn robust_cost(v: &[f64], sigma_hat: f64, robust: Robust) -> (f64, usize) {
    v.par_iter()
        .map(|x| {
            if !x.is_finite() {
                return (Robust::Tukey.weight_rho(1e9).1, 1);
            }
            let e = x / sigma_hat;
            (robust.weight_rho(e).1, usize::from(e.abs() > OUTLIER_LIMIT))
        })
        .reduce(|| (0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
}

/// The solved reduced system: eigen-decomposition of S in typical units scaled to unit diagonal.
pub(crate) struct Solution {
    /// Covariance factor S⁻¹ (written units), k × k (pseudo-inverse over the determined space).
    pub inverse: DMatrix<f64>,
    /// Near-null directions.
    pub null: Vec<NullDirection>,
    /// Parameters whose reduced diagonal vanished (absorbed by the planes, or unseen).
    pub absorbed: Vec<usize>,
    /// Condition number of the unit-diagonal matrix.
    pub condition: f64,
}

const ABSORBED: f64 = 1e-9;
/// A level-flight pair whose estimates correlate beyond this is merged: the design's roll and
/// pitch motion is too small to separate them (the separate estimates would be more than three
/// times as uncertain as their combination, a variance inflation of 1/(1 − r²) > 10).
pub const LEVEL_FLIGHT_CORRELATION: f64 = 0.95;

/// Half the window of the trajectory rate in the time offset's derivative, seconds
/// ([`alscal_model::trajectory::Trajectory::rate_over`]): ±10 epochs of a 200 Hz trajectory, short against the aircraft's
/// attitude changes (seconds), long against the epoch-to-epoch noise whose derivative would
/// otherwise bias the time offset.
const RATE_WINDOW: f64 = 0.05;
const NULL_EIGEN: f64 = 1e-9;

fn solve_system(lin: &Linearized, unknowns: &[Unknown]) -> Solution {
    let typ: Vec<f64> = unknowns.iter().map(|u| u.typical()).collect();
    let names: Vec<String> = unknowns.iter().map(|u| u.name.clone()).collect();
    solve_constrained(lin, &typ, &names, None)
}

/// The names and typical sizes of every column: the system unknowns, then the time-varying ones.
fn column_info(unknowns: &[Unknown], tv: Option<&TvModel>) -> (Vec<String>, Vec<f64>) {
    let mut names: Vec<String> = unknowns.iter().map(|u| u.name.clone()).collect();
    let mut typ: Vec<f64> = unknowns.iter().map(|u| u.typical()).collect();
    if let Some(tv) = tv {
        for u in tv.describe() {
            names.push(u.name);
            typ.push(u.typical);
        }
    }
    (names, typ)
}

/// The constraints of the time-varying unknowns as rows over all `k` columns (system columns
/// zero), or `None` without them.
fn constraint_matrix(unknowns: &[Unknown], tv: Option<&TvModel>) -> Option<DMatrix<f64>> {
    let tv = tv?;
    let (rows, _) = tv.constraints_for(&global_span(unknowns));
    if rows.is_empty() {
        return None;
    }
    let k_system = unknowns.len();
    let k = k_system + tv.len();
    Some(DMatrix::from_fn(rows.len(), k, |r, c| {
        if c < k_system {
            0.0
        } else {
            rows[r][c - k_system]
        }
    }))
}

/// Which global parameters are estimated, for the per-strip constraints.
fn global_span(unknowns: &[Unknown]) -> GlobalSpan {
    let has = |p: Param| unknowns.iter().any(|u| u.contains(p));
    let three = |first: Param| {
        let i = first.index();
        [0, 1, 2].map(|a| has(Param::ALL[i + a]))
    };
    let la = three(Param::LeverArmScannerX);
    let lg = three(Param::LeverArmAntennaX);
    GlobalSpan {
        ins_attitude: three(Param::InsAttitudeN),
        boresight: three(Param::BoresightRoll),
        lever_arm: [la[0] || lg[0], la[1] || lg[1], la[2] || lg[2]],
    }
}

/// [`solve_system`] with names, typical sizes and optional linear constraints `A θ = 0` (imposed
/// exactly: the unit-diagonal matrix is solved in the null space of the scaled constraints, with
/// the projector `P = I − Aₛᵀ (Aₛ Aₛᵀ)⁺ Aₛ`; `P C P + (I − P)` is decomposed, so the constraint
/// directions are neither inverted nor reported as null, and the inverse is `P (·)⁺ P`).
fn solve_constrained(lin: &Linearized, typ: &[f64], names: &[String], constraints: Option<&DMatrix<f64>>) -> Solution {
    let k = lin.k;
    let mut absorbed = Vec::new();
    let mut scale = vec![0.0; k];
    for (i, sc) in scale.iter_mut().enumerate() {
        let sii = lin.s[i * k + i];
        // NaN counts as absorbed too.
        if sii > ABSORBED * lin.diag[i] && sii > 0.0 {
            *sc = 1.0 / sii.sqrt();
        } else {
            absorbed.push(i);
        }
    }
    let mut c = DMatrix::from_fn(k, k, |i, j| lin.s[i * k + j] * scale[i] * scale[j]);
    let projector = constraints.map(|a| {
        let mut a_s = DMatrix::from_fn(a.nrows(), k, |r, j| a[(r, j)] * scale[j]);
        for mut row in a_s.row_iter_mut() {
            let n = row.norm();
            if n > 0.0 {
                row /= n;
            }
        }
        let gram = &a_s * a_s.transpose();
        let ge = gram.clone().symmetric_eigen();
        let gmax = ge.eigenvalues.iter().cloned().fold(0.0, f64::max);
        let mut pinv = DMatrix::<f64>::zeros(a_s.nrows(), a_s.nrows());
        for (j, &ev) in ge.eigenvalues.iter().enumerate() {
            if ev > 1e-10 * gmax {
                let v = ge.eigenvectors.column(j);
                pinv += v * v.transpose() / ev;
            }
        }
        DMatrix::<f64>::identity(k, k) - a_s.transpose() * pinv * &a_s
    });
    if let Some(p) = &projector {
        c = p * &c * p + (DMatrix::<f64>::identity(k, k) - p);
    }
    let eig = c.symmetric_eigen();
    let max = eig.eigenvalues.iter().cloned().fold(0.0, f64::max).max(1e-300);
    let min = eig.eigenvalues.iter().copied().fold(f64::INFINITY, f64::min);
    let mut inv_c = DMatrix::zeros(k, k);
    let mut null = Vec::new();
    for (j, &ev) in eig.eigenvalues.iter().enumerate() {
        let v = eig.eigenvectors.column(j);
        if ev > NULL_EIGEN * max {
            inv_c += v * v.transpose() / ev;
        } else if v.iter().zip(&scale).any(|(w, s)| w.abs() > 0.05 && *s > 0.0) {
            // In typical units, for the report.
            let mut w: Vec<f64> = (0..k)
                .map(|i| v[i] * if scale[i] > 0.0 { 1.0 / (scale[i] * typ[i]) } else { 0.0 })
                .collect();
            let norm = w.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-300);
            w.iter_mut().for_each(|x| *x /= norm);
            null.push(NullDirection {
                singular_value: ev / max * k as f64,
                parameters: (0..k)
                    .filter(|&i| w[i].abs() > 0.05)
                    .map(|i| (names[i].clone(), w[i]))
                    .collect(),
            });
        }
    }
    if let Some(p) = &projector {
        inv_c = p * inv_c * p;
    }
    let inverse = DMatrix::from_fn(k, k, |i, j| inv_c[(i, j)] * scale[i] * scale[j]);
    Solution {
        inverse,
        null,
        absorbed,
        condition: if min > 0.0 { max / min } else { f64::INFINITY },
    }
}

/// The level-flight pairs of MODEL.md section 7 as (body-frame member, local-level member, the
/// body-frame x and y partners): a rotation about (an offset along) the body z axis and one about
/// (along) the local vertical, and the body x/y parameters of the same kind.
const LEVEL_FLIGHT_TILT: [(Param, Param, Param, Param); 2] = [
    (
        Param::BoresightYaw,
        Param::InsAttitudeD,
        Param::BoresightRoll,
        Param::BoresightPitch,
    ),
    (
        Param::LeverArmScannerZ,
        Param::GnssBiasD,
        Param::LeverArmScannerX,
        Param::LeverArmScannerY,
    ),
];

/// MODEL.md section 7's level-flight identities (boresight yaw and the INS heading error; the
/// vertical lever arm and the vertical GNSS bias) are exact only for a level body. With the
/// survey's mean pitch `p̄` and roll `r̄`, the local vertical seen from the body is
/// `v = (−sin p̄, cos p̄ sin r̄, cos p̄ cos r̄)`, so a local-level term `δ` (rotation about, or offset
/// along, the vertical) is `δ v`: its z part is the merged body-frame member, and its x and y parts
/// are carried by the body x and y partners (boresight roll and pitch; lever arms x and y). When
/// the merged unknown moves the body member, the partners' estimates therefore are `x + v_x δ`
/// and `y + v_y δ`; when it moves the local-level member, a body-frame term `β` along
/// `ẑ = v/(cos p̄ cos r̄) + (tan p̄ / cos r̄, −tan r̄, 0)` leaves `+β tan p̄ / cos r̄` and `−β tan r̄` to
/// the partners. This records those parts
/// as members of the partners' unknowns (the columns do not change). With a 2° pitch trim and
/// δD = 0.005° the roll part is 0.00017°, 70 times the noise-free σ of the default scenario's roll.
/// Returns what was recorded, in words.
fn attach_level_flight_tilt(unknowns: &mut [Unknown], survey: &Survey) -> Option<String> {
    let merged: Vec<_> = LEVEL_FLIGHT_TILT
        .iter()
        .filter_map(|&(body, level, px, py)| {
            let u = unknowns.iter().find(|u| u.contains(body) && u.contains(level))?;
            Some((level, px, py, u.apply_to, u.members.clone()))
        })
        .collect();
    if merged.is_empty() {
        return None;
    }
    // Mean attitude at the pulses (every k-th; the turns between strips are not pulses).
    let n = survey.measurements.len();
    let step = (n / 20_000).max(1);
    let (mut sp, mut sr, mut count) = (0.0, 0.0, 0usize);
    let mut hint = 0;
    for m in survey.measurements.iter().step_by(step) {
        if let Ok(pose) = survey.trajectory.interpolate_hinted(m.time, &mut hint) {
            let r = pose.attitude.m;
            // R_NG = Rz(ψ) Ry(p) Rx(r): r31 = −sin p, r32 = cos p sin r, r33 = cos p cos r.
            sp += (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
            sr += r[(2, 1)].atan2(r[(2, 2)]);
            count += 1;
        }
    }
    if count == 0 {
        return None;
    }
    let (p, r) = (sp / count as f64, sr / count as f64);
    let why = format!(
        "a level-flight pair acts about (along) the vertical, which the body sees tilted by the mean \
         pitch {:.2}° and roll {:.2}°: its part about (along) the body x and y axes is carried by \
         the x and y parameters (MODEL.md section 7 holds for a level body)",
        p.to_degrees(),
        r.to_degrees()
    );
    let mut said = Vec::new();
    for (level, px, py, apply, members) in merged {
        // The members carried by the other frame's column, and their x and y parts: geometry
        // (`J_level = v_z J_body + v_x J_x + v_y J_y`), each member with its sign in the merged
        // combination (the antenna lever arm enters negated).
        let c_apply = members.iter().find(|(q, _)| *q == apply).map_or(1.0, |(_, c)| *c);
        let (kx, ky) = if apply == level {
            (p.tan() / r.cos(), -r.tan())
        } else {
            (-p.sin(), p.cos() * r.sin())
        };
        let carried: Vec<(Param, f64)> = members
            .iter()
            .filter(|(q, _)| (*q == level) != (apply == level))
            .map(|(q, c)| (*q, c / c_apply))
            .collect();
        for (axis, k) in [(px, kx), (py, ky)] {
            // Below 1e-3 (0.06° of tilt) the part is under 0.1 % of the term: not worth a member.
            if k.abs() < 1e-3 {
                continue;
            }
            let Some(u) = unknowns
                .iter_mut()
                .find(|u| u.contains(axis) && !carried.iter().any(|(q, _)| u.contains(*q)))
            else {
                continue;
            };
            let c_partner = u.apply_coefficient();
            for (q, sign) in &carried {
                let c = k * sign * c_partner;
                u.absorb(&Unknown::single(*q), c, &why);
            }
            said.push(format!("{} (coefficient {:+.4})", u.name, k * c_partner));
        }
    }
    (!said.is_empty()).then(|| format!("{}: {why}", said.join(", ")))
}

/// The covariance, at unit a-priori variance, that the random-effects estimator
/// ([`navigation_gls`]) would give the unknowns at `system` (equal weights): `None` when it will not
/// be used (no navigation model, time-varying terms, no block length) or cannot be formed.
fn random_effects_covariance(
    ctx: &Ctx,
    system: &SystemModel,
    unknowns: &[Unknown],
    tv: Option<&TvModel>,
    planes: &[PlaneState],
    settings: &Settings,
) -> Option<DMatrix<f64>> {
    let (Some(nav), None, Some(tb)) = (settings.navigation.as_ref(), tv, settings.random_effects_seconds) else {
        return None;
    };
    // Without robust weights: far from the solution the residuals still hold the systematic errors.
    let ctx = Ctx {
        robust: Robust::None,
        ..*ctx
    };
    let lin = linearize_clustered(&ctx, system, unknowns, planes, ctx.sigma_p, Some(tb));
    navigation_gls(&lin, unknowns, nav, tb, 1.0).map(|g| g.covariance)
}

/// Checks that the design determines every unknown; merges the level-flight pairs it cannot
/// separate. Returns the merges made (in words) or the reason it cannot be solved.
fn check_design(
    lin: &Linearized,
    unknowns: &mut Vec<Unknown>,
    tv: Option<&TvModel>,
    settings: &Settings,
    joint: Option<&DMatrix<f64>>,
) -> Result<Option<String>, CalibError> {
    let k = lin.k;
    let (names, typ) = column_info(unknowns, tv);
    let constraints = constraint_matrix(unknowns, tv);
    let sol = solve_constrained(lin, &typ, &names, constraints.as_ref());
    // Level-flight pairs first: merge when the design cannot separate them.
    for (pa, pb, why) in LEVEL_FLIGHT_PAIRS {
        // Already one unknown. (Then another unknown may still carry `pb` as a tilt part, e.g.
        // roll with −sin p̄ · ins_attitude.d: that is not the pair.)
        if unknowns.iter().any(|u| u.contains(pa) && u.contains(pb)) {
            continue;
        }
        let (Some(ia), Some(ib)) = (
            unknowns.iter().position(|u| u.contains(pa)),
            unknowns.iter().position(|u| u.contains(pb)),
        ) else {
            continue;
        };
        if ia == ib {
            continue;
        }
        let (saa, sbb, sab) = (lin.s[ia * k + ia], lin.s[ib * k + ib], lin.s[ia * k + ib]);
        // Judged with the covariance of the estimator that will be used: the joint one when the
        // navigation errors are random effects (there the heading's random effects leave the
        // constant pair to the roll and pitch motion alone), least squares' otherwise.
        let cov = joint.unwrap_or(&sol.inverse);
        let sigs: Vec<f64> = (0..k).map(|i| cov[(i, i)].max(0.0).sqrt() / typ[i]).collect();
        let sig = |i: usize| sigs[i];
        let cos = if saa > 0.0 && sbb > 0.0 {
            sab / (saa * sbb).sqrt()
        } else {
            1.0
        };
        let (iaa, ibb, iab) = (cov[(ia, ia)], cov[(ib, ib)], cov[(ia, ib)]);
        let r_est = if iaa > 0.0 && ibb > 0.0 {
            iab / (iaa * ibb).sqrt()
        } else {
            1.0
        };
        let weak = r_est.abs() > LEVEL_FLIGHT_CORRELATION
            || sol.absorbed.contains(&ia)
            || sol.absorbed.contains(&ib)
            || sig(ia) > settings.max_sigma_ratio
            || sig(ib) > settings.max_sigma_ratio
            || sol.null.iter().any(|n| {
                n.parameters.iter().any(|(m, _)| *m == names[ia]) && n.parameters.iter().any(|(m, _)| *m == names[ib])
            });
        // Is the pair the level-flight identity here? Geometrically the local-level member's column
        // is the body member's plus the mean tilt's parts along the body x and y partners
        // ([`attach_level_flight_tilt`]): the design's multiple correlation of the local-level
        // column with those columns (the 2° pitch trim alone takes the pairwise cosine to 0.91 on
        // the default scenario).
        let span: Vec<usize> = {
            let mut v = vec![ia];
            if let Some(&(_, _, px, py)) = LEVEL_FLIGHT_TILT.iter().find(|t| t.0 == pa && t.1 == pb) {
                for q in [px, py] {
                    if let Some(i) = unknowns.iter().position(|u| u.contains(q)) {
                        if i != ib && !v.contains(&i) {
                            v.push(i);
                        }
                    }
                }
            }
            v
        };
        let fit = {
            let m = span.len();
            let sa = DMatrix::from_fn(m, m, |i, j| lin.s[span[i] * k + span[j]]);
            let sb = nalgebra::DVector::from_fn(m, |i, _| lin.s[span[i] * k + ib]);
            match sa.cholesky() {
                Some(c) if sbb > 0.0 => (sb.dot(&c.solve(&sb)) / sbb).clamp(0.0, 1.0).sqrt(),
                _ => cos.abs(),
            }
        };
        if weak && fit > 0.9 {
            // The combination is the geometric one of MODEL.md section 7, coefficient ±1 (the same
            // rotation about the vertical; the same vertical offset), not the pairwise regression
            // `sab/saa` of the design's columns, which also carries their correlation with the
            // other unknowns (it gave 0.85 on the default scenario, where the noise-free estimate
            // agrees with 1 to 0.00002° and is 43σ from the 0.85 combination).
            let kappa = if sab < 0.0 { -1.0 } else { 1.0 };
            let other = unknowns[ib].clone();
            let before = unknowns[ia].name.clone();
            unknowns[ia].absorb(&other, kappa, why);
            unknowns.remove(ib);
            return Ok(Some(format!(
                "{before} and {} merged into {} (separately: σ {:.2} and {:.2} × typical, correlation {:.4}): {why}",
                other.name,
                unknowns[if ib < ia { ia - 1 } else { ia }].name,
                sig(ia),
                sig(ib),
                r_est
            )));
        }
    }
    let mut directions = sol.null.clone();
    for &i in &sol.absorbed {
        directions.push(NullDirection {
            singular_value: 0.0,
            parameters: vec![(names[i].clone(), 1.0)],
        });
    }
    if directions.is_empty() {
        // Weakly determined: σ far above the typical size (with unit a-priori variance).
        for (i, (name, t)) in names.iter().zip(&typ).enumerate() {
            let ratio = sol.inverse[(i, i)].max(0.0).sqrt() / t;
            if ratio > settings.unobservable_sigma_ratio {
                directions.push(NullDirection {
                    singular_value: 1.0 / (ratio * ratio),
                    parameters: vec![(name.clone(), 1.0)],
                });
            }
        }
    }
    if directions.is_empty() && tv.is_some() {
        // Per-strip terms that the design cannot tell apart from another unknown: correlated beyond
        // the level-flight limit (variance inflation over 10) with one of the two not determined
        // (σ above max_sigma_ratio × typical): the rule by which level-flight pairs are merged, here
        // reported (a strip's INS rotation about its cross-track axis and its along-track GNSS bias
        // are one horizontal shift over flat ground).
        let ks = unknowns.len();
        let sd: Vec<f64> = (0..k).map(|i| sol.inverse[(i, i)].max(0.0).sqrt()).collect();
        for j in ks..k {
            for i in 0..j {
                if sd[i] == 0.0 || sd[j] == 0.0 {
                    continue;
                }
                let r = sol.inverse[(i, j)] / (sd[i] * sd[j]);
                let weak = sd[i] / typ[i] > settings.max_sigma_ratio || sd[j] / typ[j] > settings.max_sigma_ratio;
                if r.abs() > LEVEL_FLIGHT_CORRELATION && weak {
                    let w = std::f64::consts::FRAC_1_SQRT_2;
                    directions.push(NullDirection {
                        singular_value: 1.0 - r.abs(),
                        parameters: vec![(names[i].clone(), w), (names[j].clone(), -w * r.signum())],
                    });
                }
            }
        }
    }
    if !directions.is_empty() {
        let absorbed: Vec<String> = sol.absorbed.iter().map(|&i| names[i].clone()).collect();
        let mut advice = String::new();
        if !absorbed.is_empty() {
            advice.push_str(&format!(
                "{} do not change the strip-to-strip discrepancies (a common shift or tilt of all strips is absorbed by the plane unknowns): add control points or leave them out. ",
                absorbed.join(", ")
            ));
        }
        advice.push_str(
            "Directions that the observations cannot see are listed with their weights; to separate them fly strips in \
             opposite and crossing directions, a second altitude, and include sloped surfaces (roofs) under the overlaps.",
        );
        if tv.is_some()
            && directions
                .iter()
                .flat_map(|d| &d.parameters)
                .any(|(n, _)| n.starts_with("strip"))
        {
            advice.push_str(
                " Per-strip corrections in a direction: a strip's rotation about its cross-track axis and its along-track \
                 GNSS bias are one horizontal shift over flat ground, and per-strip constants beside global ins_attitude are \
                 a tilt of the whole block; estimate fewer per-strip terms (e.g. --time-varying ins_attitude:rate,gnss_bias:constant) \
                 or add control.",
            );
        }
        return Err(CalibError::Unobservable { directions, advice });
    }
    Ok(None)
}

/// The plane unknowns at the start of an outer iteration: each patch's fitted plane; a control
/// target's plane through the surveyed position with the surveyed normal (held by its prior), but
/// offset to where the strips' points on it are now (`points`, the current georeferencing): the
/// prior then pulls the strips towards the control through the adjustment, while the points start
/// near their plane. (Started at the surveyed offset, the points of a target the strips miss by
/// more than the robust cut, 4.685 σ̂, got weight zero and never pulled: without noise, σ̂ is about
/// a millimetre, and the GNSS north bias came out 17 cm off with the control faces ignored.)
fn initial_planes(set: &PatchSet, controls: &[ControlTarget], points: &[[f64; 3]]) -> Vec<PlaneState> {
    set.patches
        .iter()
        .map(|p| {
            let mut s = PlaneState::new(p.normal, p.centre);
            if let Some(ci) = p.control {
                let c = &controls[ci as usize];
                s = PlaneState::new(c.plane.map(|(n, _)| n).unwrap_or(p.normal), c.position);
                s.prior = Some((c.sigma, c.plane.map(|(n, ext)| (n, (c.sigma / ext.max(1.0)).max(1e-6)))));
                let obs = &set.obs[p.start as usize..p.end as usize];
                let offsets: Vec<f64> = obs
                    .iter()
                    .filter_map(|&i| points.get(i as usize))
                    .map(|q| s.n.dot(&(Vector3::from(*q) - s.c)))
                    .filter(|v| v.is_finite())
                    .collect();
                if !offsets.is_empty() {
                    s.s = offsets.iter().sum::<f64>() / offsets.len() as f64;
                }
            }
            s
        })
        .collect()
}

/// Adds the control targets to a patch set: each becomes a plane through the target (prior on
/// its offset, σ of the target; for a control plane also on its normal), observed by every
/// strip's points around it.
fn add_controls(
    set: &mut PatchSet,
    points: &[[f64; 3]],
    trees: &StripTrees,
    controls: &[ControlTarget],
    settings: &PatchSettings,
) {
    let mut buf = Vec::new();
    let radius = set.radius.max(2.0) * 1.5;
    for (ci, c) in controls.iter().enumerate() {
        let reach = match c.plane {
            Some((_, extent)) if c.outline.len() >= 3 => extent,
            _ => radius,
        };
        let search = (reach * reach + set.gate * set.gate).sqrt();
        let mut obs = Vec::new();
        let mut normal = c.plane.map(|(n, _)| n);
        let mut nstrips = 0u16;
        for k in 0..trees.ids.len() {
            trees.within(k, &c.position, search, settings.points_per_strip * 16, &mut buf);
            let sel: Vec<u32> = buf
                .iter()
                .copied()
                .filter(|&i| {
                    let q = Vector3::from(points[i as usize]);
                    let d = q - c.position;
                    match c.plane {
                        // A surveyed face: the points inside its outline, within the gate across it
                        // (not a disc around its centroid, which on a roof reaches the other face,
                        // the eaves and the ground, and biased roll by 0.00017° on hilly ground).
                        Some((n, _)) if c.outline.len() >= 3 => {
                            n.dot(&d).abs() <= set.gate && inside_outline(&c.outline, &n, &q)
                        }
                        _ => d.xy().norm() <= radius && d.z.abs() <= set.gate,
                    }
                })
                .collect();
            if sel.len() < settings.min_points {
                continue;
            }
            if normal.is_none() {
                normal =
                    crate::patches::fit_plane(sel.iter().map(|&i| Vector3::from(points[i as usize]))).map(|f| f.normal);
            }
            nstrips += 1;
            let m = (settings.points_per_strip * 2).min(sel.len());
            let mut sel = sel;
            sel.sort_unstable();
            obs.extend((0..m).map(|j| sel[j * sel.len() / m]));
        }
        if nstrips == 0 {
            continue;
        }
        let start = set.obs.len() as u32;
        set.obs.extend_from_slice(&obs);
        set.patches.push(crate::patches::Patch {
            centre: c.position,
            normal: normal.unwrap_or(Vector3::z()),
            seed_strip: u16::MAX,
            start,
            end: set.obs.len() as u32,
            strips: nstrips,
            fit_rms: f64::NAN,
            control: Some(ci as u32),
        });
    }
}

/// Keeps every k-th patch so that at most `max` observations remain (spread over the survey).
fn thin(set: &mut PatchSet, max: usize) {
    if set.obs.len() <= max || max == 0 {
        return;
    }
    let keep = max as f64 / set.obs.len() as f64;
    let mut obs = Vec::with_capacity(max + 1024);
    let mut patches = Vec::with_capacity((set.patches.len() as f64 * keep) as usize + 1);
    let mut acc = 0.0;
    for p in &set.patches {
        acc += keep;
        if acc >= 1.0 {
            acc -= 1.0;
            let mut q = *p;
            q.start = obs.len() as u32;
            obs.extend_from_slice(&set.obs[p.start as usize..p.end as usize]);
            q.end = obs.len() as u32;
            patches.push(q);
        }
    }
    set.obs = obs;
    set.patches = patches;
}

/// Finds the patches of the point cloud georeferenced with `system`.
pub fn patches_at(
    survey: &Survey,
    system: &SystemModel,
    controls: &[ControlTarget],
    settings: &Settings,
    gate: f64,
    radius: Option<f64>,
    points: &mut Vec<[f64; 3]>,
) -> PatchSet {
    patches_at_tv(survey, system, None, controls, settings, gate, radius, points)
}

/// As [`patches_at`], with the points corrected by the per-strip corrections of `tv`.
#[allow(clippy::too_many_arguments)]
fn patches_at_tv(
    survey: &Survey,
    system: &SystemModel,
    tv: Option<&TvModel>,
    controls: &[ControlTarget],
    settings: &Settings,
    gate: f64,
    radius: Option<f64>,
    points: &mut Vec<[f64; 3]>,
) -> PatchSet {
    survey.georeference_into_tv(system, tv, points);
    let ids = survey.strip_ids();
    let trees = StripTrees::build(points, &survey.strips, &ids);
    let mut set = find_patches(points, &trees, &settings.patches, gate, radius);
    thin(&mut set, settings.max_observations);
    add_controls(&mut set, points, &trees, controls, &settings.patches);
    set
}

/// Runs the sensitivity crate's recommendation on this design's reduced normal matrix.
fn auto_select(
    ctx: &Ctx,
    system: &SystemModel,
    planes: &[PlaneState],
    sigma_hat: f64,
    settings: &Settings,
) -> (Vec<Unknown>, CorrelationReport, Vec<String>) {
    let all: Vec<Unknown> = Param::ALL.iter().map(|p| Unknown::single(*p)).collect();
    let lin = linearize(ctx, system, &all, planes, sigma_hat);
    let mut normal = NormalMatrix::zeros();
    let mut sum_sq = [0.0; N_PARAMS];
    for i in 0..N_PARAMS {
        let seen = lin.s[i * N_PARAMS + i] > ABSORBED * lin.diag[i];
        for j in 0..N_PARAMS {
            let seen_j = lin.s[j * N_PARAMS + j] > ABSORBED * lin.diag[j];
            if seen && seen_j {
                normal[(i, j)] = lin.s[i * N_PARAMS + j];
            }
        }
        if seen {
            sum_sq[i] = lin.s[i * N_PARAMS + i] * ctx.sigma_p * ctx.sigma_p;
        }
    }
    let typical: [f64; N_PARAMS] = Param::ALL.map(|p| p.typical());
    let normals = DesignNormals {
        normal,
        sum_sq,
        observations: lin.used,
        surfaces_seen: Vec::new(),
        along_track: ctx.survey.has_along_track_angles(),
    };
    let report = analyse_design(system, &typical, &normals, settings.max_sigma_ratio);
    let groups = exact_groups(system, normals.along_track);
    let mut unknowns: Vec<Unknown> = report
        .recommended
        .iter()
        .filter_map(|r| groups.iter().find(|g| g.name == r.name).cloned())
        .collect();
    let mut merges = Vec::new();
    // Level-flight identities the design cannot separate: report the kept one as the combination.
    for ex in &report.excluded {
        let Some(partner) = &ex.partner else { continue };
        let Some(g_ex) = groups.iter().find(|g| g.name == ex.name) else {
            continue;
        };
        let Some(ip) = unknowns.iter().position(|u| u.name == *partner) else {
            continue;
        };
        for (pa, pb, why) in LEVEL_FLIGHT_PAIRS {
            let pair =
                (unknowns[ip].contains(pa) && g_ex.contains(pb)) || (unknowns[ip].contains(pb) && g_ex.contains(pa));
            if pair {
                let before = unknowns[ip].name.clone();
                unknowns[ip].absorb(g_ex, 1.0, why);
                merges.push(format!(
                    "{before} and {} merged into {}: {why}",
                    g_ex.name, unknowns[ip].name
                ));
            }
        }
    }
    (unknowns, report, merges)
}

/// The covariance of the estimates at a state: formal and cluster-robust.
struct Covariance {
    lin: Linearized,
    sol: Solution,
    sigma0: f64,
    sig_formal: Vec<f64>,
    sig_cluster: Vec<f64>,
    sig: Vec<f64>,
    /// Per unknown: the σ each slow navigation error alone gives (with a navigation model).
    nav_parts: Vec<std::collections::BTreeMap<String, f64>>,
    /// σ0² S⁻¹.
    formal: DMatrix<f64>,
    /// The sandwich (NaN with fewer than two clusters).
    sandwich: DMatrix<f64>,
}

#[allow(clippy::too_many_arguments)]
fn covariance(
    ctx: &Ctx,
    system: &SystemModel,
    unknowns: &[Unknown],
    tv: Option<&TvModel>,
    planes: &[PlaneState],
    sigma_hat: f64,
    settings: &Settings,
) -> Covariance {
    let lin = linearize_any(
        ctx,
        system,
        unknowns,
        tv,
        planes,
        sigma_hat,
        Some(settings.cluster_seconds),
    );
    let (names, typ) = column_info(unknowns, tv);
    let constraints = constraint_matrix(unknowns, tv);
    let sol = solve_constrained(&lin, &typ, &names, constraints.as_ref());
    let k = lin.k;
    // Cluster-robust (sandwich) covariance S⁻¹ (Σ_c g_c g_cᵀ) S⁻¹ · C/(C − 1): navigation errors
    // correlated along the flight make the formal σ optimistic; this one does not assume
    // independent observations within a strip's time block.
    let nc = lin.clusters.len();
    let all: Vec<usize> = (0..k).collect();
    let parts = sandwich_meat(&lin, &all, &sol.inverse, unknowns, tv, settings);
    let meat = parts.total();
    // Each slow navigation error's share of each σ: the sandwich with that error's part alone.
    let mut nav_parts: Vec<std::collections::BTreeMap<String, f64>> = vec![Default::default(); k];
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
        // A strip's own coefficients are informed by that strip's few clusters: the small-sample
        // factor C_s/(C_s − p_s) (C_s clusters of strip s, p_s its coefficients; the cluster analogue
        // of n/(n − p)) scales their variances, so σ is not optimistic when C_s is small (about 8
        // two-second blocks for a 17 s strip). The system columns keep C/(C − 1).
        let ks = unknowns.len();
        let described = tv.describe();
        let mut count = vec![0usize; tv.strips.len()];
        for s in &lin.cluster_strips {
            if let Some(i) = tv.strip_of(*s) {
                count[i] += 1;
            }
        }
        let mut per = vec![0usize; tv.strips.len()];
        for u in &described {
            per[tv.strip_of(u.strip).expect("strip in model")] += 1;
        }
        let factor: Vec<f64> = (0..k)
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
            .collect();
        for i in 0..k {
            for j in 0..k {
                sandwich[(i, j)] *= (factor[i] * factor[j]).sqrt();
            }
        }
    }
    let n_unknowns = k + 3 * planes.len() - constraints.as_ref().map_or(0, |c| c.nrows().min(k));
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

/// Calibrates: estimates the chosen parameters from the strips' overlaps (and control targets).
pub fn calibrate(
    survey: &Survey,
    system0: &SystemModel,
    choice: &ParamChoice,
    controls: &[ControlTarget],
    settings: &Settings,
) -> Result<Calibration, CalibError> {
    calibrate_tv(survey, system0, choice, None, controls, settings)
}

/// [`calibrate`] with optional per-strip time-varying trajectory corrections estimated beside the
/// system parameters ([`crate::timevarying`]). With `None` it is [`calibrate`], bit for bit.
pub fn calibrate_tv(
    survey: &Survey,
    system0: &SystemModel,
    choice: &ParamChoice,
    tv_request: Option<&TvRequest>,
    controls: &[ControlTarget],
    settings: &Settings,
) -> Result<Calibration, CalibError> {
    let first = calibrate_with(survey, system0, choice, None, tv_request, controls, settings)?;
    if *choice != ParamChoice::Auto || tv_request.is_some() {
        // With per-strip corrections the choice stays the design analysis's (formal σ): the
        // repetition below does not carry the per-strip unknowns.
        return Ok(first);
    }
    // `--params auto` with the σ the adjustment reports: the design analysis chose with the formal
    // σ (all it has before any residual exists); at the solution the reported σ (the larger of the
    // formal and the cluster-robust one) is known, and the same forward selection is repeated with
    // it. A parameter it no longer admits is left out and the calibration run again from the start.
    let Some(report) = &first.selection else {
        return Ok(first);
    };
    match honest_reselection(survey, &first, settings) {
        None => Ok(first),
        Some((keep, exclusions)) => {
            let mut report = report.clone();
            let dropped: Vec<String> = exclusions.iter().map(|e| e.name.clone()).collect();
            report.recommended.retain(|r| {
                !dropped.iter().any(|d| {
                    r.name == *d || d.starts_with(&format!("{}+", r.name)) || d.starts_with(&format!("{}-", r.name))
                })
            });
            report.excluded.extend(exclusions);
            calibrate_with(
                survey,
                system0,
                choice,
                Some((keep, report, first.design_merges.clone())),
                tv_request,
                controls,
                settings,
            )
        }
    }
}

/// The auto choice fixed in advance: unknowns, the design report and its merges.
type FixedChoice = (Vec<Unknown>, CorrelationReport, Vec<String>);

/// Repeats the auto choice's forward selection (the chosen unknowns in the design analysis's
/// order of decreasing sensitivity, each kept while every σ stays at most `max_sigma_ratio` × its
/// typical size) with the σ the adjustment reports at the solution of `cal`: σ0 times the formal one
/// and the cluster-robust sandwich, the larger. `None` if it keeps them all.
fn honest_reselection(
    survey: &Survey,
    cal: &Calibration,
    settings: &Settings,
) -> Option<(Vec<Unknown>, Vec<alscal_sensitivity::correlation::Exclusion>)> {
    let unknowns = &cal.unknowns;
    let ctx = Ctx {
        survey,
        set: &cal.patch_set,
        sigma_p: cal.sigma_point_apriori,
        robust: settings.robust,
    };
    let lin = linearize_clustered(
        &ctx,
        &cal.system,
        unknowns,
        &cal.planes,
        cal.sigma_hat,
        Some(settings.cluster_seconds),
    );
    let n = unknowns.len();
    let nc = lin.clusters.len();
    if nc < 2 {
        return None;
    }
    // With the navigation random effects, the estimates and σ that will be reported are the joint
    // estimator's: judge with its normal matrix of θ (the random effects eliminated) and its
    // formal σ; otherwise with least squares' S and the larger of formal and sandwich σ.
    let reduced: Option<DMatrix<f64>> = match (settings.navigation.as_ref(), settings.random_effects_seconds) {
        (Some(nav), Some(tb)) => {
            // Equal weights, without the robust cut: `cal.system` is the random-effects solution,
            // `cal.planes` the least-squares one, and on a design with a weak direction the step
            // between them moves whole strips past Tukey's cut (weight zero, no information left:
            // negative variances on strips without control, and a choice that collapsed to one
            // unknown).
            let ctx = Ctx {
                robust: Robust::None,
                ..ctx
            };
            let lin_re = linearize_clustered(&ctx, &cal.system, unknowns, &cal.planes, cal.sigma_hat, Some(tb));
            navigation_gls(&lin_re, unknowns, nav, tb, cal.sigma0).and_then(|g| g.theta_inverse.try_inverse())
        }
        _ => None,
    };
    let s_of = |i: usize, j: usize| reduced.as_ref().map_or(lin.s[i * n + j], |r| r[(i, j)]);
    let solve = |set: &[usize]| -> Option<(DMatrix<f64>, Vec<f64>)> {
        let m = set.len();
        let s = DMatrix::from_fn(m, m, |i, j| s_of(set[i], set[j]));
        let d: Vec<f64> = (0..m).map(|i| s[(i, i)]).collect();
        if d.iter().any(|x| x.is_nan() || *x <= 0.0) {
            return None;
        }
        let c = DMatrix::from_fn(m, m, |i, j| s[(i, j)] / (d[i] * d[j]).sqrt());
        let eig = c.symmetric_eigen();
        let (mx, mn) = eig
            .eigenvalues
            .iter()
            .fold((0.0f64, f64::INFINITY), |(a, b), &e| (a.max(e), b.min(e)));
        if mn.is_nan() || mn <= 1e-9 * mx {
            return None;
        }
        let mut ci = DMatrix::<f64>::zeros(m, m);
        for (k, &ev) in eig.eigenvalues.iter().enumerate() {
            let v = eig.eigenvectors.column(k);
            ci += v * v.transpose() / ev;
        }
        let inv = DMatrix::from_fn(m, m, |i, j| ci[(i, j)] / (d[i] * d[j]).sqrt());
        if reduced.is_some() {
            let sig = (0..m).map(|i| inv[(i, i)].max(0.0).sqrt() * cal.sigma0).collect();
            return Some((inv, sig));
        }
        let meat = sandwich_meat(&lin, set, &inv, unknowns, None, settings).total();
        let sandwich = &inv * meat * &inv;
        let sig = (0..m)
            .map(|i| (inv[(i, i)].max(0.0).sqrt() * cal.sigma0).max(sandwich[(i, i)].max(0.0).sqrt()))
            .collect();
        Some((inv, sig))
    };
    // Leaving `i` out (holding it at its input value) shifts the kept parameters by S_KK⁻¹ S_Ki δ_i:
    // with δ_i the change the first calibration estimated for it, or its typical size if larger, is
    // any shift larger than that parameter's reported σ? (The issue's example: a separable 4 cm
    // lever arm left out moves boresight pitch by 0.003°.)
    let size = |i: usize| -> f64 {
        let e = &cal.estimates[i];
        (e.estimate - e.initial).abs().max(unknowns[i].typical())
    };
    let omission_matters = |kept: &[usize], i: usize| -> bool {
        let Some((inv, sig)) = solve(kept) else {
            return true;
        };
        let m = kept.len();
        (0..m).any(|a| {
            let shift: f64 = (0..m).map(|b| inv[(a, b)] * s_of(kept[b], i)).sum::<f64>() * size(i);
            shift.abs() > sig[a]
        })
    };
    let mut kept: Vec<usize> = Vec::new();
    // Kept although weak (leaving them out would bias the others): the limit is not applied to them
    // again when later candidates are tried.
    let mut exempt: Vec<usize> = Vec::new();
    let mut exclusions = Vec::new();
    for i in 0..n {
        let mut trial = kept.clone();
        trial.push(i);
        let ok = solve(&trial).map(|(_, sg)| {
            trial
                .iter()
                .zip(&sg)
                .filter(|(j, _)| !exempt.contains(j))
                .map(|(&j, s)| (j, s / unknowns[j].typical()))
                .find(|(_, r)| *r > settings.max_sigma_ratio)
        });
        match ok {
            Some(None) => kept.push(i),
            // Weak, but leaving it out would bias what is kept by more than its σ: keep it, as the
            // formal choice did (it is separable; its σ is reported).
            Some(Some(_)) if !kept.is_empty() && omission_matters(&kept, i) => {
                kept.push(i);
                exempt.push(i);
            }
            Some(Some((j, ratio))) => exclusions.push(alscal_sensitivity::correlation::Exclusion {
                name: unknowns[i].name.clone(),
                partner: (j != i).then(|| unknowns[j].name.clone()),
                correlation: None,
                sigma_ratio: ratio,
                reason: format!(
                    "too weakly determined with the σ the adjustment reports ({}): {} would have σ = {:.2} × its \
                     typical size (limit {}), and leaving it out moves no other estimate by more than its σ",
                    if reduced.is_some() {
                        "the navigation errors estimated as random effects"
                    } else {
                        "cluster-robust, navigation errors correlated along the flight"
                    },
                    unknowns[j].name,
                    ratio,
                    settings.max_sigma_ratio
                ),
            }),
            None => exclusions.push(alscal_sensitivity::correlation::Exclusion {
                name: unknowns[i].name.clone(),
                partner: None,
                correlation: None,
                sigma_ratio: f64::INFINITY,
                reason: "not determined beside the parameters chosen before it".into(),
            }),
        }
    }
    if exclusions.is_empty() || kept.is_empty() {
        return None;
    }
    Some((kept.into_iter().map(|i| unknowns[i].clone()).collect(), exclusions))
}

#[allow(clippy::too_many_arguments)]
fn calibrate_with(
    survey: &Survey,
    system0: &SystemModel,
    choice: &ParamChoice,
    fixed: Option<FixedChoice>,
    tv_request: Option<&TvRequest>,
    controls: &[ControlTarget],
    settings: &Settings,
) -> Result<Calibration, CalibError> {
    let mut tv_model = match tv_request {
        Some(r) => {
            let times: Vec<f64> = survey.measurements.iter().map(|m| m.time).collect();
            Some(TvModel::new(r.clone(), &times, &survey.strips, &survey.trajectory)?)
        }
        None => None,
    };
    let mut points = Vec::new();
    let mut gate = settings.initial_gate;
    let trace = std::env::var_os("ALSCAL_CALIB_TRACE").is_some();
    let clock = std::time::Instant::now();
    let mut set = patches_at(survey, system0, controls, settings, gate, None, &mut points);
    if trace {
        eprintln!("[calib] patches {} in {:?}", set.patches.len(), clock.elapsed());
    }
    let radius = set.radius;
    if set.patches.len() < 10 {
        return Err(CalibError::TooFewObservations {
            message: format!(
                "{} planar patches seen by two or more strips (need 10): do the strips overlap, and is the terrain planar somewhere?",
                set.patches.len()
            ),
        });
    }
    let sigma_p = if set.noise.is_finite() && set.noise > 0.0 {
        set.noise
    } else {
        0.05
    };
    let mut planes = initial_planes(&set, controls, &points);
    let mut resid = Vec::new();
    let mut scratch = Vec::new();
    let mut warnings = Vec::new();
    let mut design_merges = Vec::new();
    let mut selection = None;
    let mut sigma_hat;
    {
        let ctx = Ctx {
            survey,
            set: &set,
            sigma_p,
            robust: settings.robust,
        };
        residuals(&ctx, system0, &planes, &mut resid);
        sigma_hat = robust_scale(&resid, &mut scratch);
    }
    let mut unknowns = match (choice, fixed) {
        (_, Some((u, report, merges))) => {
            design_merges.extend(merges);
            selection = Some(report);
            u
        }
        (ParamChoice::List(names), None) => resolve_list(names, system0, survey.has_along_track_angles())?,
        (ParamChoice::Auto, None) => {
            let ctx = Ctx {
                survey,
                set: &set,
                sigma_p,
                robust: settings.robust,
            };
            let (u, report, merges) = auto_select(&ctx, system0, &planes, sigma_hat, settings);
            design_merges.extend(merges);
            selection = Some(report);
            u
        }
    };
    if unknowns.is_empty() {
        return Err(CalibError::Setting {
            name: "params",
            message: "no parameter to estimate (auto found none that this design determines)".into(),
        });
    }
    if unknowns.len() > MAX_UNKNOWNS {
        return Err(CalibError::Setting {
            name: "params",
            message: format!("{} unknowns, at most {MAX_UNKNOWNS}", unknowns.len()),
        });
    }
    // The design check, with level-flight merges, on the first linearisation.
    loop {
        let ctx = Ctx {
            survey,
            set: &set,
            sigma_p,
            robust: settings.robust,
        };
        let lin = linearize_any(&ctx, system0, &unknowns, tv_model.as_ref(), &planes, sigma_hat, None);
        let joint = random_effects_covariance(&ctx, system0, &unknowns, tv_model.as_ref(), &planes, settings);
        match check_design(&lin, &mut unknowns, tv_model.as_ref(), settings, joint.as_ref())? {
            Some(m) => design_merges.push(m),
            None => break,
        }
    }
    if let Some(m) = attach_level_flight_tilt(&mut unknowns, survey) {
        design_merges.push(m);
    }

    let mut system = system0.clone();
    let mut log = Vec::new();
    let mut converged = false;
    let n_tv = tv_model.as_ref().map_or(0, |t| t.len());
    let (col_names, col_typ) = column_info(&unknowns, tv_model.as_ref());
    let constraints = constraint_matrix(&unknowns, tv_model.as_ref());
    let mut last_sigma: Vec<f64> = vec![f64::INFINITY; unknowns.len() + n_tv];
    let mut previous_end: Option<Vec<f64>> = None;
    for outer in 0..settings.max_outer {
        if outer > 0 {
            set = patches_at_tv(
                survey,
                &system,
                tv_model.as_ref(),
                controls,
                settings,
                gate,
                Some(radius),
                &mut points,
            );
            planes = initial_planes(&set, controls, &points);
            if trace {
                eprintln!(
                    "[calib] outer {outer}: patches {} at {:?}",
                    set.patches.len(),
                    clock.elapsed()
                );
            }
        }
        let ctx = Ctx {
            survey,
            set: &set,
            sigma_p,
            robust: settings.robust,
        };
        residuals_tv(&ctx, &system, tv_model.as_ref(), &planes, &mut resid);
        sigma_hat = robust_scale(&resid, &mut scratch);
        for inner in 0..settings.max_inner {
            let lin = linearize_any(&ctx, &system, &unknowns, tv_model.as_ref(), &planes, sigma_hat, None);
            let sol = match &tv_model {
                None => solve_system(&lin, &unknowns),
                Some(_) => solve_constrained(&lin, &col_typ, &col_names, constraints.as_ref()),
            };
            let k = lin.k;
            let dtheta: Vec<f64> = (0..k)
                .map(|i| (0..k).map(|j| sol.inverse[(i, j)] * lin.g[j]).sum())
                .collect();
            let dplanes = plane_steps(&lin, &dtheta);
            let (cost0, _) = robust_cost(&resid, sigma_hat, settings.robust);
            let mut step = 1.0;
            let mut trial_system;
            let mut trial_planes;
            let mut trial_tv;
            loop {
                trial_system = system.clone();
                for (u, d) in unknowns.iter().zip(&dtheta) {
                    u.add(&mut trial_system.errors, d * step);
                }
                trial_tv = tv_model.clone();
                if let Some(t) = &mut trial_tv {
                    let ks = unknowns.len();
                    for (c, d) in t.coefficients.iter_mut().zip(&dtheta[ks..]) {
                        *c += d * step;
                    }
                }
                trial_planes = planes
                    .iter()
                    .zip(&dplanes)
                    .map(|(p, d)| p.updated(d[0] * step, d[1] * step, d[2] * step))
                    .collect::<Vec<_>>();
                residuals_tv(&ctx, &trial_system, trial_tv.as_ref(), &trial_planes, &mut resid);
                let (cost1, _) = robust_cost(&resid, sigma_hat, settings.robust);
                if cost1 <= cost0 * (1.0 + 1e-12) || step < 0.1 {
                    break;
                }
                step *= 0.5;
            }
            system = trial_system;
            planes = trial_planes;
            tv_model = trial_tv;
            // σ̂ is held within an outer iteration (IRLS with a fixed scale converges; a scale
            // re-estimated at every step keeps moving the weights), and re-estimated with the patches.
            let (_, outliers) = robust_cost(&resid, sigma_hat, settings.robust);
            let redundancy = lin.used.saturating_sub(k + 3 * planes.len()).max(1);
            let sigma0 = (lin.wvv / redundancy as f64).sqrt();
            last_sigma = (0..k).map(|i| sol.inverse[(i, i)].max(0.0).sqrt() * sigma0).collect();
            let max_step_sigma = dtheta
                .iter()
                .zip(&last_sigma)
                .map(|(d, s)| (d * step).abs() / s.max(1e-300))
                .fold(0.0, f64::max);
            let max_step_typical = dtheta
                .iter()
                .zip(&col_typ)
                .map(|(d, t)| (d * step).abs() / t)
                .fold(0.0, f64::max);
            log.push(IterationLog {
                outer,
                inner,
                patches: set.patches.len(),
                observations: set.obs.len(),
                gate,
                sigma_robust: sigma_hat,
                outliers,
                step,
                max_step_sigma,
            });
            if trace {
                eprintln!(
                    "[calib] outer {outer} inner {inner} step {step} max {max_step_sigma:.3} at {:?}",
                    clock.elapsed()
                );
            }
            if max_step_sigma < settings.step_tolerance || max_step_typical < settings.typical_tolerance {
                break;
            }
        }
        // σ for the outer test: formal or cluster-robust, whichever is larger.
        last_sigma = covariance(
            &ctx,
            &system,
            &unknowns,
            tv_model.as_ref(),
            &planes,
            sigma_hat,
            settings,
        )
        .sig;
        // Converged when the estimates at the end of two outer iterations agree (the patches found
        // again no longer move the solution) and the gate has stopped narrowing.
        let mut end: Vec<f64> = unknowns.iter().map(|u| u.value(&system.errors)).collect();
        if let Some(t) = &tv_model {
            end.extend_from_slice(&t.coefficients);
        }
        let moved = previous_end.as_ref().map(|p| {
            let by = |f: &dyn Fn(usize) -> f64| {
                p.iter()
                    .zip(&end)
                    .enumerate()
                    .map(|(i, (a, b))| (a - b).abs() / f(i))
                    .fold(0.0, f64::max)
            };
            (by(&|i| last_sigma[i].max(1e-300)), by(&|i| col_typ[i]))
        });
        previous_end = Some(end);
        if trace {
            eprintln!("[calib] outer {outer}: moved (σ, typical) {moved:?}");
        }
        let new_gate = (8.0 * sigma_hat).clamp(settings.min_gate, gate);
        let settled = moved.is_some_and(|(m_sigma, m_typical)| {
            m_sigma < settings.outer_tolerance || m_typical < settings.typical_tolerance
        });
        if settled && (new_gate - gate).abs() < 1e-9 {
            converged = true;
            break;
        }
        gate = new_gate;
    }
    if !converged {
        warnings.push(format!(
            "the outer loop did not converge within {} iterations: the estimates may still move",
            settings.max_outer
        ));
    }
    // Final statistics at the solution.
    let ctx = Ctx {
        survey,
        set: &set,
        sigma_p,
        robust: settings.robust,
    };
    residuals_tv(&ctx, &system, tv_model.as_ref(), &planes, &mut resid);
    sigma_hat = robust_scale(&resid, &mut scratch);
    let Covariance {
        lin,
        sol,
        sigma0,
        sig_formal,
        sig_cluster,
        sig,
        nav_parts,
        formal,
        sandwich,
    } = covariance(
        &ctx,
        &system,
        &unknowns,
        tv_model.as_ref(),
        &planes,
        sigma_hat,
        settings,
    );
    let k_all = lin.k;
    let k = unknowns.len();
    let mut covariance_formal = formal.view((0, 0), (k, k)).into_owned();
    let mut covariance_cluster = sandwich.view((0, 0), (k, k)).into_owned();
    // With a navigation error model (constant parameters): the navigation errors as random
    // effects, one generalised least-squares step from the least-squares solution.
    let mut navigation_effects = None;
    let mut sig_gls: Option<Vec<f64>> = None;
    if let (Some(nav), None, Some(block_seconds)) = (
        settings.navigation.as_ref(),
        tv_model.as_ref(),
        settings.random_effects_seconds,
    ) {
        // Weights that fall with the residual, taken at the least-squares solution whose residuals
        // still hold the navigation errors, bias the step (range bias +1σ, range scale −2.5σ with
        // Tukey's weights on a survey with slow navigation errors only; +0.05σ and −1.7σ without):
        // equal weights, without the least-squares solution's rejections.
        let ctx = Ctx {
            robust: match ctx.robust {
                Robust::Tukey | Robust::Rejection => Robust::Rejection,
                Robust::Huber | Robust::None => Robust::None,
            },
            ..ctx
        };
        let lin_re = linearize_clustered(&ctx, &system, &unknowns, &planes, sigma_hat, Some(block_seconds));
        match navigation_gls(&lin_re, &unknowns, nav, block_seconds, sigma0) {
            Some(gls) => {
                let sandwich = navigation_gls_sandwich(
                    &ctx,
                    &system,
                    &unknowns,
                    &planes,
                    sigma_hat,
                    &gls,
                    block_seconds,
                    settings.cluster_seconds,
                );
                for (u, d) in unknowns.iter().zip(&gls.step) {
                    u.add(&mut system.errors, *d);
                }
                sig_gls = Some(
                    (0..k)
                        .map(|i| {
                            gls.covariance[(i, i)]
                                .max(0.0)
                                .sqrt()
                                .max(sandwich[(i, i)].max(0.0).sqrt())
                        })
                        .collect(),
                );
                covariance_formal = gls.covariance.clone();
                covariance_cluster = sandwich;
                navigation_effects = Some(NavigationEffects {
                    block_seconds,
                    blocks: gls.blocks,
                    random_effects: gls.random_effects,
                });
            }
            None => warnings.push(format!(
                "the navigation errors were not estimated as random effects (no modelled component, fewer \
                 than two time blocks, a singular joint system, or more than {MAX_RANDOM_EFFECTS} random \
                 effects): the estimates are the least-squares ones with the model's sandwich σ"
            )),
        }
    }
    let n_constraints = constraints.as_ref().map_or(0, |c| c.nrows().min(k_all));
    let redundancy = lin.used.saturating_sub(k_all + 3 * planes.len() - n_constraints).max(1);
    let (_, outliers) = robust_cost(&resid, sigma_hat, settings.robust);
    // From the estimator's covariance: S⁻¹ for least squares, the joint one with random effects.
    let corr_source = if navigation_effects.is_some() {
        covariance_formal.clone()
    } else {
        sol.inverse.view((0, 0), (k, k)).into_owned()
    };
    let correlation = (0..k)
        .map(|i| {
            (0..k)
                .map(|j| {
                    let d = (corr_source[(i, i)] * corr_source[(j, j)]).sqrt();
                    if d > 0.0 {
                        (corr_source[(i, j)] / d).clamp(-1.0, 1.0)
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    let time_varying = tv_model.map(|model| {
        time_varying_result(
            model,
            &global_span(&unknowns),
            k,
            &sol.inverse,
            &sig,
            &sig_formal,
            &sig_cluster,
            &formal,
            &sandwich,
        )
    });
    let estimates: Vec<Estimate> = unknowns
        .iter()
        .zip(&sig)
        .enumerate()
        .map(|(i, (u, s))| Estimate {
            name: u.name.clone(),
            members: u.members.iter().map(|(p, c)| (p.name().to_string(), *c)).collect(),
            applied_to: u.apply_to.name().to_string(),
            unit: u.unit().to_string(),
            initial: u.value(&system0.errors),
            estimate: u.value(&system.errors),
            sigma: sig_gls.as_ref().map_or(*s, |g| g[i]),
            sigma_least_squares: sig_gls.is_some().then_some(*s),
            sigma_formal: sig_formal[i],
            sigma_cluster: sig_cluster[i],
            sigma_navigation: nav_parts[i].clone(),
            typical: u.typical(),
            merged_because: u.merged_because.clone(),
        })
        .collect();
    for e in &estimates {
        if e.sigma > settings.max_sigma_ratio * e.typical {
            warnings.push(format!(
                "{} is weakly determined: σ = {:.3e} {} against a typical size of {} {}",
                e.name, e.sigma, e.unit, e.typical, e.unit
            ));
        }
    }
    if time_varying.is_some() && settings.navigation.is_some() {
        warnings.push(
            "the standard deviations with per-strip time-varying corrections and a navigation error model \
             are not validated: on the default scenario (10 seeds, --time-varying ins_attitude,gnss_bias.d \
             --drift linear) the errors against the simulation's truth were up to 5 times the reported σ \
             (range_scale_ppm; docs/calibration.md, Limits)"
                .to_string(),
        );
    }
    let control_targets = set.patches.iter().filter(|p| p.control.is_some()).count();
    Ok(Calibration {
        estimates,
        correlation,
        sigma0,
        sigma_point_apriori: sigma_p,
        sigma_point: sigma0 * sigma_p,
        iterations: log,
        observations: lin.used,
        patches: set.patches.len() - control_targets,
        control_targets,
        outliers,
        redundancy,
        condition_number: sol.condition,
        converged,
        design_merges,
        warnings,
        selection,
        time_varying,
        system,
        patch_set: set,
        unknowns,
        planes,
        sigma_hat,
        covariance_formal,
        covariance_cluster,
        navigation_effects,
    })
}

/// The per-strip results: estimates with σ, their largest correlations with the system
/// parameters, and the covariance of the time-varying unknowns for the correction curves.
#[allow(clippy::too_many_arguments)]
fn time_varying_result(
    model: TvModel,
    span: &GlobalSpan,
    k: usize,
    inverse: &DMatrix<f64>,
    sig: &[f64],
    sig_formal: &[f64],
    sig_cluster: &[f64],
    formal: &DMatrix<f64>,
    sandwich: &DMatrix<f64>,
) -> TimeVaryingResult {
    let n = model.len();
    let corr = |i: usize, j: usize| {
        let d = (inverse[(i, i)] * inverse[(j, j)]).sqrt();
        if d > 0.0 {
            (inverse[(i, j)] / d).clamp(-1.0, 1.0)
        } else {
            0.0
        }
    };
    let coefficients: Vec<TvEstimate> = model
        .describe()
        .into_iter()
        .enumerate()
        .map(|(j, u)| {
            let i = k + j;
            TvEstimate {
                estimate: model.coefficients[j],
                sigma: sig[i],
                sigma_formal: sig_formal[i],
                sigma_cluster: sig_cluster[i],
                correlation_with_system: (0..k).map(|s| corr(i, s)).collect(),
                unknown: u,
            }
        })
        .collect();
    let max_abs_correlation_with_system = coefficients
        .iter()
        .flat_map(|c| c.correlation_with_system.iter().map(|x| x.abs()))
        .fold(0.0, f64::max);
    // The covariance behind the reported σ: the cluster-robust one where it is the larger (as for
    // the system parameters), else the formal one.
    let use_sandwich = (0..n).all(|j| sandwich[(k + j, k + j)].is_finite())
        && (0..n).map(|j| sandwich[(k + j, k + j)]).sum::<f64>() > (0..n).map(|j| formal[(k + j, k + j)]).sum::<f64>();
    let source = if use_sandwich { sandwich } else { formal };
    let covariance: Vec<f64> = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| source[(k + i, k + j)])
        .collect();
    let (_, constraints) = model.constraints_for(span);
    TimeVaryingResult {
        terms: model
            .request
            .terms
            .iter()
            .map(|(kind, m)| TvTerm {
                kind: kind.name().to_string(),
                model: *m,
            })
            .collect(),
        strips: model.strips.clone(),
        constraints,
        coefficients,
        max_abs_correlation_with_system,
        covariance_source: if use_sandwich { "cluster-robust" } else { "formal" },
        covariance,
        model,
    }
}

/// A term of the time-varying model.
#[derive(Clone, Debug, Serialize)]
pub struct TvTerm {
    /// `ins_attitude` or `gnss_bias`.
    pub kind: String,
    /// Its time basis.
    #[serde(flatten)]
    pub model: crate::timevarying::DriftModel,
}

/// One estimated per-strip coefficient.
#[derive(Clone, Debug, Serialize)]
pub struct TvEstimate {
    /// What it is (name, strip, kind, axis, basis, unit, typical size).
    #[serde(flatten)]
    pub unknown: TvUnknown,
    /// The estimate, in `unit`.
    pub estimate: f64,
    /// Its standard deviation: the larger of the formal and the cluster-robust one.
    pub sigma: f64,
    /// Formal standard deviation.
    pub sigma_formal: f64,
    /// Cluster-robust standard deviation.
    pub sigma_cluster: f64,
    /// Correlation with each system estimate (in the order of `estimates`).
    pub correlation_with_system: Vec<f64>,
}

/// A correction at one time: INS attitude (deg, N, E, D), GNSS bias (m, N, E, D), and their σ.
pub type CorrectionAt = ([f64; 3], [f64; 3], [f64; 3], [f64; 3]);

/// The per-strip time-varying trajectory corrections of a calibration.
#[derive(Clone, Debug, Serialize)]
pub struct TimeVaryingResult {
    /// The terms estimated.
    pub terms: Vec<TvTerm>,
    /// The strips and their times.
    pub strips: Vec<StripTime>,
    /// The constraints that keep the per-strip constants apart from the system parameters.
    pub constraints: Vec<String>,
    /// The coefficients.
    pub coefficients: Vec<TvEstimate>,
    /// Largest |correlation| of a coefficient with a system estimate.
    pub max_abs_correlation_with_system: f64,
    /// Which covariance the correction σ below come from (`cluster-robust` or `formal`).
    pub covariance_source: &'static str,
    /// Covariance of the coefficients (row-major, n × n).
    #[serde(skip)]
    pub covariance: Vec<f64>,
    /// The model with the estimated coefficients (to apply the corrections).
    #[serde(skip)]
    pub model: TvModel,
}

impl TimeVaryingResult {
    /// The correction of strip `id` at time `t`, with its standard deviations: INS attitude (deg,
    /// N, E, D) and GNSS bias (m, N, E, D); `None` for a strip not in the model.
    pub fn correction_at(&self, id: u16, t: f64) -> Option<CorrectionAt> {
        let k = self.model.strip_of(id)?;
        let (ins, gnss) = self.model.correction(k, t);
        let mut s_ins = [f64::NAN; 3];
        let mut s_gnss = [f64::NAN; 3];
        for (ti, (kind, _)) in self.model.request.terms.iter().enumerate() {
            for axis in 0..3 {
                let s = self.model.correction_sigma(&self.covariance, k, ti, axis, t);
                match kind {
                    crate::timevarying::TvKind::InsAttitude => s_ins[axis] = s,
                    crate::timevarying::TvKind::GnssBias => s_gnss[axis] = s,
                }
            }
        }
        Some((ins, gnss, s_ins, s_gnss))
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

    #[test]
    fn level_flight_merges_leave_their_tilted_parts_to_the_x_and_y_terms() {
        use alscal_model::georef::Measurement;
        use alscal_model::trajectory::{Trajectory, TrajectorySample};
        // A body pitched 2° nose up, rolled 0.5°: the vertical's body-frame direction is
        // (−sin p, cos p sin r, cos p cos r), so δD is carried by roll with −sin 2° and by pitch
        // with cos 2° sin 0.5°. Checked against the rotation itself: R_NGᵀ·ẑ at that attitude.
        let (p, r) = (2f64.to_radians(), 0.5f64.to_radians());
        let samples = (0..3)
            .map(|i| TrajectorySample {
                time: i as f64,
                lat: 0.8 + i as f64 * 1e-5,
                lon: 0.15,
                height: 800.0,
                roll: r,
                pitch: p,
                heading: 0.3,
            })
            .collect();
        let trajectory = Trajectory::new(samples).unwrap();
        let ms: Vec<_> = (0..100)
            .map(|i| Measurement::in_plane(0.1 + 0.018 * i as f64, 800.0, 0.1))
            .collect();
        let survey = Survey::new(trajectory.clone(), ms, vec![1; 100], &SystemModel::default()).unwrap();
        let mut yaw = Unknown::single(Param::BoresightYaw);
        yaw.absorb(&Unknown::single(Param::InsAttitudeD), 1.0, "level flight");
        let mut unknowns = vec![
            Unknown::single(Param::BoresightRoll),
            Unknown::single(Param::BoresightPitch),
            yaw,
        ];
        // The vertical pair merged the other way round: the column is the GNSS bias's, so the
        // body-frame lever arm leaves its x and y parts to the horizontal lever arms.
        let mut vertical = Unknown::single(Param::GnssBiasD);
        vertical.absorb(&Unknown::single(Param::LeverArmScannerZ), 1.0, "level flight");
        vertical.absorb(&Unknown::single(Param::LeverArmAntennaZ), -1.0, "identity");
        unknowns.extend([
            Unknown::single(Param::LeverArmScannerX),
            Unknown::single(Param::LeverArmScannerY),
            vertical,
        ]);
        let said = attach_level_flight_tilt(&mut unknowns, &survey).expect("recorded");
        assert!(said.contains("2.00°"), "{said}");
        let axis = trajectory.interpolate(1.0).unwrap().attitude.m.transpose() * Vector3::z();
        let coef = |u: &Unknown, q: Param| u.members.iter().find(|(m, _)| *m == q).unwrap().1;
        // Exact but for the mean of a constant attitude: 1e-12.
        let (cr, cp) = (
            coef(&unknowns[0], Param::InsAttitudeD),
            coef(&unknowns[1], Param::InsAttitudeD),
        );
        assert!((cr - axis.x).abs() < 1e-12, "{cr} vs {}", axis.x);
        assert!((cp - axis.y).abs() < 1e-12);
        assert!((axis.x + p.sin()).abs() < 1e-12);
        // Body z = a·(vertical) + b·x + c·y, solved from the attitude itself.
        let m = Matrix3::from_columns(&[axis, Vector3::x(), Vector3::y()]);
        let abc = m.lu().solve(&Vector3::z()).unwrap();
        let (cx, cy) = (
            coef(&unknowns[3], Param::LeverArmScannerZ),
            coef(&unknowns[4], Param::LeverArmScannerZ),
        );
        assert!(
            (cx - abc.y).abs() < 1e-12 && (cy - abc.z).abs() < 1e-12,
            "{cx} {cy} vs {abc:?}"
        );
        // The antenna lever arm enters negated, in the merged combination and in its parts.
        assert!((coef(&unknowns[3], Param::LeverArmAntennaZ) + abc.y).abs() < 1e-12);
        // A level body: nothing to record.
        let level: Vec<TrajectorySample> = trajectory
            .samples()
            .iter()
            .map(|s| TrajectorySample {
                roll: 0.0,
                pitch: 0.0,
                ..*s
            })
            .collect();
        let ms: Vec<_> = (0..10)
            .map(|i| Measurement::in_plane(0.1 + 0.1 * i as f64, 800.0, 0.1))
            .collect();
        let survey = Survey::new(
            Trajectory::new(level).unwrap(),
            ms,
            vec![1; 10],
            &SystemModel::default(),
        )
        .unwrap();
        let mut yaw = Unknown::single(Param::BoresightYaw);
        yaw.absorb(&Unknown::single(Param::InsAttitudeD), 1.0, "level flight");
        let mut unknowns = vec![Unknown::single(Param::BoresightRoll), yaw];
        assert!(attach_level_flight_tilt(&mut unknowns, &survey).is_none());
    }

    #[test]
    fn a_surveyed_face_is_observed_inside_its_outline_only() {
        // A 10 m × 6 m roof face sloping 35° (corners in order), and points on its plane inside,
        // just outside each edge, and beyond the ridge.
        let (s, c) = 35f64.to_radians().sin_cos();
        let along = Vector3::x();
        let up_slope = Vector3::new(0.0, c, s);
        let n = along.cross(&up_slope);
        let o = Vector3::new(100.0, 200.0, 30.0);
        let at = |u: f64, v: f64| o + along * u + up_slope * v;
        let outline = vec![at(0.0, 0.0), at(10.0, 0.0), at(10.0, 6.0), at(0.0, 6.0)];
        assert!(inside_outline(&outline, &n, &at(5.0, 3.0)));
        assert!(inside_outline(&outline, &n, &at(0.1, 5.9)));
        for (u, v) in [(-0.1, 3.0), (10.1, 3.0), (5.0, -0.1), (5.0, 6.1), (5.0, 9.0)] {
            assert!(!inside_outline(&outline, &n, &at(u, v)), "({u}, {v}) is outside");
        }
        // The test is on the projection: a point off the plane projects by its in-plane position.
        assert!(inside_outline(&outline, &n, &(at(5.0, 3.0) + n * 0.3)));
        // A triangle (a hipped roof's end face) and a concave outline (even-odd rule).
        let tri = vec![at(0.0, 0.0), at(10.0, 0.0), at(5.0, 6.0)];
        assert!(inside_outline(&tri, &n, &at(5.0, 3.0)) && !inside_outline(&tri, &n, &at(1.0, 5.0)));
        let ell = vec![
            at(0.0, 0.0),
            at(10.0, 0.0),
            at(10.0, 2.0),
            at(2.0, 2.0),
            at(2.0, 6.0),
            at(0.0, 6.0),
        ];
        assert!(inside_outline(&ell, &n, &at(1.0, 5.0)) && !inside_outline(&ell, &n, &at(6.0, 4.0)));
    }
    use nalgebra::DVector;

    #[test]
    fn robust_weights_are_the_derivative_of_rho_over_e() {
        // ψ(e) = ρ'(e) and w = ψ(e)/e: check by central differences (h = 1e-6, error ~h²).
        for r in [Robust::None, Robust::Huber, Robust::Tukey, Robust::Rejection] {
            for e in [-6.0, -3.0, -1.0, -0.2, 0.3, 1.2, 2.5, 4.0] {
                let h = 1e-6;
                let psi = (r.weight_rho(e + h).1 - r.weight_rho(e - h).1) / (2.0 * h);
                let (w, _) = r.weight_rho(e);
                assert!((w * e - psi).abs() < 1e-6, "{r:?} {e}: {} vs {psi}", w * e);
            }
        }
    }

    /// The small synthetic survey of the dense finite-difference checks: two opposite strips of
    /// 200 m at 300 m over a slope with buildings, the first 20 patches and their seed planes.
    fn dense_check_survey() -> (Survey, PatchSet, Vec<PlaneState>) {
        use crate::synthetic::{building_grid, Ground, Scene, SyntheticSurvey};
        use alscal_sensitivity::design::NominalStrip;
        let mut truth = SystemModel::default();
        truth.errors[Param::BoresightRoll] = 0.1;
        truth.errors[Param::RangeBias] = 0.05;
        let base = NominalStrip {
            flying_height: 300.0,
            length: 200.0,
            pulse_rate: 4000.0,
            scan_rate: 20.0,
            ..Default::default()
        };
        let s = SyntheticSurvey {
            strips: vec![
                NominalStrip { heading: 0.0, ..base },
                NominalStrip {
                    heading: 180.0,
                    cross_offset: 60.0,
                    ..base
                },
            ],
            scene: Scene {
                ground: Ground::Plane { ge: 0.02, gn: 0.0 },
                buildings: building_grid(300.0, 50.0, 2),
            },
            truth,
            range_noise: 0.01,
            angle_noise: 0.0,
            attitude_oscillation: (0.5, 0.3),
            seed: 5,
        };
        let d = s.generate();
        let system = SystemModel::default();
        let survey = Survey::new(d.trajectory, d.measurements, d.strips, &system).unwrap();
        let mut points = Vec::new();
        let mut set = patches_at(&survey, &system, &[], &Settings::default(), 5.0, None, &mut points);
        set.patches.truncate(20);
        assert_eq!(set.patches.len(), 20);
        let planes = initial_planes(&set, &[], &[]);
        (survey, set, planes)
    }

    /// The dense checks' linearisation context: σ_p 5 cm, plain least squares.
    fn dense_check_ctx<'a>(survey: &'a Survey, set: &'a PatchSet) -> Ctx<'a> {
        Ctx {
            survey,
            set,
            sigma_p: 0.05,
            robust: Robust::None,
        }
    }

    /// The unknowns of the dense checks.
    fn dense_check_unknowns() -> Vec<Unknown> {
        vec![
            Unknown::single(Param::BoresightRoll),
            Unknown::single(Param::RangeBias),
            Unknown::single(Param::BoresightPitch),
        ]
    }

    /// Central finite differences of the first `nobs` residuals over each plane's three
    /// unknowns (1e-6 rad for the tilts, 1e-4 m for the offset), into `jac` from column `col0`.
    fn plane_columns_by_differences(
        ctx: &Ctx,
        system: &SystemModel,
        planes: &[PlaneState],
        nobs: usize,
        jac: &mut DMatrix<f64>,
        col0: usize,
    ) {
        let (mut vp, mut vm) = (Vec::new(), Vec::new());
        for j in 0..planes.len() {
            for q in 0..3 {
                let h = if q < 2 { 1e-6 } else { 1e-4 };
                let step = |x: f64| {
                    let mut d = [0.0; 3];
                    d[q] = x;
                    let mut p = planes.to_vec();
                    p[j] = planes[j].updated(d[0], d[1], d[2]);
                    p
                };
                residuals(ctx, system, &step(h), &mut vp);
                residuals(ctx, system, &step(-h), &mut vm);
                for i in 0..nobs {
                    jac[(i, col0 + 3 * j + q)] = (vp[i] - vm[i]) / (2.0 * h);
                }
            }
        }
    }

    /// The Schur-reduced normal equations against a dense solve built from central finite
    /// differences of the residuals (independent of the analytic rows and of the reduction):
    /// `S = (N⁻¹)_θθ⁻¹` and `S⁻¹ g = (N⁻¹ b)_θ` for the full normal matrix `N = JᵀWJ`, `b = −JᵀWv`.
    #[test]
    fn schur_reduction_matches_a_dense_finite_difference_solve() {
        let (survey, set, planes) = dense_check_survey();
        let system = SystemModel::default();
        let unknowns = dense_check_unknowns();
        let ctx = dense_check_ctx(&survey, &set);
        let lin = linearize(&ctx, &system, &unknowns, &planes, 1.0);
        let k = unknowns.len();
        let nobs = set.patches.last().unwrap().end as usize;
        let nu = k + 3 * planes.len();
        let mut v0 = Vec::new();
        residuals(&ctx, &system, &planes, &mut v0);
        // Central differences: 1e-4 deg / 1e-4 m / 1e-6 rad / 1e-4 m steps; the residuals are
        // affine in the range bias and nearly so in small rotations (truncation ~h²·ρ ≈ 1e-10 m).
        let mut jac = DMatrix::<f64>::zeros(nobs, nu);
        let (mut vp, mut vm) = (Vec::new(), Vec::new());
        for (c, u) in unknowns.iter().enumerate() {
            let h = 1e-4;
            let (mut sp, mut sm) = (system.clone(), system.clone());
            u.add(&mut sp.errors, h);
            u.add(&mut sm.errors, -h);
            residuals(&ctx, &sp, &planes, &mut vp);
            residuals(&ctx, &sm, &planes, &mut vm);
            for i in 0..nobs {
                jac[(i, c)] = (vp[i] - vm[i]) / (2.0 * h);
            }
        }
        plane_columns_by_differences(&ctx, &system, &planes, nobs, &mut jac, k);
        let w = 1.0 / (0.05 * 0.05);
        let n = jac.transpose() * &jac * w;
        let v = DVector::from_column_slice(&v0[..nobs]);
        let b = -(jac.transpose() * v) * w;
        let ninv = n.clone().try_inverse().expect("full rank");
        let s_dense = ninv.view((0, 0), (k, k)).into_owned().try_inverse().unwrap();
        let x_dense = &ninv * &b;
        let s_schur = DMatrix::from_row_slice(k, k, &lin.s);
        let sol = solve_system(&lin, &unknowns);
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
    fn navigation_random_effects_match_a_dense_solve() {
        use alscal_formats::navnoise::GaussMarkov;
        let (survey, set, planes) = dense_check_survey();
        let system = SystemModel::default();
        let unknowns = dense_check_unknowns();
        let ctx = dense_check_ctx(&survey, &set);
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
        let lin = linearize_clustered(&ctx, &system, &unknowns, &planes, 1.0, Some(tb));
        let gls = navigation_gls(&lin, &unknowns, &nav, tb, 1.0).expect("solved");
        let k = unknowns.len();
        let nobs = set.patches.last().unwrap().end as usize;
        // The blocks in the order of the implementation's columns.
        let mut keys: Vec<(i64, usize)> = gls.index.iter().map(|(key, i)| (*key, *i)).collect();
        keys.sort_by_key(|x| x.1);
        let nb = keys.len();
        assert!(nb >= 8, "{nb} blocks");
        let block_of: Vec<usize> = set.obs[..nobs]
            .iter()
            .map(|&oi| {
                let key = cluster_key(survey.strips[oi as usize], survey.measurements[oi as usize].time, tb);
                gls.index[&key]
            })
            .collect();
        let nu = N_NAV * nb;
        let n = k + nu + 3 * planes.len();
        let mut v0 = Vec::new();
        residuals(&ctx, &system, &planes, &mut v0);
        let mut jac = DMatrix::<f64>::zeros(nobs, n);
        let (mut vp, mut vm) = (Vec::new(), Vec::new());
        let mut fd = |add: &dyn Fn(&mut SystemModel, f64), h: f64, out: &mut dyn FnMut(usize, f64)| {
            let (mut sp, mut sm) = (system.clone(), system.clone());
            add(&mut sp, h);
            add(&mut sm, -h);
            residuals(&ctx, &sp, &planes, &mut vp);
            residuals(&ctx, &sm, &planes, &mut vm);
            for i in 0..nobs {
                out(i, (vp[i] - vm[i]) / (2.0 * h));
            }
        };
        for (c, u) in unknowns.iter().enumerate() {
            fd(&|m, h| u.add(&mut m.errors, h), 1e-4, &mut |i, x| jac[(i, c)] = x);
        }
        for (c, p) in NAV_PARAMS.iter().enumerate() {
            let mut col = vec![0.0; nobs];
            fd(&|m, h| m.errors[*p] += h, 1e-4, &mut |i, x| col[i] = x);
            for i in 0..nobs {
                jac[(i, k + c * nb + block_of[i])] = col[i];
            }
        }
        plane_columns_by_differences(&ctx, &system, &planes, nobs, &mut jac, k + nu);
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
        // The sandwich's score pass (`gls_cluster_scores`: residuals at the joint solution with the
        // planes re-fitted, reduced rows over θ and u) against the normal equations: at the joint
        // solution the data's scores sum to minus the prior's, Σ_c s_c = −[0; K⁻¹ u], so
        // Σ_c tᶜ = −Xᵀ [0; K⁻¹ u] (σ0 = 1).
        let scores = gls_cluster_scores(&ctx, &system, &unknowns, &planes, 1.0, &gls, tb, 2.0);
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
        for (j, patch) in set.patches.iter().enumerate() {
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
                let oi = set.obs[i] as usize;
                let key = cluster_key(survey.strips[oi], survey.measurements[oi].time, 2.0);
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

    #[test]
    fn plane_update_keeps_a_unit_normal_and_moves_the_offset() {
        let p = PlaneState::new(Vector3::new(0.1, 0.2, 1.0), Vector3::zeros());
        let q = p.updated(0.01, -0.02, 0.5);
        assert!((q.n.norm() - 1.0).abs() < 1e-15);
        assert!((q.s - 0.5).abs() < 1e-15);
        // First order: n' ≈ n + a t1 + b t2.
        assert!((q.n - (p.n + p.t1 * 0.01 - p.t2 * 0.02)).norm() < 1e-3);
    }
}
