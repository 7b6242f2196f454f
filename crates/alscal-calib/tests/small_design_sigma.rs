//! The cluster-robust σ on a small design (7 strips of about 12 s, 20 kHz, white GNSS, INS and
//! range noise), where planes are seen by few 2 s blocks: a plane's fit absorbs part of each
//! block's GNSS error, and with residuals at the joint fit the σ are optimistic (RMS of error/σ
//! 1.73 over these 20 estimates). With the planes' cluster jackknife (docs/calibration.md,
//! "leave-cluster-out planes") and the system unknowns' (CR3) it is 1.34: just under the 1.37 that
//! honest σ stay under with 99 % probability for 20 estimates (√(χ²₂₀,₀.₉₉/20)), with one term at
//! 3.6σ (docs/calibration.md, Limits). The bound 1.6 lies between the two, so the test guards the
//! correction without claiming that the σ are honest here.

mod common;

use alscal_sim::scenario::{NoiseConfig, ScanPattern};

fn deviations(seed: u64) -> Vec<f64> {
    let mut s = common::small_design(
        seed,
        ScanPattern::Sawtooth,
        NoiseConfig {
            gnss_position: [0.01, 0.01, 0.015],
            ins_attitude: [0.001, 0.001, 0.002],
            range: 0.015,
            scan_angle: 0.001,
            ..Default::default()
        },
    );
    let (truth, _, cal) = common::simulate_and_calibrate(&mut s, common::SCAN_AXIS_TRUTH, common::SCAN_AXIS_PARAMS);
    cal.estimates
        .iter()
        .map(|e| (e.estimate - common::truth_of(e, &truth)) / e.sigma)
        .collect()
}

#[test]
fn leave_cluster_out_planes_keep_the_sigma_of_a_small_design_near_honest() {
    let mut all = Vec::new();
    for seed in 3..7 {
        let z = deviations(seed);
        println!(
            "seed {seed}: {:?}",
            z.iter().map(|x| format!("{x:+.2}")).collect::<Vec<_>>()
        );
        all.extend(z);
    }
    let rms = (all.iter().map(|x| x * x).sum::<f64>() / all.len() as f64).sqrt();
    println!("RMS (estimate − truth)/σ over {}: {rms:.2}", all.len());
    assert!(rms <= 1.6, "{rms}");
}
