//! The standard deviations under slow navigation errors (docs/calibration.md, "Time-correlated
//! navigation errors"), checked by Monte Carlo against simulations with known truth.
//!
//! The simulator (alscal-sim, an independent implementation of the survey) adds first-order
//! Gauss–Markov GNSS and INS errors (σ 2–3 cm and 0.0025–0.005°, τ 1200 s: the default scenario's
//! PPK-like noise) to the trajectory. The same survey is simulated with `SEEDS` different seeds and
//! calibrated each time. If the reported σ are honest, `(estimate − truth)/σ` has unit variance
//! over the seeds; with the 2 s cluster-robust σ alone (no navigation model) the slow errors'
//! correlation between strips is missed and the ratios are far larger.

mod common;

use alscal_calib::adjust::{calibrate, Settings};
use alscal_calib::ParamChoice;
use alscal_model::prelude::*;
use alscal_sim::scenario::Scenario;
use alscal_sim::scenario::{AreaConfig, BuildingsConfig, NoiseConfig};

const SEEDS: u64 = 12;
const PARAMS: &str = "boresight,scan_angle_offset,lever_arm_scanner.x,lever_arm_scanner.y,range_bias";

fn scenario(seed: u64) -> Scenario {
    let mut s = Scenario {
        seed,
        ..Scenario::default()
    };
    // The default scenario's hills; a smaller block of buildings and a smaller plan.
    s.buildings = BuildingsConfig {
        count: 80,
        area: [800.0, 800.0],
        ..BuildingsConfig::default()
    };
    s.flight.speed = 60.0;
    s.flight.height = 500.0;
    s.flight.altitudes = vec![1000.0];
    s.flight.strips = Vec::new();
    s.flight.area = AreaConfig {
        length: 800.0,
        width: 500.0,
        cross_strips: 1,
        cross_height: Some(700.0),
        ..AreaConfig::default()
    };
    s.scanner.pulse_rate = 10_000.0;
    s.noise = NoiseConfig::default_scenario();
    s.errors.0 = common::errors(&[
        (Param::BoresightRoll, 0.2),
        (Param::BoresightPitch, -0.15),
        (Param::BoresightYaw, 0.25),
        (Param::LeverArmScannerX, 0.05),
        (Param::LeverArmScannerY, -0.08),
        (Param::RangeBias, 0.05),
        (Param::ScanAngleOffset, 0.03),
    ]);
    s
}

/// `(estimate − truth)/σ` of every estimate, with and without the navigation error model.
fn ratios(seed: u64) -> (Vec<f64>, Vec<f64>) {
    let (sim, survey) = common::simulate_survey(&scenario(seed));
    let with = Settings {
        navigation: Some(sim.scenario.noise.navigation_noise()),
        ..Settings::default()
    };
    let cal = calibrate(
        &survey,
        &sim.nominal_system,
        &ParamChoice::parse(PARAMS).unwrap(),
        &[],
        &with,
    )
    .unwrap();
    // No estimate carries a navigation error here (no ins_attitude or gnss_bias_ned members), so
    // the truth is `truth.toml`'s and the whole slow error is estimation error.
    let mut honest = Vec::new();
    let mut cluster_only = Vec::new();
    for e in &cal.estimates {
        let truth: f64 = e
            .members
            .iter()
            .map(|(n, c)| c * sim.truth_system.errors[Param::from_name(n).unwrap()])
            .sum();
        let dev = e.estimate - truth;
        // The same estimate's σ without the model: the empirical (within-block) part alone is
        // sigma_cluster² minus the model's shares.
        let model: f64 = e.sigma_navigation.values().map(|s| s * s).sum();
        let empirical = (e.sigma_cluster.powi(2) - model).max(0.0).sqrt().max(e.sigma_formal);
        println!(
            "seed {seed} {:45} dev {:+.6} σ {:.6} (without the model {:.6}): {:+.2} / {:+.2}",
            e.name,
            dev,
            e.sigma,
            empirical,
            dev / e.sigma,
            dev / empirical
        );
        honest.push(dev / e.sigma);
        cluster_only.push(dev / empirical);
    }
    (honest, cluster_only)
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// RMS of `(estimate − truth)/σ` over 12 seeds × 5 estimates. The 5 estimates of one seed are
/// correlated, so count on 12 independent draws at least: the 99 % interval of √(χ²₁₂/12) is
/// [0.55, 1.53], and [0.5, 1.6] is asserted. Without the model the ratios are several times
/// larger (the 2 s blocks miss the correlation between strips), asserted above 2.
#[test]
fn sigma_with_the_navigation_model_matches_the_scatter_over_seeds() {
    let mut honest = Vec::new();
    let mut cluster_only = Vec::new();
    for seed in 0..SEEDS {
        let (h, c) = ratios(100 + seed);
        honest.extend(h);
        cluster_only.extend(c);
    }
    let (h, c) = (rms(&honest), rms(&cluster_only));
    println!("RMS (estimate − truth)/σ over {SEEDS} seeds: {h:.2} with the navigation model, {c:.2} without");
    assert!((0.5..=1.6).contains(&h), "with the navigation model: RMS {h}");
    assert!(c > 2.0, "without the model the σ should be optimistic: RMS {c}");
}
