//! Criterion benchmark of the sensitivity kernel: for every one of the 21 parameter components,
//! the exact displacement (perturbed equation) and the first-order one (analytic Jacobian), in
//! east/north/up, accumulated into the survey statistics, over 1 million pulses of a nominal strip
//! (1000 m, ±30°), on all cores; and the analytic Jacobian alone. The target is 2 million points
//! per second on 2 cores (docs/validation/performance.md); criterion prints the throughput in
//! elements (points) per second.
use alscal_design::NominalStrip;
use alscal_model::prelude::*;
use alscal_sensitivity::analysis::SensitivityAnalysis;
use alscal_sensitivity::budget::ErrorBudget;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn bench(c: &mut Criterion) {
    let strip = NominalStrip {
        length: 600.0,
        ..Default::default()
    };
    let mut system = SystemModel {
        lever_arm_scanner: Vector::new(0.2, -0.1, 0.4),
        ..Default::default()
    };
    system.errors[Param::BoresightRoll] = 0.01;
    let trajectory = strip.trajectory().unwrap();
    let measurements = strip.measurements(&system, &trajectory).unwrap();
    let measurements = &measurements[..1_000_000.min(measurements.len())];
    let strips: Vec<u32> = (0..measurements.len()).map(|i| (i / 250_000) as u32).collect();
    let budget = ErrorBudget::seed();
    let mut g = c.benchmark_group("sensitivity_kernel");
    g.throughput(Throughput::Elements(measurements.len() as u64));
    g.sample_size(10);
    g.bench_function("all_components_1M_points", |b| {
        b.iter(|| {
            let mut a = SensitivityAnalysis::new(&system, &budget, &trajectory);
            for (ms, ss) in measurements.chunks(1 << 16).zip(strips.chunks(1 << 16)) {
                a.add_chunk(ms, Some(ss), None).unwrap();
            }
            a.finish().unwrap()
        })
    });
    // The analytic Jacobian alone (3 × 21 per pulse), as calibration's Gauss-Newton uses it.
    let kernel = alscal_sensitivity::kernel::DisplacementKernel::new(&system, &budget, &trajectory);
    g.bench_function("jacobian_21_columns_1M_points", |b| {
        b.iter(|| {
            use rayon::prelude::*;
            measurements
                .par_chunks(4096)
                .map(|ms| {
                    let mut hint = 0;
                    let mut acc = 0.0;
                    for m in ms {
                        let j = kernel.jacobian(m, &mut hint).unwrap();
                        acc += j.columns[(2, 0)];
                    }
                    acc
                })
                .sum::<f64>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
