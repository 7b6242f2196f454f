//! The propagation workload shared by the criterion bench (benches/tpu.rs) and the throughput
//! example (examples/tpu_throughput.rs): 1 million pulses of a 200 Hz trajectory (1000 m above
//! ground, 60 m/s, ±30° scan) with every random input of the model non-zero and a 4-parameter
//! calibration covariance.

use alscal_model::prelude::*;
use alscal_tpu::calibration::CalibrationCovariance;
use alscal_tpu::UncertaintyModel;
use nalgebra::DMatrix;
use std::path::Path;

/// The system, trajectory, measurements and uncertainty model of the workload.
pub fn setup() -> (SystemModel, Trajectory, Vec<Measurement>, UncertaintyModel) {
    let d = core::f64::consts::PI / 180.0;
    let samples: Vec<TrajectorySample> = (0..2001)
        .map(|i| {
            let t = i as f64 / 200.0;
            TrajectorySample {
                time: t,
                lat: 0.6 + 60.0 * t / 6.37e6,
                lon: 0.2,
                height: 1000.0,
                roll: 0.01 * (t * 0.7).sin(),
                pitch: 0.02,
                heading: 0.05,
            }
        })
        .collect();
    let trajectory = Trajectory::new(samples).unwrap();
    // 100 kHz over 10 s, 100 Hz zig-zag scan of ±30°.
    let measurements: Vec<Measurement> = (0..1_000_000)
        .map(|i| {
            let t = i as f64 * 1e-5;
            let phase = (t * 100.0).fract();
            let a = (if phase < 0.5 { phase } else { 1.0 - phase } * 4.0 - 1.0) * 30.0 * d;
            Measurement {
                time: t,
                range: 1000.0 / a.cos(),
                scan_angle: a,
                along_angle: 0.0,
            }
        })
        .collect();
    let system = SystemModel {
        lever_arm_scanner: Vector::new(0.2, -0.1, 0.4),
        ..Default::default()
    };
    let cal = CalibrationCovariance::new(
        vec![
            Param::BoresightRoll,
            Param::BoresightPitch,
            Param::BoresightYaw,
            Param::RangeBias,
        ],
        DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1e-6, 1e-6, 4e-6, 1e-4])),
        Path::new("bench"),
    )
    .unwrap();
    let mut model = UncertaintyModel::parse(
        "[gnss]\nnorth = 0.05\neast = 0.05\ndown = 0.1\n\
         [ins]\nroll = 0.0025\npitch = 0.0025\nheading = 0.003\n\
         [range]\nsigma = 0.02\nppm = 5.0\n[scan_angle]\nsigma = 0.001\n\
         [boresight]\nroll = 0.001\npitch = 0.001\nyaw = 0.004\n\
         [lever_arm_scanner]\nx = 0.02\ny = 0.02\nz = 0.02\n\
         [lever_arm_antenna]\nx = 0.01\ny = 0.01\nz = 0.01\n\
         [time]\nsigma = 1e-5\n[footprint]\nbeam_divergence = 0.25\n",
        Path::new("bench"),
    )
    .expect("a valid uncertainty model");
    model.calibration = Some(cal);
    (system, trajectory, measurements, model)
}
