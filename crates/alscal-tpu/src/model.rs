//! The random error model: the uncertainty file (TOML, docs/uncertainty.md) and its SI form.
//!
//! Every systematic error of docs/model.md section 4 has a random counterpart: the sensors' noise
//! (GNSS position, INS attitude, range, scan angle, time) and the remaining uncertainty of the
//! installation (boresight, lever arms). The file gives each as a 1-sigma standard deviation in
//! the units users write (metres, degrees, seconds, ppm); every key is optional (absent = 0) and
//! unknown keys are errors.
//!
//! ```toml
//! [gnss]              # trajectory position noise, m (local level at the trajectory point)
//! north = 0.05
//! east = 0.05
//! down = 0.10
//! [ins]               # attitude noise, deg: errors in the Euler angles of R_NG = Rz(h) Ry(p) Rx(r)
//! roll = 0.0025
//! pitch = 0.0025
//! heading = 0.003
//! [range]
//! sigma = 0.02        # m
//! ppm = 0.0           # ppm of the range
//! [scan_angle]
//! sigma = 0.001       # deg
//! [boresight]         # deg, about the body axes (ΔR_LN of docs/model.md section 4)
//! roll = 0.001
//! pitch = 0.001
//! yaw = 0.004
//! [lever_arm_scanner] # m, body frame
//! x = 0.02
//! y = 0.02
//! z = 0.02
//! [lever_arm_antenna] # m, body frame
//! [time]
//! sigma = 0.0         # s
//! [footprint]
//! beam_divergence = 0.25  # mrad, full angle at 1/e²
//! normals = "vertical"    # "none", "vertical" (ellipsoid up) or "pca" (from neighbouring points)
//! neighbours = 12         # points in each PCA neighbourhood
//! in_scan_angle = false   # also add (γ/4)² to the scan-angle variance (Glennie 2007, leeward)
//! max_incidence = 85.0    # deg, incidence angles are clamped here (tan θ grows without bound)
//! [sources]
//! smrmsg = "smrmsg.out"         # per-epoch GNSS/INS sigmas (replace [gnss] and [ins])
//! calibration = "calibration.json"  # the calibration's covariance (added)
//! ```

use crate::calibration::CalibrationCovariance;
use crate::error::TpuError;
use crate::sources::{Sigmas, Source, SOURCES};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Three components north, east, down (m).
#[derive(Deserialize, Debug, Clone, Copy, Default, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct NedSigma {
    /// North, m.
    pub north: f64,
    /// East, m.
    pub east: f64,
    /// Down, m.
    pub down: f64,
}

/// Euler-angle noise of the attitude, degrees.
#[derive(Deserialize, Debug, Clone, Copy, Default, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AttitudeSigma {
    /// Roll, deg.
    pub roll: f64,
    /// Pitch, deg.
    pub pitch: f64,
    /// Heading, deg.
    pub heading: f64,
}

/// Boresight uncertainty about the body axes, degrees.
#[derive(Deserialize, Debug, Clone, Copy, Default, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RpySigma {
    /// About body x, deg.
    pub roll: f64,
    /// About body y, deg.
    pub pitch: f64,
    /// About body z, deg.
    pub yaw: f64,
}

/// A body-frame vector's uncertainty, metres.
#[derive(Deserialize, Debug, Clone, Copy, Default, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct XyzSigma {
    /// Body x (forward), m.
    pub x: f64,
    /// Body y (starboard), m.
    pub y: f64,
    /// Body z (down), m.
    pub z: f64,
}

/// Range noise.
#[derive(Deserialize, Debug, Clone, Copy, Default, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RangeSigma {
    /// Constant part, m.
    pub sigma: f64,
    /// Proportional part, ppm of the range.
    pub ppm: f64,
}

/// One scalar standard deviation.
#[derive(Deserialize, Debug, Clone, Copy, Default, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Sigma {
    /// The standard deviation in the table's unit.
    pub sigma: f64,
}

/// Where surface normals for the incidence-angle term come from.
#[derive(Deserialize, Debug, Clone, Copy, Default, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum NormalSource {
    /// No incidence term (the footprint adds nothing to the range).
    None,
    /// The ellipsoid normal at the point (flat, level terrain).
    #[default]
    Vertical,
    /// Principal component analysis of the `neighbours` nearest points (k-d tree).
    Pca,
}

/// The laser footprint.
#[derive(Deserialize, Debug, Clone, Copy, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FootprintFile {
    /// Full beam divergence at 1/e², milliradians.
    pub beam_divergence: f64,
    /// Source of the surface normals.
    pub normals: NormalSource,
    /// Neighbourhood size for PCA normals.
    pub neighbours: usize,
    /// Also add `(γ/4)²` to the scan-angle variance (the model of Glennie 2007 and leeward).
    pub in_scan_angle: bool,
    /// Incidence angles are clamped to this, degrees.
    pub max_incidence: f64,
}

impl Default for FootprintFile {
    fn default() -> Self {
        Self {
            beam_divergence: 0.0,
            normals: NormalSource::Vertical,
            neighbours: 12,
            in_scan_angle: false,
            max_incidence: 85.0,
        }
    }
}

/// Optional files with more detailed uncertainty.
#[derive(Deserialize, Debug, Clone, Default, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SourcesFile {
    /// Applanix SMRMSG file (per-epoch GNSS/INS standard deviations).
    pub smrmsg: Option<PathBuf>,
    /// The calibration's `calibration.json` with the parameters' covariance.
    pub calibration: Option<PathBuf>,
}

/// The uncertainty file as written (units: m, deg, s, ppm, mrad).
#[derive(Deserialize, Debug, Clone, Default, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct UncertaintyFile {
    /// GNSS position noise.
    pub gnss: NedSigma,
    /// INS attitude (Euler angle) noise.
    pub ins: AttitudeSigma,
    /// Range noise.
    pub range: RangeSigma,
    /// Scan-angle noise, deg.
    pub scan_angle: Sigma,
    /// Boresight uncertainty.
    pub boresight: RpySigma,
    /// Scanner lever-arm uncertainty.
    pub lever_arm_scanner: XyzSigma,
    /// Antenna lever-arm uncertainty.
    pub lever_arm_antenna: XyzSigma,
    /// Time (synchronisation) noise, s.
    pub time: Sigma,
    /// Footprint and incidence.
    pub footprint: FootprintFile,
    /// Optional detailed sources.
    pub sources: SourcesFile,
}

/// Per-epoch standard deviations of the trajectory (SMRMSG), SI units.
#[derive(Copy, Clone, Debug, PartialEq, Default)]
pub struct EpochSigma {
    /// Time, s.
    pub time: f64,
    /// North, east, down position, m.
    pub ned: [f64; 3],
    /// Roll, pitch, heading, rad.
    pub rph: [f64; 3],
}

/// A time series of [`EpochSigma`], interpolated linearly to pulse times and held constant
/// beyond its ends.
///
/// The hook for Applanix SMRMSG files: the reader (another part of the project) produces
/// [`EpochSigma`] records and [`SigmaSeries::new`] takes them.
#[derive(Clone, Debug, PartialEq)]
pub struct SigmaSeries {
    epochs: Vec<EpochSigma>,
}

impl SigmaSeries {
    /// Validates (non-empty, times strictly increasing, values finite and non-negative).
    pub fn new(epochs: Vec<EpochSigma>) -> Result<Self, String> {
        if epochs.is_empty() {
            return Err("no epochs".into());
        }
        for (i, e) in epochs.iter().enumerate() {
            if !e.time.is_finite() || e.ned.iter().chain(e.rph.iter()).any(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(format!("epoch {i}: non-finite or negative value"));
            }
            if i > 0 && e.time <= epochs[i - 1].time {
                return Err(format!("epoch {i}: time {} does not increase", e.time));
            }
        }
        Ok(Self { epochs })
    }

    /// The epochs.
    pub fn epochs(&self) -> &[EpochSigma] {
        &self.epochs
    }

    /// The standard deviations at time `t` (linear between epochs, constant outside), with a
    /// segment hint kept between sequential calls.
    #[inline]
    pub fn at(&self, t: f64, hint: &mut usize) -> EpochSigma {
        let e = &self.epochs;
        let n = e.len();
        if n == 1 || t <= e[0].time {
            return e[0];
        }
        if t >= e[n - 1].time {
            return e[n - 1];
        }
        let i = if *hint + 1 < n && e[*hint].time <= t && t <= e[*hint + 1].time {
            *hint
        } else {
            e.partition_point(|x| x.time <= t).saturating_sub(1).min(n - 2)
        };
        *hint = i;
        let (a, b) = (&e[i], &e[i + 1]);
        let u = (t - a.time) / (b.time - a.time);
        let lerp = |x: f64, y: f64| x + u * (y - x);
        EpochSigma {
            time: t,
            ned: [0, 1, 2].map(|k| lerp(a.ned[k], b.ned[k])),
            rph: [0, 1, 2].map(|k| lerp(a.rph[k], b.rph[k])),
        }
    }
}

/// The footprint model in SI units.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Footprint {
    /// Full beam divergence γ at 1/e², radians.
    pub beam_divergence: f64,
    /// Normal source.
    pub normals: NormalSource,
    /// PCA neighbourhood size.
    pub neighbours: usize,
    /// Add `(γ/4)²` to the scan-angle variance.
    pub in_scan_angle: bool,
    /// Incidence clamp, radians.
    pub max_incidence: f64,
}

impl Default for Footprint {
    fn default() -> Self {
        Self {
            beam_divergence: 0.0,
            normals: NormalSource::Vertical,
            neighbours: 12,
            in_scan_angle: false,
            max_incidence: 85f64.to_radians(),
        }
    }
}

/// The random error model in SI units (metres, radians, seconds, ratio): 1-sigma values.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct UncertaintyModel {
    /// The standard deviation of each random source ([`crate::sources`]), SI units.
    pub sigma: Sigmas,
    /// Footprint / incidence.
    pub footprint: Footprint,
    /// Per-epoch GNSS/INS sigmas (replace the GNSS and INS sources' constant sigmas when present).
    pub epochs: Option<SigmaSeries>,
    /// The calibration's covariance (added).
    pub calibration: Option<CalibrationCovariance>,
    /// The SMRMSG file named by `sources.smrmsg` (resolved against the uncertainty file's folder).
    /// [`UncertaintyModel::read`] only resolves it: the caller reads it (`alscal_formats::smrmsg`,
    /// as [`crate::run`] does) and sets [`UncertaintyModel::epochs`]; until then the constant
    /// sigmas apply.
    pub smrmsg: Option<PathBuf>,
}

impl UncertaintyModel {
    /// From the file's contents (`path` names the file in errors and anchors relative paths).
    ///
    /// `sources.smrmsg` is only resolved to a path ([`UncertaintyModel::smrmsg`]); the caller
    /// reads the file and sets [`UncertaintyModel::epochs`].
    pub fn from_file(file: &UncertaintyFile, path: &Path) -> Result<Self, TpuError> {
        let d = core::f64::consts::PI / 180.0;
        let check = |key: &str, v: f64| -> Result<f64, TpuError> {
            if !v.is_finite() || v < 0.0 {
                return Err(TpuError::BadValue {
                    path: path.to_path_buf(),
                    key: key.to_string(),
                    value: v,
                    problem: "a standard deviation must be finite and not negative",
                });
            }
            Ok(v)
        };
        let f = file;
        let fp = &f.footprint;
        if !(fp.max_incidence.is_finite() && fp.max_incidence > 0.0 && fp.max_incidence < 90.0) {
            return Err(TpuError::BadValue {
                path: path.to_path_buf(),
                key: "footprint.max_incidence".into(),
                value: fp.max_incidence,
                problem: "must be between 0 and 90 degrees (exclusive)",
            });
        }
        if fp.normals == NormalSource::Pca && fp.neighbours < 3 {
            return Err(TpuError::BadValue {
                path: path.to_path_buf(),
                key: "footprint.neighbours".into(),
                value: fp.neighbours as f64,
                problem: "a PCA normal needs at least 3 points",
            });
        }
        let base = path.parent().unwrap_or(Path::new("."));
        let calibration = match &f.sources.calibration {
            Some(p) => Some(CalibrationCovariance::read(&base.join(p))?),
            None => None,
        };
        let mut sigma = Sigmas::default();
        for src in &SOURCES {
            sigma[src.source] = check(src.key, (src.read)(f))? * src.unit.to_si();
        }
        Ok(Self {
            sigma,
            footprint: Footprint {
                beam_divergence: check("footprint.beam_divergence", fp.beam_divergence)? * 1e-3,
                normals: fp.normals,
                neighbours: fp.neighbours,
                in_scan_angle: fp.in_scan_angle,
                max_incidence: fp.max_incidence * d,
            },
            epochs: None,
            calibration,
            smrmsg: f.sources.smrmsg.as_ref().map(|p| base.join(p)),
        })
    }

    /// Parses uncertainty TOML text.
    pub fn parse(text: &str, path: &Path) -> Result<Self, TpuError> {
        let file: UncertaintyFile = toml::from_str(text).map_err(|e| TpuError::Toml {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::from_file(&file, path)
    }

    /// Reads an uncertainty file.
    pub fn read(path: &Path) -> Result<Self, TpuError> {
        let text = std::fs::read_to_string(path).map_err(|source| TpuError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// The sources' standard deviations in the units they are written in, grouped by their
    /// summary key in table order ([`crate::sources`]): `("boresight_deg", [roll, pitch, yaw])`.
    pub fn written_sigmas(&self) -> Vec<(&'static str, Vec<f64>)> {
        let mut groups: Vec<(&'static str, Vec<f64>)> = Vec::new();
        for src in &SOURCES {
            let v = self.sigma.written(src.source);
            match groups.iter_mut().find(|(k, _)| *k == src.summary_key) {
                Some((_, values)) => values.push(v),
                None => groups.push((src.summary_key, vec![v])),
            }
        }
        groups
    }

    /// GNSS and INS sigmas at time `t`: per epoch if present, else the constants.
    #[inline]
    pub fn trajectory_sigmas(&self, t: f64, hint: &mut usize) -> ([f64; 3], [f64; 3]) {
        match &self.epochs {
            Some(s) => {
                let e = s.at(t, hint);
                (e.ned, e.rph)
            }
            None => {
                let g = &self.sigma;
                (
                    [g[Source::GnssNorth], g[Source::GnssEast], g[Source::GnssDown]],
                    [g[Source::InsRoll], g[Source::InsPitch], g[Source::InsHeading]],
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_is_optional_and_units_convert_to_si() {
        let m = UncertaintyModel::parse("", Path::new("u.toml")).unwrap();
        assert_eq!(m.sigma[Source::Range], 0.0);
        assert_eq!(m.footprint.normals, NormalSource::Vertical);
        let m = UncertaintyModel::parse(
            "[ins]\nroll = 180.0\n[range]\nppm = 2.0\n[footprint]\nbeam_divergence = 0.5\nnormals = \"pca\"\n",
            Path::new("u.toml"),
        )
        .unwrap();
        assert!((m.sigma[Source::InsRoll] - core::f64::consts::PI).abs() < 1e-15);
        assert!((m.sigma[Source::RangePpm] - 2e-6).abs() < 1e-21);
        assert!((m.footprint.beam_divergence - 5e-4).abs() < 1e-18);
        assert_eq!(m.footprint.normals, NormalSource::Pca);
    }

    #[test]
    fn unknown_keys_and_bad_values_are_errors_naming_the_key() {
        let e = UncertaintyModel::parse("[gnss]\nnorth = 0.1\nup = 0.2\n", Path::new("u.toml")).unwrap_err();
        assert!(e.to_string().contains("up"), "{e}");
        let e = UncertaintyModel::parse("rang = 1\n", Path::new("u.toml")).unwrap_err();
        assert!(e.to_string().contains("rang"), "{e}");
        let e = UncertaintyModel::parse("[range]\nsigma = -0.1\n", Path::new("u.toml")).unwrap_err();
        assert!(e.to_string().contains("range.sigma"), "{e}");
        let e = UncertaintyModel::parse("[footprint]\nmax_incidence = 90\n", Path::new("u.toml")).unwrap_err();
        assert!(e.to_string().contains("max_incidence"), "{e}");
        let m = UncertaintyModel::parse("[sources]\nsmrmsg = \"x.out\"\n", Path::new("dir/u.toml")).unwrap();
        assert_eq!(m.smrmsg.as_deref(), Some(Path::new("dir/x.out")));
    }

    #[test]
    fn sigma_series_interpolates_linearly_and_holds_at_the_ends() {
        let s = SigmaSeries::new(vec![
            EpochSigma {
                time: 0.0,
                ned: [0.1, 0.2, 0.3],
                rph: [1e-5, 2e-5, 3e-5],
            },
            EpochSigma {
                time: 1.0,
                ned: [0.3, 0.2, 0.1],
                rph: [3e-5, 2e-5, 1e-5],
            },
        ])
        .unwrap();
        let mut h = 0;
        let e = s.at(0.25, &mut h);
        assert!((e.ned[0] - 0.15).abs() < 1e-15 && (e.rph[2] - 2.5e-5).abs() < 1e-18);
        assert_eq!(s.at(-5.0, &mut h).ned, [0.1, 0.2, 0.3]);
        assert_eq!(s.at(7.0, &mut h).ned, [0.3, 0.2, 0.1]);
        assert!(SigmaSeries::new(vec![]).is_err());
    }
}
