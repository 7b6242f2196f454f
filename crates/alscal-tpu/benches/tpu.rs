//! Criterion benchmark of the per-point propagation: 1 million pulses of a 200 Hz trajectory
//! (1000 m above ground, 60 m/s, ±30° scan) with every random input of the model non-zero
//! (GNSS, INS Euler angles, range + ppm, scan angle, boresight, both lever arms, time, the
//! footprint with the vertical normal, and a 4-parameter calibration covariance), on all cores
//! (rayon). The target: 2 million points per second on a 2-core machine
//! (docs/validation/performance.md); criterion prints the throughput in elements (points) per
//! second. A second case adds PCA normals (k-d tree, 12 neighbours) for 200 000 points.
use alscal_model::prelude::*;
use alscal_tpu::calibration::CalibrationCovariance;
use alscal_tpu::{normals, Propagator, SurfaceNormal, UncertaintyModel};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::DMatrix;
use std::path::Path;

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

fn bench(c: &mut Criterion) {
    let (system, trajectory, measurements, model) = setup();
    let prop = Propagator::new(&system, model);
    let mut out = Vec::new();
    let mut g = c.benchmark_group("tpu");
    g.sample_size(10);
    g.throughput(Throughput::Elements(measurements.len() as u64));
    g.bench_function("propagate_1M_points_vertical_normal", |b| {
        b.iter(|| {
            prop.batch(&trajectory, &measurements, None, SurfaceNormal::Vertical, &mut out)
                .unwrap();
            out.len()
        })
    });
    let few = &measurements[..200_000];
    g.throughput(Throughput::Elements(few.len() as u64));
    g.bench_function("pca_normals_and_propagate_200k_points", |b| {
        b.iter(|| {
            let geo = prop.georeferencer();
            let pts: Vec<_> = few.iter().map(|m| geo.point(&trajectory, m).unwrap().v).collect();
            let ns: Vec<SurfaceNormal> = normals::pca_normals(&pts, 12)
                .into_iter()
                .map(|n| n.map(SurfaceNormal::Given).unwrap_or(SurfaceNormal::Vertical))
                .collect();
            prop.batch(&trajectory, few, Some(&ns), SurfaceNormal::Vertical, &mut out)
                .unwrap();
            out.len()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
