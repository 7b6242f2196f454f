//! Synthetic surveys with known truth for tests, benchmarks and examples: straight strips
//! ([`NominalStrip`] flight lines, with optional roll/pitch oscillation) over a scene of planes
//! (flat or sloped ground and gable-roofed buildings), ray-cast exactly with the **true** system;
//! range and scan-angle noise added to the recorded measurements.
//!
//! The multi-sensor equation is affine in the recorded range (`P(ρ) = P(0) + ρ (P(1) − P(0))`,
//! docs/model.md section 4), so a pulse's range to a plane `n·x = d` is `(d − n·P(0)) / n·(P(1) − P(0))`
//! exactly, systematic errors included. This is independent of the calibration code (it uses
//! only [`Georeferencer`]), so recovering the injected errors is a real check.

use crate::survey::LocalFrame;
use alscal_design::NominalStrip;
use alscal_model::geodesy::{geodetic_to_ecef, Geodetic};
use alscal_model::georef::{Georeferencer, Measurement};
use alscal_model::system::SystemModel;
use alscal_model::trajectory::{Trajectory, TrajectorySample};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

/// A gable-roofed building: footprint centred at (`east`, `north`), ridge along `azimuth`.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Building {
    /// East of the scene origin, metres.
    pub east: f64,
    /// North, metres.
    pub north: f64,
    /// Length along the ridge, metres.
    pub length: f64,
    /// Width across the ridge, metres.
    pub width: f64,
    /// Eave height above the ground at the centre, metres.
    pub eave: f64,
    /// Roof pitch, degrees.
    pub pitch: f64,
    /// Ridge azimuth, degrees clockwise from north.
    pub azimuth: f64,
}

/// The ground: `z = g_e·e + g_n·n` (gradients), or terrain facets over a grid.
#[derive(Copy, Clone, Debug, PartialEq)]
pub enum Ground {
    /// A plane with these east and north gradients (0, 0: flat).
    Plane {
        /// dz/de.
        ge: f64,
        /// dz/dn.
        gn: f64,
    },
    /// Tilted facets: on a grid of `cell` metres each cell is its own plane with gradients up to
    /// `max_gradient` (a piecewise-planar terrain, discontinuous at the cell edges by design:
    /// break lines), from `seed`.
    Facets {
        /// Cell size, metres.
        cell: f64,
        /// Largest gradient.
        max_gradient: f64,
        /// Seed.
        seed: u64,
    },
}

/// The scene: ground and buildings, in the local east/north/up frame at the first strip's centre.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The ground.
    pub ground: Ground,
    /// The buildings.
    pub buildings: Vec<Building>,
}

/// A synthetic survey.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntheticSurvey {
    /// The strips (their `lat`, `lon`, `ground_height` are the scene's origin; take them from the first).
    pub strips: Vec<NominalStrip>,
    /// The scene.
    pub scene: Scene,
    /// The true system (with the injected errors).
    pub truth: SystemModel,
    /// Range noise, metres (1σ).
    pub range_noise: f64,
    /// Scan-angle noise, degrees (1σ).
    pub angle_noise: f64,
    /// Roll and pitch oscillation amplitudes, degrees (periods 7 s and 11 s).
    pub attitude_oscillation: (f64, f64),
    /// Seed.
    pub seed: u64,
}

/// The generated data.
#[derive(Clone, Debug)]
pub struct SyntheticData {
    /// The (error-free navigation) trajectory of all strips.
    pub trajectory: Trajectory,
    /// The recorded measurements.
    pub measurements: Vec<Measurement>,
    /// Strip of each.
    pub strips: Vec<u16>,
    /// The scene frame.
    pub frame: LocalFrame,
    /// Pulses without a return (walls, outside the scene).
    pub misses: usize,
}

impl Building {
    fn axes(&self) -> (Vector3<f64>, Vector3<f64>) {
        let (s, c) = self.azimuth.to_radians().sin_cos();
        (Vector3::new(s, c, 0.0), Vector3::new(c, -s, 0.0))
    }
    /// Local (along, across) coordinates of a horizontal position.
    fn local(&self, e: f64, n: f64) -> (f64, f64) {
        let (u, v) = self.axes();
        let d = Vector3::new(e - self.east, n - self.north, 0.0);
        (u.dot(&d), v.dot(&d))
    }
    fn inside(&self, e: f64, n: f64) -> bool {
        let (a, c) = self.local(e, n);
        a.abs() <= 0.5 * self.length && c.abs() <= 0.5 * self.width
    }
    /// The roof's two faces as planes `n·x = d` (upward normals), with the face's sign of `across`.
    fn faces(&self, ground_z: f64) -> [(Vector3<f64>, f64, f64); 2] {
        let (_, v) = self.axes();
        let t = self.pitch.to_radians().tan();
        let ridge_z = ground_z + self.eave + 0.5 * self.width * t;
        let centre = Vector3::new(self.east, self.north, ridge_z);
        let mut out = [(Vector3::zeros(), 0.0, 0.0); 2];
        for (k, side) in [1.0, -1.0].iter().enumerate() {
            // z = ridge − t·|across|: on side σ, z = ridge − t σ (v·(x − c)).
            let n = Vector3::new(t * side * v.x, t * side * v.y, 1.0).normalize();
            out[k] = (n, n.dot(&centre), *side);
        }
        out
    }
}

impl Ground {
    fn plane_at(&self, e: f64, n: f64) -> (Vector3<f64>, f64) {
        let (ge, gn, z0) = match *self {
            Ground::Plane { ge, gn } => (ge, gn, 0.0),
            Ground::Facets {
                cell,
                max_gradient,
                seed,
            } => {
                let (i, j) = ((e / cell).floor() as i64, (n / cell).floor() as i64);
                let mut r = ChaCha8Rng::seed_from_u64(
                    seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
                        ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
                );
                let ge = r.random_range(-max_gradient..max_gradient);
                let gn = r.random_range(-max_gradient..max_gradient);
                let (ce, cn) = ((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell);
                (ge, gn, -(ge * ce + gn * cn) + r.random_range(-3.0..3.0))
            }
        };
        // z = ge e + gn n + z0  →  (−ge, −gn, 1)·x = z0
        let nn = Vector3::new(-ge, -gn, 1.0);
        let len = nn.norm();
        (nn / len, z0 / len)
    }
    /// Ground height at a position.
    pub fn height(&self, e: f64, n: f64) -> f64 {
        let (nn, d) = self.plane_at(e, n);
        (d - nn.x * e - nn.y * n) / nn.z
    }
}

/// Buildings bucketed on a horizontal grid (a footprint is listed in every cell its bounding
/// circle touches), so a ray tests only the buildings near where it reaches the ground.
struct BuildingIndex {
    cell: f64,
    cells: std::collections::HashMap<(i64, i64), Vec<usize>>,
}

impl BuildingIndex {
    fn new(buildings: &[Building]) -> Self {
        let cell = 50.0;
        let mut cells: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
        for (k, b) in buildings.iter().enumerate() {
            let r = 0.5 * b.length.hypot(b.width);
            let (i0, i1) = (
                ((b.east - r) / cell).floor() as i64,
                ((b.east + r) / cell).floor() as i64,
            );
            let (j0, j1) = (
                ((b.north - r) / cell).floor() as i64,
                ((b.north + r) / cell).floor() as i64,
            );
            for i in i0..=i1 {
                for j in j0..=j1 {
                    cells.entry((i, j)).or_default().push(k);
                }
            }
        }
        Self { cell, cells }
    }
    /// Buildings near the segment from `p` to `q` (horizontal bounding box of the two).
    fn near(&self, p: &Vector3<f64>, q: &Vector3<f64>, out: &mut Vec<usize>) {
        out.clear();
        let (i0, i1) = (
            (p.x.min(q.x) / self.cell).floor() as i64,
            (p.x.max(q.x) / self.cell).floor() as i64,
        );
        let (j0, j1) = (
            (p.y.min(q.y) / self.cell).floor() as i64,
            (p.y.max(q.y) / self.cell).floor() as i64,
        );
        for i in i0..=i1 {
            for j in j0..=j1 {
                if let Some(v) = self.cells.get(&(i, j)) {
                    out.extend_from_slice(v);
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}

impl Scene {
    /// The first hit of the ray `a + ρ u` (ρ > 0): range and whether it is valid (a ground hit
    /// inside a building footprint is a wall: no return).
    fn cast(&self, a: &Vector3<f64>, u: &Vector3<f64>, index: &BuildingIndex, near: &mut Vec<usize>) -> Option<f64> {
        let mut best: Option<f64> = None;
        // The segment of the ray between 60 m above and 20 m below the local ground.
        let g = self.ground.height(a.x, a.y);
        let r_hi = (a.z - (g + 60.0)) / -u.z;
        let r_lo = (a.z - (g - 20.0)) / -u.z;
        index.near(&(a + u * r_hi), &(a + u * r_lo), near);
        for &bi in near.iter() {
            let b = &self.buildings[bi];
            let gz = self.ground.height(b.east, b.north);
            for (n, d, side) in b.faces(gz) {
                let den = n.dot(u);
                if den.abs() < 1e-12 {
                    continue;
                }
                let rho = (d - n.dot(a)) / den;
                if rho <= 0.0 || best.is_some_and(|r| rho >= r) {
                    continue;
                }
                let x = a + u * rho;
                let (al, ac) = b.local(x.x, x.y);
                if al.abs() <= 0.5 * b.length && ac * side >= 0.0 && ac.abs() <= 0.5 * b.width {
                    best = Some(rho);
                }
            }
        }
        if best.is_some() {
            return best;
        }
        // Ground: planes are per cell for facets; iterate (two passes suffice near nadir).
        let mut rho = {
            let (n, d) = self.ground.plane_at(a.x, a.y);
            (d - n.dot(a)) / n.dot(u)
        };
        for _ in 0..6 {
            let x = a + u * rho;
            let (n, d) = self.ground.plane_at(x.x, x.y);
            let r = (d - n.dot(a)) / n.dot(u);
            if (r - rho).abs() < 1e-9 {
                break;
            }
            rho = r;
        }
        let x = a + u * rho;
        let (n, d) = self.ground.plane_at(x.x, x.y);
        if (n.dot(&x) - d).abs() > 1e-6 || rho <= 0.0 {
            return None; // on a break line: no consistent hit
        }
        if near.iter().any(|&bi| self.buildings[bi].inside(x.x, x.y)) {
            return None;
        }
        Some(rho)
    }
}

/// Seconds between strips (turns, not recorded).
const STRIP_GAP_S: f64 = 30.0;

impl SyntheticSurvey {
    /// Generates trajectory, measurements and strips.
    pub fn generate(&self) -> SyntheticData {
        let first = self.strips[0];
        let origin = geodetic_to_ecef(&Geodetic::from_degrees(first.lat, first.lon, first.ground_height));
        let frame = LocalFrame::at(&origin);
        let mut samples: Vec<TrajectorySample> = Vec::new();
        let mut pulses: Vec<(f64, f64, u16)> = Vec::new();
        let mut t0 = 0.0;
        let (ar, ap) = self.attitude_oscillation;
        for (k, s) in self.strips.iter().enumerate() {
            let s = NominalStrip {
                lat: first.lat,
                lon: first.lon,
                ground_height: first.ground_height,
                ..*s
            };
            let traj = s.trajectory().expect("valid synthetic strip");
            for smp in traj.samples() {
                let mut x = *smp;
                x.time += t0;
                x.roll += ar.to_radians() * (2.0 * core::f64::consts::PI * x.time / 7.0).sin();
                x.pitch += ap.to_radians() * (2.0 * core::f64::consts::PI * x.time / 11.0).sin();
                samples.push(x);
            }
            let n = s.pulse_count();
            for i in 0..n {
                let t = i as f64 / s.pulse_rate;
                pulses.push((t0 + t, s.scan_angle(t), k as u16));
            }
            t0 += traj.span().1 - traj.span().0 + STRIP_GAP_S;
        }
        // Shift each strip's local times: the trajectory starts at −2 s for strip 0.
        let trajectory = Trajectory::new(samples).expect("increasing synthetic trajectory");
        let geo = Georeferencer::new(&self.truth);
        let rn = Normal::new(0.0, self.range_noise.max(0.0)).expect("σ ≥ 0");
        let an = Normal::new(0.0, self.angle_noise.max(0.0).to_radians()).expect("σ ≥ 0");
        let index = BuildingIndex::new(&self.scene.buildings);
        // Chunks of pulses in parallel, each with its own generator seeded from (seed, chunk):
        // the same seed gives the same data whatever the thread count.
        let chunks: Vec<(Vec<Measurement>, Vec<u16>, usize)> = pulses
            .par_chunks(1 << 14)
            .enumerate()
            .map(|(c, chunk)| {
                let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ (c as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
                let mut near = Vec::new();
                let mut ms = Vec::with_capacity(chunk.len());
                let mut ss = Vec::with_capacity(chunk.len());
                let mut misses = 0;
                let mut hint = 0;
                for &(t, alpha, k) in chunk {
                    let pose = trajectory
                        .interpolate_hinted(t + geo.time_offset, &mut hint)
                        .expect("inside");
                    let a = frame.to_local(&geo.point_at_pose(&pose, 0.0, alpha, 0.0));
                    let u = frame.to_local(&geo.point_at_pose(&pose, 1.0, alpha, 0.0)) - a;
                    match self.scene.cast(&a, &u, &index, &mut near) {
                        Some(rho) => {
                            ms.push(Measurement {
                                time: t,
                                range: rho + rn.sample(&mut rng),
                                scan_angle: alpha + an.sample(&mut rng),
                                along_angle: 0.0,
                            });
                            ss.push(k);
                        }
                        None => misses += 1,
                    }
                }
                (ms, ss, misses)
            })
            .collect();
        let mut measurements = Vec::with_capacity(pulses.len());
        let mut strips = Vec::with_capacity(pulses.len());
        let mut misses = 0;
        for (m, s, x) in chunks {
            measurements.extend(m);
            strips.extend(s);
            misses += x;
        }
        SyntheticData {
            trajectory,
            measurements,
            strips,
            frame,
            misses,
        }
    }

    /// A calibration flight of the usual kind at `height` metres: three parallel strips north
    /// and south with 50 % side overlap, one cross strip east, and one strip at twice the height,
    /// over `scene`; `length` metres long, `pulse_rate` Hz.
    pub fn standard_flight(height: f64, length: f64, pulse_rate: f64) -> Vec<NominalStrip> {
        let base = NominalStrip {
            flying_height: height,
            length,
            pulse_rate,
            scan_rate: (pulse_rate / 400.0).clamp(10.0, 100.0),
            ..Default::default()
        };
        let swath = 2.0 * height * 30f64.to_radians().tan();
        vec![
            NominalStrip {
                heading: 0.0,
                cross_offset: -0.25 * swath,
                ..base
            },
            NominalStrip {
                heading: 180.0,
                cross_offset: -0.25 * swath,
                ..base
            },
            NominalStrip {
                heading: 0.0,
                cross_offset: 0.25 * swath,
                ..base
            },
            NominalStrip { heading: 90.0, ..base },
            NominalStrip {
                heading: 180.0,
                flying_height: 2.0 * height,
                ..base
            },
        ]
    }
}

/// Buildings on a grid over a square of side `extent` metres, `spacing` apart, ridges in four
/// azimuths, pitches 25–40°, sizes 12–24 m (from `seed`).
pub fn building_grid(extent: f64, spacing: f64, seed: u64) -> Vec<Building> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    let n = (extent / spacing).floor() as i64;
    for i in -n / 2..=n / 2 {
        for j in -n / 2..=n / 2 {
            out.push(Building {
                east: i as f64 * spacing + rng.random_range(-0.2..0.2) * spacing,
                north: j as f64 * spacing + rng.random_range(-0.2..0.2) * spacing,
                length: rng.random_range(16.0..26.0),
                width: rng.random_range(12.0..18.0),
                eave: rng.random_range(4.0..9.0),
                pitch: rng.random_range(25.0..40.0),
                azimuth: [0.0, 45.0, 90.0, 135.0][rng.random_range(0..4)] + rng.random_range(-10.0..10.0),
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn true_points_lie_on_the_scene() {
        let survey = SyntheticSurvey {
            strips: vec![NominalStrip {
                flying_height: 500.0,
                length: 200.0,
                pulse_rate: 5000.0,
                scan_rate: 20.0,
                ..Default::default()
            }],
            scene: Scene {
                ground: Ground::Plane { ge: 0.05, gn: -0.02 },
                buildings: building_grid(300.0, 60.0, 3),
            },
            truth: SystemModel::default(),
            range_noise: 0.0,
            angle_noise: 0.0,
            attitude_oscillation: (1.0, 0.5),
            seed: 1,
        };
        let d = survey.generate();
        let geo = Georeferencer::new(&survey.truth);
        let mut roof = 0;
        for m in &d.measurements {
            let x = d.frame.to_local(&geo.point(&d.trajectory, m).unwrap());
            let g = survey.scene.ground.height(x.x, x.y);
            if (x.z - g).abs() > 1e-6 {
                // Not on the ground: on a roof face, above the ground (1 µm tolerance: rounding of
                // ECEF coordinates of 6·10⁶ m).
                roof += 1;
                assert!(survey.scene.buildings.iter().any(|b| b.inside(x.x, x.y)), "{x:?}");
            }
        }
        assert!(roof > 50, "{roof} roof points");
    }
}
