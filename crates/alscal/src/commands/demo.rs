//! `alscal demo`: the main job on a built-in example.
//!
//! Builds a small survey in memory (a 20 s strip at 1000 m over flat ground at the ellipsoid,
//! 60 m/s, an oscillating mirror of ±30° at 50 Hz, 20 kHz pulses, gentle roll and pitch
//! motion, recorded at 200 Hz), writes it as files a user can open, georeferences it with the
//! nominal system and with the seed's typical errors (Table 4), and reports what the errors do.

use crate::pipeline::georeference;
use alscal_formats::crs::CrsRequest;
use alscal_formats::measurements::{Columns, MeasurementReader, MeasurementRecord, MeasurementWriter};
use alscal_formats::system::write_system;
use alscal_formats::trajectory::{read_trajectory, write_trajectory_csv};
use alscal_model::prelude::*;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

/// Run the main job on the built-in example.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Directory for the example's files and results (created if missing).
    #[arg(long, value_name = "DIR", default_value = "alscal-demo")]
    pub output: PathBuf,
    /// No progress bars.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The built-in example's trajectory: 200 Hz, 1000 m, heading 30°, 60 m/s, roll ±1°, pitch ±0.5°.
pub fn example_trajectory() -> Vec<TrajectorySample> {
    let (lat0, lon0) = (37.0f64.to_radians(), (-119.0f64).to_radians());
    let heading = 30.0f64.to_radians();
    let speed = 60.0;
    let r = 6_371_000.0;
    (0..=4400)
        .map(|i| {
            let t = 400_000.0 + i as f64 / 200.0;
            let s = speed * (t - 400_000.0);
            TrajectorySample {
                time: t,
                lat: lat0 + s * heading.cos() / r,
                lon: lon0 + s * heading.sin() / (r * lat0.cos()),
                height: 1000.0 + 2.0 * (0.3 * (t - 400_000.0)).sin(),
                roll: 1.0f64.to_radians() * (0.5 * (t - 400_000.0)).sin(),
                pitch: 0.5f64.to_radians() * (0.23 * (t - 400_000.0)).cos(),
                heading: heading + 0.5f64.to_radians() * (0.1 * (t - 400_000.0)).sin(),
            }
        })
        .collect()
}

/// Pulses of the example: the range to flat ground (height 0) found by Newton iteration on the nominal model.
pub fn example_measurements(trajectory: &Trajectory, system: &SystemModel) -> Result<Vec<MeasurementRecord>> {
    let geo = Georeferencer::new(system);
    let (t0, _) = trajectory.span();
    let pulses = 20_000 * 20;
    let mut out = Vec::with_capacity(pulses);
    for i in 0..pulses {
        let time = t0 + 1.0 + i as f64 / 20_000.0;
        // Sinusoidal mirror: ±30° at 50 Hz.
        let angle = 30.0f64.to_radians() * (core::f64::consts::TAU * 50.0 * (time - t0)).sin();
        let pose = trajectory.interpolate(time)?;
        let mut range = 1000.0 / angle.cos();
        for _ in 0..4 {
            let h = |r: f64| ecef_to_geodetic(&geo.point_at_pose(&pose, r, angle)).height;
            let slope = (h(range + 1.0) - h(range - 1.0)) / 2.0;
            range -= h(range) / slope;
        }
        out.push(MeasurementRecord {
            time,
            range,
            scan_angle_deg: angle.to_degrees(),
            intensity: 100 + (i % 50) as u16,
            return_number: 1,
            strip: 1,
        });
    }
    Ok(out)
}

/// Runs the command.
pub fn run(a: DemoArgs) -> Result<()> {
    std::fs::create_dir_all(&a.output).with_context(|| format!("{}: cannot create directory", a.output.display()))?;
    let dir = &a.output;
    let nominal = SystemModel {
        lever_arm_scanner: Vector::new(0.12, -0.05, 0.25),
        ..Default::default()
    };
    let trajectory = Trajectory::new(example_trajectory())?;
    write_trajectory_csv(dir.join("trajectory.csv"), trajectory.samples())?;
    write_system(dir.join("system.toml"), &nominal)?;
    let with_errors = nominal.with_errors(ErrorParams::typical());
    write_system(dir.join("system-typical-errors.toml"), &with_errors)?;
    let records = example_measurements(&trajectory, &nominal)?;
    let mut w = MeasurementWriter::create(dir.join("measurements.alsm"), Columns::ALL)?;
    w.write(&records)?;
    w.finish()?;

    let trajectory = read_trajectory(dir.join("trajectory.csv"))?;
    let open = || MeasurementReader::open(dir.join("measurements.alsm"));
    let s1 = georeference(
        &trajectory,
        &nominal,
        open()?,
        &dir.join("points.las"),
        CrsRequest::Utm(None),
        a.quiet,
    )?;
    let s2 = georeference(
        &trajectory,
        &with_errors,
        open()?,
        &dir.join("points-typical-errors.las"),
        CrsRequest::Utm(None),
        a.quiet,
    )?;

    // What the seed's typical errors do to the points, in east/north/up at each point.
    let g0 = Georeferencer::new(&nominal);
    let g1 = Georeferencer::new(&with_errors);
    let (mut h2, mut v2, mut hmax, mut vmax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut n = 0usize;
    for r in &records {
        let m = r.measurement();
        let (Ok(p0), Ok(p1)) = (g0.point(&trajectory, &m), g1.point(&trajectory, &m)) else {
            continue;
        };
        let d = ecef_displacement_to_enu(&(p1 - p0), &ecef_to_geodetic(&p0));
        let h = d.v.x.hypot(d.v.y);
        h2 += h * h;
        v2 += d.v.z * d.v.z;
        hmax = hmax.max(h);
        vmax = vmax.max(d.v.z.abs());
        n += 1;
    }
    println!(
        "alscal demo: a 20 s strip at 1000 m, ±30° scan, {} pulses",
        records.len()
    );
    println!(
        "  files in {}: trajectory.csv, measurements.alsm, system.toml, system-typical-errors.toml",
        dir.display()
    );
    println!(
        "  georeferenced {} points -> {} (EPSG:{})",
        s1.points,
        s1.output.display(),
        s1.epsg
    );
    println!("  with the seed's typical errors -> {}", s2.output.display());
    println!(
        "  displacement by all typical errors together: horizontal RMS {:.3} m (max {:.3} m), vertical RMS {:.3} m (max {:.3} m) over {n} points",
        (h2 / n as f64).sqrt(),
        hmax,
        (v2 / n as f64).sqrt(),
        vmax
    );
    Ok(())
}
