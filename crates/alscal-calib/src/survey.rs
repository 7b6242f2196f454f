//! The survey being calibrated: trajectory, measurements with their strips, and a local
//! east/north/up frame in which point clouds, planes and discrepancies are expressed.
//!
//! Points are georeferenced with the full multi-sensor equation (docs/model.md section 4,
//! [`Georeferencer`]) at the current parameter estimates, then carried into the local frame by
//! the rigid map `x = R_ENU (P_W − O)` (metres, exact: no projection distortion).

use crate::error::CalibError;
use crate::timevarying::TvModel;
use alscal_model::frames::{Ecef, Rotation, Vector};
use alscal_model::geodesy::{ecef_to_geodetic, r_ecef_enu};
use alscal_model::georef::{Georeferencer, Measurement};
use alscal_model::rotation::RollPitchYaw;
use alscal_model::system::SystemModel;
use alscal_model::trajectory::Trajectory;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// A local east/north/up frame: origin `O` (ECEF) and rotation `R` (ECEF → ENU).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct LocalFrame {
    /// Origin, ECEF metres.
    pub origin: Vector3<f64>,
    /// ECEF → ENU rotation at the origin.
    pub r: Matrix3<f64>,
}

impl LocalFrame {
    /// The frame at an ECEF point.
    pub fn at(origin: &Vector<Ecef>) -> Self {
        let g = ecef_to_geodetic(origin);
        Self {
            origin: origin.v,
            r: r_ecef_enu(g.lat, g.lon).m,
        }
    }
    /// ECEF → local.
    #[inline]
    pub fn to_local(&self, p: &Vector<Ecef>) -> Vector3<f64> {
        self.r * (p.v - self.origin)
    }
    /// Local → ECEF.
    #[inline]
    pub fn to_ecef(&self, x: &Vector3<f64>) -> Vector<Ecef> {
        Vector::from_raw(self.r.transpose() * x + self.origin)
    }
}

/// Trajectory and measurements of a survey, with the strip of each measurement.
#[derive(Clone, Debug)]
pub struct Survey {
    /// The trajectory (IMU or antenna, as the system says).
    pub trajectory: Trajectory,
    /// The measurements.
    pub measurements: Vec<Measurement>,
    /// Strip (flight line) of each measurement.
    pub strips: Vec<u16>,
    /// The local frame.
    pub frame: LocalFrame,
}

const CHUNK: usize = 1 << 15;

/// Spread of the along-track angles above which the scanner is taken as conical, radians (1°).
const ALONG_TRACK_SPREAD: f64 = 0.017_453_292_519_943_295;

/// True if the measurements' along-track angles have a standard deviation above 1°
/// ([`Survey::has_along_track_angles`]).
fn along_angles_spread(ms: &[Measurement]) -> bool {
    let n = ms.len();
    if n < 2 {
        return false;
    }
    let mean = ms.iter().map(|m| m.along_angle).sum::<f64>() / n as f64;
    let var = ms.iter().map(|m| (m.along_angle - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    var.sqrt() > ALONG_TRACK_SPREAD
}

impl Survey {
    /// True if the pulses' along-track angles β spread by more than 1° (standard deviation): a
    /// conical (Palmer) scanner, whose β spans ± half its along-track field of view. Boresight roll
    /// and the scan-angle offset are then not identical: they differ by `Δα·β` about the scanner's z
    /// axis (docs/model.md section 7 needs β = 0). A planar scanner's β is zero, or, for measurements
    /// recovered from LAS points with a nominal system that differs from the one that made them,
    /// nearly constant: the difference is then `Δα·β̄`, a constant yaw of a few 1e-6 rad for
    /// β̄ ≈ 0.2°, and the two stay one parameter.
    pub fn has_along_track_angles(&self) -> bool {
        along_angles_spread(&self.measurements)
    }

    /// Checks that every measurement lies inside the trajectory (with `margin` seconds to spare for
    /// time-offset changes) and is finite, and fixes the local frame at the first point.
    pub fn new(
        trajectory: Trajectory,
        measurements: Vec<Measurement>,
        strips: Vec<u16>,
        system: &SystemModel,
    ) -> Result<Self, CalibError> {
        if measurements.len() != strips.len() {
            return Err(CalibError::Setting {
                name: "strips",
                message: format!("{} strip ids for {} measurements", strips.len(), measurements.len()),
            });
        }
        if measurements.is_empty() {
            return Err(CalibError::TooFewObservations {
                message: "no measurements".into(),
            });
        }
        let geo = Georeferencer::new(system);
        // Validate in parallel; report the first bad one.
        let bad = measurements
            .par_chunks(CHUNK)
            .enumerate()
            .filter_map(|(c, chunk)| {
                let mut hint = 0;
                for (j, m) in chunk.iter().enumerate() {
                    if let Err(source) = geo.point_hinted(&trajectory, m, &mut hint) {
                        return Some((c * CHUNK + j, source));
                    }
                }
                None
            })
            .min_by_key(|(i, _)| *i);
        if let Some((index, source)) = bad {
            return Err(CalibError::Model { index, source });
        }
        let first = geo.point(&trajectory, &measurements[0]).expect("validated");
        Ok(Self {
            trajectory,
            measurements,
            strips,
            frame: LocalFrame::at(&first),
        })
    }

    /// Number of measurements.
    pub fn len(&self) -> usize {
        self.measurements.len()
    }
    /// True if there are none (never, after [`Survey::new`]).
    pub fn is_empty(&self) -> bool {
        self.measurements.is_empty()
    }

    /// The distinct strip ids, ascending.
    pub fn strip_ids(&self) -> Vec<u16> {
        let mut seen = vec![false; 65536];
        for s in &self.strips {
            seen[*s as usize] = true;
        }
        (0..65536u32).filter(|s| seen[*s as usize]).map(|s| s as u16).collect()
    }

    /// Georeferences every measurement with `system` and, when given, the per-strip trajectory
    /// corrections, into the local frame, in parallel, into `out` (resized; no allocation when it
    /// already has the length). A pulse that a changed time offset moved outside the trajectory
    /// gives NaN.
    pub fn georeference_into(&self, system: &SystemModel, corrections: Option<&TvModel>, out: &mut Vec<[f64; 3]>) {
        let geo = Georeferencer::new(system);
        out.resize(self.measurements.len(), [0.0; 3]);
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, o)| {
            let mut hint = 0;
            for (j, x) in o.iter_mut().enumerate() {
                *x = self.point(&geo, corrections, c * CHUNK + j, &mut hint).into();
            }
        });
    }

    /// The local point of measurement `i` for a georeferencer, with its strip's trajectory
    /// correction when `corrections` has one: `ΔR_NG → ΔR_NG · D_k(t)`, `Δ_NED → Δ_NED + g_k(t)`
    /// ([`crate::timevarying`]). NaN outside the trajectory.
    #[inline]
    pub fn point(
        &self,
        geo: &Georeferencer,
        corrections: Option<&TvModel>,
        i: usize,
        hint: &mut usize,
    ) -> Vector3<f64> {
        let m = &self.measurements[i];
        let strip = corrections.and_then(|c| Some((c, c.strip_of(self.strips[i])?)));
        let p = match strip {
            Some((c, k)) => {
                let (ins, gnss) = c.correction(k, m.time);
                corrected(geo, &ins, &gnss).point_hinted(&self.trajectory, m, hint)
            }
            None => geo.point_hinted(&self.trajectory, m, hint),
        };
        match p {
            Ok(p) => self.frame.to_local(&p),
            Err(_) => Vector3::repeat(f64::NAN),
        }
    }
}

/// A georeferencer with a trajectory correction folded in: INS attitude `ins` (degrees about north,
/// east, down; `ΔR_NG · D`) and GNSS bias `gnss` (metres, north, east, down; added to `Δ_NED`).
#[inline]
pub fn corrected(geo: &Georeferencer, ins: &[f64; 3], gnss: &[f64; 3]) -> Georeferencer {
    let d = RollPitchYaw::new(ins[0].to_radians(), ins[1].to_radians(), ins[2].to_radians()).matrix();
    let mut g = *geo;
    g.dr_ng = Rotation::from_matrix(geo.dr_ng.m * d);
    g.gnss_bias = Vector::from_raw(geo.gnss_bias.v + Vector3::from(*gnss));
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pulses(beta: impl Fn(usize) -> f64) -> Vec<Measurement> {
        (0..1000)
            .map(|i| Measurement {
                time: i as f64 * 1e-3,
                range: 500.0,
                scan_angle: 0.0,
                along_angle: beta(i),
            })
            .collect()
    }

    #[test]
    fn only_a_spread_of_along_track_angles_makes_a_conical_scanner() {
        // Planar: β = 0.
        assert!(!along_angles_spread(&pulses(|_| 0.0)));
        // Recovered from LAS with a nominal system 0.2° off in pitch, with millidegree scatter:
        // nearly constant β.
        assert!(!along_angles_spread(&pulses(|i| (0.2
            + 0.001 * ((i % 7) as f64 - 3.0))
            .to_radians())));
        // Palmer with a 28° along-track field of view: β = 14° cos θ around the ellipse.
        assert!(along_angles_spread(&pulses(
            |i| 14f64.to_radians() * (i as f64 * 0.05).cos()
        )));
        // Too few pulses to tell.
        assert!(!along_angles_spread(&pulses(|_| 0.3)[..1]));
    }
}
