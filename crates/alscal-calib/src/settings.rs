//! The settings of an adjustment: robust kernel, loop limits and stopping rules, the patch search,
//! the design's determinacy limits, the cluster length of the robust covariance and the
//! navigation error model.

use crate::observations::patches::PatchSettings;
use crate::robust::Robust;
use alscal_formats::navnoise::NavigationNoise;
use serde::Serialize;

/// Most system unknowns in one adjustment.
pub const MAX_UNKNOWNS: usize = 32;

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
