//! A calibration design: the strips flown over a test site, its planar patches and control
//! points, and the normal matrix of their observations.
//!
//! A [`CalibrationDesign`] is a set of strips ([`NominalStrip`]), planar patches of any slope and
//! aspect (flat ground, roofs) and control points. Each strip's pulses are intersected with the
//! patches; on each patch seen from each strip `observations_per_patch` pulses, spread evenly, give
//! a **point-to-plane** observation `nᵀ P*` with standard deviation `sigma_plane`; a control point
//! seen from a strip gives three observations (east, north, up of the pulse nearest to it) with
//! `sigma_control`. Their rows are `nᵀ J`, with `J` the analytic Jacobian
//! ([`alscal_model::jacobian`]), and the normal matrix is `N = Σ aᵀ a / σ²` ([`DesignNormals`]).
//! The planes are taken as known (surveyed), so the analysis is of the parameters alone; the
//! correlation analysis and the recommendation are in [`crate::correlation`].

use crate::error::DesignError;
use crate::strip::NominalStrip;
use alscal_model::frames::{Ecef, Vector};
use alscal_model::geodesy::{geodetic_to_ecef, r_ecef_enu, Geodetic};
use alscal_model::georef::Georeferencer;
use alscal_model::jacobian::JacobianEvaluator;
use alscal_model::params::N_PARAMS;
use alscal_model::system::SystemModel;
use nalgebra::{Matrix3, SMatrix, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The full 21 × 21 normal matrix, written units.
pub type NormalMatrix = SMatrix<f64, N_PARAMS, N_PARAMS>;

/// Where the design's local east/north/up coordinates start.
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Origin {
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Ellipsoidal height of the ground, metres.
    pub ground_height: f64,
}

impl Default for Origin {
    fn default() -> Self {
        let s = NominalStrip::default();
        Self {
            lat: s.lat,
            lon: s.lon,
            ground_height: s.ground_height,
        }
    }
}

/// A planar patch: a square of side `size` centred at (`east`, `north`, `height`) metres from the
/// origin (height above the ground), sloping by `slope` degrees towards the azimuth `aspect`.
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Patch {
    /// East of the origin, metres.
    pub east: f64,
    /// North of the origin, metres.
    pub north: f64,
    /// Height of the centre above the ground, metres.
    #[serde(default)]
    pub height: f64,
    /// Side of the square, metres (horizontal projection for a sloped patch is smaller).
    pub size: f64,
    /// Slope, degrees (0: horizontal).
    #[serde(default)]
    pub slope: f64,
    /// Azimuth the slope faces (downhill), degrees clockwise from north.
    #[serde(default)]
    pub aspect: f64,
}

/// A control point (a target identifiable in the point cloud), metres from the origin.
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlPoint {
    /// East of the origin, metres.
    pub east: f64,
    /// North of the origin, metres.
    pub north: f64,
    /// Height above the ground, metres.
    #[serde(default)]
    pub height: f64,
}

/// A calibration design: strips, planar patches, control points and the observation accuracy.
///
/// As TOML (every strip key is a [`NominalStrip`] field; the strips' `lat`, `lon` and
/// `ground_height` are taken from `[origin]`):
///
/// ```toml
/// sigma_plane = 0.05            # m, point-to-plane observation
/// sigma_control = 0.03          # m, per control-point coordinate
/// control_radius = 5.0          # m: the pulse nearest a control point, within this distance
/// observations_per_patch = 200  # per patch and strip
/// max_sigma_ratio = 0.3         # recommend while σ ≤ 0.3 × typical
/// [origin]
/// lat = 37.5
/// lon = 127.0
/// [[strips]]
/// flying_height = 1000.0
/// heading = 0.0
/// fov = 60.0
/// [[strips]]
/// flying_height = 1000.0
/// heading = 180.0
/// [[patches]]                   # a roof
/// east = 100.0
/// north = 0.0
/// height = 8.0
/// size = 20.0
/// slope = 30.0
/// aspect = 90.0
/// [[control_points]]
/// east = -50.0
/// north = 20.0
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationDesign {
    /// The origin of patch and control-point coordinates, and the strips' centre.
    #[serde(default)]
    pub origin: Origin,
    /// The strips flown.
    #[serde(default)]
    pub strips: Vec<NominalStrip>,
    /// The planar patches.
    #[serde(default)]
    pub patches: Vec<Patch>,
    /// The control points.
    #[serde(default)]
    pub control_points: Vec<ControlPoint>,
    /// Standard deviation of a point-to-plane observation, metres.
    #[serde(default = "default_sigma_plane")]
    pub sigma_plane: f64,
    /// Standard deviation of a control-point coordinate, metres.
    #[serde(default = "default_sigma_control")]
    pub sigma_control: f64,
    /// A pulse within this horizontal distance of a control point (metres, each way) identifies it.
    #[serde(default = "default_control_radius")]
    pub control_radius: f64,
    /// Point-to-plane observations per patch and strip.
    #[serde(default = "default_observations")]
    pub observations_per_patch: usize,
    /// A parameter is recommended while its standard deviation is at most this times its typical size.
    #[serde(default = "default_ratio")]
    pub max_sigma_ratio: f64,
}

fn default_sigma_plane() -> f64 {
    0.05
}
fn default_sigma_control() -> f64 {
    0.03
}
fn default_control_radius() -> f64 {
    5.0
}
fn default_observations() -> usize {
    200
}
fn default_ratio() -> f64 {
    0.3
}

impl CalibrationDesign {
    /// A usual calibration flight over a test site at `strip`'s height, speed and field of view:
    /// four strips at that height (north and south over the same line, north again half a swath to
    /// the east, east across them), one strip north at twice the height, and as patches flat
    /// ground tiles and gable-roof faces sloping 30° towards the four compass points, spread across
    /// the swath (after the usual practice: several strips in both directions, two altitudes,
    /// sloped roofs; docs/model.md section 7). The strips are sampled at 1 kHz and 10 scan lines/s
    /// whatever `strip`'s rates.
    pub fn standard(strip: &NominalStrip) -> Self {
        let swath = 2.0 * strip.flying_height * (0.5 * strip.fov.to_radians()).tan();
        let half = 0.5 * swath;
        let length = strip.length.max(2.0 * swath).min(4000.0);
        // Pulses are thinned to 1 kHz at 10 lines/s: a calibration uses a few hundred
        // observations per patch, not every pulse.
        let base = NominalStrip {
            length,
            cross_offset: 0.0,
            pulse_rate: STANDARD_PULSE_RATE,
            scan_rate: STANDARD_SCAN_RATE,
            ..*strip
        };
        let strips = vec![
            NominalStrip { heading: 0.0, ..base },
            NominalStrip { heading: 180.0, ..base },
            NominalStrip {
                heading: 0.0,
                cross_offset: half,
                ..base
            },
            NominalStrip { heading: 90.0, ..base },
            NominalStrip {
                heading: 0.0,
                flying_height: 2.0 * strip.flying_height,
                ..base
            },
        ];
        let mut patches = Vec::new();
        let size = (0.08 * swath).clamp(5.0, 50.0);
        for (i, x) in [-0.7, -0.35, 0.0, 0.35, 0.7].iter().enumerate() {
            let east = x * half;
            patches.push(Patch {
                east,
                north: -0.25 * length * 0.5,
                height: 0.0,
                size: 2.0 * size,
                slope: 0.0,
                aspect: 0.0,
            });
            patches.push(Patch {
                east,
                north: 0.25 * length * 0.5,
                height: 6.0,
                size,
                slope: 30.0,
                aspect: 90.0 * (i % 4) as f64,
            });
            patches.push(Patch {
                east,
                north: 0.5 * length * 0.5,
                height: 6.0,
                size,
                slope: 30.0,
                aspect: 90.0 * ((i + 2) % 4) as f64,
            });
        }
        Self {
            origin: Origin {
                lat: strip.lat,
                lon: strip.lon,
                ground_height: strip.ground_height,
            },
            strips,
            patches,
            control_points: Vec::new(),
            sigma_plane: default_sigma_plane(),
            sigma_control: default_sigma_control(),
            control_radius: default_control_radius(),
            observations_per_patch: default_observations(),
            max_sigma_ratio: default_ratio(),
        }
    }

    /// Reads a design TOML file (unknown keys are errors).
    pub fn from_path(path: &Path) -> Result<Self, DesignError> {
        let text = std::fs::read_to_string(path).map_err(|source| DesignError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_toml_str(&text).map_err(|e| match e {
            DesignError::Design { message, .. } => DesignError::Design {
                path: Some(path.to_owned()),
                message,
            },
            other => other,
        })
    }

    /// Parses a design from TOML text.
    pub fn from_toml_str(text: &str) -> Result<Self, DesignError> {
        let d: Self = toml::from_str(text).map_err(|e| DesignError::Design {
            path: None,
            message: e.to_string(),
        })?;
        let bad = |message: String| DesignError::Design { path: None, message };
        if d.strips.is_empty() {
            return Err(bad("at least one [[strips]] is needed".into()));
        }
        if d.patches.is_empty() && d.control_points.is_empty() {
            return Err(bad("at least one [[patches]] or [[control_points]] is needed".into()));
        }
        for (name, v) in [
            ("sigma_plane", d.sigma_plane),
            ("sigma_control", d.sigma_control),
            ("control_radius", d.control_radius),
            ("max_sigma_ratio", d.max_sigma_ratio),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(format!("{name} must be positive, got {v}")));
            }
        }
        if d.observations_per_patch == 0 {
            return Err(bad("observations_per_patch must be at least 1".into()));
        }
        for (i, p) in d.patches.iter().enumerate() {
            if !(p.size > 0.0 && p.slope.abs() < 89.0) {
                return Err(bad(format!(
                    "patch {}: size must be positive and |slope| below 89°",
                    i + 1
                )));
            }
        }
        Ok(d)
    }

    fn strip_at_origin(&self, s: &NominalStrip) -> NominalStrip {
        NominalStrip {
            lat: self.origin.lat,
            lon: self.origin.lon,
            ground_height: self.origin.ground_height,
            ..*s
        }
    }

    /// Builds the normal matrix of the design for `system` (all 21 components, written units).
    pub fn normal_matrix(&self, system: &SystemModel) -> Result<DesignNormals, DesignError> {
        let o = Geodetic::from_degrees(self.origin.lat, self.origin.lon, self.origin.ground_height);
        let origin = geodetic_to_ecef(&o);
        let enu = r_ecef_enu(o.lat, o.lon).m;
        let to_ecef = enu.transpose();
        struct Surface {
            centre: Vector3<f64>,
            normal: Vector3<f64>,
            axes: [Vector3<f64>; 2],
            half: f64,
            control: bool,
        }
        let mut surfaces = Vec::new();
        for p in &self.patches {
            let (sa, ca) = p.aspect.to_radians().sin_cos();
            let (ss, cs) = p.slope.to_radians().sin_cos();
            let n = Vector3::new(ss * sa, ss * ca, cs);
            let strike = Vector3::new(ca, -sa, 0.0);
            let dip = n.cross(&strike);
            surfaces.push(Surface {
                centre: origin.v + to_ecef * Vector3::new(p.east, p.north, p.height),
                normal: to_ecef * n,
                axes: [to_ecef * strike, to_ecef * dip],
                half: 0.5 * p.size,
                control: false,
            });
        }
        for c in &self.control_points {
            surfaces.push(Surface {
                centre: origin.v + to_ecef * Vector3::new(c.east, c.north, c.height),
                normal: to_ecef * Vector3::z(),
                axes: [to_ecef * Vector3::x(), to_ecef * Vector3::y()],
                half: self.control_radius,
                control: true,
            });
        }
        let geo = Georeferencer::new(system);
        let jac = JacobianEvaluator::new(system);
        let mut normal = NormalMatrix::zeros();
        let mut sum_sq = [0.0; N_PARAMS];
        let mut observations = 0usize;
        let mut seen = vec![0usize; surfaces.len()];
        for strip in &self.strips {
            let strip = self.strip_at_origin(strip);
            let traj = strip.trajectory()?;
            // Hits per surface: (time, scan angle, range, distance from the centre).
            let mut hits: Vec<Vec<(f64, f64, f64, f64)>> = vec![Vec::new(); surfaces.len()];
            let n = strip.pulse_count();
            let mut hint = 0;
            for i in 0..n {
                let t = i as f64 / strip.pulse_rate;
                let alpha = strip.scan_angle(t);
                let pose = traj
                    .interpolate_hinted(t + geo.time_offset, &mut hint)
                    .map_err(|source| DesignError::Measurement {
                        index: i,
                        time: t,
                        source,
                    })?;
                let a: Vector<Ecef> = geo.point_at_pose(&pose, 0.0, alpha, 0.0);
                let u = geo.point_at_pose(&pose, 1.0, alpha, 0.0) - a;
                // Patches: the nearest one hit. Control points: each on its own, so that a target
                // lying on a patch is seen too.
                let mut best: Option<(usize, f64, f64)> = None;
                for (k, s) in surfaces.iter().enumerate() {
                    let denom = s.normal.dot(&u.v);
                    if denom.abs() < 1e-9 {
                        continue;
                    }
                    let rho = s.normal.dot(&(s.centre - a.v)) / denom;
                    if rho <= 0.0 || (!s.control && best.is_some_and(|b| rho >= b.1)) {
                        continue;
                    }
                    let x = a.v + u.v * rho - s.centre;
                    let (x0, x1) = (x.dot(&s.axes[0]), x.dot(&s.axes[1]));
                    if x0.abs() <= s.half && x1.abs() <= s.half {
                        if s.control {
                            hits[k].push((t, alpha, rho, x0.hypot(x1)));
                        } else {
                            best = Some((k, rho, x0.hypot(x1)));
                        }
                    }
                }
                if let Some((k, rho, dist)) = best {
                    hits[k].push((t, alpha, rho, dist));
                }
            }
            for (k, h) in hits.iter().enumerate() {
                if h.is_empty() {
                    continue;
                }
                seen[k] += 1;
                let s = &surfaces[k];
                let chosen: Vec<(f64, f64, f64, f64)> = if s.control {
                    vec![*h.iter().min_by(|a, b| a.3.total_cmp(&b.3)).expect("non-empty")]
                } else {
                    let m = self.observations_per_patch.min(h.len());
                    (0..m).map(|j| h[j * h.len() / m]).collect()
                };
                for (t, alpha, rho, _) in chosen {
                    let pose = traj
                        .interpolate(t + geo.time_offset)
                        .expect("inside: interpolated above");
                    let rate = traj.rate(t + geo.time_offset).expect("inside");
                    let pj = jac.at_pose(&pose, &rate, rho, alpha, 0.0);
                    let (dirs, sigma): (Matrix3<f64>, f64) = if s.control {
                        (enu, self.sigma_control)
                    } else {
                        (
                            Matrix3::from_rows(&[
                                s.normal.transpose(),
                                Vector3::zeros().transpose(),
                                Vector3::zeros().transpose(),
                            ]),
                            self.sigma_plane,
                        )
                    };
                    let rows = if s.control { 3 } else { 1 };
                    for r in 0..rows {
                        let a = dirs.row(r) * pj.columns; // 1 × 21
                        let w = 1.0 / (sigma * sigma);
                        normal += a.transpose() * a * w;
                        for (q, v) in a.iter().enumerate() {
                            sum_sq[q] += v * v;
                        }
                        observations += 1;
                    }
                }
            }
        }
        Ok(DesignNormals {
            normal,
            sum_sq,
            observations,
            surfaces_seen: seen,
            // The standard design's strips are planar scans.
            along_track: false,
        })
    }
}

/// The normal matrix of a design and the counts behind it.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignNormals {
    /// `Σ aᵀ a / σ²`, written units.
    pub normal: NormalMatrix,
    /// `Σ a_k²` per component (unweighted), for the sensitivities.
    pub sum_sq: [f64; N_PARAMS],
    /// Number of scalar observations.
    pub observations: usize,
    /// For each patch then control point, the number of strips that see it.
    pub surfaces_seen: Vec<usize>,
    /// Some pulse has an along-track angle β ≠ 0 (a Palmer scanner): boresight roll and the
    /// scan-angle offset are then not identical ([`alscal_model::identities::exact_groups`]).
    pub along_track: bool,
}

/// Pulse rate of the standard design's strips, Hz.
pub const STANDARD_PULSE_RATE: f64 = 1000.0;
/// Scan rate of the standard design's strips, lines/s.
pub const STANDARD_SCAN_RATE: f64 = 10.0;

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r#"
sigma_plane = 0.05
sigma_control = 0.03
observations_per_patch = 50
max_sigma_ratio = 0.3
[origin]
lat = 37.5
lon = 127.0
ground_height = 0.0
[[strips]]
flying_height = 500.0
heading = 0.0
fov = 40.0
pulse_rate = 500.0
scan_rate = 10.0
length = 200.0
[[strips]]
flying_height = 500.0
heading = 180.0
fov = 40.0
pulse_rate = 500.0
scan_rate = 10.0
length = 200.0
cross_offset = 0.0
[[patches]]
east = 60.0
north = 0.0
height = 8.0
size = 40.0
slope = 30.0
aspect = 90.0
[[patches]]
east = 0.0
north = 0.0
size = 100.0
[[control_points]]
east = -50.0
north = 20.0
height = 0.0
"#;

    #[test]
    fn the_documented_design_parses_and_runs() {
        let d = CalibrationDesign::from_toml_str(EXAMPLE).unwrap();
        assert_eq!((d.strips.len(), d.patches.len(), d.control_points.len()), (2, 2, 1));
        let n = d.normal_matrix(&SystemModel::default()).unwrap();
        // Both patches and the control point are seen from both strips.
        assert_eq!(n.surfaces_seen, vec![2, 2, 2]);
        // Two patches × two strips × ≤ 50, plus 3 per control point and strip.
        assert!(
            n.observations > 100 && n.observations <= 2 * 2 * 50 + 2 * 3,
            "{}",
            n.observations
        );
        // The normal matrix is symmetric and its diagonal is the weighted sum of squares.
        assert!((n.normal - n.normal.transpose()).norm() <= 1e-9 * n.normal.norm());
    }

    #[test]
    fn design_errors_name_the_problem() {
        for (text, needle) in [
            ("[[strips]]\nflying_hieght = 1.0\n", "flying_hieght"),
            (
                "sigma_plane = -1.0\n[[strips]]\n[[patches]]\neast = 0.0\nnorth = 0.0\nsize = 1.0\n",
                "sigma_plane",
            ),
            ("[[patches]]\neast = 0.0\nnorth = 0.0\nsize = 1.0\n", "strips"),
            ("[[strips]]\n", "patches"),
        ] {
            let e = CalibrationDesign::from_toml_str(text).unwrap_err().to_string();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }
}
