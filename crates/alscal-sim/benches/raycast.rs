//! Ray casting and the whole pulse loop over a DEM plus 1,000 buildings.
//!
//! - `cast`: `Scene::cast` alone for beams of a 60° sawtooth scan from 700 m over hills (5 m DEM)
//!   with 1,000 buildings;
//! - `pulse_loop`: `Simulation::run` (truth interpolation, true beam, first hit, the inverted
//!   measurement with noise, the nominal georeferencing of `observed.las`) on all cores, output
//!   discarded; throughput in pulses.

use alscal_sim::scenario::{NoiseConfig, Scenario};
use alscal_sim::simulate::{PulseRecord, PulseSink};
use alscal_sim::{SimError, Simulation};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector3;
use std::hint::black_box;

fn scenario() -> Scenario {
    let mut s = Scenario::default();
    s.buildings.count = 1000;
    s.buildings.area = [2400.0, 2400.0];
    s.flight.strips = vec![alscal_sim::scenario::StripSpec {
        start: [0.0, -120.0],
        end: [0.0, 120.0],
        height: None,
    }];
    s.flight.height = 700.0;
    s.scanner.pulse_rate = 1_000_000.0;
    s.scanner.scan_rate = 100.0;
    s.noise = NoiseConfig::default_scenario();
    s
}

struct Discard(u64);
impl PulseSink for Discard {
    fn write(&mut self, records: &[PulseRecord]) -> Result<(), SimError> {
        self.0 += records.len() as u64;
        Ok(())
    }
}

fn bench(c: &mut Criterion) {
    let sim = Simulation::prepare(&scenario()).unwrap();
    assert!(sim.scene.buildings.len() >= 990, "{}", sim.scene.buildings.len());
    // Beams: from a point 700 m above the scene origin, a scan line of 1,000 angles, repeated
    // along 2,000 m of track.
    let frame = sim.scene.frame;
    let mut rays = Vec::new();
    for k in 0..100 {
        let n = -1000.0 + 20.0 * k as f64;
        let o = frame.to_ecef(&Vector3::new(0.0, n, 850.0));
        for j in 0..1000 {
            let a = (-30.0 + 0.06 * j as f64).to_radians();
            let d = frame.r.transpose() * Vector3::new(a.sin(), 0.0, -a.cos());
            rays.push((o, d));
        }
    }
    let mut g = c.benchmark_group("cast");
    g.throughput(Throughput::Elements(rays.len() as u64));
    g.sample_size(10);
    g.bench_function("dem_and_1000_buildings", |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for (o, d) in &rays {
                if sim.scene.cast(o, d, 3000.0).is_some() {
                    hits += 1;
                }
            }
            black_box(hits)
        })
    });
    g.finish();
    let mut g = c.benchmark_group("pulse_loop");
    g.throughput(Throughput::Elements(sim.pulse_slots()));
    g.sample_size(10);
    g.bench_function("dem_and_1000_buildings_all_cores", |b| {
        b.iter(|| {
            let mut sink = Discard(0);
            sim.run(&mut sink, &mut |_| {}).unwrap();
            black_box(sink.0)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
