//! The per-point kernel: the exact displacement `P*(p_typ) − P` and the first-order one
//! `J · p_typ` of one ground point for every parameter component, in east/north/up at the point
//! (MODEL.md section 5).
//!
//! # Method
//!
//! `P` is the point of the system as given (its `[errors]` included). For component `k`, `P*_k`
//! is the point of the same system with `p_k` increased by its typical value; every other
//! component keeps its value. The exact displacement is evaluated from the perturbed system's
//! own [`Georeferencer`] (the one definition of the equation), sharing the pose and the
//! trigonometry of the trajectory point across the components:
//!
//! ```text
//! P*_k − P = R_GW · ( q_k − q ),   q = Δ_NED + ΔR_NG R_NG (R_LN* d ρ* + a_L* − a_G*)   (NED)
//! ```
//!
//! which also avoids the cancellation of two 6.4·10⁶ m ECEF coordinates. The time offset moves
//! the pose itself, so its exact displacement is `P(t + δt + δt_typ) − P(t + δt)` from two
//! interpolations; when `t + δt + δt_typ` falls beyond the trajectory's end the first-order value
//! is used for that point (the two differ by `a δt²/2`, below a micrometre for δt = 0.17 ms) and
//! counted. The first-order displacement comes from the analytic Jacobian
//! ([`alscal_model::jacobian`]). Both are rotated into the local east/north/up frame at the
//! (unperturbed) ground point `P`.

use alscal_model::frames::{Ecef, Vector};
use alscal_model::geodesy::{ecef_to_geodetic, r_ecef_enu, r_gw, Geodetic};
use alscal_model::georef::{Georeferencer, Measurement};
use alscal_model::jacobian::{JacobianEvaluator, PointJacobian};
use alscal_model::params::{Param, N_PARAMS};
use alscal_model::system::SystemModel;
use alscal_model::trajectory::{PoseRate, Trajectory};
use alscal_model::ModelError;
use nalgebra::Vector3;

use crate::budget::ErrorBudget;

/// The displacements of one ground point.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct PointDisplacements {
    /// The ground point `P` (ECEF).
    pub point: Vector<Ecef>,
    /// `P` as latitude, longitude (radians) and ellipsoidal height.
    pub geodetic: Geodetic,
    /// Exact displacement per component, east/north/up metres.
    pub exact: [[f64; 3]; N_PARAMS],
    /// First-order displacement `J p_typ` per component, east/north/up metres.
    pub first_order: [[f64; 3]; N_PARAMS],
    /// True when the time offset's exact displacement fell back to first order (trajectory end).
    pub time_offset_fallback: bool,
}

/// Everything that is constant over a survey: the system, its typical errors and the trajectory.
#[derive(Clone, Debug)]
pub struct DisplacementKernel<'a> {
    trajectory: &'a Trajectory,
    /// The trajectory's rate per segment (constant within one).
    rates: Vec<PoseRate>,
    jacobian: JacobianEvaluator,
    base: Georeferencer,
    perturbed: [Georeferencer; N_PARAMS],
    beam_changes: [bool; N_PARAMS],
    typical: [f64; N_PARAMS],
}

impl<'a> DisplacementKernel<'a> {
    /// Prepares the kernel for one system, budget and trajectory.
    pub fn new(system: &SystemModel, budget: &ErrorBudget, trajectory: &'a Trajectory) -> Self {
        let base = Georeferencer::new(system);
        let perturbed = Param::ALL.map(|p| {
            let mut e = system.errors;
            e[p] += budget.typical(p);
            Georeferencer::new(&system.with_errors(e))
        });
        let beam_changes = perturbed
            .map(|g| g.angle_factor != base.angle_factor || g.angle_offset != base.angle_offset || g.tilt != base.tilt);
        let samples = trajectory.samples();
        let rates = samples
            .windows(2)
            .map(|w| {
                trajectory
                    .rate(0.5 * (w[0].time + w[1].time))
                    .expect("a segment's midpoint lies in the trajectory")
            })
            .collect();
        Self {
            trajectory,
            rates,
            jacobian: JacobianEvaluator::new(system),
            base,
            perturbed,
            beam_changes,
            typical: Param::ALL.map(|p| budget.typical(p)),
        }
    }

    /// The typical values used, in written units.
    pub fn typical(&self) -> &[f64; N_PARAMS] {
        &self.typical
    }

    /// The point's Jacobian (ECEF metres per written unit) and pose rate, for callers that
    /// build normal matrices.
    #[inline]
    pub fn jacobian(&self, m: &Measurement, hint: &mut usize) -> Result<PointJacobian, ModelError> {
        let tau = m.time + self.base.time_offset;
        let pose = self.trajectory.interpolate_hinted(tau, hint)?;
        Ok(self.jacobian.at_pose(&pose, &self.rates[*hint], m.range, m.scan_angle))
    }

    /// The displacements of one measurement's ground point. `hints` are two segment hints kept
    /// between sequential calls (one for `t + δt`, one for `t + δt + δt_typ`).
    #[inline]
    pub fn evaluate(&self, m: &Measurement, hints: &mut [usize; 2]) -> Result<PointDisplacements, ModelError> {
        if !(m.range.is_finite() && m.scan_angle.is_finite()) {
            let (field, value) = if m.range.is_finite() {
                ("scan_angle", m.scan_angle)
            } else {
                ("range", m.range)
            };
            return Err(ModelError::NonFinite {
                what: "measurement",
                index: 0,
                field,
                value,
            });
        }
        let g = &self.base;
        let tau = m.time + g.time_offset;
        let pose = self.trajectory.interpolate_hinted(tau, &mut hints[0])?;
        let jac = self
            .jacobian
            .at_pose(&pose, &self.rates[hints[0]], m.range, m.scan_angle);
        let point = jac.point;
        let geodetic = ecef_to_geodetic(&point);
        let enu = r_ecef_enu(geodetic.lat, geodetic.lon).m;
        let r_gw = r_gw(pose.position.lat, pose.position.lon).m;
        let r_ng = pose.attitude.m;

        // The unperturbed factors.
        let d = g.beam(m.scan_angle).v;
        let b = g.r_ln.m * d * g.range(m.range) + g.lever.v;
        let q = g.gnss_bias.v + g.dr_ng.m * (r_ng * b);

        let mut exact = [[0.0; 3]; N_PARAMS];
        let mut first_order = [[0.0; 3]; N_PARAMS];
        let mut time_offset_fallback = false;
        for (k, gk) in self.perturbed.iter().enumerate() {
            let fo = enu * jac.columns.column(k) * self.typical[k];
            first_order[k] = [fo.x, fo.y, fo.z];
            let ecef: Vector3<f64> = if gk.time_offset != g.time_offset {
                match self
                    .trajectory
                    .interpolate_hinted(m.time + gk.time_offset, &mut hints[1])
                {
                    Ok(pose_k) => (gk.point_at_pose(&pose_k, m.range, m.scan_angle) - point).v,
                    Err(_) => {
                        time_offset_fallback = true;
                        exact[k] = first_order[k];
                        continue;
                    }
                }
            } else {
                let dk = if self.beam_changes[k] {
                    gk.beam(m.scan_angle).v
                } else {
                    d
                };
                let bk = gk.r_ln.m * dk * gk.range(m.range) + gk.lever.v;
                let qk = gk.gnss_bias.v + gk.dr_ng.m * (r_ng * bk);
                r_gw * (qk - q)
            };
            let e = enu * ecef;
            exact[k] = [e.x, e.y, e.z];
        }
        Ok(PointDisplacements {
            point,
            geodetic,
            exact,
            first_order,
            time_offset_fallback,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alscal_model::geodesy::ecef_displacement_to_enu;
    use alscal_model::params::ErrorParams;
    use alscal_model::rotation::RollPitchYaw;
    use alscal_model::trajectory::TrajectorySample;

    fn trajectory() -> Trajectory {
        let s = |t: f64| TrajectorySample {
            time: t,
            lat: 0.65 + 9e-6 * t,
            lon: 2.2 + 2e-6 * t,
            height: 1200.0 + 3.0 * t,
            roll: 0.03 * (t * 1.3).sin(),
            pitch: 0.02 * t.cos(),
            heading: 0.4 + 0.01 * t,
        };
        Trajectory::new((0..=10).map(|i| s(i as f64 * 0.5)).collect()).unwrap()
    }

    /// The fast kernel against the slow, obvious computation: two full georeferences per
    /// component. Both evaluate the same equation in double precision, so they agree to
    /// rounding of the ECEF coordinates (~1e-9 m); 1e-7 m leaves margin.
    #[test]
    fn exact_displacement_equals_two_full_georeferences() {
        let mut errors = ErrorParams::typical();
        errors[Param::BoresightYaw] = -0.1;
        let system = SystemModel {
            lever_arm_scanner: Vector::new(0.3, -0.2, 0.5),
            lever_arm_antenna: Vector::new(-1.0, 0.1, -1.2),
            mounting: RollPitchYaw::from_degrees(0.5, -1.0, 90.0),
            errors,
            ..Default::default()
        };
        let mut budget = ErrorBudget::seed();
        budget.typical[Param::TimeOffset] = 0.01; // large enough to be far from first order
        let traj = trajectory();
        let kernel = DisplacementKernel::new(&system, &budget, &traj);
        let mut hints = [0, 0];
        for i in 0..200 {
            let m = Measurement {
                time: 0.01 + i as f64 * 0.0248,
                range: 300.0 + 20.0 * i as f64,
                scan_angle: (-70.0 + 0.7 * i as f64).to_radians(),
            };
            let d = kernel.evaluate(&m, &mut hints).unwrap();
            let base = Georeferencer::new(&system).point(&traj, &m).unwrap();
            let g = ecef_to_geodetic(&base);
            for p in Param::ALL {
                let mut e = system.errors;
                e[p] += budget.typical(p);
                let moved = Georeferencer::new(&system.with_errors(e)).point(&traj, &m).unwrap();
                let expected = ecef_displacement_to_enu(&(moved - base), &g).v;
                let got = Vector3::from(d.exact[p.index()]);
                assert!((got - expected).norm() < 1e-7, "{p} at {i}: {got:?} vs {expected:?}");
            }
        }
    }

    #[test]
    fn first_order_is_close_to_exact_for_small_errors_and_not_for_large_ones() {
        let traj = trajectory();
        let system = SystemModel::default();
        let m = Measurement {
            time: 2.2,
            range: 3000.0,
            scan_angle: 0.5,
        };
        // 0.3° boresight at 3 km: exact and first order differ by ~ ρ θ²/2 = 4 cm.
        let k = DisplacementKernel::new(&system, &ErrorBudget::seed(), &traj);
        let d = k.evaluate(&m, &mut [0, 0]).unwrap();
        let i = Param::BoresightPitch.index();
        let diff = (Vector3::from(d.exact[i]) - Vector3::from(d.first_order[i])).norm();
        let theta = 0.3f64.to_radians();
        assert!(
            diff > 0.2 * 3000.0 * theta * theta / 2.0 && diff < 3.0 * 3000.0 * theta * theta,
            "{diff}"
        );
        // A lever-arm error is linear: exact and first order agree to rounding.
        let i = Param::LeverArmScannerX.index();
        assert!((Vector3::from(d.exact[i]) - Vector3::from(d.first_order[i])).norm() < 1e-9);
    }
}
