//! Monte Carlo check of the propagation: sample every random input, georeference each sample with
//! the full non-linear equation (`alscal_model::georef`, seed eq. 2) and compare the empirical
//! covariance of the points with the propagated one.
//!
//! Each sample draws, independently and normally distributed with the model's standard deviations:
//! the GNSS position offset (added as `gnss_bias_ned`, i.e. through `R_GW`), the INS roll, pitch
//! and heading (added to the Euler angles of the interpolated `R_NG`), range and ppm noise
//! (`range_bias`, `range_scale_ppm`), scan-angle noise (`scan_angle_offset`), boresight, lever arms
//! and time (`time_offset`, re-interpolating the trajectory), and the calibrated parameters
//! (correlated, through the covariance's square root). The footprint is sampled physically: the
//! ray leaves the scanner at an angular offset `δ ~ N(0, (γ/4)² I₂)` from the beam axis, meets the
//! plane through the nominal point with the surface normal, and the distance along that ray
//! replaces the range (the point is still placed on the axis). With `in_scan_angle`, an extra
//! `N(0, (γ/4)²)` is added to the scan angle.
//!
//! The sampling error of a standard deviation estimated from `N` normal samples is
//! `σ/√(2(N−1))` (1.6 % at N = 2000, 1.1 % at N = 4000).

use crate::model::UncertaintyModel;
use crate::propagate::{Cursor, Propagator, SurfaceNormal};
use crate::sources::{ActsThrough, EpochComponent, Source, SOURCES};
use alscal_model::frames::Rotation;
use alscal_model::georef::{Georeferencer, Measurement};
use alscal_model::rotation::RollPitchYaw;
use alscal_model::system::SystemModel;
use alscal_model::trajectory::Trajectory;
use alscal_model::ModelError;
use nalgebra::{DVector, Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Propagated against empirical covariance of one pulse (ENU at the nominal point, m²).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct McComparison {
    /// First-order propagated covariance.
    pub propagated: Matrix3<f64>,
    /// Empirical covariance of the sampled points.
    pub empirical: Matrix3<f64>,
    /// Mean displacement of the samples from the nominal point (ENU, m).
    pub mean: Vector3<f64>,
    /// Number of samples.
    pub samples: usize,
}

impl McComparison {
    /// Propagated 1-sigma east, north, up.
    pub fn sigma_propagated(&self) -> [f64; 3] {
        [0, 1, 2].map(|i| self.propagated[(i, i)].sqrt())
    }
    /// Empirical 1-sigma east, north, up.
    pub fn sigma_empirical(&self) -> [f64; 3] {
        [0, 1, 2].map(|i| self.empirical[(i, i)].sqrt())
    }
    /// `σ_empirical / σ_propagated − 1` for east, north, up.
    pub fn relative_difference(&self) -> [f64; 3] {
        let (e, p) = (self.sigma_empirical(), self.sigma_propagated());
        [0, 1, 2].map(|i| e[i] / p[i] - 1.0)
    }
    /// The largest `|σ_empirical / σ_propagated − 1|` over east, north and up.
    pub fn worst_relative_difference(&self) -> f64 {
        self.relative_difference().iter().fold(0.0, |a, b| a.max(b.abs()))
    }
    /// Correlation coefficients (EN, EU, NU) of a covariance.
    pub fn correlations(c: &Matrix3<f64>) -> [f64; 3] {
        let r = |i: usize, j: usize| c[(i, j)] / (c[(i, i)] * c[(j, j)]).sqrt();
        [r(0, 1), r(0, 2), r(1, 2)]
    }
    /// The standard error of an estimated standard deviation with this many samples, relative.
    pub fn sampling_error(&self) -> f64 {
        1.0 / (2.0 * (self.samples as f64 - 1.0)).sqrt()
    }
}

/// Samples `samples` realisations of the model for one measurement (deterministic for a seed).
#[allow(clippy::too_many_arguments)]
pub fn monte_carlo(
    system: &SystemModel,
    model: &UncertaintyModel,
    trajectory: &Trajectory,
    m: &Measurement,
    normal: SurfaceNormal,
    samples: usize,
    seed: u64,
) -> Result<McComparison, ModelError> {
    let prop = Propagator::new(system, model.clone());
    let tpu = prop.measurement(trajectory, m, normal, &mut Cursor::default())?;
    let p0 = tpu.point.v;
    let r_enu = tpu.enu;

    let geo0 = Georeferencer::new(system);
    let t0 = m.time + geo0.time_offset;
    let pose0 = trajectory.interpolate(t0)?;
    let rho0 = geo0.range(m.range);
    // The beam axis: the equation is linear in the range.
    let u = {
        let a = geo0.point_at_pose(&pose0, m.range + 1.0, m.scan_angle, m.along_angle).v;
        let b = geo0.point_at_pose(&pose0, m.range, m.scan_angle, m.along_angle).v;
        (a - b).normalize()
    };
    let up = r_enu.row(2).transpose();
    let n = match normal {
        SurfaceNormal::None => None,
        SurfaceNormal::Vertical => Some(up),
        SurfaceNormal::Given(v) => Some(v.normalize()),
    };
    let p1 = u
        .cross(&if u.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() })
        .normalize();
    let p2 = u.cross(&p1);
    let fp = model.footprint;
    let q = fp.beam_divergence / 4.0;
    let mut hint = 0;
    let (s_gnss, s_ins) = model.trajectory_sigmas(t0, &mut hint);
    let deg = 180.0 / core::f64::consts::PI;
    let scan = model.sigma[Source::ScanAngle];
    let scan_sigma_deg = (scan * scan + if fp.in_scan_angle { q * q } else { 0.0 }).sqrt() * deg;

    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut z = || -> f64 { rng.sample(StandardNormal) };
    let mut d = Vec::with_capacity(samples);
    for _ in 0..samples {
        let mut sys = system.clone();
        let e = &mut sys.errors;
        // Every source through its parameter, in the table's order ([`crate::sources`]); the INS
        // Euler angles below, on the interpolated attitude.
        for src in &SOURCES {
            let ActsThrough::Param(p) = src.acts_through else {
                continue;
            };
            let sigma = match (src.source, src.per_epoch()) {
                (Source::Range, _) => {
                    // Footprint: the distance along an offset ray to the surface plane through
                    // the nominal point.
                    let mut footprint = 0.0;
                    if let (Some(n), true) = (n, q > 0.0) {
                        let u2 = (u + (p1 * z() + p2 * z()) * q).normalize();
                        footprint = rho0 * u.dot(&n) / u2.dot(&n) - rho0;
                    }
                    e[p] += model.sigma.written(Source::Range) * z() + footprint;
                    continue;
                }
                (Source::ScanAngle, _) => scan_sigma_deg,
                (_, Some(EpochComponent::Ned(k))) => s_gnss[k],
                (s, _) => model.sigma.written(s),
            };
            e[p] += sigma * z();
        }
        if let Some(c) = &model.calibration {
            let w = DVector::from_fn(c.params.len(), |_, _| z());
            let dp = &c.sqrt * w;
            for (i, p) in c.params.iter().enumerate() {
                e[*p] += dp[i];
            }
        }
        let geo = Georeferencer::new(&sys);
        let mut pose = trajectory.interpolate(m.time + geo.time_offset)?;
        let a = RollPitchYaw::from_matrix(&pose.attitude.m);
        let mut euler = [0.0; 3];
        for src in &SOURCES {
            if let ActsThrough::InsEuler(k) = src.acts_through {
                euler[k] = s_ins[k] * z();
            }
        }
        let noisy = RollPitchYaw::new(a.roll + euler[0], a.pitch + euler[1], a.yaw + euler[2]);
        pose.attitude = Rotation::from_matrix(noisy.matrix());
        let p = geo.point_at_pose(&pose, m.range, m.scan_angle, m.along_angle).v;
        d.push(r_enu * (p - p0));
    }
    let nf = d.len() as f64;
    let mean = d.iter().fold(Vector3::zeros(), |a, b| a + b) / nf;
    let empirical = d
        .iter()
        .fold(Matrix3::zeros(), |a, b| a + (b - mean) * (b - mean).transpose())
        / (nf - 1.0);
    Ok(McComparison {
        propagated: tpu.covariance,
        empirical,
        mean,
        samples,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::CalibrationCovariance;
    use crate::model::{Footprint, NormalSource};
    use crate::propagate::tests::random_case;
    use crate::sources::Sigmas;
    use alscal_model::geodesy::r_ecef_enu;
    use alscal_model::params::Param;
    use nalgebra::DMatrix;
    use std::path::Path;

    fn random_model(rng: &mut ChaCha8Rng) -> UncertaintyModel {
        let d = core::f64::consts::PI / 180.0;
        let mut r = |lo: f64, hi: f64| rng.random_range(lo..hi);
        use Source::*;
        let mut sigma = Sigmas::default();
        for (s, v) in [
            (GnssNorth, r(0.01, 0.1)),
            (GnssEast, r(0.01, 0.1)),
            (GnssDown, r(0.02, 0.15)),
            (InsRoll, r(0.001, 0.01) * d),
            (InsPitch, r(0.001, 0.01) * d),
            (InsHeading, r(0.002, 0.02) * d),
            (Range, r(0.005, 0.05)),
            (RangePpm, r(0.0, 20.0) * 1e-6),
            (ScanAngle, r(0.0005, 0.005) * d),
            (BoresightRoll, r(0.0005, 0.01) * d),
            (BoresightPitch, r(0.0005, 0.01) * d),
            (BoresightYaw, r(0.001, 0.02) * d),
            (LeverArmScannerX, r(0.002, 0.03)),
            (LeverArmScannerY, r(0.002, 0.03)),
            (LeverArmScannerZ, r(0.002, 0.03)),
            (LeverArmAntennaX, r(0.002, 0.03)),
            (LeverArmAntennaY, r(0.002, 0.03)),
            (LeverArmAntennaZ, r(0.002, 0.03)),
            (Time, r(1e-5, 2e-4)),
        ] {
            sigma[s] = v;
        }
        UncertaintyModel {
            sigma,
            footprint: Footprint {
                beam_divergence: r(0.1, 1.0) * 1e-3,
                normals: NormalSource::Vertical,
                neighbours: 12,
                in_scan_angle: r(0.0, 1.0) < 0.5,
                max_incidence: 85.0 * d,
            },
            epochs: None,
            calibration: None,
            smrmsg: None,
        }
    }

    /// A correlated calibration covariance of four parameters (random, positive definite).
    fn random_calibration(rng: &mut ChaCha8Rng) -> CalibrationCovariance {
        let params = vec![
            Param::BoresightRoll,
            Param::BoresightPitch,
            Param::LeverArmScannerZ,
            Param::RangeBias,
        ];
        let scale = [0.003, 0.003, 0.02, 0.02];
        let a = DMatrix::from_fn(4, 4, |i, _| rng.random_range(-1.0..1.0) * scale[i]);
        CalibrationCovariance::new(params, &a * a.transpose(), Path::new("test")).unwrap()
    }

    /// On random configurations (system, flight, pulse, surface normal up to 60° of
    /// incidence, every random input non-zero at realistic sizes, half of them with a correlated
    /// calibration covariance), the empirical standard deviations from 4000 samples of the full
    /// non-linear equation agree with the propagated ones within 5 %.
    ///
    /// Why 5 %: the standard error of a standard deviation from N = 4000 normal samples is
    /// 1/√(2·3999) = 1.1 %, so 5 % is 4.5 standard errors (a chance failure in 90 comparisons has
    /// probability ≈ 1e-3; the seed is fixed). At these error sizes the second-order terms are
    /// below 1e-4 of the first-order ones (an angle of 1e-4 rad at 8 km: 8e-5 m of curvature
    /// against 0.8 m), so a real disagreement would be a wrong column, not linearisation.
    /// Correlations (EN, EU, NU) must agree within 0.07 (their standard error is ≤ 1/√N = 0.016).
    #[test]
    fn empirical_sigmas_agree_with_propagated_within_5_percent_on_random_configurations() {
        let mut rng = ChaCha8Rng::seed_from_u64(20261213);
        let mut worst: f64 = 0.0;
        for case in 0..30 {
            let (system, trajectory, m) = random_case(&mut rng);
            let mut model = random_model(&mut rng);
            if case % 2 == 1 {
                model.calibration = Some(random_calibration(&mut rng));
            }
            // A random surface normal within 60° of the local vertical.
            let pose = trajectory.interpolate(m.time).unwrap();
            let g = pose.position;
            let enu_to_ecef = r_ecef_enu(g.lat, g.lon).m.transpose();
            let tilt: f64 = rng.random_range(0.0f64..60.0).to_radians();
            let az: f64 = rng.random_range(0.0..core::f64::consts::TAU);
            let n = enu_to_ecef * Vector3::new(tilt.sin() * az.cos(), tilt.sin() * az.sin(), tilt.cos());
            let normal = if case % 3 == 0 {
                SurfaceNormal::Vertical
            } else {
                SurfaceNormal::Given(n)
            };
            let c = monte_carlo(&system, &model, &trajectory, &m, normal, 4000, 1000 + case).unwrap();
            let rel = c.relative_difference();
            worst = worst.max(c.worst_relative_difference());
            assert!(
                c.worst_relative_difference() < 0.05,
                "case {case}: σ empirical {:?} propagated {:?} ({rel:?})",
                c.sigma_empirical(),
                c.sigma_propagated()
            );
            let (re, rp) = (
                McComparison::correlations(&c.empirical),
                McComparison::correlations(&c.propagated),
            );
            for k in 0..3 {
                assert!(
                    (re[k] - rp[k]).abs() < 0.07,
                    "case {case}: correlations {re:?} vs {rp:?}"
                );
            }
            // The sample mean is within 4 standard errors of the nominal point (no bias at first order).
            for k in 0..3 {
                let se = c.empirical[(k, k)].sqrt() / (c.samples as f64).sqrt();
                assert!(c.mean[k].abs() < 4.0 * se + 1e-6, "case {case}: mean {:?}", c.mean);
            }
        }
        println!("worst |σ_MC/σ_propagated − 1| over 30 random configurations × 3 axes: {worst:.4}");
    }

    /// Each random input alone, on one configuration, within 5 % (locates a wrong column).
    #[test]
    fn each_source_alone_agrees() {
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        let (system, trajectory, m) = random_case(&mut rng);
        let full = random_model(&mut rng);
        let mut alone: Vec<(&str, UncertaintyModel)> = Vec::new();
        let z = UncertaintyModel {
            footprint: Footprint {
                beam_divergence: 0.0,
                ..full.footprint
            },
            ..Default::default()
        };
        use Source::*;
        for (name, sources) in [
            ("gnss", &[GnssNorth, GnssEast, GnssDown][..]),
            ("ins", &[InsRoll, InsPitch, InsHeading]),
            ("scan", &[ScanAngle]),
            ("boresight", &[BoresightRoll, BoresightPitch, BoresightYaw]),
            ("time", &[Time]),
            (
                "levers",
                &[
                    LeverArmScannerX,
                    LeverArmScannerY,
                    LeverArmScannerZ,
                    LeverArmAntennaX,
                    LeverArmAntennaY,
                    LeverArmAntennaZ,
                ],
            ),
        ] {
            let mut model = z.clone();
            for s in sources {
                model.sigma[*s] = full.sigma[*s];
            }
            alone.push((name, model));
        }
        for (name, model) in alone {
            let c = monte_carlo(&system, &model, &trajectory, &m, SurfaceNormal::None, 4000, 5).unwrap();
            // Single sources can leave one axis (nearly) without variance: compare the total.
            let (e, p) = (c.empirical.trace().sqrt(), c.propagated.trace().sqrt());
            assert!((e / p - 1.0).abs() < 0.05, "{name}: {e} vs {p}");
        }
    }
}
