//! Prints the sensitivity kernel's throughput (all 21 components, exact and first order, with
//! statistics) in points per second of wall time on all cores, and in points per CPU-second
//! (from /proc/self/stat on Linux), which stays meaningful on a machine shared with other work.
//!
//! `cargo run --release -p alscal-sensitivity --example sensitivity_throughput [POINTS]` (default 1 million;
//! docs/validation/performance.md gives the figure for 10 million).
use alscal_design::NominalStrip;
use alscal_model::prelude::*;
use alscal_sensitivity::analysis::SensitivityAnalysis;
use alscal_sensitivity::budget::ErrorBudget;
use std::time::Instant;

/// User + system CPU time of this process, seconds (None off Linux).
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn main() {
    let wanted: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1_000_000);
    let base = NominalStrip::default();
    // A strip long enough for the number of points asked for.
    let strip = NominalStrip {
        length: (wanted as f64 / base.pulse_rate * base.speed).max(60.0) + 1.0,
        ..base
    };
    let system = SystemModel {
        lever_arm_scanner: Vector::new(0.2, -0.1, 0.4),
        ..Default::default()
    };
    let trajectory = strip.trajectory().unwrap();
    let measurements = strip.measurements(&system, &trajectory).unwrap();
    let n = measurements.len().min(wanted);
    let measurements = &measurements[..n];
    let budget = ErrorBudget::seed();
    for round in 0..3 {
        let (c0, t0) = (cpu_seconds(), Instant::now());
        let mut a = SensitivityAnalysis::new(&system, &budget, &trajectory);
        for ms in measurements.chunks(1 << 17) {
            a.add_chunk(ms, None, None).unwrap();
        }
        let r = a.finish().unwrap();
        let wall = t0.elapsed().as_secs_f64();
        let cpu = cpu_seconds().zip(c0).map(|(c1, c0)| c1 - c0);
        println!(
            "round {round}: {} points, {:.2} M points/s wall on {} threads, {} M points per CPU-second",
            r.points,
            n as f64 / wall / 1e6,
            rayon::current_num_threads(),
            cpu.map(|c| format!("{:.2}", n as f64 / c / 1e6))
                .unwrap_or_else(|| "?".into())
        );
    }
}
