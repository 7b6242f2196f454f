//! `alscal simulate`: a survey over terrain and buildings with every error of the model
//! (docs/simulator.md).

use alscal_sim::output::simulate_to_dir;
use alscal_sim::{Scenario, Simulation};
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

/// Simulate an airborne LiDAR survey: flight plan, trajectory dynamics, scanner, terrain and
/// buildings, constant and time-varying errors and noise. Writes trajectories (SBET, CSV),
/// measurements (.alsm, CSV when small), truth.las, observed.las, scenario.toml, truth.toml and
/// summary.json into the output directory.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// Scenario file (TOML, docs/simulator.md); every key has a default, unknown keys are errors.
    /// Without it, the built-in default scenario (five strips, both ways, at 300 m and again at
    /// 1400 m above ground, and two cross strips at 900 m, over generated hills with 100 buildings,
    /// about 4.9 million pulses, with surveyed control and PPK-like navigation noise).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Output directory (created if missing; files in it are replaced).
    #[arg(long, value_name = "DIR")]
    pub output: PathBuf,
    /// Random seed (ChaCha8), overriding the scenario's `seed`: the same scenario and seed give the same bytes.
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// No progress bar and no printed summary.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Runs the command.
pub fn run(a: SimulateArgs) -> Result<()> {
    let started = Instant::now();
    let mut scenario = match &a.scenario {
        Some(p) => Scenario::read(p)?,
        None => Scenario::default(),
    };
    if let Some(seed) = a.seed {
        scenario.seed = seed;
    }
    let sim = Simulation::prepare(&scenario).context("preparing the simulation")?;
    let pb = crate::progress::bar(Some(sim.pulse_slots()), "pulses", a.quiet);
    let summary = simulate_to_dir(&sim, &a.output, &mut |done| pb.set_position(done))?;
    pb.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    if !a.quiet {
        println!(
            "simulated {} -> {}",
            a.scenario
                .as_ref()
                .map_or("the default scenario".into(), |p| p.display().to_string()),
            a.output.display()
        );
        println!(
            "  strips {}  flight {:.1} s (scanning {:.1} s)  buildings {} ({} triangles)",
            summary.strip_count,
            summary.flight_duration,
            summary.scanning_duration,
            summary.buildings,
            summary.triangles
        );
        println!(
            "  pulses {}  hits {} (terrain {}, roofs {}, walls {})  misses {}",
            summary.pulses, summary.hits, summary.terrain_hits, summary.roof_hits, summary.wall_hits, summary.misses
        );
        println!(
            "  density {:.2} returns/m² over {:.3} km²  seed {}  {:.1} s ({:.0} pulses/s end to end)",
            summary.density,
            summary.covered_area / 1e6,
            summary.seed,
            elapsed,
            summary.pulses as f64 / elapsed.max(1e-9)
        );
    }
    Ok(())
}
