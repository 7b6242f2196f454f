//! The error budget: the typical size of each error parameter at which displacements are
//! evaluated (docs/model.md section 4, the seed's Table 4 by default).
//!
//! # File format
//!
//! ```toml
//! # Typical error sizes, in the units of the system file's [errors] table
//! # (m, ppm, deg, s). Every key is optional; a missing one keeps the seed's value.
//! [typical]
//! range_bias = 0.02                  # m
//! boresight = [0.01, 0.01, 0.02]     # deg: roll, pitch, yaw (after calibration)
//! "ins_attitude.d" = 0.005           # one component by its output name
//! time_offset = 1e-4                 # s
//! ```
//!
//! Keys are the system file's error keys (a 3-element array for the vector ones) or a single
//! component's name as it appears in the outputs (`boresight.yaw`, quoted in TOML because of the
//! dot). A component given both ways takes the component key. Unknown keys, unknown tables,
//! wrong array lengths, negative and non-finite values are errors that name the key (the table is
//! read by [`alscal_formats::param_table::ParamTable::Typical`], the system file's parser).

use crate::error::SensitivityError;
use alscal_formats::param_table::ParamTable;
use alscal_model::params::{ErrorParams, Param};
use serde::Deserialize;
use std::path::Path;

/// Typical values of every parameter component, in written units.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct ErrorBudget {
    /// The typical size of each component.
    pub typical: ErrorParams,
}

impl Default for ErrorBudget {
    fn default() -> Self {
        Self {
            typical: ErrorParams::typical(),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BudgetFile {
    #[serde(default)]
    typical: toml::Table,
}

impl ErrorBudget {
    /// The seed's typical values (docs/model.md section 4).
    pub fn seed() -> Self {
        Self::default()
    }

    /// Reads a budget file.
    pub fn from_path(path: &Path) -> Result<Self, SensitivityError> {
        let text = std::fs::read_to_string(path).map_err(|source| SensitivityError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_toml_str(&text).map_err(|e| match e {
            SensitivityError::Budget { message, .. } => SensitivityError::Budget {
                path: Some(path.to_owned()),
                message,
            },
            other => other,
        })
    }

    /// Parses budget TOML text (see the module documentation for the format).
    pub fn from_toml_str(text: &str) -> Result<Self, SensitivityError> {
        let bad = |message: String| SensitivityError::Budget { path: None, message };
        let file: BudgetFile = toml::from_str(text).map_err(|e| bad(e.to_string()))?;
        let mut budget = Self::default();
        ParamTable::Typical
            .apply(&file.typical, &mut budget.typical)
            .map_err(|e| bad(e.to_string()))?;
        Ok(budget)
    }

    /// The typical value of one component.
    pub fn typical(&self, p: Param) -> f64 {
        self.typical[p]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_override_the_seed_and_components_win() {
        let b = ErrorBudget::from_toml_str(
            "[typical]\nrange_bias = 0.05\nboresight = [0.01, 0.02, 0.03]\n\"boresight.yaw\" = 0.5\ntime_offset = 1e-4\n",
        )
        .unwrap();
        assert_eq!(b.typical(Param::RangeBias), 0.05);
        assert_eq!(b.typical(Param::BoresightRoll), 0.01);
        assert_eq!(b.typical(Param::BoresightPitch), 0.02);
        assert_eq!(b.typical(Param::BoresightYaw), 0.5);
        assert_eq!(b.typical(Param::TimeOffset), 1e-4);
        // Untouched keys keep the seed's value.
        assert_eq!(b.typical(Param::GnssBiasN), Param::GnssBiasN.typical());
        assert_eq!(ErrorBudget::from_toml_str("").unwrap(), ErrorBudget::seed());
    }

    #[test]
    fn unknown_and_malformed_keys_are_rejected_by_name() {
        for (text, needle) in [
            ("[typical]\nboresite = [0.1, 0.1, 0.1]\n", "boresite"),
            ("[typicals]\n", "typicals"),
            ("[typical]\nboresight = [0.1, 0.1]\n", "typical.boresight"),
            ("[typical]\nrange_bias = \"big\"\n", "typical.range_bias"),
            ("[typical]\nrange_bias = -1.0\n", "typical.range_bias"),
            ("[typical]\n\"boresight.twist\" = 1.0\n", "boresight.twist"),
        ] {
            let e = ErrorBudget::from_toml_str(text).unwrap_err().to_string();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }
}
