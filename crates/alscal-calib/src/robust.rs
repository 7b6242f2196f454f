//! Robust kernels: the loss `ρ` and the weight `w = ψ(e)/e` of a standardised residual
//! `e = v/σ̂`, for iteratively reweighted least squares.
//!
//! `σ̂ = 1.4826 · median |v|` (the normal-consistent median absolute residual) is recomputed when
//! the patches are found again and held within an outer iteration (IRLS with a fixed scale
//! converges; a scale re-estimated at every step keeps moving the weights). A kernel wraps any
//! kind of observation: it only sees standardised residuals.

use rayon::prelude::*;
use serde::Serialize;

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

    /// The kernel of a step that must not lean on the least-squares solution's downweighting:
    /// Tukey's and the rejection kernel become the rejection kernel (full weight within the cut),
    /// Huber's and least squares become least squares.
    pub fn without_downweighting(self) -> Robust {
        match self {
            Robust::Tukey | Robust::Rejection => Robust::Rejection,
            Robust::Huber | Robust::None => Robust::None,
        }
    }
}

/// Standardised residual beyond which an observation is counted as an outlier.
pub const OUTLIER_LIMIT: f64 = 4.685;

/// 1.4826 · median |v| over the finite residuals (`scratch` reused).
pub(crate) fn robust_scale(v: &[f64], scratch: &mut Vec<f64>) -> f64 {
    scratch.clear();
    scratch.extend(v.iter().filter(|x| x.is_finite()).map(|x| x.abs()));
    if scratch.is_empty() {
        return f64::NAN;
    }
    let mid = scratch.len() / 2;
    let (_, m, _) = scratch.select_nth_unstable_by(mid, f64::total_cmp);
    (1.4826 * *m).max(1e-6)
}

/// The robust cost `Σ ρ(v/σ̂)` and the number of outliers; a non-finite residual (a pulse moved
/// outside the trajectory) costs as much as the largest Tukey loss and counts as an outlier.
pub(crate) fn robust_cost(v: &[f64], sigma_hat: f64, robust: Robust) -> (f64, usize) {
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

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn the_scale_is_normal_consistent_and_ignores_non_finite_residuals() {
        let v = [0.01, -0.02, 0.03, f64::NAN, -0.04, 0.05];
        // |v| sorted: 0.01 0.02 0.03 0.04 0.05: the median is 0.03.
        let s = robust_scale(&v, &mut Vec::new());
        assert!((s - 1.4826 * 0.03).abs() < 1e-15, "{s}");
        assert!(robust_scale(&[f64::NAN], &mut Vec::new()).is_nan());
    }
}
