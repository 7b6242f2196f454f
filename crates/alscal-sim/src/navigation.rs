//! The navigation solution as the GNSS/INS would record it, built from the truth so that the
//! model's parameters (docs/model.md section 4) undo its systematic errors exactly.
//!
//! # The inversion
//!
//! With `M = R_GW(p_T) R_NG^T` the true body → ECEF rotation at the true IMU position `p_T`, the
//! model with the constant errors maps the recorded position `t_R` and attitude `R_NG^R` to
//!
//! ```text
//! P = t_R + R_GW(t_R) Δ_NED + R_GW(t_R) ΔR_NG R_NG^R (R_LN* d ρ* + a_L* − a_G*)
//! ```
//!
//! and the truth is `P = p_T + M (a_L* + R_LN* d ρ*)`. They agree for every beam when
//!
//! ```text
//! R_NG^R = ΔR_NG⁻¹ R_GW(t_R)ᵀ M                   (the INS attitude error undone by ins_attitude)
//! t_R    = p_T + M a_G* − R_GW(t_R) Δ_NED          (GNSS bias and antenna lever arm undone)
//! ```
//!
//! with `a_G* = a_G + Δa_G` (`a_G` applied only for an antenna-referenced trajectory: docs/model.md
//! section 4). The second equation is solved by fixed-point iteration (`R_GW` changes by
//! 1.6·10⁻⁸ rad per 10 cm: three rounds reach 10⁻¹⁵ m). The clock offset is a time-scale
//! difference: the trajectory is on the true time scale and the scanner stamps a pulse emitted at
//! `t` with `t − δt`, so the model's `t + δt` finds the right epoch.
//!
//! The time-varying errors enter the same way with `ΔR_NG → ΔR_NG · D(t)` (INS drift `D`) and
//! `Δ_NED → Δ_NED + b_k` (GNSS bias of strip `k`); noise is added on top: GNSS position noise
//! (white plus a first-order Gauss–Markov part continuous over the flight) drawn at GNSS epochs and
//! linearly interpolated, white INS attitude noise on roll, pitch and heading at each INS epoch,
//! and a Gauss–Markov tilt of the local level (`ΔR_NG → ΔR_NG · D(t) · G(t)`). None of it is
//! undone by the constant parameters of `truth.toml`.
//!
//! Two trajectories result:
//! - **recorded** (`trajectory.sbet`, `trajectory.csv`): at the INS rate, with every error and
//!   noise; with `position_source = "gnss"` its positions are the GNSS epochs' positions linearly
//!   interpolated (the interpolation error of the seed's section 2.2);
//! - **truth-rate navigation** (`trajectory_truth.csv`): the same inversion at every truth epoch
//!   with the constant errors only. Between its epochs the model's interpolation (linear position,
//!   slerp attitude) equals the truth's own, because the inversion is a fixed rotation per epoch
//!   that slerp carries through; so this trajectory, the measurements and `truth.toml` reproduce
//!   the true points exactly (the 1 mm consistency).

use crate::scenario::{DriftModel, PositionSource, Scenario};
use alscal_model::frames::{Ecef, Vector};
use alscal_model::geodesy::{ecef_to_geodetic, geodetic_to_ecef, r_gw, wrap_pi, Geodetic};
use alscal_model::params::{ErrorParams, Param};
use alscal_model::rotation::RollPitchYaw;
use alscal_model::trajectory::{Trajectory, TrajectorySample};
use nalgebra::{Matrix3, Vector3};
use rand::Rng;
use rand_distr::StandardNormal;

/// Systematic state of the navigation errors at one epoch.
#[derive(Copy, Clone, Debug)]
pub struct NavErrors {
    /// `ΔR_NG` (including any drift): NED → NED.
    pub dr_ng: Matrix3<f64>,
    /// `Δ_NED` (including any strip bias), metres.
    pub gnss_bias: Vector3<f64>,
}

/// The navigation-frame sample for a truth sample: position and attitude that the model with
/// `errors` and the antenna lever arm `a_g` (body frame, `a_G*`) maps back to the truth.
pub fn invert_sample(truth: &TrajectorySample, a_g: &Vector3<f64>, errors: &NavErrors) -> TrajectorySample {
    let g = Geodetic::new(truth.lat, truth.lon, truth.height);
    let p_t = geodetic_to_ecef(&g).v;
    let m = r_gw(truth.lat, truth.lon).m * truth.attitude().matrix();
    let base = p_t + m * a_g;
    let mut t_r = base - r_gw(truth.lat, truth.lon).m * errors.gnss_bias;
    let mut gr = ecef_to_geodetic(&Vector::<Ecef>::from_raw(t_r));
    for _ in 0..3 {
        t_r = base - r_gw(gr.lat, gr.lon).m * errors.gnss_bias;
        gr = ecef_to_geodetic(&Vector::<Ecef>::from_raw(t_r));
    }
    let r_ng = errors.dr_ng.transpose() * r_gw(gr.lat, gr.lon).m.transpose() * m;
    let a = RollPitchYaw::from_matrix(&r_ng);
    TrajectorySample {
        time: truth.time,
        lat: gr.lat,
        lon: gr.lon,
        height: gr.height,
        roll: a.roll,
        pitch: a.pitch,
        heading: a.yaw,
    }
}

/// The constant-error part of the navigation errors.
pub fn constant_errors(errors: &ErrorParams) -> NavErrors {
    let [dn, de, dd] = errors.si3(Param::InsAttitudeN);
    NavErrors {
        dr_ng: RollPitchYaw::new(dn, de, dd).matrix(),
        gnss_bias: Vector3::from(errors.si3(Param::GnssBiasN)),
    }
}

/// The recorded navigation solution and what went into it.
pub struct Navigation {
    /// The recorded trajectory at the INS rate.
    pub recorded: Trajectory,
    /// The truth-rate navigation trajectory with the constant errors only (for the consistency check).
    pub truth_rate: Option<Vec<TrajectorySample>>,
    /// The GNSS bias drawn for each strip (north, east, down, metres).
    pub strip_gnss_bias: Vec<[f64; 3]>,
    /// The time-varying navigation errors (drift, strip biases, noise) as deviations of the
    /// model's parameters, sampled at 10 Hz or the INS rate if lower.
    pub varying: Vec<VaryingErrors>,
}

/// The navigation errors beyond the constant ones at one epoch, as the parameters that would undo
/// them (so that `truth.toml`'s value plus a mean of these is the constant error the flight had).
#[derive(Copy, Clone, Debug)]
pub struct VaryingErrors {
    /// Time, s.
    pub time: f64,
    /// `ins_attitude` deviation about north, east, down, radians (small angles).
    pub ins_attitude: [f64; 3],
    /// `gnss_bias_ned` deviation north, east, down, metres.
    pub gnss_bias: [f64; 3],
}

/// The antenna lever arm `a_G*` that the model applies: `Δa_G`, plus the nominal `a_G` for an
/// antenna-referenced trajectory.
pub fn applied_antenna_arm(scenario: &Scenario, errors: &ErrorParams) -> Vector3<f64> {
    let d = Vector3::from(errors.si3(Param::LeverArmAntennaX));
    match scenario.system.reference {
        crate::scenario::Reference::Imu => d,
        crate::scenario::Reference::Antenna => Vector3::from(scenario.system.lever_arm_antenna) + d,
    }
}

/// Builds the recorded navigation solution from the truth. `strip_starts` are the times the
/// segments of the strips begin (the flight's start, then the middle of each turn): the
/// time-varying errors restart there, so each strip is flown under one GNSS bias and one drift run.
pub fn record(
    scenario: &Scenario,
    truth: &Trajectory,
    strip_starts: &[f64],
    rng: &mut impl Rng,
) -> Result<Navigation, alscal_model::ModelError> {
    let errors = &scenario.errors.0;
    let a_g = applied_antenna_arm(scenario, errors);
    let constant = constant_errors(errors);
    let nav = &scenario.navigation;
    let tv = &scenario.time_varying;
    let noise = &scenario.noise;
    let (t_start, t_end) = truth.span();

    let truth_rate = scenario.output.truth_trajectory.then(|| {
        truth
            .samples()
            .iter()
            .map(|s| invert_sample(s, &a_g, &constant))
            .collect()
    });

    // Per-strip GNSS biases.
    let strip_gnss_bias: Vec<[f64; 3]> = strip_starts
        .iter()
        .map(|_| {
            let mut b = [0.0; 3];
            for (k, v) in b.iter_mut().enumerate() {
                let w: f64 = rng.sample(StandardNormal);
                *v = if tv.gnss_bias_per_strip[k] > 0.0 {
                    tv.gnss_bias_per_strip[k] * w
                } else {
                    0.0
                };
            }
            b
        })
        .collect();
    let segment = |t: f64| -> usize { strip_starts.partition_point(|s| *s <= t).saturating_sub(1) };

    // GNSS position noise at GNSS epochs (NED metres).
    let n_gnss = ((t_end - t_start) * nav.gnss_rate).floor() as usize + 2;
    let gnss_noise: Vec<[f64; 3]> = (0..n_gnss)
        .map(|_| {
            let mut v = [0.0; 3];
            for (k, x) in v.iter_mut().enumerate() {
                *x = noise.gnss_position[k] * rng.sample::<f64, _>(StandardNormal);
            }
            v
        })
        .collect();
    // The time-correlated GNSS error (first-order Gauss–Markov, continuous over the flight),
    // sampled at the same epochs and added to the white part.
    let mut gnss_noise = gnss_noise;
    if noise.gnss_position_correlated.iter().any(|s| *s > 0.0) {
        let a = (-1.0 / (nav.gnss_rate * noise.gnss_correlation_time)).exp();
        let q = (1.0 - a * a).sqrt();
        let sigma = noise.gnss_position_correlated;
        let mut x = [0.0f64; 3];
        for (j, v) in gnss_noise.iter_mut().enumerate() {
            for k in 0..3 {
                let w: f64 = rng.sample(StandardNormal);
                x[k] = if j == 0 {
                    sigma[k] * w
                } else {
                    a * x[k] + sigma[k] * q * w
                };
                v[k] += x[k];
            }
        }
    }
    let noise_at = |t: f64| -> Vector3<f64> {
        let x = (t - t_start) * nav.gnss_rate;
        let i = (x.floor() as usize).min(n_gnss - 2);
        let f = x - i as f64;
        let (a, b) = (gnss_noise[i], gnss_noise[i + 1]);
        Vector3::new(
            a[0] + f * (b[0] - a[0]),
            a[1] + f * (b[1] - a[1]),
            a[2] + f * (b[2] - a[2]),
        )
    };

    // INS epochs.
    let n_ins = ((t_end - t_start) * nav.ins_rate).floor() as usize + 1;
    let dt_ins = 1.0 / nav.ins_rate;
    let drift_sigma: [f64; 3] = tv.ins_drift_sigma.map(|d| d.to_radians());
    let drift_rate: [f64; 3] = tv.ins_drift_rate.map(|d| d.to_radians() / 3600.0);
    let mut drift = [0.0f64; 3];
    let mut current_segment = usize::MAX;
    let gm_a = (-dt_ins / tv.ins_drift_tau).exp();
    let att_sigma: [f64; 3] = noise.ins_attitude.map(|d| d.to_radians());
    // The time-correlated INS attitude error: a tilt of the local level about N, E, D
    // (first-order Gauss–Markov, continuous over the flight, as `ΔR_NG`).
    let att_corr: [f64; 3] = noise.ins_attitude_correlated.map(|d| d.to_radians());
    let att_corr_on = att_corr.iter().any(|s| *s > 0.0);
    let att_a = if att_corr_on {
        (-dt_ins / noise.ins_correlation_time).exp()
    } else {
        0.0
    };
    let mut att_x = [0.0f64; 3];
    let mut hint = 0;
    let mut out = Vec::with_capacity(n_ins);
    let varying_step = ((nav.ins_rate / 10.0).round() as usize).max(1);
    let mut varying = Vec::with_capacity(n_ins / varying_step + 1);
    for j in 0..n_ins {
        let t = (t_start + j as f64 * dt_ins).min(t_end);
        let seg = segment(t);
        let t_seg = strip_starts.get(seg).copied().unwrap_or(t_start);
        if seg != current_segment {
            current_segment = seg;
            drift = match tv.ins_drift {
                DriftModel::GaussMarkov => {
                    let mut d = [0.0; 3];
                    for k in 0..3 {
                        d[k] = drift_sigma[k] * rng.sample::<f64, _>(StandardNormal);
                    }
                    d
                }
                _ => [0.0; 3],
            };
        } else {
            match tv.ins_drift {
                DriftModel::RandomWalk => {
                    for k in 0..3 {
                        // σ per √hour → per step: σ √(dt / 3600 s).
                        drift[k] += drift_sigma[k] * (dt_ins / 3600.0).sqrt() * rng.sample::<f64, _>(StandardNormal);
                    }
                }
                DriftModel::GaussMarkov => {
                    for k in 0..3 {
                        drift[k] = gm_a * drift[k]
                            + drift_sigma[k] * (1.0 - gm_a * gm_a).sqrt() * rng.sample::<f64, _>(StandardNormal);
                    }
                }
                _ => {}
            }
        }
        let d = match tv.ins_drift {
            DriftModel::None => [0.0; 3],
            DriftModel::Linear => {
                let el = (t - t_seg).max(0.0);
                [drift_rate[0] * el, drift_rate[1] * el, drift_rate[2] * el]
            }
            _ => drift,
        };
        let sb = strip_gnss_bias.get(seg).copied().unwrap_or([0.0; 3]);
        let mut dr_ng = constant.dr_ng * RollPitchYaw::new(d[0], d[1], d[2]).matrix();
        if att_corr_on {
            let q = (1.0 - att_a * att_a).sqrt();
            for k in 0..3 {
                let w: f64 = rng.sample(StandardNormal);
                att_x[k] = if j == 0 {
                    att_corr[k] * w
                } else {
                    att_a * att_x[k] + att_corr[k] * q * w
                };
            }
            dr_ng *= RollPitchYaw::new(att_x[0], att_x[1], att_x[2]).matrix();
        }
        let gnss_dev = Vector3::from(sb) - noise_at(t);
        if j % varying_step == 0 {
            let g = if att_corr_on { att_x } else { [0.0; 3] };
            varying.push(VaryingErrors {
                time: t,
                ins_attitude: [d[0] + g[0], d[1] + g[1], d[2] + g[2]],
                gnss_bias: [gnss_dev.x, gnss_dev.y, gnss_dev.z],
            });
        }
        let e = NavErrors {
            dr_ng,
            gnss_bias: constant.gnss_bias + gnss_dev,
        };
        let pose = truth.interpolate_hinted(t, &mut hint)?;
        let a = RollPitchYaw::from_matrix(&pose.attitude.m);
        let truth_sample = TrajectorySample {
            time: t,
            lat: pose.position.lat,
            lon: pose.position.lon,
            height: pose.position.height,
            roll: a.roll,
            pitch: a.pitch,
            heading: a.yaw,
        };
        let mut s = invert_sample(&truth_sample, &a_g, &e);
        s.roll += att_sigma[0] * rng.sample::<f64, _>(StandardNormal);
        s.pitch += att_sigma[1] * rng.sample::<f64, _>(StandardNormal);
        s.heading = wrap_pi(s.heading + att_sigma[2] * rng.sample::<f64, _>(StandardNormal));
        out.push(s);
    }
    if nav.position_source == PositionSource::Gnss {
        // Replace positions by those at GNSS epochs, linearly interpolated (seed section 2.2).
        let gnss_times: Vec<f64> = (0..n_gnss)
            .map(|k| t_start + k as f64 / nav.gnss_rate)
            .take_while(|t| *t <= t_end)
            .collect();
        let recorded_at_ins = Trajectory::new(out.clone())?;
        let mut h = 0;
        let gpos: Vec<TrajectorySample> = gnss_times
            .iter()
            .map(|&t| recorded_at_ins.interpolate_hinted(t, &mut h).map(|p| (t, p)))
            .map(|r| {
                r.map(|(t, p)| TrajectorySample {
                    time: t,
                    lat: p.position.lat,
                    lon: p.position.lon,
                    height: p.position.height,
                    ..Default::default()
                })
            })
            .collect::<Result<_, _>>()?;
        if gpos.len() >= 2 {
            let gtraj = Trajectory::new(gpos)?;
            let (g0, g1) = gtraj.span();
            let mut h = 0;
            for s in out.iter_mut() {
                let t = s.time.clamp(g0, g1);
                let p = gtraj.interpolate_hinted(t, &mut h)?;
                s.lat = p.position.lat;
                s.lon = p.position.lon;
                s.height = p.position.height;
            }
        }
    }
    Ok(Navigation {
        recorded: Trajectory::new(out)?,
        truth_rate,
        strip_gnss_bias,
        varying,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use alscal_model::frames::Body;
    use alscal_model::georef::Georeferencer;
    use alscal_model::system::{SystemModel, TrajectoryReference};

    #[test]
    fn inverted_sample_maps_back_to_the_truth_through_the_model() {
        // Every error parameter non-zero (large values, to expose any first-order shortcut).
        let mut errors = ErrorParams::zero();
        for (i, p) in Param::ALL.iter().enumerate() {
            errors[*p] = 0.01 * (i as f64 + 1.0) * if i % 2 == 0 { 1.0 } else { -1.0 };
        }
        errors[Param::BoresightRoll] = 0.3;
        errors[Param::InsAttitudeD] = 0.2;
        errors[Param::GnssBiasD] = 0.5;
        errors[Param::TimeOffset] = 0.0; // the time offset is a time-scale shift, tested in the simulation
        for reference in [TrajectoryReference::Imu, TrajectoryReference::Antenna] {
            let system = SystemModel {
                reference,
                lever_arm_scanner: Vector::<Body>::new(0.2, -0.1, 0.4),
                lever_arm_antenna: Vector::<Body>::new(-1.0, 0.1, -1.5),
                mounting: RollPitchYaw::from_degrees(0.5, -0.3, 1.0),
                errors,
            };
            let truth = TrajectorySample {
                time: 10.0,
                lat: 0.8,
                lon: 0.15,
                height: 900.0,
                roll: 0.05,
                pitch: 0.03,
                heading: 2.5,
            };
            let mut scenario = Scenario::default();
            scenario.system.reference = match reference {
                TrajectoryReference::Imu => crate::scenario::Reference::Imu,
                TrajectoryReference::Antenna => crate::scenario::Reference::Antenna,
            };
            scenario.system.lever_arm_antenna = system.lever_arm_antenna.to_array();
            let a_g = applied_antenna_arm(&scenario, &errors);
            let rec = invert_sample(&truth, &a_g, &constant_errors(&errors));
            let rec2 = TrajectorySample { time: 11.0, ..rec };
            let traj = Trajectory::new(vec![rec, rec2]).unwrap();
            let georef = Georeferencer::new(&system);
            // The truth, computed independently from the physical installation.
            let m = r_gw(truth.lat, truth.lon).m * truth.attitude().matrix();
            let p_t = geodetic_to_ecef(&Geodetic::new(truth.lat, truth.lon, truth.height)).v;
            let a_l = system.lever_arm_scanner.v + Vector3::from(errors.si3(Param::LeverArmScannerX));
            let [br, bp, by] = errors.si3(Param::BoresightRoll);
            let r_ln = RollPitchYaw::new(br, bp, by).matrix() * system.mounting.matrix();
            for &(rho_true, alpha_true) in &[(800.0, 0.0), (1200.0, 0.5), (3000.0, -1.0)] {
                let eps = errors.si(Param::ScanPlaneTilt);
                let d = Vector3::new(
                    f64::cos(alpha_true) * eps.sin(),
                    f64::sin(alpha_true),
                    f64::cos(alpha_true) * eps.cos(),
                );
                let p_true = p_t + m * (a_l + r_ln * d * rho_true);
                let rho = (rho_true - errors.si(Param::RangeBias)) / (1.0 + errors.si(Param::RangeScalePpm));
                let alpha =
                    (alpha_true - errors.si(Param::ScanAngleOffset)) / (1.0 + errors.si(Param::ScanAngleScalePpm));
                let p = georef
                    .point(
                        &traj,
                        &alscal_model::georef::Measurement {
                            time: 10.0,
                            range: rho,
                            scan_angle: alpha,
                            along_angle: 0.0,
                        },
                    )
                    .unwrap();
                let err = (p.v - p_true).norm();
                // Exact inversion: only rounding remains (µm would already reveal a wrong term).
                assert!(err < 1e-6, "{reference:?}: {err} m");
            }
        }
    }
}
