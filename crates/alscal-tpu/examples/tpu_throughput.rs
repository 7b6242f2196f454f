//! Prints the propagation throughput (points per second, wall clock) and the CPU time per point
//! (from /proc/self/stat, so it can be read on a shared machine): `cargo run --release -p alscal-tpu
//! --example tpu_throughput`. The same workload as the criterion bench (benches/tpu.rs).
use alscal_model::prelude::*;
use alscal_tpu::calibration::CalibrationCovariance;
use alscal_tpu::{Propagator, SurfaceNormal, UncertaintyModel};
use nalgebra::DMatrix;
use std::path::Path;

fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = s.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let tick = 100.0; // USER_HZ on Linux
    let g = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (g(11) + g(12)) / tick
}

fn setup() -> (SystemModel, Trajectory, Vec<Measurement>, UncertaintyModel) {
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

fn main() {
    let (system, trajectory, measurements, model) = setup();
    let prop = Propagator::new(&system, model);
    let mut out = Vec::new();
    prop.batch(&trajectory, &measurements, None, SurfaceNormal::Vertical, &mut out)
        .unwrap();
    let reps = 5;
    let (c0, t0) = (cpu_seconds(), std::time::Instant::now());
    for _ in 0..reps {
        prop.batch(&trajectory, &measurements, None, SurfaceNormal::Vertical, &mut out)
            .unwrap();
    }
    let (wall, cpu) = (t0.elapsed().as_secs_f64(), cpu_seconds() - c0);
    let n = (reps * measurements.len()) as f64;
    println!(
        "{:.2} M points/s wall clock on {} threads; {:.0} ns CPU per point ({:.2} M points/s per fully available core)",
        n / wall / 1e6,
        rayon::current_num_threads(),
        cpu / n * 1e9,
        n / cpu / 1e6
    );
}
