//! A Palmer (conical) scanner: each pulse has an along-track angle β, and the scan-angle offset
//! turns the beam about the scanner's x axis before `R_y(ε + β)` while boresight roll turns it
//! after; they differ by about `Δα·β` about the scanner's z axis, so they are not one parameter
//! there (docs/model.md section 7 needs β = 0; its "The along-track angle"). Merged, the
//! difference would put roll − offset 15σ (0.0006°) off here and bias the cross-track lever arm by
//! 3.5σ on a Palmer version of the default scenario; kept apart, both are within 3σ.

mod common;

use alscal_model::prelude::*;
use alscal_sim::scenario::{NoiseConfig, ScanPattern};

#[test]
fn palmer_scan_angle_offset_is_estimated_apart_from_boresight_roll() {
    // Range noise only (5 mm): the test is of the model, so nothing but a wrong identity may move
    // the estimates by more than a few of their (then small) σ. (With navigation noise the σ of a
    // design this small are optimistic for other reasons: docs/calibration.md, Limits.)
    let mut s = common::small_design(
        3,
        ScanPattern::Palmer,
        NoiseConfig {
            range: 0.005,
            ..Default::default()
        },
    );
    let (truth, survey, cal) =
        common::simulate_and_calibrate(&mut s, common::SCAN_AXIS_TRUTH, common::SCAN_AXIS_PARAMS);
    assert!(survey.has_along_track_angles());
    let has = |i: usize, p: Param| cal.estimates[i].members.iter().any(|(n, _)| *n == p);
    let n = cal.estimates.len();
    let value = |i: usize| common::truth_of(&cal.estimates[i], &truth);
    for (i, e) in cal.estimates.iter().enumerate() {
        let dev = e.estimate - value(i);
        println!(
            "{:40} {:+.6} ± {:.6} (truth {:+.6}, {:+.2}σ)",
            e.name,
            e.estimate,
            e.sigma,
            value(i),
            dev / e.sigma
        );
        // 3σ: a 0.3 % chance per estimate when σ is right.
        assert!(dev.abs() <= 3.0 * e.sigma, "{} off by {:.2}σ", e.name, dev / e.sigma);
    }
    // Two unknowns, not one combination.
    assert!(!(0..n).any(|i| has(i, Param::BoresightRoll) && has(i, Param::ScanAngleOffset)));
    let roll = (0..n).find(|&i| has(i, Param::BoresightRoll)).unwrap();
    let offset = (0..n).find(|&i| has(i, Param::ScanAngleOffset)).unwrap();
    // The rotation about the scan axis (an acceptance quantity, tolerance 0.002°): roll − offset,
    // with σ from the covariance.
    let (combined, sigma) = cal.combination(&[(roll, 1.0), (offset, -1.0)]);
    let dev = combined - (value(roll) - value(offset));
    println!("roll − offset {combined:+.6} ± {sigma:.6} ({:+.2}σ)", dev / sigma);
    assert!(dev.abs() <= 3.0 * sigma && dev.abs() <= 0.002);
    // Far better determined than either alone (they are strongly correlated).
    assert!(sigma < 0.5 * cal.estimates[roll].sigma.min(cal.estimates[offset].sigma));
}
