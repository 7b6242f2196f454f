//! The calibration's covariance, read from `calibration.json` (docs/uncertainty.md, "Calibration
//! covariance").
//!
//! The fields read (other fields of the file are ignored, so the calibration may write more):
//!
//! ```json
//! {
//!   "estimates": [
//!     { "name": "boresight.roll",  "value": 0.0123, "sigma": 0.0004, "unit": "deg" },
//!     { "name": "lever_arm_scanner.x", "value": 0.012, "sigma": 0.003, "unit": "m" }
//!   ],
//!   "correlation": [[1.0, 0.31], [0.31, 1.0]],
//!   "covariance": [[1.6e-7, 3.7e-7], [3.7e-7, 9.0e-6]]
//! }
//! ```
//!
//! - `estimates[].name`: a parameter component as named by `alscal_model::params` (`Param::name`);
//!   `sigma` its standard deviation in the parameter's written unit (m, ppm, deg, s); `unit`, if
//!   present, must be that unit's symbol; the estimate (`estimate` or `value`) is not used here
//!   (the system file carries the calibrated values).
//! - A merged estimate (docs/model.md section 7: `C = Σ c_m p_m`, estimated once and applied to one
//!   member) names the combination in `name` and gives `members` (`[["boresight.roll", 1.0],
//!   ["scan_angle_offset", -1.0]]`) and `applied_to` (the member the calibrated system changed):
//!   its uncertainty is taken as that of `applied_to`, scaled by `1/c_applied`, since the
//!   calibrated system moved that member by `ΔC / c_applied`.
//! - `covariance` (n × n, in written units squared, rows and columns in the order of
//!   `estimates`) or `correlation` (n × n, with the `sigma`s); if both are present the covariance
//!   is used; with neither the parameters are taken as uncorrelated with their `sigma`s.
//!
//! The matrix must be symmetric (to 1e-9 relative) and positive semi-definite (eigenvalues above
//! −1e-9 of the largest): calibrations of docs/model.md section 7's merged parameters may be singular.

use crate::error::TpuError;
use alscal_model::params::Param;
use nalgebra::{DMatrix, SymmetricEigen};
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Deserialize)]
struct EstimateJson {
    name: String,
    #[serde(default)]
    sigma: Option<f64>,
    #[serde(default)]
    unit: Option<String>,
    #[serde(default)]
    applied_to: Option<String>,
    #[serde(default)]
    members: Option<Vec<(String, f64)>>,
}

#[derive(Deserialize)]
struct CalibrationJson {
    estimates: Vec<EstimateJson>,
    #[serde(default)]
    covariance: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    correlation: Option<Vec<Vec<f64>>>,
}

/// The covariance of calibrated parameters, in their written units.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationCovariance {
    /// The parameters, in matrix order.
    pub params: Vec<Param>,
    /// Covariance, written units squared.
    pub covariance: DMatrix<f64>,
    /// A square-root factor `S` with `S Sᵀ = covariance` (for sampling).
    pub sqrt: DMatrix<f64>,
}

impl CalibrationCovariance {
    /// From parameters and a covariance matrix (written units), validated.
    pub fn new(params: Vec<Param>, covariance: DMatrix<f64>, path: &Path) -> Result<Self, TpuError> {
        let bad = |problem: String| TpuError::BadCalibration {
            path: path.to_path_buf(),
            problem,
        };
        let n = params.len();
        if covariance.nrows() != n || covariance.ncols() != n {
            return Err(bad(format!(
                "the matrix is {}×{} for {n} estimates",
                covariance.nrows(),
                covariance.ncols()
            )));
        }
        for (i, p) in params.iter().enumerate() {
            if params[..i].contains(p) {
                return Err(bad(format!("estimate `{p}` appears twice")));
            }
        }
        if covariance.iter().any(|v| !v.is_finite()) {
            return Err(bad("the matrix has a non-finite entry".into()));
        }
        let scale = covariance.amax().max(f64::MIN_POSITIVE);
        for i in 0..n {
            for j in 0..i {
                if (covariance[(i, j)] - covariance[(j, i)]).abs() > 1e-9 * scale {
                    return Err(bad(format!("the matrix is not symmetric at ({i}, {j})")));
                }
            }
        }
        let eig = SymmetricEigen::new(covariance.clone());
        let max = eig.eigenvalues.amax();
        if eig.eigenvalues.iter().any(|l| *l < -1e-9 * max) {
            return Err(bad("the matrix is not positive semi-definite".into()));
        }
        let root = DMatrix::from_diagonal(&eig.eigenvalues.map(|l| l.max(0.0).sqrt()));
        let sqrt = &eig.eigenvectors * root;
        Ok(Self {
            params,
            covariance,
            sqrt,
        })
    }

    /// Parses the JSON text described in the module documentation.
    pub fn parse(text: &str, path: &Path) -> Result<Self, TpuError> {
        let json: CalibrationJson = serde_json::from_str(text).map_err(|e| TpuError::Json {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let bad = |problem: String| TpuError::BadCalibration {
            path: path.to_path_buf(),
            problem,
        };
        let n = json.estimates.len();
        let mut params = Vec::with_capacity(n);
        let mut sigmas = Vec::with_capacity(n);
        let mut factors = Vec::with_capacity(n);
        for (i, e) in json.estimates.iter().enumerate() {
            let target = e.applied_to.as_deref().unwrap_or(&e.name);
            let p =
                Param::from_name(target).ok_or_else(|| bad(format!("estimates[{i}]: unknown parameter `{target}`")))?;
            let factor = match (&e.applied_to, &e.members) {
                (Some(a), Some(ms)) => {
                    let c = ms
                        .iter()
                        .find(|(m, _)| m == a)
                        .map(|(_, c)| *c)
                        .ok_or_else(|| bad(format!("estimates[{i}]: `applied_to` {a} is not among its members")))?;
                    if !(c.is_finite() && c != 0.0) {
                        return Err(bad(format!("estimates[{i}]: coefficient of {a} is {c}")));
                    }
                    1.0 / c
                }
                _ => 1.0,
            };
            factors.push(factor);
            if let Some(u) = &e.unit {
                if u != p.unit().symbol() {
                    return Err(bad(format!(
                        "estimates[{i}] `{}`: unit `{u}`, expected `{}`",
                        e.name,
                        p.unit().symbol()
                    )));
                }
            }
            params.push(p);
            sigmas.push(e.sigma);
        }
        let to_matrix = |rows: &Vec<Vec<f64>>, what: &str| -> Result<DMatrix<f64>, TpuError> {
            if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                return Err(bad(format!(
                    "`{what}` must be {n}×{n} (one row and column per estimate)"
                )));
            }
            Ok(DMatrix::from_fn(n, n, |i, j| rows[i][j]))
        };
        let need_sigma = |i: usize| -> Result<f64, TpuError> {
            match sigmas[i] {
                Some(s) if s.is_finite() && s >= 0.0 => Ok(s),
                Some(s) => Err(bad(format!(
                    "estimates[{i}]: sigma {s} must be finite and not negative"
                ))),
                None => Err(bad(format!("estimates[{i}]: `sigma` is needed without a `covariance`"))),
            }
        };
        let covariance = if let Some(c) = &json.covariance {
            to_matrix(c, "covariance")?
        } else {
            let s: Vec<f64> = (0..n).map(need_sigma).collect::<Result<_, _>>()?;
            match &json.correlation {
                Some(r) => {
                    let r = to_matrix(r, "correlation")?;
                    for i in 0..n {
                        if (r[(i, i)] - 1.0).abs() > 1e-9 {
                            return Err(bad(format!("correlation[{i}][{i}] = {} is not 1", r[(i, i)])));
                        }
                    }
                    DMatrix::from_fn(n, n, |i, j| r[(i, j)] * s[i] * s[j])
                }
                None => DMatrix::from_fn(n, n, |i, j| if i == j { s[i] * s[i] } else { 0.0 }),
            }
        };
        let covariance = DMatrix::from_fn(n, n, |i, j| covariance[(i, j)] * factors[i] * factors[j]);
        Self::new(params, covariance, path)
    }

    /// Reads `calibration.json`.
    pub fn read(path: &Path) -> Result<Self, TpuError> {
        let text = std::fs::read_to_string(path).map_err(|source| TpuError::Io {
            path: PathBuf::from(path),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// The standard deviation of the `i`-th parameter (written unit).
    pub fn sigma(&self, i: usize) -> f64 {
        self.covariance[(i, i)].sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn correlation_and_sigmas_give_the_covariance() {
        let text = r#"{"estimates": [
            {"name": "boresight.roll", "value": 0.01, "sigma": 0.002, "unit": "deg"},
            {"name": "lever_arm_scanner.x", "value": 0.0, "sigma": 0.03}],
          "correlation": [[1.0, 0.5], [0.5, 1.0]], "rmse": 0.04}"#;
        let c = CalibrationCovariance::parse(text, Path::new("c.json")).unwrap();
        assert_eq!(c.params, vec![Param::BoresightRoll, Param::LeverArmScannerX]);
        assert!((c.covariance[(0, 1)] - 0.5 * 0.002 * 0.03).abs() < 1e-18);
        let back = &c.sqrt * c.sqrt.transpose();
        assert!((back - &c.covariance).amax() < 1e-15);
    }

    /// The calibration branch's merged unknowns: `C = boresight.roll − scan_angle_offset` applied to
    /// `scan_angle_offset` (coefficient −1) moves that member by −ΔC: σ unchanged, correlations
    /// with the other estimates change sign.
    #[test]
    fn merged_estimates_map_to_the_member_they_were_applied_to() {
        let text = r#"{"estimates": [
            {"name": "boresight.roll-scan_angle_offset", "members": [["boresight.roll", 1.0], ["scan_angle_offset", -1.0]],
             "applied_to": "scan_angle_offset", "unit": "deg", "estimate": 0.01, "sigma": 0.002},
            {"name": "range_bias", "members": [["range_bias", 1.0]], "applied_to": "range_bias", "unit": "m", "sigma": 0.01}],
          "correlation": [[1.0, 0.4], [0.4, 1.0]]}"#;
        let c = CalibrationCovariance::parse(text, Path::new("c.json")).unwrap();
        assert_eq!(c.params, vec![Param::ScanAngleOffset, Param::RangeBias]);
        assert!((c.sigma(0) - 0.002).abs() < 1e-15);
        assert!((c.covariance[(0, 1)] + 0.4 * 0.002 * 0.01).abs() < 1e-18);
    }

    #[test]
    fn bad_calibration_files_are_rejected_with_the_reason() {
        let p = Path::new("c.json");
        let e = CalibrationCovariance::parse(r#"{"estimates": [{"name": "boresight.rol", "sigma": 1}]}"#, p);
        assert!(e.unwrap_err().to_string().contains("boresight.rol"));
        let e = CalibrationCovariance::parse(
            r#"{"estimates": [{"name": "boresight.roll", "sigma": 1, "unit": "rad"}]}"#,
            p,
        );
        assert!(e.unwrap_err().to_string().contains("unit"));
        let e = CalibrationCovariance::parse(
            r#"{"estimates": [{"name": "boresight.roll"}, {"name": "time_offset"}],
                "covariance": [[1, 2], [2, 1]]}"#,
            p,
        );
        assert!(e.unwrap_err().to_string().contains("positive semi-definite"));
        let e = CalibrationCovariance::parse(r#"{"estimates": [{"name": "time_offset"}]}"#, p);
        assert!(e.unwrap_err().to_string().contains("sigma"));
    }
}
