//! Scan patterns: the true (mirror) scan angle `α*` as a function of time.
//!
//! With `A = FOV/2` and `f` the scan rate:
//!
//! - **sawtooth** (oscillating mirror at constant angular speed): `α* = A (4 |φ − ½| − 1)` with
//!   `φ = frac(f t)`, a zigzag of two lines per period;
//! - **sinusoidal** (galvanometer): `α* = A sin(2π f t)`;
//! - **polygon** (rotating polygon, one line per facet): the facet sweeps `A/0.8` either side
//!   over a period, `α* = (A/0.8)(2φ − 1)`, and pulses outside the field of view are not emitted
//!   (80 % duty cycle).

use crate::scenario::{ScanPattern, ScannerConfig};

/// Polygon duty cycle: the part of each facet's sweep inside the field of view.
const POLYGON_DUTY: f64 = 0.8;

/// A scan pattern ready to evaluate.
#[derive(Copy, Clone, Debug)]
pub struct Scan {
    pattern: ScanPattern,
    half_fov: f64,
    rate: f64,
}

impl Scan {
    /// From the scanner configuration.
    pub fn new(c: &ScannerConfig) -> Self {
        Self {
            pattern: c.pattern,
            half_fov: (0.5 * c.fov).to_radians(),
            rate: c.scan_rate,
        }
    }
    /// The true scan angle (radians) at time `t`, or `None` if no pulse is emitted then.
    #[inline]
    pub fn angle(&self, t: f64) -> Option<f64> {
        let x = self.rate * t;
        let phase = x - x.floor();
        match self.pattern {
            ScanPattern::Sawtooth => Some(self.half_fov * (4.0 * (phase - 0.5).abs() - 1.0)),
            ScanPattern::Sinusoidal => Some(self.half_fov * (core::f64::consts::TAU * phase).sin()),
            ScanPattern::Polygon => {
                let a = self.half_fov / POLYGON_DUTY * (2.0 * phase - 1.0);
                (a.abs() <= self.half_fov).then_some(a)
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
}
