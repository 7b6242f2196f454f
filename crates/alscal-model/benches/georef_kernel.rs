//! Criterion benchmark of the georeferencing kernel: trajectory interpolation plus the full
//! multi-sensor equation with every error non-zero, over 1 million sorted pulses, on all cores.
use alscal_model::prelude::*;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rayon::prelude::*;

fn setup() -> (Trajectory, Georeferencer, Vec<Measurement>) {
    let samples: Vec<_> = (0..=2000)
        .map(|i| {
            let t = i as f64 * 0.005;
            TrajectorySample {
                time: t,
                lat: (37.0f64).to_radians() + t * 1e-5,
                lon: (-119.0f64).to_radians(),
                height: 1000.0 + (t * 3.0).sin(),
                roll: 0.01 * (t * 2.0).sin(),
                pitch: 0.02,
                heading: 0.3,
            }
        })
        .collect();
    let trajectory = Trajectory::new(samples).unwrap();
    let system = SystemModel {
        errors: ErrorParams::typical(),
        lever_arm_scanner: Vector::new(0.1, 0.2, 0.3),
        ..Default::default()
    };
    let geo = Georeferencer::new(&system);
    let n = 1_000_000;
    let measurements = (0..n)
        .map(|i| {
            let t = 0.001 + i as f64 * (9.99 / n as f64);
            Measurement {
                time: t,
                range: 1000.0 + (i % 100) as f64,
                scan_angle: ((i % 200) as f64 - 100.0) * 0.005,
                along_angle: 0.0,
            }
        })
        .collect();
    (trajectory, geo, measurements)
}

fn bench(c: &mut Criterion) {
    let (trajectory, geo, measurements) = setup();
    let mut out = vec![[0.0f64; 3]; measurements.len()];
    let mut g = c.benchmark_group("georef_kernel");
    g.throughput(Throughput::Elements(measurements.len() as u64));
    g.sample_size(20);
    g.bench_function("parallel_1M", |b| {
        b.iter(|| {
            out.par_chunks_mut(8192)
                .zip(measurements.par_chunks(8192))
                .for_each(|(o, m)| {
                    let mut hint = 0;
                    for (o, m) in o.iter_mut().zip(m) {
                        *o = geo.point_hinted(&trajectory, m, &mut hint).unwrap().to_array();
                    }
                })
        })
    });
    g.bench_function("single_thread_1M", |b| {
        b.iter(|| {
            let mut hint = 0;
            for (o, m) in out.iter_mut().zip(&measurements) {
                *o = geo.point_hinted(&trajectory, m, &mut hint).unwrap().to_array();
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
