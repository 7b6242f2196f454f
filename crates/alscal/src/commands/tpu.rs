//! `alscal tpu`: per-point total propagated uncertainty (docs/uncertainty.md).
//!
//! Measurements (or LAS points, reverse-georeferenced) + trajectory + system file + uncertainty
//! file → per-point σ east/north/up/horizontal/vertical and 95 % values (CSV), a per-strip summary
//! (JSON), a self-contained HTML report with maps, and optionally a Monte Carlo check of the
//! propagation on a sample of pulses (`alscal_tpu::run`).

use crate::progress::Bar;
use alscal_tpu::run::{run as run_tpu, TpuInput, TpuJob};
use anyhow::{bail, Result};
use clap::{ArgGroup, Args};
use std::path::PathBuf;

/// Per-point total propagated uncertainty (TPU): first-order propagation of the random error
/// model through the analytic Jacobian of the georeferencing equation, with a Monte Carlo check.
///
/// Every σ is 1-sigma. 95 % values: horizontal = 2.4477·√((σE²+σN²)/2) (NSSDA circular),
/// vertical = 1.96·σU.
#[derive(Args, Debug)]
#[command(group(ArgGroup::new("input").required(true).args(["measurements", "las"])))]
pub struct TpuArgs {
    /// Trajectory: SBET (binary, radians) or CSV with header time,lat,lon,height,roll,pitch,heading
    /// (GPS seconds, degrees, ellipsoidal metres).
    #[arg(long, value_name = "FILE")]
    pub trajectory: PathBuf,
    /// Measurements: CSV with header time,range,scan_angle (s, m, deg) and optional
    /// intensity,return_number,strip and along_angle (deg, the along-track angle of a conical
    /// scanner; absent = 0), or the binary .alsm format (docs/formats.md).
    #[arg(long, value_name = "FILE")]
    pub measurements: Option<PathBuf>,
    /// Instead of measurements: LAS/LAZ points with GPS time and a CRS; their ranges and scan angles
    /// are recovered by reverse georeferencing with the system file (alscal measurements).
    #[arg(long, value_name = "FILE")]
    pub las: Option<PathBuf>,
    /// System file (TOML): trajectory reference, lever arms (m), mounting (deg), [errors].
    #[arg(long, value_name = "FILE")]
    pub system: PathBuf,
    /// Uncertainty file (TOML, docs/uncertainty.md): 1-sigma GNSS (m), INS roll/pitch/heading
    /// (deg), range (m, ppm), scan angle (deg), boresight (deg), lever arms (m), time (s),
    /// footprint (beam divergence in mrad, normals), optional SMRMSG and calibration.json.
    #[arg(long, value_name = "FILE")]
    pub uncertainty: PathBuf,
    /// Per-point output. .csv: time (s), latitude, longitude (deg), height (m, ellipsoidal),
    /// sigma_east, sigma_north, sigma_up, sigma_horizontal, sigma_vertical (1-sigma, m),
    /// horizontal_95, vertical_95 (m), cov_en, cov_eu, cov_nu (m²), incidence (deg), strip.
    /// .las/.laz: LAS 1.4 point format 6 in the UTM zone of the first point, with the same σ,
    /// 95 % values and incidence as f32 extra bytes (incidence NaN without a normal).
    #[arg(long, value_name = "FILE")]
    pub output: PathBuf,
    /// Per-strip summary (JSON). Default: the output with extension .summary.json.
    #[arg(long, value_name = "FILE")]
    pub summary: Option<PathBuf>,
    /// HTML report with maps (one self-contained file). Default: the output with extension .html.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Monte Carlo check: samples per checked pulse (0: no check; 2000 or more for a 1.6 %
    /// standard error of the sampled σ).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub monte_carlo: usize,
    /// Number of pulses checked by Monte Carlo, spread evenly over the input.
    #[arg(long, value_name = "K", default_value_t = 20)]
    pub mc_pulses: usize,
    /// Seed of the Monte Carlo sampling (ChaCha8; the same seed gives the same output).
    #[arg(long, value_name = "SEED", default_value_t = 1)]
    pub seed: u64,
    /// GPS week, when the LAS times and the trajectory are on different time scales.
    #[arg(long, value_name = "N")]
    pub gps_week: Option<u32>,
    /// Pulses per chunk (memory is bounded by about 600 bytes per pulse of a chunk).
    #[arg(long, value_name = "N", default_value_t = 1 << 20)]
    pub chunk: usize,
    /// No progress bar and no summary on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

impl TpuArgs {
    /// The library's job for these arguments.
    pub fn job(&self) -> TpuJob {
        let input = match (&self.measurements, &self.las) {
            (Some(m), _) => TpuInput::Measurements(m.clone()),
            (None, las) => TpuInput::Las {
                path: las.clone().expect("clap requires one input"),
                gps_week: self.gps_week,
            },
        };
        TpuJob {
            trajectory: self.trajectory.clone(),
            input,
            system: self.system.clone(),
            uncertainty: self.uncertainty.clone(),
            summary: self
                .summary
                .clone()
                .unwrap_or_else(|| TpuJob::default_summary(&self.output)),
            report: self
                .report
                .clone()
                .unwrap_or_else(|| TpuJob::default_report(&self.output)),
            output: self.output.clone(),
            monte_carlo: self.monte_carlo,
            mc_pulses: self.mc_pulses,
            seed: self.seed,
            chunk: self.chunk,
        }
    }
}

/// Runs the command.
pub fn run(a: TpuArgs) -> Result<()> {
    let job = a.job();
    if a.chunk == 0 {
        bail!("--chunk must be at least 1");
    }
    let s = run_tpu(&job, &mut Bar::new("tpu", a.quiet))?;
    if !a.quiet {
        let all = &s.all;
        eprintln!(
            "{} points -> {}: σ horizontal median {:.3} m (95 % {:.3} m), σ vertical median {:.3} m (95 % {:.3} m); {} and {}",
            s.points,
            a.output.display(),
            all.sigma_horizontal.median,
            all.horizontal_95.median,
            all.sigma_vertical.median,
            all.vertical_95.median,
            job.summary.display(),
            job.report.display()
        );
        if let Some(mc) = &s.monte_carlo {
            eprintln!(
                "Monte Carlo: {} pulses × {} samples, worst |σ_MC/σ_propagated − 1| = {:.2} % (σ standard error {:.2} %)",
                mc.pulses.len(),
                mc.samples_per_pulse,
                100.0 * mc.worst_relative_difference,
                100.0 / (2.0 * (mc.samples_per_pulse as f64 - 1.0)).sqrt()
            );
        }
    }
    Ok(())
}
