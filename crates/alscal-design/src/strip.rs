//! Nominal strips: flights that need no files, so a system or a calibration design can be
//! explored before it flies.
//!
//! A [`NominalStrip`] is a straight, level strip at constant speed and heading over flat ground
//! (the WGS84 ellipsoid raised to `ground_height`), scanned by an oscillating mirror: the scan
//! angle runs linearly from `−FOV/2` to `+FOV/2` and back, one scan line per `1/scan_rate`
//! seconds, one pulse per `1/pulse_rate` seconds. Each pulse's range is found by intersecting the
//! system's beam (its mounting, lever arms and current errors included) with the ground by Newton
//! iteration on the ellipsoidal height.
//!
//! The strip is centred on (`lat`, `lon`) and offset `cross_offset` metres to the right of that
//! point's line along the heading. Positions are those of the IMU (the trajectory reference point).

use crate::error::DesignError;
use alscal_model::frames::{Ecef, Vector};
use alscal_model::geodesy::{ecef_to_geodetic, prime_vertical_radius, r_ecef_enu, WGS84_E2};
use alscal_model::georef::{Georeferencer, Measurement};
use alscal_model::system::SystemModel;
use alscal_model::trajectory::{Pose, Trajectory, TrajectorySample};
use serde::{Deserialize, Serialize};

/// Seconds of trajectory kept before the first and after the last pulse (room for time offsets).
const TRAJECTORY_MARGIN_S: f64 = 2.0;

/// A straight, level strip over flat ground.
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NominalStrip {
    /// Flying height above the ground, metres.
    pub flying_height: f64,
    /// Ground speed, m/s.
    pub speed: f64,
    /// Full field of view, degrees (the scan angle spans ±FOV/2).
    pub fov: f64,
    /// Pulse rate, Hz.
    pub pulse_rate: f64,
    /// Scan lines per second, Hz.
    pub scan_rate: f64,
    /// Strip length, metres.
    pub length: f64,
    /// Heading, degrees clockwise from north.
    pub heading: f64,
    /// Offset of the flight line to the right of the centre point, metres.
    pub cross_offset: f64,
    /// Latitude of the strip centre, degrees.
    pub lat: f64,
    /// Longitude of the strip centre, degrees.
    pub lon: f64,
    /// Ellipsoidal height of the flat ground, metres.
    pub ground_height: f64,
}

impl Default for NominalStrip {
    /// 1000 m above the ground at 60 m/s, ±30°, 100 kHz, 50 lines/s, 1 km long, heading north,
    /// near Seoul (the seed's authors' city), ground on the ellipsoid.
    fn default() -> Self {
        Self {
            flying_height: 1000.0,
            speed: 60.0,
            fov: 60.0,
            pulse_rate: 100_000.0,
            scan_rate: 50.0,
            length: 1000.0,
            heading: 0.0,
            cross_offset: 0.0,
            lat: 37.5,
            lon: 127.0,
            ground_height: 0.0,
        }
    }
}

impl NominalStrip {
    /// Checks every value's range.
    pub fn validate(&self) -> Result<(), DesignError> {
        let check = |name: &'static str, value: f64, ok: bool, reason: &'static str| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(DesignError::BadDesignParameter { name, value, reason })
            }
        };
        check(
            "flying_height",
            self.flying_height,
            self.flying_height > 1.0 && self.flying_height < 20_000.0,
            "must be between 1 m and 20 km",
        )?;
        check(
            "speed",
            self.speed,
            self.speed > 0.0 && self.speed < 400.0,
            "must be between 0 and 400 m/s",
        )?;
        check(
            "fov",
            self.fov,
            self.fov > 0.0 && self.fov < 150.0,
            "must be between 0° and 150° (full angle)",
        )?;
        check("pulse_rate", self.pulse_rate, self.pulse_rate > 0.0, "must be positive")?;
        check(
            "scan_rate",
            self.scan_rate,
            self.scan_rate > 0.0 && self.scan_rate < self.pulse_rate,
            "must be positive and below the pulse rate",
        )?;
        check("length", self.length, self.length > 0.0, "must be positive")?;
        check("lat", self.lat, self.lat.abs() < 89.9, "must be within ±89.9°")?;
        for (name, v) in [
            ("heading", self.heading),
            ("cross_offset", self.cross_offset),
            ("lon", self.lon),
            ("ground_height", self.ground_height),
        ] {
            check(name, v, true, "must be finite")?;
        }
        let pulses = self.duration() * self.pulse_rate;
        check(
            "pulse_rate",
            self.pulse_rate,
            pulses < 2e9,
            "gives more than 2·10⁹ pulses for this strip",
        )?;
        Ok(())
    }

    /// Seconds from the first to the last pulse.
    pub fn duration(&self) -> f64 {
        self.length / self.speed
    }

    /// The flight line's position `along` metres from the strip centre (negative: before it).
    fn position(&self, along: f64) -> TrajectorySample {
        let psi = self.heading.to_radians();
        let north = along * psi.cos() - self.cross_offset * psi.sin();
        let east = along * psi.sin() + self.cross_offset * psi.cos();
        let lat0 = self.lat.to_radians();
        let h = self.ground_height + self.flying_height;
        let s = lat0.sin();
        let n_rad = prime_vertical_radius(s);
        let m_rad = n_rad * (1.0 - WGS84_E2) / (1.0 - WGS84_E2 * s * s);
        TrajectorySample {
            time: 0.0,
            lat: lat0 + north / (m_rad + h),
            lon: self.lon.to_radians() + east / ((n_rad + h) * lat0.cos()),
            height: h,
            roll: 0.0,
            pitch: 0.0,
            heading: psi,
        }
    }

    /// The trajectory: epochs every 0.5 s, from 2 s before the first pulse to 2 s after the last.
    pub fn trajectory(&self) -> Result<Trajectory, DesignError> {
        self.validate()?;
        let t0 = -TRAJECTORY_MARGIN_S;
        let t1 = self.duration() + TRAJECTORY_MARGIN_S;
        let n = ((t1 - t0) / 0.5).ceil() as usize;
        let samples = (0..=n)
            .map(|i| {
                let t = t0 + (t1 - t0) * i as f64 / n as f64;
                let mut s = self.position(-0.5 * self.length + self.speed * t);
                s.time = t;
                s
            })
            .collect();
        Trajectory::new(samples).map_err(|e| DesignError::BadDesignParameter {
            name: "trajectory",
            value: f64::NAN,
            reason: if matches!(e, alscal_model::ModelError::TooFewRecords(_)) {
                "too short"
            } else {
                "not valid"
            },
        })
    }

    /// The scan angle (radians) of the pulse at time `t`: a triangle wave of amplitude FOV/2.
    pub fn scan_angle(&self, t: f64) -> f64 {
        let a = 0.5 * self.fov.to_radians();
        let phase = (t * self.scan_rate).rem_euclid(2.0);
        if phase < 1.0 {
            -a + 2.0 * a * phase
        } else {
            a - 2.0 * a * (phase - 1.0)
        }
    }

    /// Number of pulses.
    pub fn pulse_count(&self) -> u64 {
        (self.duration() * self.pulse_rate).floor() as u64 + 1
    }

    /// The measurements of the strip for `system` (ranges to the flat ground), in time order.
    pub fn measurements(&self, system: &SystemModel, trajectory: &Trajectory) -> Result<Vec<Measurement>, DesignError> {
        self.validate()?;
        let geo = Georeferencer::new(system);
        let n = self.pulse_count();
        let mut out = Vec::with_capacity(n as usize);
        let mut hint = 0;
        for i in 0..n {
            let time = i as f64 / self.pulse_rate;
            let alpha = self.scan_angle(time);
            let pose = trajectory
                .interpolate_hinted(time + geo.time_offset, &mut hint)
                .map_err(|source| DesignError::Measurement { index: i, time, source })?;
            let range = range_to_height(&geo, &pose, alpha, self.ground_height, self.flying_height / alpha.cos());
            out.push(Measurement {
                time,
                range,
                scan_angle: alpha,
                along_angle: 0.0,
            });
        }
        Ok(out)
    }
}

/// The range at which the beam of `geo` at `pose` and scan angle `alpha` reaches the ellipsoidal
/// height `ground`: Newton on `h(ρ)`, whose derivative is the beam's up component. The point is
/// affine in the range, `P(ρ) = P(0) + ρ (P(1) − P(0))`.
pub fn range_to_height(geo: &Georeferencer, pose: &Pose, alpha: f64, ground: f64, start: f64) -> f64 {
    let p0 = geo.point_at_pose(pose, 0.0, alpha, 0.0);
    let u = geo.point_at_pose(pose, 1.0, alpha, 0.0) - p0;
    let mut rho = start;
    for _ in 0..8 {
        let p: Vector<Ecef> = p0 + u * rho;
        let g = ecef_to_geodetic(&p);
        let up = r_ecef_enu(g.lat, g.lon).m.row(2).transpose();
        let slope = up.dot(&u.v);
        let step = (g.height - ground) / slope;
        rho -= step;
        if step.abs() < 1e-7 {
            break;
        }
    }
    rho
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nominal_strip_points_lie_on_the_ground_across_the_field_of_view() {
        let strip = NominalStrip {
            pulse_rate: 2000.0,
            scan_rate: 10.0,
            length: 120.0,
            heading: 45.0,
            ground_height: 150.0,
            ..Default::default()
        };
        let system = SystemModel {
            lever_arm_scanner: Vector::new(0.2, 0.1, 0.4),
            ..Default::default()
        };
        let traj = strip.trajectory().unwrap();
        let ms = strip.measurements(&system, &traj).unwrap();
        assert_eq!(ms.len() as u64, strip.pulse_count());
        let geo = Georeferencer::new(&system);
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        for m in &ms {
            let g = ecef_to_geodetic(&geo.point(&traj, m).unwrap());
            assert!((g.height - 150.0).abs() < 1e-6, "{}", g.height);
            lo = lo.min(m.scan_angle);
            hi = hi.max(m.scan_angle);
            // Over flat ground the range is about H / cos α (the lever arm and curvature aside).
            assert!((m.range - 1000.0 / m.scan_angle.cos()).abs() < 1.0, "{}", m.range);
        }
        assert!((hi.to_degrees() - 30.0).abs() < 0.1 && (lo.to_degrees() + 30.0).abs() < 0.1);
    }

    #[test]
    fn bad_design_values_are_named() {
        let s = NominalStrip {
            fov: 200.0,
            ..Default::default()
        };
        assert!(s.validate().unwrap_err().to_string().contains("fov"));
        let s = NominalStrip {
            speed: f64::NAN,
            ..Default::default()
        };
        assert!(s.validate().unwrap_err().to_string().contains("speed"));
    }
}
