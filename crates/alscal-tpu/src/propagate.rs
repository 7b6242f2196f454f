//! First-order propagation of the random error model to a 3 × 3 covariance per point.
//!
//! # Method (docs/uncertainty.md)
//!
//! With `J_k = ∂P*_W/∂x_k` the derivative of the ground point (seed eq. 2, docs/model.md section 4)
//! with respect to the independent random input `x_k` of standard deviation `σ_k`, and `C` the
//! calibration's covariance of the parameters `p` with derivatives `J_p`,
//!
//! ```text
//! Σ_W = Σ_k σ_k² J_k J_kᵀ + J_p C J_pᵀ          Σ_ENU = R_WE Σ_W R_WEᵀ   (ENU at the point)
//! ```
//!
//! The columns come from the analytic Jacobian of `alscal_model::jacobian` (docs/model.md section 5):
//! each random input acts through the parameter of [`crate::sources::SOURCES`] (GNSS noise
//! through `gnss_bias_ned`, `R_GW e_k`; range noise, with the footprint term, through
//! `range_bias`, the beam direction `M R_LN* d`; time through `time_offset`, `dP/dt`; ...), except
//! the INS roll, pitch and heading, derived here, below.
//!
//! **INS attitude noise is noise in the Euler angles of `R_NG = Rz(h) Ry(p) Rx(r)`**, not the
//! rotations about north, east and down of `ins_attitude.n/e/d`. By the chain rule
//!
//! ```text
//! ∂R_NG/∂r = Rz Ry Rx [x̂]×  = [e_r]× R_NG,   e_r = R_NG x̂            (the body x axis in NED)
//! ∂R_NG/∂p = Rz [ŷ]× Ry Rx  = [e_p]× R_NG,   e_p = Rz(h) ŷ = (−sin h, cos h, 0)
//! ∂R_NG/∂h = [ẑ]× Rz Ry Rx  = [e_h]× R_NG,   e_h = ẑ = (0, 0, 1)
//! ∂P/∂θ_k  = R_GW ΔR_NG (e_k × R_NG b)       b = R_LN* d ρ* + a_L* − a_G*
//! ```
//!
//! so roll noise turns the point about the aircraft's forward axis, pitch noise about the
//! horizontal axis normal to the heading, heading noise about the local vertical; the unit test
//! checks these columns against central differences of the full equation.
//!
//! # Footprint and incidence
//!
//! A beam of full divergence `γ` (at 1/e², so the Gaussian intensity profile has an angular
//! standard deviation `γ/4` about the axis) hitting a surface at incidence `θ` (between the beam
//! and the surface normal) returns from points whose range differs from the axis's by
//! `ρ tan θ · δ` for an angular offset `δ` in the plane of incidence. Its standard deviation
//!
//! ```text
//! σ_footprint = ρ* · (γ/4) · tan θ
//! ```
//!
//! adds in quadrature to the range noise along the beam. Optionally (`in_scan_angle`, the model
//! of Glennie 2007 used by leeward) `(γ/4)²` is also added to the scan-angle variance.

use crate::model::UncertaintyModel;
use crate::sources::{ActsThrough, EpochComponent, Source, SOURCES};
use alscal_model::frames::{Ecef, Vector};
use alscal_model::geodesy::{ecef_to_geodetic, Geodetic, WGS84_A, WGS84_B};
use alscal_model::georef::{Georeferencer, Measurement};
use alscal_model::jacobian::{JacobianEvaluator, PointJacobian};
use alscal_model::params::Param;
use alscal_model::system::SystemModel;
use alscal_model::trajectory::{Pose, PoseRate, Trajectory};
use alscal_model::ModelError;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// The factor from a 1-sigma vertical standard deviation to the 95 % vertical accuracy
/// (normal distribution, NSSDA / ASPRS 2014).
pub const VERTICAL_95: f64 = 1.9600;
/// The factor from the circular standard deviation `σ_c = √((σ_E² + σ_N²)/2)` to the 95 %
/// horizontal (circular) accuracy, NSSDA (FGDC-STD-007.3-1998): `2.4477 σ_c`, i.e.
/// `1.7308 √(σ_E² + σ_N²)`. Valid for `0.6 < σ_min/σ_max < 1`.
pub const HORIZONTAL_95: f64 = 2.4477;

/// The surface normal used by the incidence-angle term.
#[derive(Copy, Clone, Debug, PartialEq)]
pub enum SurfaceNormal {
    /// No incidence term.
    None,
    /// The ellipsoid normal (up) at the point.
    Vertical,
    /// A known normal, ECEF components (any length and sign).
    Given(Vector3<f64>),
}

/// The uncertainty of one point.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct PointTpu {
    /// The ground point, ECEF.
    pub point: Vector<Ecef>,
    /// ECEF → east/north/up at the point (rows: the east, north and up unit vectors).
    pub enu: Matrix3<f64>,
    /// The 3 × 3 covariance in east, north, up at the point, m².
    pub covariance: Matrix3<f64>,
    /// Incidence angle (beam to surface normal) used, radians; NaN without a normal.
    pub incidence: f64,
}

impl PointTpu {
    /// The ground point, geodetic (computed on demand: Bowring's iteration).
    #[inline]
    pub fn position(&self) -> Geodetic {
        ecef_to_geodetic(&self.point)
    }
    /// 1-sigma east, m.
    #[inline]
    pub fn sigma_east(&self) -> f64 {
        self.covariance[(0, 0)].max(0.0).sqrt()
    }
    /// 1-sigma north, m.
    #[inline]
    pub fn sigma_north(&self) -> f64 {
        self.covariance[(1, 1)].max(0.0).sqrt()
    }
    /// 1-sigma up (= vertical), m.
    #[inline]
    pub fn sigma_up(&self) -> f64 {
        self.covariance[(2, 2)].max(0.0).sqrt()
    }
    /// Horizontal radial 1-sigma `√(σ_E² + σ_N²)` (NSSDA's RMSE_r for one point), m.
    #[inline]
    pub fn sigma_horizontal(&self) -> f64 {
        (self.covariance[(0, 0)] + self.covariance[(1, 1)]).max(0.0).sqrt()
    }
    /// Vertical 1-sigma, m.
    #[inline]
    pub fn sigma_vertical(&self) -> f64 {
        self.sigma_up()
    }
    /// Horizontal accuracy at 95 % confidence, `2.4477 √((σ_E² + σ_N²)/2)` (NSSDA), m.
    #[inline]
    pub fn horizontal_95(&self) -> f64 {
        HORIZONTAL_95 * core::f64::consts::FRAC_1_SQRT_2 * self.sigma_horizontal()
    }
    /// Vertical accuracy at 95 % confidence, `1.96 σ_U`, m.
    #[inline]
    pub fn vertical_95(&self) -> f64 {
        VERTICAL_95 * self.sigma_up()
    }
    /// The values the per-point outputs give, in their column order: σ east, north, up,
    /// horizontal and vertical, then the 95 % horizontal and vertical values, m.
    #[inline]
    pub fn reported(&self) -> [f64; 7] {
        [
            self.sigma_east(),
            self.sigma_north(),
            self.sigma_up(),
            self.sigma_horizontal(),
            self.sigma_vertical(),
            self.horizontal_95(),
            self.vertical_95(),
        ]
    }
}

/// Keeps the trajectory segment, its rate and the sigma-series position between sequential pulses.
#[derive(Clone, Debug, Default)]
pub struct Cursor {
    segment: usize,
    rate_segment: Option<usize>,
    rate: Option<PoseRate>,
    sigma_hint: usize,
}

/// The propagator for one system and one random error model (constant factors folded).
#[derive(Clone, Debug)]
pub struct Propagator {
    jac: JacobianEvaluator,
    model: UncertaintyModel,
    /// Scan-angle variance in deg² (noise plus the optional footprint term).
    scan_var_deg2: f64,
    /// `γ/4`, rad.
    quarter_divergence: f64,
    tan_max: f64,
}

const RAD2DEG: f64 = 180.0 / core::f64::consts::PI;

impl Propagator {
    /// Folds a system and an uncertainty model.
    pub fn new(system: &SystemModel, model: UncertaintyModel) -> Self {
        let q = model.footprint.beam_divergence / 4.0;
        let scan = model.sigma[Source::ScanAngle];
        let mut scan_var = scan * scan;
        if model.footprint.in_scan_angle {
            scan_var += q * q;
        }
        Self {
            jac: JacobianEvaluator::new(system),
            scan_var_deg2: scan_var * RAD2DEG * RAD2DEG,
            quarter_divergence: q,
            tan_max: model.footprint.max_incidence.tan(),
            model,
        }
    }

    /// The model.
    pub fn model(&self) -> &UncertaintyModel {
        &self.model
    }

    /// The georeferencer of the system.
    pub fn georeferencer(&self) -> &Georeferencer {
        self.jac.georeferencer()
    }

    /// The derivatives of the point with respect to the INS roll, pitch and heading (Euler
    /// angles of `R_NG`), m/rad, ECEF (module documentation).
    pub fn euler_columns(&self, pose: &Pose, jp: &PointJacobian, range: f64, _scan_angle: f64) -> [Vector3<f64>; 3] {
        let geo = self.jac.georeferencer();
        let cols = &jp.columns;
        let c = |p: Param| cols.column(p.index()).into_owned();
        // M = R_GW ΔR_NG R_NG is the lever-arm columns; M b = (M R_LN* d) ρ* + M (a_L* − a_G*).
        let m = Matrix3::from_columns(&[
            c(Param::LeverArmScannerX),
            c(Param::LeverArmScannerY),
            c(Param::LeverArmScannerZ),
        ]);
        let mb = c(Param::RangeBias) * geo.range(range) + m * geo.lever.v;
        // A = R_GW ΔR_NG = M R_NGᵀ; A (e × q0) = (A e) × (A q0) and A q0 = M b.
        let r_ng = pose.attitude.m;
        let a = m * r_ng.transpose();
        let e_r = r_ng.column(0).into_owned();
        let hn = (e_r.x * e_r.x + e_r.y * e_r.y).sqrt(); // a unit vector: no overflow
                                                         // At pitch ±90° the heading is undefined; any horizontal axis is then as good.
        let (ch, sh) = if hn > 1e-12 {
            (e_r.x / hn, e_r.y / hn)
        } else {
            (1.0, 0.0)
        };
        let a_r = m.column(0).into_owned(); // A R_NG x̂ = M x̂
        let a_p = a * Vector3::new(-sh, ch, 0.0);
        let a_h = a.column(2).into_owned();
        [a_r.cross(&mb), a_p.cross(&mb), a_h.cross(&mb)]
    }

    /// ECEF → ENU at the ground point `P`, without trigonometry: the up axis is the ellipsoid
    /// normal at the foot of `P`, `n ∝ (F_x/a², F_y/a², F_z/b²)` with `F = P − h n₀`, where
    /// `n₀` is the same expression at `P` itself (off by ≈ h e²/a ≈ 3e-6 rad at 3 km) and `h` the
    /// point's height estimated from the trajectory height and the up component of the
    /// displacement (good to (|q|²/2R) ≈ 5 m); one such step leaves ≈ 1e-8 rad. East is
    /// `k̂ × n` normalised (k̂ the Earth's axis), north `n × east`. Falls back to the trajectory
    /// point's axes within 1e-9 rad of a pole.
    #[inline]
    fn enu_at_point(jp: &PointJacobian, height: f64, mb: Vector3<f64>, gnss_bias: Vector3<f64>) -> Matrix3<f64> {
        let cols = &jp.columns;
        let north0 = cols.column(Param::GnssBiasN.index()).into_owned();
        let east0 = cols.column(Param::GnssBiasE.index()).into_owned();
        let up0 = -cols.column(Param::GnssBiasD.index()).into_owned();
        let v = mb + north0 * gnss_bias.x + east0 * gnss_bias.y - up0 * gnss_bias.z;
        let h = height + up0.dot(&v);
        let p = jp.point.v;
        let (ia2, ib2) = (1.0 / (WGS84_A * WGS84_A), 1.0 / (WGS84_B * WGS84_B));
        let n0 = Vector3::new(p.x * ia2, p.y * ia2, p.z * ib2).normalize();
        let f = p - n0 * h;
        let up = Vector3::new(f.x * ia2, f.y * ia2, f.z * ib2).normalize();
        let r = (up.x * up.x + up.y * up.y).sqrt(); // a unit vector: no overflow
        let (east, north) = if r > 1e-9 {
            let e = Vector3::new(-up.y / r, up.x / r, 0.0);
            (e, up.cross(&e))
        } else {
            (east0, north0)
        };
        Matrix3::from_rows(&[east.transpose(), north.transpose(), up.transpose()])
    }

    /// The point and its covariance for a pulse whose pose and pose rate at `t + δt` are known,
    /// with the GNSS (m, NED) and INS (rad, roll/pitch/heading) sigmas at that time.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn at_pose(
        &self,
        pose: &Pose,
        rate: &PoseRate,
        range: f64,
        scan_angle: f64,
        along_angle: f64,
        gnss_ned: [f64; 3],
        ins_rph: [f64; 3],
        normal: SurfaceNormal,
    ) -> PointTpu {
        let m = &self.model;
        let jp = self.jac.at_pose(pose, rate, range, scan_angle, along_angle);
        let col = |p: Param| jp.columns.column(p.index()).into_owned();
        let mut s = Matrix3::zeros();
        let mut add = |v: Vector3<f64>, sigma: f64| {
            if sigma != 0.0 {
                let w = v * sigma;
                s += w * w.transpose();
            }
        };

        // ENU axes at the ground point.
        let geo = self.jac.georeferencer();
        let lever_m = Matrix3::from_columns(&[
            col(Param::LeverArmScannerX),
            col(Param::LeverArmScannerY),
            col(Param::LeverArmScannerZ),
        ]);
        let mb = col(Param::RangeBias) * geo.range(range) + lever_m * geo.lever.v;
        let r = Self::enu_at_point(&jp, pose.position.height, mb, geo.gnss_bias.v);
        let up = r.row(2).transpose();

        // Range: noise plus the footprint on the surface, along the beam.
        let beam = col(Param::RangeBias);
        let n = match normal {
            SurfaceNormal::None => None,
            SurfaceNormal::Vertical => Some(up),
            SurfaceNormal::Given(v) => {
                let l = v.norm();
                (l > 0.0 && l.is_finite()).then(|| v / l)
            }
        };
        let range_sigma = m.sigma[Source::Range];
        let mut range_var = range_sigma * range_sigma;
        let incidence = match n {
            Some(n) => {
                let c = beam.dot(&n).abs().min(1.0);
                if self.quarter_divergence > 0.0 {
                    let tan = if c > 0.0 {
                        ((1.0 - c * c).sqrt() / c).min(self.tan_max)
                    } else {
                        self.tan_max
                    };
                    let sf = geo.range(range) * self.quarter_divergence * tan;
                    range_var += sf * sf;
                }
                c.acos().min(m.footprint.max_incidence)
            }
            None => f64::NAN,
        };
        // Every random source along its column, in the table's order ([`crate::sources`]); the
        // parameters' columns are per unit of the parameter, the INS Euler columns per radian.
        let mut euler: Option<[Vector3<f64>; 3]> = None;
        for src in &SOURCES {
            let sigma = match (src.source, src.per_epoch()) {
                (Source::Range, _) => range_var.sqrt(),
                (Source::ScanAngle, _) => self.scan_var_deg2.sqrt(),
                (_, Some(EpochComponent::Ned(k))) => gnss_ned[k],
                (_, Some(EpochComponent::Rph(k))) => ins_rph[k],
                (s, None) => m.sigma.written(s),
            };
            if sigma == 0.0 {
                continue;
            }
            match src.acts_through {
                ActsThrough::Param(p) => add(col(p), sigma),
                ActsThrough::InsEuler(k) => {
                    let e = euler.get_or_insert_with(|| self.euler_columns(pose, &jp, range, scan_angle));
                    add(e[k], sigma);
                }
            }
        }

        // The calibration's covariance, J_p C J_pᵀ.
        if let Some(c) = &m.calibration {
            // Σ_ij C_ij c_i c_jᵀ = Σ_i c_i (Σ_j C_ij c_j)ᵀ.
            let k = c.params.len();
            for i in 0..k {
                let mut w = Vector3::zeros();
                for j in 0..k {
                    w += col(c.params[j]) * c.covariance[(i, j)];
                }
                s += col(c.params[i]) * w.transpose();
            }
        }

        PointTpu {
            point: jp.point,
            enu: r,
            covariance: r * s * r.transpose(),
            incidence,
        }
    }

    /// The point and covariance of one measurement, with a cursor kept between sequential calls.
    #[inline]
    pub fn measurement(
        &self,
        trajectory: &Trajectory,
        m: &Measurement,
        normal: SurfaceNormal,
        cursor: &mut Cursor,
    ) -> Result<PointTpu, ModelError> {
        m.check_finite()?;
        let t = m.time + self.georeferencer().time_offset;
        let pose = trajectory.interpolate_hinted(t, &mut cursor.segment)?;
        let rate = match (cursor.rate_segment, cursor.rate) {
            (Some(seg), Some(r)) if seg == cursor.segment => r,
            _ => {
                let r = trajectory.rate(t)?;
                cursor.rate_segment = Some(cursor.segment);
                cursor.rate = Some(r);
                r
            }
        };
        let (g, i) = self.model.trajectory_sigmas(t, &mut cursor.sigma_hint);
        Ok(self.at_pose(&pose, &rate, m.range, m.scan_angle, m.along_angle, g, i, normal))
    }

    /// Propagates a batch in parallel (rayon, blocks of 4096 pulses with their own cursors).
    ///
    /// `normals`, if given, has one entry per measurement (from [`crate::normals`]); otherwise
    /// every point uses `default_normal`. On error, returns the index of the first failing pulse.
    pub fn batch(
        &self,
        trajectory: &Trajectory,
        measurements: &[Measurement],
        normals: Option<&[SurfaceNormal]>,
        default_normal: SurfaceNormal,
        out: &mut Vec<PointTpu>,
    ) -> Result<(), (usize, ModelError)> {
        const BLOCK: usize = 4096;
        // Every slot is overwritten below: only a change of length needs filling.
        out.truncate(measurements.len());
        out.resize(
            measurements.len(),
            PointTpu {
                point: Vector::zeros(),
                enu: Matrix3::identity(),
                covariance: Matrix3::zeros(),
                incidence: f64::NAN,
            },
        );
        out.par_chunks_mut(BLOCK)
            .zip(measurements.par_chunks(BLOCK))
            .enumerate()
            .try_for_each(|(b, (o, ms))| {
                let mut cursor = Cursor::default();
                for (j, (slot, m)) in o.iter_mut().zip(ms).enumerate() {
                    let i = b * BLOCK + j;
                    let normal = normals.map(|n| n[i]).unwrap_or(default_normal);
                    *slot = self
                        .measurement(trajectory, m, normal, &mut cursor)
                        .map_err(|e| (i, e))?;
                }
                Ok(())
            })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use alscal_model::frames::Vector;
    use alscal_model::geodesy::{ecef_displacement_to_enu, ecef_to_geodetic};
    use alscal_model::params::ErrorParams;
    use alscal_model::rotation::RollPitchYaw;
    use alscal_model::system::TrajectoryReference;
    use alscal_model::trajectory::TrajectorySample;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    pub(crate) fn random_case(rng: &mut ChaCha8Rng) -> (SystemModel, Trajectory, Measurement) {
        let mut errors = ErrorParams::zero();
        for p in Param::ALL {
            errors[p] = p.typical() * rng.random_range(-2.0..2.0);
        }
        let rv = |rng: &mut ChaCha8Rng, s: f64| {
            Vector::new(
                rng.random_range(-s..s),
                rng.random_range(-s..s),
                rng.random_range(-s..s),
            )
        };
        let system = SystemModel {
            reference: if rng.random_bool(0.5) {
                TrajectoryReference::Imu
            } else {
                TrajectoryReference::Antenna
            },
            lever_arm_scanner: rv(rng, 1.5),
            lever_arm_antenna: rv(rng, 2.0),
            mounting: RollPitchYaw::from_degrees(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
            ),
            errors,
        };
        let lat = rng.random_range(-80.0f64..80.0).to_radians();
        let lon = rng.random_range(-180.0f64..180.0).to_radians();
        let h = rng.random_range(300.0..5000.0);
        let heading: f64 = rng.random_range(-3.1..3.1);
        let v = rng.random_range(30.0..90.0);
        let samples = (0..3)
            .map(|i| {
                let s = 0.5 * i as f64;
                TrajectorySample {
                    time: 100.0 + s,
                    lat: lat + v * s * heading.cos() / 6.37e6,
                    lon: lon + v * s * heading.sin() / (6.37e6 * lat.cos()),
                    height: h + rng.random_range(-2.0..2.0),
                    roll: rng.random_range(-0.15..0.15),
                    pitch: rng.random_range(-0.15..0.15),
                    heading: heading + rng.random_range(-0.05..0.05),
                }
            })
            .collect();
        let trajectory = Trajectory::new(samples).unwrap();
        let m = Measurement {
            time: 100.0 + 0.5 * rng.random_range(0..2) as f64 + rng.random_range(0.1..0.4),
            range: h * rng.random_range(0.9..1.6),
            scan_angle: rng.random_range(-35.0f64..35.0).to_radians(),
            along_angle: 0.0,
        };
        (system, trajectory, m)
    }

    /// The Euler-angle columns against central differences of the full equation, perturbing the
    /// pose's roll, pitch and heading. Step 1e-6 rad: truncation ≈ h²·ρ ≈ 1e-9 m/rad, rounding of
    /// ECEF coordinates (≈ 1e-9 m) / h ≈ 1e-3 m/rad against columns of ~ρ ≈ 300–8000 m/rad, so a
    /// tolerance of 1e-6 relative plus 4e-3 m/rad absolute.
    #[test]
    fn ins_euler_columns_match_central_differences_of_the_full_equation() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..200 {
            let (system, trajectory, m) = random_case(&mut rng);
            let prop = Propagator::new(&system, UncertaintyModel::default());
            let geo = *prop.georeferencer();
            let t = m.time + geo.time_offset;
            let pose = trajectory.interpolate(t).unwrap();
            let rate = trajectory.rate(t).unwrap();
            let jp = prop.jac.at_pose(&pose, &rate, m.range, m.scan_angle, m.along_angle);
            let cols = prop.euler_columns(&pose, &jp, m.range, m.scan_angle);
            let rpy = RollPitchYaw::from_matrix(&pose.attitude.m);
            let h = 1e-6;
            for (k, an) in cols.iter().enumerate() {
                let shifted = |d: f64| {
                    let mut a = [rpy.roll, rpy.pitch, rpy.yaw];
                    a[k] += d;
                    let mut p = pose;
                    p.attitude =
                        alscal_model::frames::Rotation::from_matrix(RollPitchYaw::new(a[0], a[1], a[2]).matrix());
                    geo.point_at_pose(&p, m.range, m.scan_angle, m.along_angle).v
                };
                let fd = (shifted(h) - shifted(-h)) / (2.0 * h);
                let err = (fd - an).norm();
                assert!(err < 1e-6 * an.norm() + 4e-3, "angle {k}: {an:?} vs {fd:?}");
            }
            // They differ from the rotations about north/east/down unless heading and attitude are zero.
            let n = jp.columns.column(Param::InsAttitudeN.index()).into_owned() * RAD2DEG;
            assert!(n.norm() > 0.0);
        }
    }

    /// The ENU axes at the point (foot-point normal, no trigonometry) against the exact ones at
    /// the point's geodetic latitude and longitude (Bowring), ranges 300–8000 m, latitudes to 80°:
    /// within 1e-7 rad (the one-step foot-point estimate leaves ≈ 1e-8 rad).
    #[test]
    fn enu_axes_at_the_point_match_the_exact_ones() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        for _ in 0..300 {
            let (system, trajectory, m) = random_case(&mut rng);
            let p = Propagator::new(&system, UncertaintyModel::default());
            let t = p
                .measurement(&trajectory, &m, SurfaceNormal::None, &mut Cursor::default())
                .unwrap();
            let g = t.position();
            let exact = alscal_model::geodesy::r_ecef_enu(g.lat, g.lon).m;
            assert!((t.enu - exact).amax() < 1e-7, "{}", (t.enu - exact).amax());
        }
    }

    #[test]
    fn a_nan_along_track_angle_is_rejected_by_name() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (system, trajectory, mut m) = random_case(&mut rng);
        m.along_angle = f64::NAN;
        let p = Propagator::new(&system, UncertaintyModel::default());
        let e = p
            .measurement(&trajectory, &m, SurfaceNormal::None, &mut Cursor::default())
            .unwrap_err();
        assert_eq!(e.to_string(), "measurement 0: along_angle is not finite (NaN)");
    }

    #[test]
    fn gnss_noise_alone_passes_through_to_enu() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (system, trajectory, m) = random_case(&mut rng);
        let mut model = UncertaintyModel::default();
        model.sigma[Source::GnssNorth] = 0.03;
        model.sigma[Source::GnssEast] = 0.05;
        model.sigma[Source::GnssDown] = 0.10;
        let p = Propagator::new(&system, model);
        let tpu = p
            .measurement(&trajectory, &m, SurfaceNormal::None, &mut Cursor::default())
            .unwrap();
        // ENU at the point differs from NED at the aircraft by the angle subtended at the Earth's
        // centre (≲ 1e-3 rad for a few km), so σ agree to 1e-3 relative.
        assert!((tpu.sigma_north() - 0.03).abs() < 1e-4, "{}", tpu.sigma_north());
        assert!((tpu.sigma_east() - 0.05).abs() < 1e-4, "{}", tpu.sigma_east());
        assert!((tpu.sigma_up() - 0.10).abs() < 1e-4, "{}", tpu.sigma_up());
        assert!(tpu.incidence.is_nan());
    }

    #[test]
    fn footprint_term_is_range_times_quarter_divergence_times_tan_incidence() {
        // Level flight, nadir beam, a surface tilted 30° about north: θ = 30°.
        let s = |t: f64| TrajectorySample {
            time: t,
            lat: 0.6 + 1e-6 * t,
            lon: 0.2,
            height: 1000.0,
            ..Default::default()
        };
        let trajectory = Trajectory::new(vec![s(0.0), s(1.0)]).unwrap();
        let m = Measurement {
            time: 0.5,
            range: 1000.0,
            scan_angle: 0.0,
            along_angle: 0.0,
        };
        let mut model = UncertaintyModel::default();
        model.footprint.beam_divergence = 0.5e-3;
        let p = Propagator::new(&SystemModel::default(), model);
        let pose = trajectory.interpolate(0.5).unwrap();
        let g = ecef_to_geodetic(&p.georeferencer().point_at_pose(&pose, 1000.0, 0.0, 0.0));
        let enu_to_ecef = alscal_model::geodesy::r_ecef_enu(g.lat, g.lon).m.transpose();
        let n_enu = Vector3::new(30f64.to_radians().sin(), 0.0, 30f64.to_radians().cos());
        let tpu = p
            .measurement(
                &trajectory,
                &m,
                SurfaceNormal::Given(enu_to_ecef * n_enu),
                &mut Cursor::default(),
            )
            .unwrap();
        let expected = 1000.0 * 0.5e-3 / 4.0 * 30f64.to_radians().tan();
        assert!((tpu.incidence - 30f64.to_radians()).abs() < 1e-6, "{}", tpu.incidence);
        // Nadir beam: the range error is vertical (to 1e-9 of the beam's tilt from the local vertical).
        assert!(
            (tpu.sigma_up() - expected).abs() < 1e-9,
            "{} vs {expected}",
            tpu.sigma_up()
        );
        assert!(tpu.sigma_horizontal() < 1e-9);
        // The vertical normal gives θ = 0 and no footprint term.
        let flat = p
            .measurement(&trajectory, &m, SurfaceNormal::Vertical, &mut Cursor::default())
            .unwrap();
        assert!(flat.sigma_up() < 1e-9 && flat.incidence.abs() < 1e-6);
        let _ = ecef_displacement_to_enu(&Vector::zeros(), &g);
    }

    #[test]
    fn confidence_levels_follow_nssda() {
        let t = PointTpu {
            point: Vector::zeros(),
            enu: Matrix3::identity(),
            covariance: Matrix3::from_diagonal(&Vector3::new(0.04, 0.04, 0.09)),
            incidence: f64::NAN,
        };
        // σ_E = σ_N = 0.2: 95 % circular = 2.4477 × 0.2; vertical 1.96 × 0.3.
        assert!((t.horizontal_95() - 2.4477 * 0.2).abs() < 1e-12);
        assert!((t.vertical_95() - 1.96 * 0.3).abs() < 1e-12);
        assert!((t.sigma_horizontal() - 0.08f64.sqrt()).abs() < 1e-15);
    }
}
