//! Prints the pulse loop's speed over a DEM plus 1,000 buildings (the benchmark's scene), as wall
//! time and as CPU time (Linux `/proc/self/stat`), so the figure means something on a shared machine:
//! `pulses per CPU-second × cores` is the rate on an idle machine.
//!
//! `cargo run --release -p alscal-sim --example pulse_rate`

use alscal_sim::scenario::{NoiseConfig, Scenario, StripSpec};
use alscal_sim::simulate::{PulseRecord, PulseSink};
use alscal_sim::{SimError, Simulation};
use std::time::Instant;

struct Discard(u64);
impl PulseSink for Discard {
    fn write(&mut self, records: &[PulseRecord]) -> Result<(), SimError> {
        self.0 += records.len() as u64;
        Ok(())
    }
}

/// User + system CPU seconds of this process.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // Fields 14 and 15 of the file are utime and stime; `after` starts at field 3.
    (ticks(11) + ticks(12)) / 100.0
}

fn main() {
    let mut s = Scenario::default();
    s.buildings.count = 1000;
    s.buildings.area = [2400.0, 2400.0];
    s.flight.strips = vec![StripSpec {
        start: [0.0, -300.0],
        end: [0.0, 300.0],
        height: None,
    }];
    s.flight.height = 700.0;
    s.scanner.pulse_rate = 1_000_000.0;
    s.scanner.scan_rate = 100.0;
    s.noise = NoiseConfig::default_scenario();
    let sim = Simulation::prepare(&s).expect("scenario");
    let (w0, c0) = (Instant::now(), cpu_seconds());
    let mut sink = Discard(0);
    let summary = sim.run(&mut sink, &mut |_| {}).expect("run");
    let (wall, cpu) = (w0.elapsed().as_secs_f64(), cpu_seconds() - c0);
    let threads = rayon::current_num_threads();
    println!(
        "{} pulses ({} hits) over a DEM and {} buildings ({} triangles) on {threads} threads",
        summary.pulses, summary.hits, summary.buildings, summary.triangles
    );
    println!(
        "wall {wall:.2} s: {:.0} pulses/s;  CPU {cpu:.2} s: {:.0} pulses per CPU-second ({:.0} pulses/s on {threads} idle cores)",
        summary.pulses as f64 / wall,
        summary.pulses as f64 / cpu,
        summary.pulses as f64 / cpu * threads as f64
    );
}
