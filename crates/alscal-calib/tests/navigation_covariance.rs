//! The standard deviations under slow navigation errors (docs/calibration.md, "Time-correlated
//! navigation errors"), checked by Monte Carlo against simulations with known truth.
//!
//! The simulator (alscal-sim, an independent implementation of the survey) adds first-order
//! Gauss–Markov GNSS and INS errors (σ 2–3 cm and 0.0025–0.005°, τ 1200 s: the default scenario's
//! PPK-like noise) to the trajectory. The same survey is simulated with `SEEDS` different seeds and
//! calibrated each time, with the navigation errors as random effects (the default with a model)
//! and by least squares with the model's sandwich σ. If the reported σ are honest,
//! `(estimate − truth)/σ` has unit variance over the seeds; with the 2 s cluster-robust σ alone
//! (no navigation model) the slow errors' correlation between strips is missed and the ratios are
//! far larger.

mod common;

use alscal_calib::ParamChoice;
use alscal_calib::{calibrate, Settings};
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

/// Per estimate of one seed: (the random-effects estimate's deviation / its σ, the least-squares
/// estimate's deviation / its σ with the model, the same / its σ without the model, the
/// random-effects deviation / the least-squares σ with the model).
fn ratios(seed: u64) -> Vec<[f64; 4]> {
    let (sim, survey) = common::simulate_survey(&scenario(seed));
    let with = Settings {
        navigation: Some(sim.scenario.noise.navigation_noise(&sim.scenario.navigation)),
        ..Settings::default()
    };
    let run = |settings: &Settings| {
        calibrate(
            &survey,
            &sim.nominal_system,
            &ParamChoice::parse(PARAMS).unwrap(),
            None,
            &[],
            settings,
        )
        .unwrap()
    };
    let gls = run(&with);
    assert!(
        gls.navigation_effects.is_some(),
        "the random effects were not estimated"
    );
    let ls = run(&Settings {
        random_effects_seconds: None,
        ..with
    });
    assert!(ls.navigation_effects.is_none());
    // No estimate carries a navigation error here (no ins_attitude or gnss_bias_ned members), so
    // the truth is `truth.toml`'s and the whole slow error is estimation error.
    let mut out = Vec::new();
    for (g, e) in gls.estimates.iter().zip(&ls.estimates) {
        assert_eq!(g.name, e.name);
        let truth: f64 = e.members.iter().map(|(n, c)| c * sim.truth_system.errors[*n]).sum();
        let (dev_g, dev) = (g.estimate - truth, e.estimate - truth);
        // The least-squares σ without the model: the empirical (within-block) part alone is
        // sigma_cluster² minus the model's shares.
        let model: f64 = e.sigma_navigation.values().map(|s| s * s).sum();
        let empirical = (e.sigma_cluster.powi(2) - model).max(0.0).sqrt().max(e.sigma_formal);
        println!(
            "seed {seed} {:45} random effects {:+.6} ± {:.6} ({:+.2}) | least squares {:+.6} ± {:.6} ({:+.2}; without the model σ {:.6}: {:+.2})",
            e.name,
            dev_g,
            g.sigma,
            dev_g / g.sigma,
            dev,
            e.sigma,
            dev / e.sigma,
            empirical,
            dev / empirical
        );
        out.push([dev_g / g.sigma, dev / e.sigma, dev / empirical, dev_g / e.sigma]);
    }
    out
}

fn rms(v: &[[f64; 4]], i: usize) -> f64 {
    (v.iter().map(|x| x[i] * x[i]).sum::<f64>() / v.len() as f64).sqrt()
}

/// RMS of `(estimate − truth)/σ` over 12 seeds × 6 estimates. The estimates of one seed are
/// correlated, so count on 12 independent draws at least: the 99 % interval of √(χ²₁₂/12) is
/// [0.55, 1.53], and [0.5, 1.6] is asserted, for the random-effects estimates (the default with a
/// navigation model) and for the least-squares ones with the model's sandwich σ. Without the model
/// the least-squares ratios are several times larger (the 2 s blocks miss the correlation between
/// strips), asserted above 2. And the random-effects estimates are closer to the truth: their
/// deviations, in units of the least-squares σ, have an RMS below 0.75 of the least-squares
/// deviations' (measured: 0.49 against 0.84, a ratio of 0.58; the RMS of 12 independent draws
/// scatters by about 1/√24 = 20 %, so 0.75 asks for a gain beyond that scatter).
#[test]
fn sigma_with_the_navigation_model_matches_the_scatter_over_seeds() {
    let mut all = Vec::new();
    for seed in 0..SEEDS {
        all.extend(ratios(100 + seed));
    }
    let (g, h, c, e) = (rms(&all, 0), rms(&all, 1), rms(&all, 2), rms(&all, 3));
    println!(
        "RMS (estimate − truth)/σ over {SEEDS} seeds: random effects {g:.2}; least squares {h:.2} with the navigation model, \
         {c:.2} without; random-effects deviations in least-squares σ {e:.2}"
    );
    assert!((0.5..=1.6).contains(&g), "random effects: RMS {g}");
    assert!(
        (0.5..=1.6).contains(&h),
        "least squares with the navigation model: RMS {h}"
    );
    assert!(c > 2.0, "without the model the σ should be optimistic: RMS {c}");
    assert!(
        e < 0.75 * h,
        "the random effects should be closer to the truth: {e} against {h}"
    );
}
