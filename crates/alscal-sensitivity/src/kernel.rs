//! The per-point kernel: the exact displacement `P*(p_typ) − P` and the first-order one
//! `J · p_typ` of one ground point for every parameter component, in east/north/up at the point
//! (docs/model.md section 5).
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
use alscal_model::geodesy::{geodetic_to_ecef_trig, r_gw_trig};
use alscal_model::georef::{Georeferencer, Measurement};
use alscal_model::jacobian::{JacobianEvaluator, PointJacobian};
use alscal_model::params::{Param, N_PARAMS};
use alscal_model::system::SystemModel;
use alscal_model::trajectory::{PoseRate, Trajectory};
use alscal_model::ModelError;
use nalgebra::{Matrix3, Vector3};

use crate::budget::ErrorBudget;

/// The displacements of one ground point.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct PointDisplacements {
    /// The ground point `P` (ECEF).
    pub point: Vector<Ecef>,
    /// Exact displacement per component, east/north/up metres.
    pub exact: [[f64; 3]; N_PARAMS],
    /// First-order displacement `J p_typ` per component, east/north/up metres.
    pub first_order: [[f64; 3]; N_PARAMS],
    /// True when the time offset's exact displacement fell back to first order (trajectory end).
    pub time_offset_fallback: bool,
}

impl Default for PointDisplacements {
    fn default() -> Self {
        Self {
            point: Vector::zeros(),
            exact: [[0.0; 3]; N_PARAMS],
            first_order: [[0.0; 3]; N_PARAMS],
            time_offset_fallback: false,
        }
    }
}

/// Everything that is constant over a survey: the system, its typical errors and the trajectory.
#[derive(Clone, Debug)]
pub struct DisplacementKernel<'a> {
    trajectory: &'a Trajectory,
    /// The trajectory's rate per segment (constant within one).
    rates: Vec<PoseRate>,
    /// Per segment, the body rotation over the time-offset perturbation, `exp([ω]× δt_typ)`
    /// (empty when the budget's time offset is zero).
    time_rotations: Vec<Matrix3<f64>>,
    /// The time-offset perturbation `δt_typ`, seconds.
    time_step: f64,
    jacobian: JacobianEvaluator,
    base: Georeferencer,
    perturbed: [Georeferencer; N_PARAMS],
    exact: [Exact; N_PARAMS],
    typical: [f64; N_PARAMS],
}

/// Which factor of the equation a perturbation changes, found by comparing the perturbed
/// [`Georeferencer`] with the base one; each class has a short exact form of `P*_k − P`.
#[derive(Copy, Clone, Debug, PartialEq)]
enum Exact {
    /// Only `ρ*`: `M R_LN* d (ρ*_k − ρ*)`.
    Range,
    /// Only the beam `d(α*, ε)`: `M R_LN* (d_k − d) ρ*`, with `(sin ε_k, cos ε_k)` of the
    /// perturbed tilt.
    Beam(f64, f64),
    /// Only `R_LN*`: `M (R_LN*_k − R_LN*) d ρ*`.
    Mounting(Matrix3<f64>),
    /// Only `ΔR_NG`: `R_GW (ΔR_NG_k − ΔR_NG) R_NG b`.
    Ins(Matrix3<f64>),
    /// Only `a_L* − a_G*`: `M Δa`.
    Lever(Vector3<f64>),
    /// Only `Δ_NED`: `R_GW Δ`.
    Gnss(Vector3<f64>),
    /// The time offset: a second pose.
    Time,
    /// Several factors: `R_GW (q_k − q)` in full.
    General,
    /// Nothing (a zero typical value).
    None,
}

fn classify(base: &Georeferencer, g: &Georeferencer) -> Exact {
    let range = g.range_factor != base.range_factor || g.range_bias != base.range_bias;
    let beam = g.angle_factor != base.angle_factor || g.angle_offset != base.angle_offset || g.tilt != base.tilt;
    let mounting = g.r_ln.m != base.r_ln.m;
    let ins = g.dr_ng.m != base.dr_ng.m;
    let lever = g.lever.v != base.lever.v;
    let gnss = g.gnss_bias.v != base.gnss_bias.v;
    let time = g.time_offset != base.time_offset;
    let changed = [range, beam, mounting, ins, lever, gnss, time]
        .iter()
        .filter(|c| **c)
        .count();
    match changed {
        0 => Exact::None,
        1 if range => Exact::Range,
        1 if beam => {
            let (st, ct) = g.tilt.sin_cos();
            Exact::Beam(st, ct)
        }
        1 if mounting => Exact::Mounting(g.r_ln.m - base.r_ln.m),
        1 if ins => Exact::Ins(g.dr_ng.m - base.dr_ng.m),
        1 if lever => Exact::Lever(g.lever.v - base.lever.v),
        1 if gnss => Exact::Gnss(g.gnss_bias.v - base.gnss_bias.v),
        1 if time => Exact::Time,
        _ => Exact::General,
    }
}

/// The rotation ECEF → east/north/up at the geodetic position of an ECEF point, without
/// trigonometric functions: longitude from `(x, y)` directly, latitude by two iterations of
/// Bowring's formula from the parametric latitude (error below 1e-12 rad for heights within
/// ±30 km, far below the 1e-9 rad that keeps a 100 m displacement exact to 0.1 µm).
#[inline]
pub fn enu_rotation_at(p: &Vector<Ecef>) -> Matrix3<f64> {
    use alscal_model::geodesy::{WGS84_A, WGS84_B, WGS84_E2, WGS84_EP2, WGS84_F};
    let (x, y, z) = (p.v.x, p.v.y, p.v.z);
    let r = (x * x + y * y).sqrt();
    let (so, co) = if r > 0.0 { (y / r, x / r) } else { (0.0, 1.0) };
    // tan β = z / ((1 − f) r); tan φ = (z + e'² b sin³β) / (r − e² a cos³β); tan β = (1 − f) tan φ.
    let (mut nb, mut db) = (z, (1.0 - WGS84_F) * r);
    let (mut sl, mut cl) = (0.0, 1.0);
    for _ in 0..2 {
        let h = (nb * nb + db * db).sqrt();
        let (sb, cb) = (nb / h, db / h);
        let n = z + WGS84_EP2 * WGS84_B * sb * sb * sb;
        let d = r - WGS84_E2 * WGS84_A * cb * cb * cb;
        let hh = (n * n + d * d).sqrt();
        (sl, cl) = (n / hh, d / hh);
        (nb, db) = ((1.0 - WGS84_F) * sl, cl);
    }
    Matrix3::new(-so, co, 0.0, -sl * co, -sl * so, cl, cl * co, cl * so, sl)
}

/// `(sin x, cos x)`, by their Taylor series for |x| < 1e-3 (terms to x⁶: the remainder is below
/// 1e-22, under the rounding of the result), by `sin_cos` otherwise.
#[inline]
fn small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() < 1e-3 {
        let x2 = x * x;
        // Multiplications by the reciprocals (their rounding is far below the terms' size).
        const S3: f64 = 1.0 / 6.0;
        const S5: f64 = 1.0 / 20.0;
        const C4: f64 = 1.0 / 12.0;
        const C6: f64 = 1.0 / 30.0;
        (
            x * (1.0 - x2 * S3 * (1.0 - x2 * S5)),
            1.0 - x2 * 0.5 * (1.0 - x2 * C4 * (1.0 - x2 * C6)),
        )
    } else {
        x.sin_cos()
    }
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
        let exact = perturbed.map(|g| classify(&base, &g));
        let samples = trajectory.samples();
        let rates: Vec<PoseRate> = samples
            .windows(2)
            .map(|w| {
                trajectory
                    .rate(0.5 * (w[0].time + w[1].time))
                    .expect("a segment's midpoint lies in the trajectory")
            })
            .collect();
        let time_step = budget.typical(Param::TimeOffset) * Param::TimeOffset.unit().to_si();
        let time_rotations = if time_step != 0.0 {
            rates
                .iter()
                .map(|r: &PoseRate| nalgebra::Rotation3::new(r.omega_body * time_step).into_inner())
                .collect()
        } else {
            Vec::new()
        };
        Self {
            trajectory,
            rates,
            time_rotations,
            time_step,
            jacobian: JacobianEvaluator::new(system),
            base,
            perturbed,
            exact,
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
        Ok(self
            .jacobian
            .at_pose(&pose, &self.rates[*hint], m.range, m.scan_angle, m.along_angle))
    }

    /// The displacements of one measurement's ground point. `hints` are two segment hints kept
    /// between sequential calls (one for `t + δt`, one for `t + δt + δt_typ`).
    #[inline]
    pub fn evaluate(&self, m: &Measurement, hints: &mut [usize; 2]) -> Result<PointDisplacements, ModelError> {
        let mut out = PointDisplacements::default();
        self.evaluate_into(m, hints, &mut out)?;
        Ok(out)
    }

    /// As [`DisplacementKernel::evaluate`], writing into `out` (no copy of the 1 KB result).
    #[inline]
    pub fn evaluate_into(
        &self,
        m: &Measurement,
        hints: &mut [usize; 2],
        out: &mut PointDisplacements,
    ) -> Result<(), ModelError> {
        m.check_finite()?;
        let g = &self.base;
        let tau = m.time + g.time_offset;
        let pose = self.trajectory.interpolate_hinted(tau, &mut hints[0])?;
        let (jac, f) =
            self.jacobian
                .at_pose_with_factors(&pose, &self.rates[hints[0]], m.range, m.scan_angle, m.along_angle);
        let point = jac.point;
        let enu = enu_rotation_at(&point);
        let first = enu * jac.columns; // 3 × 21, ENU metres per written unit
        let em = enu * f.m; // body → ENU
        let eg = enu * f.r_gw; // NED → ENU
        let r_ln = g.r_ln.m;
        let beam_enu = em * (r_ln * f.beam);
        let alpha_star = g.scan_angle(m.scan_angle);
        let (sa, ca) = alpha_star.sin_cos();

        out.point = point;
        out.time_offset_fallback = false;
        let PointDisplacements {
            exact,
            first_order,
            time_offset_fallback,
            ..
        } = out;
        for (k, gk) in self.perturbed.iter().enumerate() {
            let fo = first.column(k) * self.typical[k];
            first_order[k] = [fo.x, fo.y, fo.z];
            let e: Vector3<f64> = match &self.exact[k] {
                Exact::None => Vector3::zeros(),
                Exact::Range => beam_enu * (gk.range(m.range) - f.range),
                Exact::Beam(st, ct) => {
                    // α*_k = α* + δ: sin and cos by the addition formulas, δ being small.
                    let delta = gk.scan_angle(m.scan_angle) - alpha_star;
                    let (sd, cd) = small_sin_cos(delta);
                    let (sk, ck) = (sa * cd + ca * sd, ca * cd - sa * sd);
                    let dk = Vector3::new(ck * st, sk, ck * ct);
                    em * (r_ln * (dk - f.beam)) * f.range
                }
                Exact::Mounting(dr) => em * (dr * f.beam) * f.range,
                Exact::Ins(dr) => eg * (dr * f.r_ng_body),
                Exact::Lever(da) => em * da,
                Exact::Gnss(dg) => eg * dg,
                Exact::General => {
                    let dk = gk.beam(m.scan_angle, m.along_angle).v;
                    let bk = gk.r_ln.m * dk * gk.range(m.range) + gk.lever.v;
                    let qk = gk.gnss_bias.v + gk.dr_ng.m * (f.r_ng * bk);
                    let q = g.gnss_bias.v + g.dr_ng.m * f.r_ng_body;
                    eg * (qk - q)
                }
                Exact::Time => {
                    let seg = hints[0];
                    let end = self.trajectory.samples()[seg + 1].time;
                    if tau + self.time_step <= end && tau + self.time_step >= self.trajectory.samples()[seg].time {
                        // Within the segment the interpolation is linear in latitude, longitude
                        // and height and turns the body at the constant rate ω (slerp), so the
                        // pose at τ + δt is the pose at τ moved by the rates and turned by
                        // exp([ω]× δt): the interpolation itself, without a second search.
                        let rate = &self.rates[seg];
                        let pos = &pose.position;
                        let (dl, dlo) = (rate.lat * self.time_step, rate.lon * self.time_step);
                        let (sd, cd) = small_sin_cos(dl);
                        let (sod, cod) = small_sin_cos(dlo);
                        let (sl, cl) = pos.lat.sin_cos();
                        let (so, co) = pos.lon.sin_cos();
                        let (slk, clk) = (sl * cd + cl * sd, cl * cd - sl * sd);
                        let (sok, cok) = (so * cod + co * sod, co * cod - so * sod);
                        let hk = pos.height + rate.height * self.time_step;
                        let t_w = geodetic_to_ecef_trig(sl, cl, so, co, pos.height);
                        let t_wk = geodetic_to_ecef_trig(slk, clk, sok, cok, hk);
                        let r_gwk = r_gw_trig(slk, clk, sok, cok).m;
                        let r_ngk = f.r_ng * self.time_rotations[seg];
                        let q = g.gnss_bias.v + g.dr_ng.m * f.r_ng_body;
                        let qk = g.gnss_bias.v + g.dr_ng.m * (r_ngk * f.body);
                        enu * ((t_wk - t_w).v + r_gwk * qk - f.r_gw * q)
                    } else {
                        match self
                            .trajectory
                            .interpolate_hinted(m.time + gk.time_offset, &mut hints[1])
                        {
                            Ok(pose_k) => {
                                enu * (gk.point_at_pose(&pose_k, m.range, m.scan_angle, m.along_angle) - point).v
                            }
                            Err(_) => {
                                *time_offset_fallback = true;
                                fo
                            }
                        }
                    }
                }
            };
            exact[k] = [e.x, e.y, e.z];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alscal_model::geodesy::{ecef_displacement_to_enu, ecef_to_geodetic, r_ecef_enu, Geodetic};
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
                along_angle: 0.0,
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
    fn a_nan_along_track_angle_is_rejected_by_name() {
        let traj = trajectory();
        let kernel = DisplacementKernel::new(&SystemModel::default(), &ErrorBudget::seed(), &traj);
        let m = Measurement {
            time: 1.0,
            range: 1200.0,
            scan_angle: 0.2,
            along_angle: f64::NAN,
        };
        let e = kernel.evaluate(&m, &mut [0, 0]).unwrap_err();
        assert_eq!(e.to_string(), "measurement 0: along_angle is not finite (NaN)");
    }

    #[test]
    fn small_angle_sine_and_cosine_are_exact_to_rounding() {
        for x in [0.0, 1e-12, -3e-7, 5e-5, 9.99e-4, -9.99e-4, 0.002, -0.5] {
            let (s, c) = small_sin_cos(x);
            assert!((s - x.sin()).abs() <= 2e-19_f64.max(x.abs() * 1e-16), "{x}");
            assert!((c - x.cos()).abs() <= 2e-16, "{x}");
        }
    }

    #[test]
    fn fast_enu_rotation_matches_the_converged_geodetic_one() {
        let mut worst: f64 = 0.0;
        for i in 0..=180 {
            for &h in &[-1000.0, 0.0, 2500.0, 30_000.0] {
                let g = Geodetic::from_degrees(-90.0 + i as f64, -170.0 + 2.0 * i as f64, h);
                let p = g.to_ecef();
                let exact = {
                    let b = ecef_to_geodetic(&p);
                    r_ecef_enu(b.lat, b.lon).m
                };
                let got = enu_rotation_at(&p);
                // At the poles longitude is undefined: compare the up row only.
                let d = if i == 0 || i == 180 {
                    (got.row(2) - exact.row(2)).norm()
                } else {
                    (got - exact).norm()
                };
                worst = worst.max(d);
            }
        }
        assert!(worst < 1e-12, "worst {worst:e}");
    }

    #[test]
    fn first_order_is_close_to_exact_for_small_errors_and_not_for_large_ones() {
        let traj = trajectory();
        let system = SystemModel::default();
        let m = Measurement {
            time: 2.2,
            range: 3000.0,
            scan_angle: 0.5,
            along_angle: 0.0,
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
