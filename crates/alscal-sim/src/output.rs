//! Writing a simulation to a directory (the files are listed in `docs/simulator.md`).
//!
//! | file | what |
//! |---|---|
//! | `trajectory.sbet`, `trajectory.csv` | the navigation solution as recorded (INS rate, every error and noise) |
//! | `trajectory_truth.csv` | the navigation trajectory at the truth rate with the constant errors only: with `truth.toml` and noise-free measurements it reproduces `truth.las` to < 1 mm |
//! | `measurements.alsm` (+ `measurements.csv` when small) | time, range, scan angle, intensity, return number, strip |
//! | `truth.las` (+ `truth.csv`, ECEF, when small) | the true hit points, one per measurement, same order and time |
//! | `observed.las` | the measurements georeferenced with the nominal system (no errors) and the recorded trajectory |
//! | `scenario.toml` | the resolved scenario |
//! | `truth.toml` | a system file with the injected constant errors in `[errors]` |
//! | `summary.json` | pulses, hits, misses, strips, density, duration |
//! | `terrain.tif` | the DEM as intersected (float64 GeoTIFF, nodata −999999) |
//! | `buildings.json` | the buildings and their faces as ECEF planes and polygons |
//! | `navigation_noise.toml` | the time-correlated navigation errors' model (σ and correlation time per axis), when the scenario has them: `alscal calibrate --navigation-noise` |
//! | `control.csv` | surveyed control (ground points, roof-face corners) with survey noise, `id,x,y,z,sigma` in UTM |
//!
//! LAS files are in WGS 84 / UTM (the zone of the scene origin), 0.1 mm resolution, with the ASPRS
//! class of the surface hit ([`asprs_class`]: 2 ground, 6 building for roofs and walls) in both
//! `truth.las` and `observed.las` (an observed point keeps the class of its pulse's true hit). Every file is
//! written to a temporary name and renamed when complete. The pulse outputs are streamed chunk by
//! chunk (bounded memory).

use crate::error::SimError;
use crate::scenario::ScanPattern;
use crate::simulate::{PulseRecord, PulseSink, Simulation, Summary, SurfaceClass};
use alscal_formats::atomic::AtomicFile;
use alscal_formats::crs::Crs;
use alscal_formats::las::{LasPoint, LasWriter};
use alscal_formats::measurements::{Columns, MeasurementRecord, MeasurementWriter};
use alscal_formats::sbet::{write_sbet, SbetRecord};
use alscal_formats::FormatError;
use alscal_model::frames::{Ecef, Vector};
use alscal_model::utm::UtmZone;
use std::io::Write;
use std::path::{Path, PathBuf};

fn out_err(e: FormatError) -> SimError {
    SimError::Format(e)
}

/// The streaming part of the outputs: measurements, truth and observed points.
pub struct OutputSink {
    crs: Crs,
    measurements: MeasurementWriter,
    measurements_csv: Option<MeasurementWriter>,
    truth_csv: Option<(AtomicFile, PathBuf)>,
    truth_csv_text: Vec<u8>,
    truth: LasWriter,
    observed: LasWriter,
    scratch_m: Vec<MeasurementRecord>,
    scratch_t: Vec<LasPoint>,
    scratch_o: Vec<LasPoint>,
}

/// Intensity from the incidence angle and range: `I = 40000 cos θ · min(1, (500 m / ρ)²)`.
fn intensity(r: &PulseRecord) -> u16 {
    let k = (500.0 / r.range.max(1.0)).powi(2).min(1.0);
    (40_000.0 * r.incidence.cos() * k).clamp(1.0, 65_535.0) as u16
}

impl OutputSink {
    /// Opens the streamed outputs in `dir`; CSV copies when at most `csv_max` pulses are expected.
    pub fn create(dir: &Path, sim: &Simulation, expected_pulses: u64) -> Result<Self, SimError> {
        let [lat, lon] = sim.scenario.terrain.origin.unwrap_or([0.0, 0.0]);
        let crs = Crs::Utm(UtmZone::from_lon_lat(lon, lat));
        let small = expected_pulses <= sim.scenario.output.csv_max_pulses;
        // A conical scanner's pulses carry the along-track angle (`.alsm` version 2); a planar
        // scanner's files stay version 1 with no `along_angle` column.
        let columns = if sim.scenario.scanner.pattern == ScanPattern::Palmer {
            Columns::ALL
        } else {
            Columns::ATTRIBUTES
        };
        let measurements = MeasurementWriter::create(dir.join("measurements.alsm"), columns).map_err(out_err)?;
        let measurements_csv = if small {
            Some(MeasurementWriter::create(dir.join("measurements.csv"), columns).map_err(out_err)?)
        } else {
            None
        };
        let truth_csv = if small {
            let p = dir.join("truth.csv");
            Some((AtomicFile::create(&p).map_err(out_err)?, p))
        } else {
            None
        };
        let mut s = Self {
            crs,
            measurements,
            measurements_csv,
            truth_csv,
            truth_csv_text: Vec::new(),
            truth: LasWriter::create(dir.join("truth.las"), crs).map_err(out_err)?,
            observed: LasWriter::create(dir.join("observed.las"), crs).map_err(out_err)?,
            scratch_m: Vec::new(),
            scratch_t: Vec::new(),
            scratch_o: Vec::new(),
        };
        if let Some((f, p)) = s.truth_csv.as_mut() {
            writeln!(f.file(), "time,x,y,z,strip,surface").map_err(|e| SimError::Output {
                path: p.clone(),
                message: e.to_string(),
            })?;
        }
        Ok(s)
    }

    /// Completes every streamed file (renames them into place).
    pub fn finish(self) -> Result<(), SimError> {
        self.measurements.finish().map_err(out_err)?;
        if let Some(m) = self.measurements_csv {
            m.finish().map_err(out_err)?;
        }
        if let Some((f, _)) = self.truth_csv {
            f.commit().map_err(out_err)?;
        }
        self.truth.finish().map_err(out_err)?;
        self.observed.finish().map_err(out_err)?;
        Ok(())
    }
}

/// The ASPRS class of the surface a pulse hit (LAS 1.4 R15 Table 17): 2 ground for the terrain,
/// 6 building for roofs and walls alike.
pub fn asprs_class(s: SurfaceClass) -> u8 {
    match s {
        SurfaceClass::Ground => 2,
        SurfaceClass::Roof | SurfaceClass::Wall => 6,
    }
}

impl PulseSink for OutputSink {
    fn write(&mut self, records: &[PulseRecord]) -> Result<(), SimError> {
        self.scratch_m.clear();
        self.scratch_t.clear();
        self.scratch_o.clear();
        for r in records {
            let m = MeasurementRecord {
                time: r.time,
                range: r.range,
                scan_angle_deg: r.scan_angle.to_degrees(),
                intensity: intensity(r),
                return_number: 1,
                strip: r.strip,
                along_angle_deg: r.along_angle.to_degrees(),
            };
            let point = |xyz: [f64; 3]| LasPoint {
                xyz: self.crs.coordinates(&Vector::<Ecef>::from_array(xyz)),
                gps_time: r.time,
                scan_angle_deg: m.scan_angle_deg,
                intensity: m.intensity,
                return_number: 1,
                point_source_id: r.strip,
                classification: asprs_class(r.surface),
            };
            self.scratch_t.push(point(r.truth));
            if r.observed[0].is_finite() {
                self.scratch_o.push(point(r.observed));
            }
            self.scratch_m.push(m);
        }
        self.measurements.write(&self.scratch_m).map_err(out_err)?;
        if let Some(w) = self.measurements_csv.as_mut() {
            w.write(&self.scratch_m).map_err(out_err)?;
        }
        self.truth.write(&self.scratch_t).map_err(out_err)?;
        self.observed.write(&self.scratch_o).map_err(out_err)?;
        if let Some((f, p)) = self.truth_csv.as_mut() {
            self.truth_csv_text.clear();
            for r in records {
                let surface = match r.surface {
                    SurfaceClass::Ground => "ground",
                    SurfaceClass::Roof => "roof",
                    SurfaceClass::Wall => "wall",
                };
                let _ = writeln!(
                    self.truth_csv_text,
                    "{},{},{},{},{},{}",
                    r.time, r.truth[0], r.truth[1], r.truth[2], r.strip, surface
                );
            }
            f.file().write_all(&self.truth_csv_text).map_err(|e| SimError::Output {
                path: p.clone(),
                message: e.to_string(),
            })?;
        }
        Ok(())
    }
}

/// SBET records of a trajectory: velocities (north, east, down) and accelerations from the
/// neighbouring epochs by central differences, body angular rates from the attitude's own
/// interpolation (`Trajectory::rate`, the slerp's constant rate over the segment after the epoch).
fn sbet_records(trajectory: &alscal_model::trajectory::Trajectory) -> Vec<SbetRecord> {
    let samples = trajectory.samples();
    let n = samples.len();
    let velocity = |i: usize| -> [f64; 3] {
        let (a, b) = (&samples[i.saturating_sub(1)], &samples[(i + 1).min(n - 1)]);
        let dt = b.time - a.time;
        if dt <= 0.0 {
            return [0.0; 3];
        }
        let (m, nn) = alscal_dem::generate::radii(samples[i].lat);
        [
            (b.lat - a.lat) * (m + samples[i].height) / dt,
            alscal_model::geodesy::wrap_pi(b.lon - a.lon) * (nn + samples[i].height) * samples[i].lat.cos() / dt,
            -(b.height - a.height) / dt,
        ]
    };
    (0..n)
        .map(|i| {
            let mut r = SbetRecord::from_sample(&samples[i]);
            let v = velocity(i);
            (r.x_velocity, r.y_velocity, r.z_velocity) = (v[0], v[1], v[2]);
            let (ia, ib) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let dt = samples[ib].time - samples[ia].time;
            if dt > 0.0 {
                let (va, vb) = (velocity(ia), velocity(ib));
                r.x_acceleration = (vb[0] - va[0]) / dt;
                r.y_acceleration = (vb[1] - va[1]) / dt;
                r.z_acceleration = (vb[2] - va[2]) / dt;
            }
            if let Ok(rate) = trajectory.rate(samples[i.min(n - 2)].time) {
                r.x_angular_rate = rate.omega_body.x;
                r.y_angular_rate = rate.omega_body.y;
                r.z_angular_rate = rate.omega_body.z;
            }
            r
        })
        .collect()
}

/// `buildings.json`: every building's specification and heights, and its faces as ECEF planes
/// `normal · P = offset` with their polygons (ECEF metres), for checking points against the scene.
pub fn scene_json(sim: &Simulation) -> serde_json::Value {
    use serde_json::json;
    let frame = &sim.scene.frame;
    let ecef = |v: &nalgebra::Vector3<f64>| {
        let p = frame.to_ecef(v);
        [p.x, p.y, p.z]
    };
    let buildings: Vec<serde_json::Value> = sim
        .scene
        .buildings
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let faces: Vec<serde_json::Value> = sim
                .scene
                .faces
                .iter()
                .filter(|f| f.building as usize == i)
                .map(|f| {
                    let n = frame.r.transpose() * f.normal;
                    json!({
                        "kind": match f.kind { crate::scene::FaceKind::Roof => "roof", crate::scene::FaceKind::Wall => "wall" },
                        "normal_ecef": [n.x, n.y, n.z],
                        "offset_ecef": f.offset + n.dot(&frame.origin),
                        "vertices_ecef": f.vertices.iter().map(ecef).collect::<Vec<_>>(),
                    })
                })
                .collect();
            json!({
                "index": i,
                "centre": b.spec.centre,
                "length": b.spec.length,
                "width": b.spec.width,
                "azimuth": b.spec.azimuth,
                "roof": b.spec.roof,
                "wall_height": b.spec.wall_height,
                "roof_height": b.spec.roof_height,
                "base_height": b.base,
                "eaves_height": b.eaves,
                "faces": faces,
            })
        })
        .collect();
    json!({
        "origin": sim.scenario.terrain.origin,
        "buildings": buildings,
    })
}

/// Runs a prepared simulation and writes every output into `dir` (created if missing).
/// `progress` receives the pulse slots done. Returns the summary (also in `summary.json`).
pub fn simulate_to_dir(sim: &Simulation, dir: &Path, progress: &mut dyn FnMut(u64)) -> Result<Summary, SimError> {
    std::fs::create_dir_all(dir).map_err(|e| SimError::Output {
        path: dir.into(),
        message: e.to_string(),
    })?;
    let recorded = sim.navigation.recorded.samples();
    write_sbet(dir.join("trajectory.sbet"), &sbet_records(&sim.navigation.recorded)).map_err(out_err)?;
    alscal_formats::trajectory::write_trajectory_csv(dir.join("trajectory.csv"), recorded).map_err(out_err)?;
    if let Some(t) = &sim.navigation.truth_rate {
        alscal_formats::trajectory::write_trajectory_csv(dir.join("trajectory_truth.csv"), t).map_err(out_err)?;
    }
    alscal_formats::atomic::write_atomic(dir.join("scenario.toml"), sim.scenario.to_toml_string().as_bytes())
        .map_err(out_err)?;
    alscal_formats::system::write_system(dir.join("truth.toml"), &sim.truth_system).map_err(out_err)?;
    // The slow navigation errors' model, for the calibration's covariance.
    let nav = sim.scenario.noise.navigation_noise(&sim.scenario.navigation);
    if !nav.is_zero() {
        alscal_formats::navnoise::write_navigation_noise(dir.join("navigation_noise.toml"), &nav).map_err(out_err)?;
    }
    // The scene: the DEM exactly as intersected (float64 GeoTIFF) and the buildings' planes.
    let tmp = dir.join(".terrain.tif.tmp");
    alscal_dem::geotiff::write_geotiff(&tmp, sim.scene.terrain.dem())?;
    std::fs::rename(&tmp, dir.join("terrain.tif")).map_err(|e| SimError::Output {
        path: dir.join("terrain.tif"),
        message: e.to_string(),
    })?;
    let json = serde_json::to_string_pretty(&scene_json(sim)).expect("scene serialises");
    alscal_formats::atomic::write_atomic(dir.join("buildings.json"), json.as_bytes()).map_err(out_err)?;
    // Surveyed control from the true scene, in the calibrate command's format.
    let control = crate::control::surveyed_control(sim);
    if !control.is_empty() {
        let text = crate::control::control_csv(&control, crate::control::control_zone(sim));
        alscal_formats::atomic::write_atomic(dir.join("control.csv"), text.as_bytes()).map_err(out_err)?;
    }
    // Optional outputs this run does not write must not survive from an earlier run in `dir`.
    let small = sim.pulse_slots() <= sim.scenario.output.csv_max_pulses;
    for (name, written) in [
        ("measurements.csv", small),
        ("truth.csv", small),
        ("trajectory_truth.csv", sim.navigation.truth_rate.is_some()),
        ("control.csv", !control.is_empty()),
    ] {
        if !written && dir.join(name).is_file() {
            std::fs::remove_file(dir.join(name)).map_err(|e| SimError::Output {
                path: dir.join(name),
                message: format!("cannot remove the stale file: {e}"),
            })?;
        }
    }
    let mut sink = OutputSink::create(dir, sim, sim.pulse_slots())?;
    let summary = sim.run(&mut sink, progress)?;
    sink.finish()?;
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
    alscal_formats::atomic::write_atomic(dir.join("summary.json"), json.as_bytes()).map_err(out_err)?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use alscal_model::trajectory::{Trajectory, TrajectorySample};

    #[test]
    fn sbet_rates_and_velocities_follow_the_trajectory() {
        // Due north at 60 m/s, climbing 2 m/s, turning right at 0.1 rad/s, 200 Hz.
        let (m, _) = alscal_dem::generate::radii(0.8);
        let samples: Vec<TrajectorySample> = (0..200)
            .map(|k| {
                let t = k as f64 / 200.0;
                TrajectorySample {
                    time: t,
                    lat: 0.8 + 60.0 * t / (m + 1000.0),
                    lon: 0.1,
                    height: 1000.0 + 2.0 * t,
                    roll: 0.0,
                    pitch: 0.0,
                    heading: 0.1 * t,
                }
            })
            .collect();
        let traj = Trajectory::new(samples).unwrap();
        let recs = sbet_records(&traj);
        let r = &recs[100];
        // Central differences of a linear motion are exact up to the radius change with height (1e-6).
        assert!((r.x_velocity - 60.0).abs() < 1e-3 && r.y_velocity.abs() < 1e-9, "{r:?}");
        assert!((r.z_velocity + 2.0).abs() < 1e-6);
        assert!(r.x_acceleration.abs() < 1e-3 && r.z_acceleration.abs() < 1e-6);
        // Heading rate about the body z axis (level attitude): 0.1 rad/s.
        assert!((r.z_angular_rate - 0.1).abs() < 1e-9 && r.x_angular_rate.abs() < 1e-9);
    }
}
