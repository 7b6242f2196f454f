//! The time offset under epoch-to-epoch INS attitude noise. Its derivative is the trajectory's
//! rate times the lever; taken from the segment a point lies in, that rate carries the derivative of
//! the noise (0.002° at 200 Hz: 0.6°/s), which is correlated with the noise of the point itself, and
//! the adjustment is biased (errors in variables), most for a polygon scanner, whose lines all
//! sweep the same way. The rate over ±0.05 s between other epochs (`Trajectory::rate_over`) is
//! free of it (docs/calibration.md, *The time offset's derivative*). The test compares the same
//! survey with and without the attitude noise: the noise may move the time offset only by its σ,
//! and may not make it look better determined.

mod common;

use alscal_model::prelude::*;
use alscal_sim::scenario::{NoiseConfig, ScanPattern};

/// The survey of the test, with or without the 200 Hz attitude noise (same seed: the same flight,
/// scene and other noise).
fn time_offset_estimate(attitude_noise: bool) -> (f64, f64) {
    // White noise only (the σ then need no navigation model); the attitude scatter of a
    // navigation-grade INS at 200 Hz.
    let mut s = common::small_design(
        5,
        ScanPattern::Polygon,
        NoiseConfig {
            gnss_position: [0.01, 0.01, 0.015],
            ins_attitude: if attitude_noise {
                [0.002, 0.002, 0.004]
            } else {
                [0.0; 3]
            },
            range: 0.015,
            scan_angle: 0.001,
            ..Default::default()
        },
    );
    let (truth, _, cal) = common::simulate_and_calibrate(
        &mut s,
        &[
            (Param::BoresightRoll, 0.2),
            (Param::BoresightPitch, -0.15),
            (Param::BoresightYaw, 0.25),
            (Param::LeverArmScannerX, 0.05),
            (Param::RangeBias, 0.05),
            (Param::TimeOffset, 0.0005),
        ],
        "boresight,lever_arm_scanner.x,range_bias,time_offset",
    );
    println!("attitude noise {attitude_noise}:");
    for e in &cal.estimates {
        let t = common::truth_of(e, &truth);
        println!(
            "  {:45} {:+.6} ± {:.6} (truth {t:+.6}, {:+.2}σ)",
            e.name,
            e.estimate,
            e.sigma,
            (e.estimate - t) / e.sigma
        );
    }
    let to = cal.estimates.iter().find(|e| e.name == "time_offset").unwrap();
    (to.estimate, to.sigma)
}

#[test]
fn white_attitude_noise_does_not_bias_the_time_offset_under_a_polygon_scanner() {
    // The same survey without the attitude noise is the reference: the noise may move the time
    // offset only by its σ, and may not make it look better determined than without it (with the
    // rate of the point's own segment as the derivative, the noise's rate inflates the time
    // offset's column: σ 0.06 ms against 0.41 ms, estimate 2.80 ms against 1.87 ms;
    // docs/validation/calibration.md, *The time offset is not biased by the attitude noise*).
    // (Against the truth, 0.5 ms, this small design puts both about 3.4σ high: its σ are optimistic
    // with or without the attitude noise; docs/calibration.md, Limits.)
    let (with, sigma_with) = time_offset_estimate(true);
    let (without, sigma_without) = time_offset_estimate(false);
    println!(
        "time offset {with:.6} ± {sigma_with:.6} s with attitude noise, {without:.6} ± {sigma_without:.6} s without"
    );
    assert!(
        sigma_with >= 0.5 * sigma_without,
        "σ {sigma_with} against {sigma_without}"
    );
    assert!((with - without).abs() <= 3.0 * sigma_with, "{with} against {without}");
}
