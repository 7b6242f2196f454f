//! The nominal strip that stands for a survey: its flying height, field of view, speed, centre and
//! ground, from which the survey's default calibration design is built
//! ([`alscal_design::CalibrationDesign::standard`]).
//!
//! - flying height: the median over a thin sample of the pulses of `ρ cos α` (range times the
//!   cosine of the scan angle), clamped to 50 m – 10 km (1000 m without a pulse);
//! - field of view: twice the largest |scan angle|, clamped to 2°–120°;
//! - speed: the trajectory's path length over its duration (strips flown back and forth
//!   included), clamped to 5–300 m/s;
//! - centre and ground: the first point of the sensitivity map and the median height of the map's
//!   points (the trajectory's first epoch and 0 m without points).

use crate::analysis::SensitivityReport;
use alscal_design::NominalStrip;
use alscal_model::geodesy::Geodetic;
use alscal_model::georef::Measurement;
use alscal_model::trajectory::Trajectory;

/// Every this many pulses one enters the median of the flying height.
const HEIGHT_SAMPLE_STEP: usize = 97;

/// Flying heights and the largest scan angle of a survey's pulses, accumulated chunk by chunk.
#[derive(Clone, Debug, Default)]
pub struct SurveyGeometry {
    heights: Vec<f64>,
    max_angle: f64,
}

impl SurveyGeometry {
    /// Adds a chunk of pulses (non-finite ranges and angles are skipped).
    pub fn add(&mut self, ms: &[Measurement]) {
        // A thin sample is enough for a median.
        for m in ms.iter().step_by(HEIGHT_SAMPLE_STEP) {
            if m.range.is_finite() && m.scan_angle.is_finite() {
                self.heights.push(m.range * m.scan_angle.cos());
            }
        }
        for m in ms {
            if m.scan_angle.is_finite() {
                self.max_angle = self.max_angle.max(m.scan_angle.abs());
            }
        }
    }

    /// The nominal strip of the survey flown along `trajectory`, whose sensitivity analysis is
    /// `report` (module documentation).
    pub fn nominal(&mut self, trajectory: &Trajectory, report: &SensitivityReport) -> NominalStrip {
        self.heights.sort_by(|a, b| a.total_cmp(b));
        let h = self
            .heights
            .get(self.heights.len() / 2)
            .copied()
            .unwrap_or(1000.0)
            .clamp(50.0, 10_000.0);
        let fov = (2.0 * self.max_angle.to_degrees()).clamp(2.0, 120.0);
        let s = trajectory.samples();
        let (a, b) = (s[0], s[s.len() - 1]);
        // Mean ground speed: the path length over the time (strips flown back and forth included).
        let dist = s
            .windows(2)
            .map(|w| {
                let p = Geodetic::new(w[0].lat, w[0].lon, w[0].height).to_ecef();
                let q = Geodetic::new(w[1].lat, w[1].lon, w[1].height).to_ecef();
                (p - q).norm()
            })
            .sum::<f64>()
            .max(1.0);
        let speed = (dist / (b.time - a.time)).clamp(5.0, 300.0);
        let (lat, lon) = report
            .map
            .first()
            .map(|m| (m.lat, m.lon))
            .unwrap_or((a.lat.to_degrees(), a.lon.to_degrees()));
        let mut ground: Vec<f64> = report.map.iter().map(|m| m.height).collect();
        ground.sort_by(|x, y| x.total_cmp(y));
        NominalStrip {
            flying_height: h,
            fov,
            speed,
            lat,
            lon,
            ground_height: ground.get(ground.len() / 2).copied().unwrap_or(0.0),
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::analyse;
    use crate::budget::ErrorBudget;
    use alscal_model::system::SystemModel;

    #[test]
    fn a_nominal_strip_s_survey_gives_back_its_height_field_of_view_and_speed() {
        let strip = NominalStrip {
            flying_height: 800.0,
            fov: 50.0,
            speed: 70.0,
            pulse_rate: 2000.0,
            scan_rate: 20.0,
            length: 400.0,
            ground_height: 120.0,
            ..Default::default()
        };
        let system = SystemModel::default();
        let trajectory = strip.trajectory().unwrap();
        let ms = strip.measurements(&system, &trajectory).unwrap();
        let report = analyse(&system, &ErrorBudget::seed(), &trajectory, &ms, None).unwrap();
        let mut g = SurveyGeometry::default();
        for chunk in ms.chunks(1000) {
            g.add(chunk);
        }
        let n = g.nominal(&trajectory, &report);
        // Flat ground: ρ cos α is the flying height (to the Earth's curvature over the swath).
        assert!((n.flying_height - 800.0).abs() < 1.0, "{}", n.flying_height);
        assert!((n.fov - 50.0).abs() < 0.5, "{}", n.fov);
        assert!((n.speed - 70.0).abs() < 0.1, "{}", n.speed);
        assert!((n.ground_height - 120.0).abs() < 1e-3, "{}", n.ground_height);
        assert!((n.lat - 37.5).abs() < 0.01 && (n.lon - 127.0).abs() < 0.01);
    }

    #[test]
    fn without_pulses_the_defaults_stand() {
        let strip = NominalStrip {
            pulse_rate: 200.0,
            scan_rate: 10.0,
            length: 50.0,
            ..Default::default()
        };
        let trajectory = strip.trajectory().unwrap();
        let ms = strip.measurements(&SystemModel::default(), &trajectory).unwrap();
        let report = analyse(&SystemModel::default(), &ErrorBudget::seed(), &trajectory, &ms, None).unwrap();
        let n = SurveyGeometry::default().nominal(&trajectory, &report);
        assert_eq!(n.flying_height, 1000.0);
        assert_eq!(n.fov, 2.0);
    }
}
