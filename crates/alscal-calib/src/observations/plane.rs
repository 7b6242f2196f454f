//! A pulse on a planar patch: the point-to-plane observation of the strip adjustment.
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
//! `P*_W` is the seed's eq. (2) with every systematic error (docs/model.md section 4). `θ_k` is a
//! (possibly combined) parameter whose change moves member `p_k` with coefficient `c_k`
//! ([`crate::unknowns`]). With per-strip trajectory corrections ([`crate::timevarying`]) the
//! point carries its strip's correction at its time, and the row gains the columns of the
//! correction's basis functions active then (the INS attitude and GNSS bias columns of the
//! Jacobian times the basis value).

use super::control::ControlTarget;
use super::patches::PatchSet;
use super::prior::PlanePrior;
use super::{Estimates, Observations};
use crate::settings::MAX_UNKNOWNS;
use crate::survey::corrected;
use crate::timevarying::TvModel;
use crate::unknowns::Unknown;
use alscal_model::georef::Georeferencer;
use alscal_model::jacobian::{JacobianEvaluator, PointJacobian};
use nalgebra::Vector3;

/// Half the window of the trajectory rate in the time offset's derivative, seconds
/// ([`alscal_model::trajectory::Trajectory::rate_over`]): ±10 epochs of a 200 Hz trajectory,
/// short against the aircraft's attitude changes (seconds), long against the epoch-to-epoch noise
/// whose derivative would otherwise bias the time offset.
pub(crate) const RATE_WINDOW: f64 = 0.05;

/// Most non-zero columns of one observation row: the system unknowns and, per time-varying term
/// and axis, at most four basis functions.
pub(crate) const MAX_ROW: usize = MAX_UNKNOWNS + 24;

/// The state of one plane unknown: `n · (x − c) = s` with `c` fixed and `(t₁, t₂)` the tangent
/// directions of its tilts.
#[derive(Copy, Clone, Debug, PartialEq)]
pub(crate) struct PlaneState {
    pub n: Vector3<f64>,
    pub c: Vector3<f64>,
    pub s: f64,
    pub t1: Vector3<f64>,
    pub t2: Vector3<f64>,
    /// For a control target: its surveyed plane.
    pub prior: Option<PlanePrior>,
}

impl PlaneState {
    /// The plane through `c` with normal `n` (normalised).
    pub fn new(n: Vector3<f64>, c: Vector3<f64>) -> Self {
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

    /// The plane after the step `(a, b, δs)`.
    pub fn updated(&self, a: f64, b: f64, ds: f64) -> Self {
        let mut p = PlaneState::new(self.n + self.t1 * a + self.t2 * b, self.c);
        p.s = self.s + ds;
        p.prior = self.prior;
        p
    }

    /// The signed distance of `x` from the plane.
    #[inline]
    pub fn residual(&self, x: &Vector3<f64>) -> f64 {
        self.n.dot(&(x - self.c)) - self.s
    }
}

/// The plane unknowns at the start of an outer iteration: each patch's fitted plane; a control
/// target's plane through the surveyed position with the surveyed normal (held by its prior), but
/// offset to where the strips' points on it are now (`points`, the current georeferencing): the
/// prior then pulls the strips towards the control through the adjustment, while the points start
/// near their plane. (Started at the surveyed offset, the points of a target that the strips miss
/// by more than the robust cut would get weight zero and never pull.)
pub(crate) fn initial_planes(set: &PatchSet, controls: &[ControlTarget], points: &[[f64; 3]]) -> Vec<PlaneState> {
    set.patches
        .iter()
        .map(|p| {
            let mut s = PlaneState::new(p.normal, p.centre);
            if let Some(ci) = p.control {
                let c = &controls[ci as usize];
                s = PlaneState::new(c.plane.map(|(n, _)| n).unwrap_or(p.normal), c.position);
                s.prior = Some(PlanePrior {
                    sigma_offset: c.sigma,
                    normal: c.plane.map(|(n, ext)| (n, (c.sigma / ext.max(1.0)).max(1e-6))),
                });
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

/// One observation's row over the unknowns' columns: the system unknowns first (every one, in
/// order), then the per-strip correction columns active at the pulse.
pub(crate) struct Row {
    /// Entries in use.
    pub n: usize,
    /// Global column of each entry.
    pub idx: [u32; MAX_ROW],
    /// `∂v/∂θ` of each entry.
    pub val: [f64; MAX_ROW],
}

impl Row {
    /// An empty row.
    pub fn new() -> Self {
        Self {
            n: 0,
            idx: [0; MAX_ROW],
            val: [0.0; MAX_ROW],
        }
    }
    #[inline]
    fn push(&mut self, col: u32, value: f64) {
        self.idx[self.n] = col;
        self.val[self.n] = value;
        self.n += 1;
    }
}

/// An observation of a plane at the current estimates: the pulse's Jacobian, its offset `d` from
/// the plane's centre (local frame), the residual `v` along the normal, the weight `w` (robust
/// weight / σ_p²) and the plane columns `b = ∂v/∂(a, b, s)`.
pub(crate) struct Observed {
    pub jacobian: PointJacobian,
    pub v: f64,
    pub w: f64,
    pub b: Vector3<f64>,
}

/// Evaluates plane observations at one [`Estimates`] for a list of unknowns.
pub(crate) struct RowEvaluator<'a> {
    jac: JacobianEvaluator,
    geo: Georeferencer,
    /// The time offset, seconds: the trajectory is read at `t + dt`.
    dt: f64,
    /// Per system unknown: its member's Jacobian column and `1/c`.
    columns: Vec<(usize, f64)>,
    corrections: Option<&'a TvModel>,
    /// Per time-varying term: the Jacobian column of its north axis.
    kinds: Vec<usize>,
}

impl<'a> RowEvaluator<'a> {
    /// The evaluator for `unknowns` (then the corrections' columns) at `at`.
    pub fn new(at: Estimates<'a>, unknowns: &[Unknown]) -> Self {
        assert!(unknowns.len() <= MAX_UNKNOWNS, "at most {MAX_UNKNOWNS} unknowns");
        let jac = JacobianEvaluator::new(at.system);
        let geo = *jac.georeferencer();
        Self {
            dt: geo.time_offset,
            jac,
            geo,
            columns: unknowns
                .iter()
                .map(|u| (u.apply_to.index(), 1.0 / u.apply_coefficient()))
                .collect(),
            corrections: at.corrections,
            kinds: at.corrections.map_or(Vec::new(), |c| {
                c.request.terms.iter().map(|(kind, _)| kind.param().index()).collect()
            }),
        }
    }

    /// Columns of a row: the system unknowns, then the per-strip corrections.
    pub fn columns(&self) -> usize {
        self.columns.len() + self.corrections.map_or(0, |c| c.len())
    }

    /// The system unknowns.
    pub fn system_columns(&self) -> usize {
        self.columns.len()
    }

    /// Observation `oi` of `plane` (whose normal in ECEF is `n_ecef`), its row into `row`; `None`
    /// for a pulse outside the trajectory or with weight zero.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn observe(
        &self,
        obs: &Observations,
        plane: &PlaneState,
        n_ecef: &Vector3<f64>,
        oi: u32,
        sigma_hat: f64,
        hint: &mut usize,
        row: &mut Row,
    ) -> Option<Observed> {
        let survey = obs.survey;
        let m = &survey.measurements[oi as usize];
        let t = m.time + self.dt;
        let pose = survey.trajectory.interpolate_hinted(t, hint).ok()?;
        let rate = survey.trajectory.rate_over(t, RATE_WINDOW).ok()?;
        let jacobian = self.jac.at_pose(&pose, &rate, m.range, m.scan_angle, m.along_angle);
        let strip = self
            .corrections
            .and_then(|c| Some((c, c.strip_of(survey.strips[oi as usize])?)));
        let point = match strip {
            Some((c, k)) => {
                let (ins, gnss) = c.correction(k, m.time);
                corrected(&self.geo, &ins, &gnss).point_at_pose(&pose, m.range, m.scan_angle, m.along_angle)
            }
            None => jacobian.point,
        };
        let d = survey.frame.to_local(&point) - plane.c;
        let v = plane.n.dot(&d) - plane.s;
        let (rw, _) = obs.robust.weight_rho(v / sigma_hat);
        let w = rw / (obs.sigma_p * obs.sigma_p);
        if w.is_nan() || w <= 0.0 {
            return None;
        }
        let along = |col: usize| {
            let c = jacobian.columns.column(col);
            n_ecef.x * c[0] + n_ecef.y * c[1] + n_ecef.z * c[2]
        };
        row.n = 0;
        for (j, (ci, f)) in self.columns.iter().enumerate() {
            row.push(j as u32, along(*ci) * f);
        }
        if let Some((c, k)) = strip {
            let ks = self.columns.len() as u32;
            let mut act = [(0u8, 0u8, 0u32, 0.0f64); 24];
            let nact = c.active(k, m.time, &mut act);
            for &(term, axis, col, basis) in &act[..nact] {
                row.push(ks + col, along(self.kinds[term as usize] + axis as usize) * basis);
            }
        }
        let b = Vector3::new(plane.t1.dot(&d), plane.t2.dot(&d), -1.0);
        Some(Observed { jacobian, v, w, b })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
