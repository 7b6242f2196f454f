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
//! sigma = [0.0025, 0.0025, 0.005]  # as [errors] ins_attitude (docs/model.md section 4), degrees
//! correlation_time = 1200.0
//! ```
//!
//! The covariance of one axis between times t and t' is `σ² exp(−|t − t'|/τ)`. Optionally a
//! section also gives the solution's white epoch-to-epoch noise beside the slow part,
//! `white = [σ_n, σ_e, σ_d]` at `white_rate` Hz (the simulator writes both); the calibration's
//! navigation random effects use it (docs/calibration.md). A section left out means no error of
//! that kind; unknown keys are rejected.

use crate::atomic::write_atomic;
use crate::error::{FormatError, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One kind of navigation error: the slow part (σ per north, east, down axis and one correlation
/// time) and, optionally, the white epoch-to-epoch part beside it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaussMarkov {
    /// Steady-state standard deviation per axis (north, east, down): metres for GNSS, degrees for INS.
    pub sigma: [f64; 3],
    /// Correlation time τ, seconds.
    pub correlation_time: f64,
    /// White noise of the solution's epochs beside the slow part, σ per axis (same units; 0: none
    /// or unknown).
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub white: [f64; 3],
    /// Rate of those epochs, Hz (the GNSS solution rate, or the INS rate); needed when `white` is
    /// not zero.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub white_rate: f64,
}

fn is_zero3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| *x == 0.0)
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl GaussMarkov {
    /// The slow part's covariance of axis `axis` between two epochs `dt` seconds apart:
    /// `σ² exp(−|dt|/τ)`.
    pub fn covariance(&self, axis: usize, dt: f64) -> f64 {
        self.sigma[axis] * self.sigma[axis] * (-dt.abs() / self.correlation_time).exp()
    }
    /// The variance of the white part's mean over `seconds`: `white² / max(1, rate · seconds)`
    /// (independent epochs; a span shorter than one epoch sees one epoch's error).
    pub fn white_mean_variance(&self, axis: usize, seconds: f64) -> f64 {
        let w = self.white[axis];
        if w == 0.0 {
            return 0.0;
        }
        w * w / (self.white_rate * seconds).max(1.0)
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
            if let Some(s) = g.white.iter().find(|s| !(s.is_finite() && **s >= 0.0)) {
                return Err(FormatError::invalid(
                    path,
                    format!("{name}.white must be finite and not negative (got {s})"),
                ));
            }
            if !(g.white_rate.is_finite() && g.white_rate >= 0.0) {
                return Err(FormatError::invalid(
                    path,
                    format!(
                        "{name}.white_rate must be a rate in Hz, finite and not negative (got {})",
                        g.white_rate
                    ),
                ));
            }
            if g.white.iter().any(|s| *s > 0.0) && g.white_rate == 0.0 {
                return Err(FormatError::invalid(
                    path,
                    format!(
                        "{name}.white_rate must be a positive rate in Hz when {name}.white is given (got {})",
                        g.white_rate
                    ),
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
        let white = |g: &GaussMarkov| {
            if is_zero3(&g.white) {
                String::new()
            } else {
                format!(
                    "white = {}  # white epoch-to-epoch noise beside the slow part\nwhite_rate = {:?}  # Hz\n",
                    v3(g.white),
                    g.white_rate
                )
            }
        };
        if let Some(g) = self.gnss {
            t.push_str(&format!(
                "\n[gnss]  # trajectory position error, metres\nsigma = {}\ncorrelation_time = {:?}  # s\n{}",
                v3(g.sigma),
                g.correlation_time,
                white(&g)
            ));
        }
        if let Some(g) = self.ins {
            t.push_str(&format!(
                "\n[ins]  # attitude error about north, east, down (as [errors] ins_attitude), degrees\nsigma = {}\ncorrelation_time = {:?}  # s\n{}",
                v3(g.sigma),
                g.correlation_time,
                white(&g)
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
                white: [0.005, 0.005, 0.008],
                white_rate: 2.0,
            }),
            ins: Some(GaussMarkov {
                sigma: [0.0025, 0.0025, 0.005],
                correlation_time: 600.0,
                white: [0.0; 3],
                white_rate: 0.0,
            }),
        };
        let text = n.to_toml();
        // A zero white part is not written.
        let ins_section = text.split("[ins]").nth(1).unwrap();
        assert!(
            text.contains("white_rate = 2.0") && !ins_section.contains("white"),
            "{text}"
        );
        let back = parse_navigation_noise(Path::new("n.toml"), &text).unwrap();
        assert_eq!(back, n);
        let g = n.gnss.unwrap();
        // At one correlation time the covariance is σ²/e.
        assert!((g.covariance(2, -1200.0) - 0.03f64.powi(2) / std::f64::consts::E).abs() < 1e-15);
        // The white part's mean: one epoch within half a second at 2 Hz, four epochs over 2 s.
        assert!((g.white_mean_variance(2, 0.5) - 0.008f64.powi(2)).abs() < 1e-18);
        assert!((g.white_mean_variance(2, 2.0) - 0.008f64.powi(2) / 4.0).abs() < 1e-18);
        assert_eq!(n.ins.unwrap().white_mean_variance(0, 2.0), 0.0);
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
        let e = parse_navigation_noise(
            p,
            "[gnss]\nsigma = [0.1, 0.1, 0.1]\ncorrelation_time = 5\nwhite = [0.01, 0.01, 0.01]\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("gnss.white_rate"), "{e}");
        let e = parse_navigation_noise(
            p,
            "[ins]\nsigma = [0.1, 0.1, 0.1]\ncorrelation_time = 5\nwhite_rate = -200\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("ins.white_rate"), "{e}");
    }
}
