//! The results of a calibration: the estimates with their standard deviations, correlations,
//! the iterations, the design's merges and warnings, and the per-strip corrections, serialised as
//! `calibration.json`.

use crate::covariance::Covariance;
use crate::observations::patches::PatchSet;
use crate::observations::plane::PlaneState;
use crate::timevarying::{DriftModel, GlobalSpan, StripTime, TvKind, TvModel, TvUnknown};
use crate::unknowns::{ser_members, ser_param, Unknown};
use alscal_design::CorrelationReport;
use alscal_model::params::Param;
use alscal_model::system::SystemModel;
use nalgebra::DMatrix;
use serde::Serialize;
use std::collections::BTreeMap;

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
    /// Members and coefficients: the estimate is `Σ c · member`.
    #[serde(serialize_with = "ser_members")]
    pub members: Vec<(Param, f64)>,
    /// The member the estimate was applied to in the calibrated system.
    #[serde(serialize_with = "ser_param")]
    pub applied_to: Param,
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
    pub sigma_navigation: BTreeMap<String, f64>,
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

pub(crate) fn time_varying_result(model: TvModel, span: &GlobalSpan, k: usize, cov: &Covariance) -> TimeVaryingResult {
    let (inverse, sig, sig_formal, sig_cluster) = (&cov.sol.inverse, &cov.sig, &cov.sig_formal, &cov.sig_cluster);
    let (formal, sandwich) = (&cov.formal, &cov.sandwich);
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
    pub model: DriftModel,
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
                    TvKind::InsAttitude => s_ins[axis] = s,
                    TvKind::GnssBias => s_gnss[axis] = s,
                }
            }
        }
        Some((ins, gnss, s_ins, s_gnss))
    }
}
