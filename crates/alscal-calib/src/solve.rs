//! Solving the reduced normal equations: in typical units scaled to unit diagonal, by an
//! eigen-decomposition that finds the directions the design cannot see, with the per-strip
//! corrections' constraints imposed exactly.

use crate::error::NullDirection;
use crate::normals::NormalEquations;
use crate::timevarying::{GlobalSpan, TvModel};
use crate::unknowns::Unknown;
use alscal_model::params::Param;
use nalgebra::DMatrix;

/// The solved reduced system.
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

/// A column whose reduced diagonal is below this fraction of its diagonal before the planes were
/// eliminated is absorbed by them.
pub(crate) const ABSORBED: f64 = 1e-9;
/// Eigenvalues of the unit-diagonal matrix below this fraction of the largest are null.
const NULL_EIGEN: f64 = 1e-9;

/// The columns of an adjustment: names and typical sizes of the system unknowns, then of the
/// per-strip corrections, and the corrections' constraints.
pub(crate) struct Columns {
    /// Names.
    pub names: Vec<String>,
    /// Typical sizes.
    pub typical: Vec<f64>,
    /// The constraints `A θ = 0` of the per-strip corrections (rows over all columns), if any.
    pub constraints: Option<DMatrix<f64>>,
}

impl Columns {
    /// The columns of `unknowns` and, when given, the corrections of `tv`.
    pub fn of(unknowns: &[Unknown], tv: Option<&TvModel>) -> Self {
        let mut names: Vec<String> = unknowns.iter().map(|u| u.name.clone()).collect();
        let mut typical: Vec<f64> = unknowns.iter().map(|u| u.typical()).collect();
        if let Some(tv) = tv {
            for u in tv.describe() {
                names.push(u.name);
                typical.push(u.typical);
            }
        }
        Self {
            names,
            typical,
            constraints: constraint_matrix(unknowns, tv),
        }
    }
    /// Number of constraints.
    pub fn constraint_count(&self) -> usize {
        self.constraints.as_ref().map_or(0, |c| c.nrows().min(self.names.len()))
    }
    /// Solves `lin` over these columns.
    pub fn solve(&self, lin: &NormalEquations) -> Solution {
        solve_constrained(lin, &self.typical, &self.names, self.constraints.as_ref())
    }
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
pub(crate) fn global_span(unknowns: &[Unknown]) -> GlobalSpan {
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
fn solve_constrained(
    lin: &NormalEquations,
    typ: &[f64],
    names: &[String],
    constraints: Option<&DMatrix<f64>>,
) -> Solution {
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
