//! The navigation error model file (`navigation_noise.toml`): the slow, time-correlated part of a
//! GNSS/INS solution's errors, as a first-order Gauss–Markov process per axis.
//!
//! A post-processed trajectory's position and attitude errors are mostly slow: they wander over
//! minutes, so within one strip they look like a bias and between strips they differ. An
//! adjustment that treats its observations as independent (or correlated only over a few seconds)
//! then reports standard deviations that are far too small for every parameter that such a
//! wandering bias can imitate. `alscal calibrate --navigation-noise FILE` uses this model for the
//! covariance of its estimates (docs/calibration.md, "Time-correlated navigation errors").
//! The simulator writes the file for its own noise; for real data take the σ from the processing
//! software's accuracy report (e.g. the SMRMSG series) and a correlation time of a few minutes to
//! tens of minutes.
//!
//! ```toml
//! [gnss]               # position error of the trajectory, north, east, down
//! sigma = [0.02, 0.02, 0.03]   # steady-state standard deviation, metres
//! correlation_time = 1200.0    # seconds
//!
//! [ins]                # attitude error: a tilt of the local level about north, east, down,
//! sigma = [0.0025, 0.0025, 0.005]  # as [errors] ins_attitude (MODEL.md section 4), degrees
//! correlation_time = 1200.0
//! ```
//!
//! The covariance of one axis between times t and t' is `σ² exp(−|t − t'|/τ)`. A section left out
//! means no slow error of that kind; unknown keys are rejected.

use crate::atomic::write_atomic;
use crate::error::{FormatError, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One kind of slow navigation error: σ per north, east, down axis and one correlation time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaussMarkov {
    /// Steady-state standard deviation per axis (north, east, down): metres for GNSS, degrees for INS.
    pub sigma: [f64; 3],
    /// Correlation time τ, seconds.
    pub correlation_time: f64,
}

impl GaussMarkov {
    /// The covariance of axis `axis` between two epochs `dt` seconds apart: `σ² exp(−|dt|/τ)`.
    pub fn covariance(&self, axis: usize, dt: f64) -> f64 {
        self.sigma[axis] * self.sigma[axis] * (-dt.abs() / self.correlation_time).exp()
    }
}

/// The navigation error model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NavigationNoise {
    /// Trajectory position error (as `[errors] gnss_bias_ned`), metres.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gnss: Option<GaussMarkov>,
    /// Attitude error (as `[errors] ins_attitude`), degrees.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ins: Option<GaussMarkov>,
}

impl NavigationNoise {
    /// True if neither kind has a non-zero σ.
    pub fn is_zero(&self) -> bool {
        [self.gnss, self.ins]
            .iter()
            .flatten()
            .all(|g| g.sigma.iter().all(|s| *s == 0.0))
    }
    fn validate(&self, path: &Path) -> Result<()> {
        for (name, g) in [("gnss", self.gnss), ("ins", self.ins)] {
            let Some(g) = g else { continue };
            if let Some(s) = g.sigma.iter().find(|s| !(s.is_finite() && **s >= 0.0)) {
                return Err(FormatError::invalid(
                    path,
                    format!("{name}.sigma must be finite and not negative (got {s})"),
                ));
            }
            if !(g.correlation_time.is_finite() && g.correlation_time > 0.0) {
                return Err(FormatError::invalid(
                    path,
                    format!(
                        "{name}.correlation_time must be a positive number of seconds (got {})",
                        g.correlation_time
                    ),
                ));
            }
        }
        Ok(())
    }
    /// The file's text (comments state the units).
    pub fn to_toml(&self) -> String {
        let mut t = String::from(
            "# Slow navigation errors, first-order Gauss–Markov per axis (north, east, down):\n\
             # covariance σ² exp(−|t − t'|/τ). alscal calibrate --navigation-noise uses it.\n",
        );
        let v3 = |v: [f64; 3]| format!("[{:?}, {:?}, {:?}]", v[0], v[1], v[2]);
        if let Some(g) = self.gnss {
            t.push_str(&format!(
                "\n[gnss]  # trajectory position error, metres\nsigma = {}\ncorrelation_time = {:?}  # s\n",
                v3(g.sigma),
                g.correlation_time
            ));
        }
        if let Some(g) = self.ins {
            t.push_str(&format!(
                "\n[ins]  # attitude error about north, east, down (as [errors] ins_attitude), degrees\nsigma = {}\ncorrelation_time = {:?}  # s\n",
                v3(g.sigma),
                g.correlation_time
            ));
        }
        t
    }
}

/// Parses the file's text; `path` is used in messages.
pub fn parse_navigation_noise(path: &Path, text: &str) -> Result<NavigationNoise> {
    let n: NavigationNoise = toml::from_str(text).map_err(|e| FormatError::toml(path, text, &e))?;
    n.validate(path)?;
    Ok(n)
}

/// Reads a navigation error model file.
pub fn read_navigation_noise(path: impl AsRef<Path>) -> Result<NavigationNoise> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| FormatError::io(path, e))?;
    parse_navigation_noise(path, &text)
}

/// Writes a navigation error model file atomically.
pub fn write_navigation_noise(path: impl AsRef<Path>, n: &NavigationNoise) -> Result<()> {
    write_atomic(path, n.to_toml().as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_covariance() {
        let n = NavigationNoise {
            gnss: Some(GaussMarkov {
                sigma: [0.02, 0.02, 0.03],
                correlation_time: 1200.0,
            }),
            ins: Some(GaussMarkov {
                sigma: [0.0025, 0.0025, 0.005],
                correlation_time: 600.0,
            }),
        };
        let back = parse_navigation_noise(Path::new("n.toml"), &n.to_toml()).unwrap();
        assert_eq!(back, n);
        let g = n.gnss.unwrap();
        // At one correlation time the covariance is σ²/e.
        assert!((g.covariance(2, -1200.0) - 0.03f64.powi(2) / std::f64::consts::E).abs() < 1e-15);
        assert!(!n.is_zero());
        assert!(NavigationNoise::default().is_zero());
    }

    #[test]
    fn bad_files_are_rejected_with_the_key() {
        let p = Path::new("bad.toml");
        let e = parse_navigation_noise(p, "[gnss]\nsigma = [0.1, 0.1]\ncorrelation_time = 5\n").unwrap_err();
        assert!(e.to_string().contains("bad.toml"), "{e}");
        let e = parse_navigation_noise(p, "[gnss]\nsigma = [0.1, 0.1, 0.1]\ncorrelation_time = 0\n").unwrap_err();
        assert!(e.to_string().contains("gnss.correlation_time"), "{e}");
        let e = parse_navigation_noise(p, "[ins]\nsigma = [0.1, -1, 0.1]\ncorrelation_time = 5\n").unwrap_err();
        assert!(e.to_string().contains("ins.sigma"), "{e}");
        let e = parse_navigation_noise(p, "[gps]\nsigma = [0.1, 0.1, 0.1]\ncorrelation_time = 5\n").unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
        let e =
            parse_navigation_noise(p, "[ins]\nsigma = [0.1, 0.1, 0.1]\ncorrelation_time = 5\ntau = 3\n").unwrap_err();
        assert!(e.to_string().contains("tau"), "{e}");
    }
}
