//! Scan patterns: the true (mirror) beam angles as functions of time: the scan angle `α*` and,
//! for the Palmer pattern, the along-track angle `β` (the beam is `Ry(ε + β)·(0, sin α*, cos α*)`
//! in the scanner frame, see `alscal_model::georef`).
//!
//! With `A = FOV/2` and `f` the scan rate:
//!
//! - **sawtooth** (oscillating mirror at constant angular speed): `α* = A (4 |φ − ½| − 1)` with
//!   `φ = frac(f t)`, a zigzag of two lines per period;
//! - **sinusoidal** (galvanometer): `α* = A sin(2π f t)`;
//! - **polygon** (rotating polygon, one line per facet): the facet sweeps `A/0.8` either side
//!   over a period, `α* = (A/0.8)(2φ − 1)`, and pulses outside the field of view are not emitted
//!   (80 % duty cycle);
//! - **palmer** (a nutating mirror, the conical or elliptical scanner of e.g. Leica's bathymetric
//!   and Riegl's VQ-880 systems): with `B` = `along_fov`/2 and `θ = 2π f t`, the beam points along
//!   `(tan B cos θ, tan A sin θ, 1)` (normalised), an ellipse on level ground of semi-axes
//!   `h tan B` along and `h tan A` across track; so `α* = asin(u_y)` and `β = atan2(u_x, u_z)`.
//!   Each revolution looks forward (`β > 0`) and backward: each ground point is seen twice, from
//!   two directions, in one pass.

use crate::scenario::{ScanPattern, ScannerConfig};

/// Polygon duty cycle: the part of each facet's sweep inside the field of view.
const POLYGON_DUTY: f64 = 0.8;

/// A scan pattern ready to evaluate.
#[derive(Copy, Clone, Debug)]
pub struct Scan {
    pattern: ScanPattern,
    half_fov: f64,
    /// `tan A` and `tan B` of the Palmer ellipse.
    tan_across: f64,
    tan_along: f64,
    rate: f64,
}

/// The beam angles of one pulse, radians.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct BeamAngles {
    /// Scan angle `α*`, positive to starboard.
    pub scan: f64,
    /// Along-track angle `β`, positive forward (zero for the planar patterns).
    pub along: f64,
}

impl Scan {
    /// From the scanner configuration.
    pub fn new(c: &ScannerConfig) -> Self {
        Self {
            pattern: c.pattern,
            half_fov: (0.5 * c.fov).to_radians(),
            tan_across: (0.5 * c.fov).to_radians().tan(),
            tan_along: (0.5 * c.along_fov).to_radians().tan(),
            rate: c.scan_rate,
        }
    }
    /// True if the pattern's beam leaves the scan plane (pulses carry an along-track angle).
    pub fn is_conical(&self) -> bool {
        self.pattern == ScanPattern::Palmer
    }
    /// The true scan angle (radians) at time `t`, or `None` if no pulse is emitted then.
    #[inline]
    pub fn angle(&self, t: f64) -> Option<f64> {
        self.angles(t).map(|a| a.scan)
    }
    /// The true beam angles at time `t`, or `None` if no pulse is emitted then.
    #[inline]
    pub fn angles(&self, t: f64) -> Option<BeamAngles> {
        let x = self.rate * t;
        let phase = x - x.floor();
        let planar = |scan| BeamAngles { scan, along: 0.0 };
        match self.pattern {
            ScanPattern::Sawtooth => Some(planar(self.half_fov * (4.0 * (phase - 0.5).abs() - 1.0))),
            ScanPattern::Sinusoidal => Some(planar(self.half_fov * (core::f64::consts::TAU * phase).sin())),
            ScanPattern::Polygon => {
                let a = self.half_fov / POLYGON_DUTY * (2.0 * phase - 1.0);
                (a.abs() <= self.half_fov).then_some(planar(a))
            }
            ScanPattern::Palmer => {
                let (s, c) = (core::f64::consts::TAU * phase).sin_cos();
                let (ux, uy) = (self.tan_along * c, self.tan_across * s);
                Some(BeamAngles {
                    scan: (uy / (ux * ux + uy * uy + 1.0).sqrt()).asin(),
                    along: ux.atan(),
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(pattern: ScanPattern) -> ScannerConfig {
        ScannerConfig {
            pattern,
            fov: 60.0,
            along_fov: 40.0,
            scan_rate: 50.0,
            ..Default::default()
        }
    }

    #[test]
    fn patterns_span_the_field_of_view() {
        for p in [ScanPattern::Sawtooth, ScanPattern::Sinusoidal, ScanPattern::Polygon] {
            let s = Scan::new(&cfg(p));
            let mut lo: f64 = 0.0;
            let mut hi: f64 = 0.0;
            let mut emitted = 0;
            for k in 0..100_000 {
                if let Some(a) = s.angle(k as f64 * 1e-5) {
                    lo = lo.min(a);
                    hi = hi.max(a);
                    emitted += 1;
                }
            }
            assert!(
                (hi - 30f64.to_radians()).abs() < 1e-3 && (lo + 30f64.to_radians()).abs() < 1e-3,
                "{p:?}"
            );
            let expected = if p == ScanPattern::Polygon { 80_000 } else { 100_000 };
            assert!((emitted as i64 - expected).abs() < 100, "{p:?} {emitted}");
        }
        // Sawtooth: constant angular speed 4 A f.
        let s = Scan::new(&cfg(ScanPattern::Sawtooth));
        let (a, b) = (s.angle(0.001).unwrap(), s.angle(0.002).unwrap());
        assert!(((a - b).abs() / 0.001 - 4.0 * 30f64.to_radians() * 50.0).abs() < 1e-6);
    }

    #[test]
    fn palmer_beam_traces_the_ellipse() {
        // On level ground at height h below an aligned scanner, the beam Ry(β)(0, sin α, cos α)
        // meets z = h at x = h tan β and y = h tan α / cos β (since u_z = cos α cos β): the points
        // must satisfy (x / h tan B)² + (y / h tan A)² = 1 with A = 30°, B = 20°.
        let s = Scan::new(&cfg(ScanPattern::Palmer));
        assert!(s.is_conical());
        let (ta, tb) = (30f64.to_radians().tan(), 20f64.to_radians().tan());
        let mut forward = 0;
        for k in 0..1000 {
            let a = s.angles(k as f64 * 1e-5).expect("a Palmer scanner always emits");
            let (x, y) = (a.along.tan(), a.scan.tan() / a.along.cos());
            let e = (x / tb).powi(2) + (y / ta).powi(2);
            // Double-precision rounding of a few trigonometric calls: 1e-12.
            assert!((e - 1.0).abs() < 1e-12, "ellipse residual {e} at k = {k}");
            forward += (a.along > 0.0) as usize;
            assert!(a.scan.abs() <= 30f64.to_radians() + 1e-12);
        }
        // Half of each revolution looks forward: 1000 pulses span half a revolution at 50 Hz.
        let fwd_full: usize = (0..2000)
            .filter(|k| s.angles(*k as f64 * 1e-5).unwrap().along > 0.0)
            .count();
        assert!((fwd_full as i64 - 1000).abs() <= 2, "{fwd_full}");
        assert!(forward > 0);
        // The planar patterns never leave the scan plane.
        for p in [ScanPattern::Sawtooth, ScanPattern::Sinusoidal, ScanPattern::Polygon] {
            let s = Scan::new(&cfg(p));
            assert!(!s.is_conical());
            assert!((0..100)
                .filter_map(|k| s.angles(k as f64 * 1e-4))
                .all(|a| a.along == 0.0));
        }
    }
}
