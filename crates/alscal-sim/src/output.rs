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
//!
//! LAS files are in WGS 84 / UTM (the zone of the scene origin), 0.1 mm resolution. Every file is
//! written to a temporary name and renamed when complete. The pulse outputs are streamed chunk by
//! chunk (bounded memory).

use crate::error::SimError;
use crate::simulate::{PulseRecord, PulseSink, Simulation, Summary, SurfaceClass};
use alscal_formats::atomic::AtomicFile;
use alscal_formats::crs::Crs;
use alscal_formats::las::{LasPoint, LasWriter};
use alscal_formats::measurements::{Columns, MeasurementRecord, MeasurementWriter};
use alscal_formats::sbet::{write_sbet, SbetRecord};
use alscal_formats::FormatError;
use alscal_model::frames::{Ecef, Vector};
use alscal_model::trajectory::TrajectorySample;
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
        let measurements = MeasurementWriter::create(dir.join("measurements.alsm"), Columns::ALL).map_err(out_err)?;
        let measurements_csv = if small {
            Some(MeasurementWriter::create(dir.join("measurements.csv"), Columns::ALL).map_err(out_err)?)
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
            };
            let point = |xyz: [f64; 3]| LasPoint {
                xyz: self.crs.coordinates(&Vector::<Ecef>::from_array(xyz)),
                gps_time: r.time,
                scan_angle_deg: m.scan_angle_deg,
                intensity: m.intensity,
                return_number: 1,
                point_source_id: r.strip,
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

/// SBET records of a trajectory, with north/east/down velocities from the neighbouring epochs.
fn sbet_records(samples: &[TrajectorySample]) -> Vec<SbetRecord> {
    let n = samples.len();
    (0..n)
        .map(|i| {
            let mut r = SbetRecord::from_sample(&samples[i]);
            let (a, b) = (&samples[i.saturating_sub(1)], &samples[(i + 1).min(n - 1)]);
            let dt = b.time - a.time;
            if dt > 0.0 {
                let (m, nn) = alscal_dem::generate::radii(samples[i].lat);
                r.x_velocity = (b.lat - a.lat) * (m + samples[i].height) / dt;
                r.y_velocity =
                    alscal_model::geodesy::wrap_pi(b.lon - a.lon) * (nn + samples[i].height) * samples[i].lat.cos()
                        / dt;
                r.z_velocity = -(b.height - a.height) / dt;
            }
            r
        })
        .collect()
}

/// Runs a prepared simulation and writes every output into `dir` (created if missing).
/// `progress` receives the pulse slots done. Returns the summary (also in `summary.json`).
pub fn simulate_to_dir(sim: &Simulation, dir: &Path, progress: &mut dyn FnMut(u64)) -> Result<Summary, SimError> {
    std::fs::create_dir_all(dir).map_err(|e| SimError::Output {
        path: dir.into(),
        message: e.to_string(),
    })?;
    let recorded = sim.navigation.recorded.samples();
    write_sbet(dir.join("trajectory.sbet"), &sbet_records(recorded)).map_err(out_err)?;
    alscal_formats::trajectory::write_trajectory_csv(dir.join("trajectory.csv"), recorded).map_err(out_err)?;
    if let Some(t) = &sim.navigation.truth_rate {
        alscal_formats::trajectory::write_trajectory_csv(dir.join("trajectory_truth.csv"), t).map_err(out_err)?;
    }
    alscal_formats::atomic::write_atomic(dir.join("scenario.toml"), sim.scenario.to_toml_string().as_bytes())
        .map_err(out_err)?;
    alscal_formats::system::write_system(dir.join("truth.toml"), &sim.truth_system).map_err(out_err)?;
    let mut sink = OutputSink::create(dir, sim, sim.pulse_slots())?;
    let summary = sim.run(&mut sink, progress)?;
    sink.finish()?;
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
    alscal_formats::atomic::write_atomic(dir.join("summary.json"), json.as_bytes()).map_err(out_err)?;
    Ok(summary)
}
