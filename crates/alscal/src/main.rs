//! `alscal`: error analysis, modelling, simulation and calibration of airborne LiDAR systems.
//!
//! A thin binary: each subcommand parses its flags (clap) in `commands/<name>.rs` and calls the
//! library crates; errors are printed as one line with their causes and a non-zero exit.

// Doc comments on the argument structs are the `--help` texts users read (`[errors]`, `<zone>`),
// not rustdoc markup.
#![allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]

mod commands;
mod progress;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// alscal: airborne LiDAR error analysis, simulation and calibration.
///
/// Conventions (docs/model.md): body frame x forward, y right, z down; roll, pitch, yaw compose as
/// Rz(yaw)·Ry(pitch)·Rx(roll); angles in files are degrees, lengths metres, times GPS seconds.
#[derive(Parser, Debug)]
#[command(name = "alscal", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Estimate the systematic errors from the strips' overlaps and control; write the calibrated system.
    Calibrate(commands::calibrate::CalibrateArgs),
    /// Run the main job (simulate, sensitivity, calibrate, report against the truth) on the built-in scenario or --scenario FILE.
    Demo(commands::demo::DemoArgs),
    /// Georeference laser measurements with a trajectory and a system file (seed eq. 2).
    Georef(commands::georef::GeorefArgs),
    /// Describe a LAS/LAZ, trajectory, SMRMSG, measurement, system or GeoTIFF DEM file (text, or --json).
    Info(commands::info::InfoArgs),
    /// Recover range and scan angle from LAS/LAZ points, a trajectory and a system file (the inverse of georef).
    Measurements(commands::measurements::MeasurementsArgs),
    /// Which errors matter (displacement per parameter) and which a calibration can estimate.
    Sensitivity(commands::sensitivity::SensitivityArgs),
    /// Simulate a survey (flight, scanner, terrain, buildings, every error) with its ground truth.
    Simulate(commands::simulate::SimulateArgs),
    /// Per-point total propagated uncertainty (TPU) with a Monte Carlo check (docs/uncertainty.md).
    Tpu(commands::tpu::TpuArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Calibrate(a) => commands::calibrate::run(a),
        Command::Demo(a) => commands::demo::run(a),
        Command::Georef(a) => commands::georef::run(a),
        Command::Measurements(a) => commands::measurements::run(a),
        Command::Info(a) => commands::info::run(a),
        Command::Sensitivity(a) => commands::sensitivity::run(a),
        Command::Simulate(a) => commands::simulate::run(a),
        Command::Tpu(a) => commands::tpu::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, skipping a cause whose text the message already holds
/// (library errors name their cause themselves: "file: No such file or directory").
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line.replace('\n', " ")
}
