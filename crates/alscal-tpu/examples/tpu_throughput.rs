//! Prints the propagation throughput (points per second, wall clock) and the CPU time per point
//! (from /proc/self/stat, so it can be read on a shared machine): `cargo run --release -p alscal-tpu
//! --example tpu_throughput`. The same workload as the criterion bench (benches/tpu.rs).

#[path = "../benches/common/mod.rs"]
mod common;

use alscal_tpu::{Propagator, SurfaceNormal};
use common::setup;

fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = s.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let tick = 100.0; // USER_HZ on Linux
    let g = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (g(11) + g(12)) / tick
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
