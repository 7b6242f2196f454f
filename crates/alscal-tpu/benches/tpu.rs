//! Criterion benchmark of the per-point propagation: 1 million pulses of a 200 Hz trajectory
//! (1000 m above ground, 60 m/s, ±30° scan) with every random input of the model non-zero
//! (GNSS, INS Euler angles, range + ppm, scan angle, boresight, both lever arms, time, the
//! footprint with the vertical normal, and a 4-parameter calibration covariance), on all cores
//! (rayon). The target: 2 million points per second on a 2-core machine
//! (docs/validation/performance.md); criterion prints the throughput in elements (points) per
//! second. A second case adds PCA normals (k-d tree, 12 neighbours) for 200 000 points.

mod common;

use alscal_tpu::{normals, Propagator, SurfaceNormal};
use common::setup;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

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
