//! The pulse loop: emission along the true beam, first hit, and the measurements that the
//! erroneous model maps back to that hit.
//!
//! For a pulse emitted at true time `t` with true mirror angle `α*`:
//!
//! ```text
//! M = R_GW(p_T(t)) R_NG^T(t)                       true body → ECEF (truth trajectory)
//! O = p_T + M a_L*                                 true scanner origin, a_L* = a_L + Δa_L
//! u = M ΔR_LN R_LN d(α*, ε)                        true beam, d = Ry(ε)(0, sin α*, cos α*)
//! ρ* = first hit distance along u                  ([`crate::scene::Scene::cast`])
//! recorded: time t − δt, range ρ = (ρ* − Δr)/(1 + s_r), scan angle α = (α* − Δα)/(1 + s_α)
//! ```
//!
//! plus the range and scan-angle noise. With the navigation trajectory of
//! [`crate::navigation`] this inverts docs/model.md section 4's equation exactly. Pulses are processed
//! in chunks of [`CHUNK`] in parallel (rayon); chunk `k` draws its noise from its own ChaCha8
//! stream, so the output does not depend on the thread count.

use crate::error::SimError;
use crate::flight::{fly, plan, TruthFlight};
use crate::navigation::{record, Navigation};
use crate::scanner::Scan;
use crate::scenario::{BuildingSpec, Reference, Scenario, TerrainKind};
use crate::scene::{LocalFrame, Scene, Surface};
use crate::terrain::Terrain;
use alscal_dem::generate::{generate, TerrainSpec};
use alscal_model::frames::{Body, Vector};
use alscal_model::geodesy::{geodetic_to_ecef, r_gw};
use alscal_model::georef::{beam_direction, Georeferencer, Measurement};
use alscal_model::params::Param;
use alscal_model::rotation::RollPitchYaw;
use alscal_model::system::{SystemModel, TrajectoryReference};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use serde::Serialize;

/// Pulses per chunk (one RNG stream each).
pub const CHUNK: usize = 32_768;
/// Chunks simulated in parallel before they are handed to the sink (bounds memory).
const BATCH: usize = 16;

/// RNG streams.
const STREAM_BUILDINGS: u64 = 1;
const STREAM_DYNAMICS: u64 = 2;
const STREAM_NAVIGATION: u64 = 3;
/// RNG stream of the surveyed control's noise (`control.csv`).
pub(crate) const STREAM_CONTROL: u64 = 4;
const STREAM_PULSES: u64 = 1 << 32;

/// The surface class of a hit, as stored (LAS classification codes: 2 ground, 6 building).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize)]
pub enum SurfaceClass {
    /// Terrain (LAS class 2).
    Ground,
    /// A roof (LAS class 6).
    Roof,
    /// A wall (LAS class 6).
    Wall,
}

/// One simulated return: the recorded measurement, the truth and the nominal georeferencing.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct PulseRecord {
    /// Recorded time (scanner clock: true time − δt), s.
    pub time: f64,
    /// Recorded range `ρ`, m.
    pub range: f64,
    /// Recorded scan angle `α`, radians.
    pub scan_angle: f64,
    /// Recorded along-track angle `β`, radians (zero for the planar scan patterns).
    pub along_angle: f64,
    /// Strip number (1-based).
    pub strip: u16,
    /// What was hit.
    pub surface: SurfaceClass,
    /// Building index for roof and wall hits.
    pub building: Option<u32>,
    /// True hit point, ECEF metres.
    pub truth: [f64; 3],
    /// The recorded measurement georeferenced with the nominal system (no errors) and the
    /// recorded trajectory, ECEF metres.
    pub observed: [f64; 3],
    /// Incidence angle between the beam and the surface normal, radians (for intensity).
    pub incidence: f64,
}

/// Where simulated returns go, in pulse order.
pub trait PulseSink {
    /// Takes the next chunk of returns.
    fn write(&mut self, records: &[PulseRecord]) -> Result<(), SimError>;
}

impl PulseSink for Vec<PulseRecord> {
    fn write(&mut self, records: &[PulseRecord]) -> Result<(), SimError> {
        self.extend_from_slice(records);
        Ok(())
    }
}

/// Per-strip figures.
#[derive(Clone, Debug, Serialize)]
pub struct StripSummary {
    /// Strip number.
    pub id: u16,
    /// Cross strip?
    pub cross: bool,
    /// Start and end time, s.
    pub start_time: f64,
    /// End time, s.
    pub end_time: f64,
    /// Length, m.
    pub length: f64,
    /// Nominal ellipsoidal flying height, m.
    pub height: f64,
    /// Start `[east, north]` from the scene origin, m.
    pub start: [f64; 2],
    /// End, m.
    pub end: [f64; 2],
    /// Pulses emitted.
    pub pulses: u64,
    /// Returns.
    pub hits: u64,
    /// The strip's time-varying GNSS bias (north, east, down), m.
    pub gnss_bias: [f64; 3],
}

/// What a simulation produced.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// The seed.
    pub seed: u64,
    /// Pulses emitted.
    pub pulses: u64,
    /// Pulses with a return.
    pub hits: u64,
    /// Pulses without a return within the maximum range (counted, not written).
    pub misses: u64,
    /// Returns from the terrain.
    pub terrain_hits: u64,
    /// Returns from roofs.
    pub roof_hits: u64,
    /// Returns from walls.
    pub wall_hits: u64,
    /// Number of strips.
    pub strip_count: usize,
    /// Each strip.
    pub strips: Vec<StripSummary>,
    /// Duration of the whole flight (turns included), s.
    pub flight_duration: f64,
    /// Time spent scanning (sum of the strips), s.
    pub scanning_duration: f64,
    /// Area with at least one return, in 10 m × 10 m cells, m².
    pub covered_area: f64,
    /// Returns per square metre over that area.
    pub density: f64,
    /// Buildings in the scene.
    pub buildings: usize,
    /// Random buildings left out (outside the DEM or on nodata).
    pub buildings_skipped: usize,
    /// Their triangles.
    pub triangles: usize,
    /// Truth trajectory epochs.
    pub truth_epochs: usize,
    /// Recorded trajectory epochs.
    pub recorded_epochs: usize,
    /// The mean of the time-varying navigation errors (INS drift and correlated attitude error,
    /// strip GNSS biases, GNSS noise) over the strips' scanning time, as parameter deviations: the
    /// constant errors the flight had are `truth.toml`'s plus these (a calibration cannot tell a
    /// constant error from the flight mean of a slow one).
    pub navigation_error_mean: NavigationErrorMean,
}

/// Flight means of the time-varying navigation errors (see [`Summary::navigation_error_mean`]).
#[derive(Clone, Debug, Default, Serialize)]
pub struct NavigationErrorMean {
    /// `ins_attitude` about north, east, down, degrees.
    pub ins_attitude: [f64; 3],
    /// `gnss_bias_ned` north, east, down, metres.
    pub gnss_bias_ned: [f64; 3],
}

impl NavigationErrorMean {
    /// The flight mean of `p`'s time-varying part, in `p`'s unit: zero for a parameter the
    /// navigation errors do not move. `truth.toml`'s value plus it is the constant error the flight
    /// had.
    pub fn of(&self, p: alscal_model::params::Param) -> f64 {
        use alscal_model::params::Param;
        match p {
            Param::InsAttitudeN | Param::InsAttitudeE | Param::InsAttitudeD => {
                self.ins_attitude[p.index() - Param::InsAttitudeN.index()]
            }
            Param::GnssBiasN | Param::GnssBiasE | Param::GnssBiasD => {
                self.gnss_bias_ned[p.index() - Param::GnssBiasN.index()]
            }
            _ => 0.0,
        }
    }
    /// The means over the samples of `varying` inside the strips' scanning windows.
    pub fn over_strips(varying: &[crate::navigation::VaryingErrors], strips: &[crate::flight::StripTiming]) -> Self {
        let mut m = Self::default();
        let mut n = 0usize;
        for v in varying {
            if strips.iter().any(|s| v.time >= s.start_time && v.time <= s.end_time) {
                for k in 0..3 {
                    m.ins_attitude[k] += v.ins_attitude[k].to_degrees();
                    m.gnss_bias_ned[k] += v.gnss_bias[k];
                }
                n += 1;
            }
        }
        if n > 0 {
            for k in 0..3 {
                m.ins_attitude[k] /= n as f64;
                m.gnss_bias_ned[k] /= n as f64;
            }
        }
        m
    }
}

/// A prepared simulation: scene, truth, navigation, and the systems.
pub struct Simulation {
    /// The resolved scenario (origin filled in).
    pub scenario: Scenario,
    /// Terrain and buildings.
    pub scene: Scene,
    /// The truth trajectory and the strips' timing.
    pub flight: TruthFlight,
    /// The recorded navigation solution.
    pub navigation: Navigation,
    /// Nominal installation with the constant errors: `truth.toml`.
    pub truth_system: SystemModel,
    /// Nominal installation without errors: what `observed.las` is georeferenced with.
    pub nominal_system: SystemModel,
    /// Random buildings left out because they would stand outside the DEM or on nodata.
    pub buildings_skipped: usize,
}

pub(crate) fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

/// Scene origin of a generated terrain when the scenario gives none: lat, lon in degrees.
const DEFAULT_ORIGIN: [f64; 2] = [49.41, 8.69];

/// The terrain and the resolved scene origin (degrees).
fn terrain(scenario: &Scenario) -> Result<(Terrain, [f64; 2]), SimError> {
    let t = &scenario.terrain;
    let dem = match t.kind {
        TerrainKind::Geotiff => {
            let path = t
                .path
                .as_ref()
                .ok_or_else(|| SimError::scenario("terrain.path", "missing"))?;
            alscal_dem::geotiff::read_geotiff(path)?
        }
        kind => {
            let [lat, lon] = t.origin.unwrap_or(DEFAULT_ORIGIN);
            let spec = match kind {
                TerrainKind::Flat => TerrainSpec::Flat { height: t.height },
                TerrainKind::Slope => TerrainSpec::Slope {
                    height: t.height,
                    gradient_east: t.gradient[0],
                    gradient_north: t.gradient[1],
                },
                _ => TerrainSpec::Hills {
                    height: t.height,
                    amplitude: t.amplitude,
                    wavelength: t.wavelength,
                },
            };
            generate(&spec, lat, lon, t.size, t.cell)?
        }
    };
    let (x0, x1, y0, y1) = dem.extent();
    let terrain = Terrain::new(dem).map_err(|m| SimError::scenario("terrain", m))?;
    let origin = match (t.origin, t.kind) {
        (Some(o), _) => o,
        // A generated terrain is centred on the default origin exactly (recomputing it from the
        // grid's extent would differ in the last bit, and the resolved scenario must reproduce).
        (None, k) if k != TerrainKind::Geotiff => DEFAULT_ORIGIN,
        (None, _) => {
            let (lat, lon) = terrain.geodetic_of(0.5 * (x0 + x1), 0.5 * (y0 + y1));
            [lat.to_degrees(), lon.to_degrees()]
        }
    };
    Ok((terrain, origin))
}

/// The buildings: the explicit list, then `count` random ones (seeded, not overlapping): `(explicit, random)`.
fn buildings(scenario: &Scenario, rng: &mut impl Rng) -> (Vec<BuildingSpec>, Vec<BuildingSpec>) {
    let b = &scenario.buildings;
    let mut out = b.list.clone();
    let mut tries = 0;
    let mut placed = 0;
    while placed < b.count && tries < 50 * b.count.max(1) {
        tries += 1;
        let length = rng.random_range(b.length[0]..=b.length[1]);
        let width = rng.random_range(b.width[0]..=b.width[1]).min(length);
        let centre = [
            rng.random_range(-0.5 * b.area[0]..=0.5 * b.area[0]),
            rng.random_range(-0.5 * b.area[1]..=0.5 * b.area[1]),
        ];
        let azimuth = if b.azimuths.is_empty() {
            rng.random_range(0.0..180.0)
        } else {
            b.azimuths[rng.random_range(0..b.azimuths.len())]
        };
        let wall_height = rng.random_range(b.wall_height[0]..=b.wall_height[1]);
        let roof_height = rng.random_range(b.roof_height[0]..=b.roof_height[1]);
        let radius = 0.5 * length.hypot(width);
        let clear = out.iter().all(|o: &BuildingSpec| {
            let r = 0.5 * o.length.hypot(o.width);
            (o.centre[0] - centre[0]).hypot(o.centre[1] - centre[1]) > r + radius + 4.0
        });
        if !clear {
            continue;
        }
        out.push(BuildingSpec {
            centre,
            length,
            width,
            azimuth,
            wall_height,
            roof: b.roofs[placed % b.roofs.len()],
            roof_height,
        });
        placed += 1;
    }
    let random = out.split_off(b.list.len());
    (out, random)
}

/// The nominal installation of the scenario, without errors.
pub fn nominal_system(scenario: &Scenario) -> SystemModel {
    let s = &scenario.system;
    SystemModel {
        reference: match s.reference {
            Reference::Imu => TrajectoryReference::Imu,
            Reference::Antenna => TrajectoryReference::Antenna,
        },
        lever_arm_scanner: Vector::<Body>::from_array(s.lever_arm_scanner),
        lever_arm_antenna: Vector::<Body>::from_array(s.lever_arm_antenna),
        mounting: RollPitchYaw::from_degrees(s.mounting[0], s.mounting[1], s.mounting[2]),
        errors: Default::default(),
    }
}

impl Simulation {
    /// Builds the scene, plans and flies the survey, and records the navigation solution.
    pub fn prepare(scenario: &Scenario) -> Result<Self, SimError> {
        scenario.validate()?;
        let mut scenario = scenario.clone();
        let (terrain, origin) = terrain(&scenario)?;
        scenario.terrain.origin = Some(origin);
        // The resolved scenario names the DEM by its absolute path, so it runs from anywhere.
        if let Some(p) = &scenario.terrain.path {
            if let Ok(abs) = std::fs::canonicalize(p) {
                scenario.terrain.path = Some(abs);
            }
        }
        let frame = LocalFrame::new(origin[0].to_radians(), origin[1].to_radians());
        let (explicit, random) = buildings(&scenario, &mut rng(scenario.seed, STREAM_BUILDINGS));
        // Random buildings that would stand outside the DEM or on nodata are left out (counted).
        let (scene, buildings_skipped) = Scene::with_optional(frame, terrain, &explicit, &random)
            .map_err(|m| SimError::scenario("buildings.list", m))?;
        let strips = plan(&scenario, &scene)?;
        let flight = fly(&scenario, &scene, &strips, &mut rng(scenario.seed, STREAM_DYNAMICS))?;
        // Time-varying errors change in the middle of each turn (the first segment starts with the flight).
        let starts: Vec<f64> = flight
            .strips
            .iter()
            .enumerate()
            .map(|(k, s)| match k {
                0 => flight.trajectory.span().0,
                _ => 0.5 * (flight.strips[k - 1].end_time + s.start_time),
            })
            .collect();
        let navigation = record(
            &scenario,
            &flight.trajectory,
            &starts,
            &mut rng(scenario.seed, STREAM_NAVIGATION),
        )?;
        let nominal = nominal_system(&scenario);
        let truth_system = nominal.with_errors(scenario.errors.0);
        Ok(Self {
            scenario,
            scene,
            flight,
            navigation,
            truth_system,
            nominal_system: nominal,
            buildings_skipped,
        })
    }

    /// Number of pulse slots (emitted pulses, plus the polygon's dead time).
    pub fn pulse_slots(&self) -> u64 {
        let prf = self.scenario.scanner.pulse_rate;
        self.flight
            .strips
            .iter()
            .map(|s| ((s.end_time - s.start_time) * prf).floor() as u64)
            .sum()
    }

    /// Runs the pulse loop, handing returns to `sink` in order; `progress` gets the pulse slots done.
    pub fn run(&self, sink: &mut dyn PulseSink, progress: &mut dyn FnMut(u64)) -> Result<Summary, SimError> {
        let prf = self.scenario.scanner.pulse_rate;
        let mut jobs = Vec::new();
        for (si, s) in self.flight.strips.iter().enumerate() {
            let n = ((s.end_time - s.start_time) * prf).floor() as u64;
            let mut first = 0;
            while first < n {
                let count = (n - first).min(CHUNK as u64) as usize;
                jobs.push(Job {
                    strip: si,
                    first,
                    count,
                    stream: STREAM_PULSES + jobs.len() as u64,
                });
                first += count as u64;
            }
        }
        let kernel = Kernel::new(self);
        let mut totals = Counts::default();
        let mut per_strip = vec![(0u64, 0u64); self.flight.strips.len()];
        let mut cells = std::collections::HashSet::new();
        let mut done = 0u64;
        for batch in jobs.chunks(BATCH) {
            // Each chunk also lists the 10 m cells its returns fall in (sorted, unique), for the density.
            type ChunkResult = (Vec<PulseRecord>, Counts, Vec<(i64, i64)>);
            let results: Vec<ChunkResult> = batch
                .par_iter()
                .map(|job| {
                    let mut out = Vec::with_capacity(job.count);
                    let c = kernel.run(job, &mut out);
                    let mut cell_list: Vec<(i64, i64)> = out
                        .iter()
                        .map(|r| {
                            let p = self.scene.frame.to_local(&Vector3::from(r.truth));
                            ((p.x / 10.0).floor() as i64, (p.y / 10.0).floor() as i64)
                        })
                        .collect();
                    cell_list.sort_unstable();
                    cell_list.dedup();
                    (out, c, cell_list)
                })
                .collect();
            for (job, (records, c, cell_list)) in batch.iter().zip(results) {
                sink.write(&records)?;
                totals.add(&c);
                per_strip[job.strip].0 += c.pulses;
                per_strip[job.strip].1 += c.hits;
                cells.extend(cell_list);
                done += job.count as u64;
                progress(done);
            }
        }
        let strips: Vec<StripSummary> = self
            .flight
            .strips
            .iter()
            .zip(&per_strip)
            .enumerate()
            .map(|(i, (s, &(pulses, hits)))| StripSummary {
                id: s.strip.id,
                cross: s.strip.cross,
                start_time: s.start_time,
                end_time: s.end_time,
                length: s.strip.length(),
                height: s.strip.height,
                start: s.strip.start,
                end: s.strip.end,
                pulses,
                hits,
                gnss_bias: self.navigation.strip_gnss_bias.get(i).copied().unwrap_or([0.0; 3]),
            })
            .collect();
        let (t0, t1) = self.flight.trajectory.span();
        let covered_area = cells.len() as f64 * 100.0;
        Ok(Summary {
            seed: self.scenario.seed,
            pulses: totals.pulses,
            hits: totals.hits,
            misses: totals.pulses - totals.hits,
            terrain_hits: totals.terrain,
            roof_hits: totals.roof,
            wall_hits: totals.wall,
            strip_count: strips.len(),
            scanning_duration: strips.iter().map(|s| s.end_time - s.start_time).sum(),
            strips,
            flight_duration: t1 - t0,
            covered_area,
            density: if covered_area > 0.0 {
                totals.hits as f64 / covered_area
            } else {
                0.0
            },
            buildings: self.scene.buildings.len(),
            buildings_skipped: self.buildings_skipped,
            triangles: self.scene.triangle_count(),
            truth_epochs: self.flight.trajectory.len(),
            recorded_epochs: self.navigation.recorded.len(),
            navigation_error_mean: NavigationErrorMean::over_strips(&self.navigation.varying, &self.flight.strips),
        })
    }
}

struct Job {
    strip: usize,
    first: u64,
    count: usize,
    stream: u64,
}

#[derive(Default, Clone, Copy)]
struct Counts {
    pulses: u64,
    hits: u64,
    terrain: u64,
    roof: u64,
    wall: u64,
}

impl Counts {
    fn add(&mut self, o: &Counts) {
        self.pulses += o.pulses;
        self.hits += o.hits;
        self.terrain += o.terrain;
        self.roof += o.roof;
        self.wall += o.wall;
    }
}

/// Everything constant in the pulse loop, folded once.
struct Kernel<'a> {
    sim: &'a Simulation,
    scan: Scan,
    /// True scanner lever arm `a_L* = a_L + Δa_L`, body frame.
    a_l: Vector3<f64>,
    /// `|a_L*|`: how far the scanner origin is from the trajectory point.
    a_l_norm: f64,
    /// True mounting `R_LN* = ΔR_LN R_LN`.
    r_ln: Matrix3<f64>,
    tilt: f64,
    range_bias: f64,
    range_factor: f64,
    angle_offset: f64,
    angle_factor: f64,
    time_offset: f64,
    nominal: Georeferencer,
    prf: f64,
    max_range: f64,
    divergence: f64,
    range_noise: f64,
    angle_noise: f64,
}

impl<'a> Kernel<'a> {
    fn new(sim: &'a Simulation) -> Self {
        let e = &sim.truth_system.errors;
        let [br, bp, by] = e.si3(Param::BoresightRoll);
        let sc = &sim.scenario.scanner;
        Self {
            sim,
            scan: Scan::new(sc),
            a_l: sim.truth_system.lever_arm_scanner.v + Vector3::from(e.si3(Param::LeverArmScannerX)),
            a_l_norm: (sim.truth_system.lever_arm_scanner.v + Vector3::from(e.si3(Param::LeverArmScannerX))).norm(),
            r_ln: RollPitchYaw::new(br, bp, by).matrix() * sim.truth_system.mounting.matrix(),
            tilt: e.si(Param::ScanPlaneTilt),
            range_bias: e.si(Param::RangeBias),
            range_factor: 1.0 + e.si(Param::RangeScalePpm),
            angle_offset: e.si(Param::ScanAngleOffset),
            angle_factor: 1.0 + e.si(Param::ScanAngleScalePpm),
            time_offset: e.si(Param::TimeOffset),
            nominal: Georeferencer::new(&sim.nominal_system),
            prf: sc.pulse_rate,
            max_range: sc.max_range,
            divergence: sc.divergence * 1e-3,
            range_noise: sim.scenario.noise.range,
            angle_noise: sim.scenario.noise.scan_angle.to_radians(),
        }
    }

    fn run(&self, job: &Job, out: &mut Vec<PulseRecord>) -> Counts {
        let sim = self.sim;
        let strip = &sim.flight.strips[job.strip];
        let mut rng = rng(sim.scenario.seed, job.stream);
        let mut c = Counts::default();
        let mut hint = 0;
        let mut hint_rec = 0;
        let truth = &sim.flight.trajectory;
        for i in 0..job.count {
            let t = strip.start_time + (job.first + i as u64) as f64 / self.prf;
            let Some(angles) = self.scan.angles(t - strip.start_time) else {
                continue;
            };
            let (alpha_true, beta) = (angles.scan, angles.along);
            c.pulses += 1;
            let Ok(pose) = truth.interpolate_hinted(t, &mut hint) else {
                continue;
            };
            let g = pose.position;
            let p_t = geodetic_to_ecef(&g).v;
            let m = r_gw(g.lat, g.lon).m * pose.attitude.m;
            let o = p_t + m * self.a_l;
            // d = R_LN* Ry(ε + β)(0, sin α*, cos α*): docs/model.md section 4 with the pulse's β.
            let mut d = self.r_ln * beam_direction(alpha_true, self.tilt + beta).v;
            if self.divergence > 0.0 {
                d = perturb_within_cone(&d, 0.5 * self.divergence, &mut rng);
            }
            let u = m * d;
            let Some(hit) = sim.scene.cast_near(&o, &u, self.max_range, &g, self.a_l_norm) else {
                continue;
            };
            c.hits += 1;
            let truth_point = o + u * hit.range;
            let (surface, building, normal) = match hit.surface {
                Surface::Terrain => {
                    c.terrain += 1;
                    (SurfaceClass::Ground, None, None)
                }
                Surface::Roof { building, face } => {
                    c.roof += 1;
                    (SurfaceClass::Roof, Some(building), Some(face))
                }
                Surface::Wall { building, face } => {
                    c.wall += 1;
                    (SurfaceClass::Wall, Some(building), Some(face))
                }
            };
            let incidence = match normal {
                Some(f) => {
                    let n = sim.scene.frame.r.transpose() * sim.scene.faces[f as usize].normal;
                    n.dot(&u).abs().clamp(0.0, 1.0).acos()
                }
                None => {
                    let up = truth_point.normalize();
                    up.dot(&u).abs().clamp(0.0, 1.0).acos()
                }
            };
            let mut range = (hit.range - self.range_bias) / self.range_factor;
            let mut scan_angle = (alpha_true - self.angle_offset) / self.angle_factor;
            if self.range_noise > 0.0 {
                range += self.range_noise * rng.sample::<f64, _>(StandardNormal);
            }
            let mut along_angle = beta;
            if self.angle_noise > 0.0 {
                scan_angle += self.angle_noise * rng.sample::<f64, _>(StandardNormal);
                if self.scan.is_conical() {
                    // Both encoder angles of a conical scanner carry the same angle noise.
                    along_angle += self.angle_noise * rng.sample::<f64, _>(StandardNormal);
                }
            }
            let time = t - self.time_offset;
            let observed = self
                .nominal
                .point_hinted(
                    &sim.navigation.recorded,
                    &Measurement {
                        time,
                        range,
                        scan_angle,
                        along_angle,
                    },
                    &mut hint_rec,
                )
                .map(|p| p.to_array())
                .unwrap_or([f64::NAN; 3]);
            out.push(PulseRecord {
                time,
                range,
                scan_angle,
                along_angle,
                strip: strip.strip.id,
                surface,
                building,
                truth: [truth_point.x, truth_point.y, truth_point.z],
                observed,
                incidence,
            });
        }
        c
    }
}

/// A direction within a cone of half-angle `half` about `d` (uniform over the footprint disc).
fn perturb_within_cone(d: &Vector3<f64>, half: f64, rng: &mut impl Rng) -> Vector3<f64> {
    let helper = if d.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let e1 = d.cross(&helper).normalize();
    let e2 = d.cross(&e1);
    let r = half * rng.random::<f64>().sqrt();
    let phi = core::f64::consts::TAU * rng.random::<f64>();
    (d + (e1 * phi.cos() + e2 * phi.sin()) * r.tan()).normalize()
}

#[cfg(test)]
mod tests {
    use super::NavigationErrorMean;
    use alscal_model::params::Param;

    #[test]
    fn navigation_error_mean_of_a_parameter_is_its_own_component() {
        let m = NavigationErrorMean {
            ins_attitude: [1.0, 2.0, 3.0],
            gnss_bias_ned: [4.0, 5.0, 6.0],
        };
        assert_eq!(m.of(Param::InsAttitudeN), 1.0);
        assert_eq!(m.of(Param::InsAttitudeE), 2.0);
        assert_eq!(m.of(Param::InsAttitudeD), 3.0);
        assert_eq!(m.of(Param::GnssBiasN), 4.0);
        assert_eq!(m.of(Param::GnssBiasE), 5.0);
        assert_eq!(m.of(Param::GnssBiasD), 6.0);
        // Not moved by the navigation errors.
        assert_eq!(m.of(Param::BoresightYaw), 0.0);
        assert_eq!(m.of(Param::LeverArmScannerZ), 0.0);
    }
}
