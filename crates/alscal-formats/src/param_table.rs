//! TOML tables with a value for each systematic error parameter: the system file's and the
//! scenario's `[errors]` (the errors themselves) and the error budget's `[typical]` (their typical
//! sizes). One parser for all, built on the parameter registry ([`alscal_model::params`]), so
//! the keys, units and messages are the same everywhere and a parameter added to the registry is
//! a key in every file.
//!
//! ```toml
//! [errors]                              # docs/model.md section 4, units as in the registry
//! range_bias = 0.02                     # m
//! boresight = [0.3, -0.2, 0.1]          # deg: roll, pitch, yaw
//! time_offset = 1.7e-4                  # s
//! ```
//!
//! Keys are the registry's error keys ([`ERROR_KEYS`]): one number for a scalar parameter, an
//! array of three for a vector one, in the parameter's unit ([`Param::unit`]). A `[typical]` table
//! also takes a single component by its output name (`"boresight.yaw" = 0.02`, quoted in TOML
//! because of the dot), which wins over the component's key, and its values are sizes (≥ 0).
//! Unknown keys, wrong types or lengths and non-finite values are errors that name the key; the
//! caller adds the file.
//!
//! ```
//! use alscal_formats::param_table::ParamTable;
//! use alscal_model::params::{ErrorParams, Param};
//!
//! let table: toml::Table = toml::from_str("boresight = [0.1, 0.0, -0.2]\nrange_bias = 0.02").unwrap();
//! let errors = ParamTable::Errors.parse(&table).unwrap();
//! assert_eq!(errors[Param::BoresightYaw], -0.2);
//!
//! let bad: toml::Table = toml::from_str("boresite = [0, 0, 0]").unwrap();
//! let e = ParamTable::Errors.parse(&bad).unwrap_err().to_string();
//! assert!(e.starts_with("unknown key 'errors.boresite'"));
//! ```

use alscal_model::params::{ErrorParams, Param, ERROR_KEYS};
use thiserror::Error;

/// Which table: what its values mean and which keys it takes.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum ParamTable {
    /// `[errors]` of a system file or scenario: the error values (any sign), by error key.
    Errors,
    /// `[typical]` of an error budget: typical sizes (≥ 0), by error key or component name.
    Typical,
}

/// What is wrong with one key of a parameter table. Each message names the key as
/// `table.key`.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum ParamTableError {
    /// The key is not a parameter of the registry.
    #[error("unknown key '{table}.{key}' (known: {known})")]
    UnknownKey {
        /// The table (`errors`, `typical`).
        table: &'static str,
        /// The key as written.
        key: String,
        /// The keys the table takes.
        known: String,
    },
    /// A scalar key holds something other than a number.
    #[error("{table}.{key} must be a number, got {value}")]
    NotANumber {
        /// The table.
        table: &'static str,
        /// The key.
        key: String,
        /// What it holds, as TOML.
        value: String,
    },
    /// A vector key does not hold an array of numbers of its length.
    #[error("{table}.{key} must be an array of {len} numbers ({components})")]
    NotAnArray {
        /// The table.
        table: &'static str,
        /// The key.
        key: String,
        /// How many numbers it takes.
        len: usize,
        /// The components they are, in order.
        components: String,
    },
    /// A value is NaN or infinite.
    #[error("{table}.{key} is not finite ({value})")]
    NotFinite {
        /// The table.
        table: &'static str,
        /// The key.
        key: String,
        /// The value.
        value: f64,
    },
    /// A typical size is negative.
    #[error("{table}.{key} must be a size >= 0, got {value}")]
    Negative {
        /// The table.
        table: &'static str,
        /// The key.
        key: String,
        /// The value.
        value: f64,
    },
}

impl ParamTable {
    /// The table's name in files and messages.
    pub const fn name(self) -> &'static str {
        match self {
            ParamTable::Errors => "errors",
            ParamTable::Typical => "typical",
        }
    }

    /// The components `key` holds, if this table takes it.
    fn components(self, key: &str) -> Option<&'static [Param]> {
        match self {
            ParamTable::Errors => ERROR_KEYS.iter().find(|(k, _)| *k == key).map(|(_, c)| *c),
            ParamTable::Typical => Param::components_of(key),
        }
    }

    /// Parses `table` over zero values: the keys it leaves out are 0.
    pub fn parse(self, table: &toml::Table) -> Result<ErrorParams, ParamTableError> {
        let mut values = ErrorParams::zero();
        self.apply(table, &mut values)?;
        Ok(values)
    }

    /// Sets the values `table` gives in `values`, leaving the others. Whole keys are applied
    /// before single components, so that a component key wins.
    pub fn apply(self, table: &toml::Table, values: &mut ErrorParams) -> Result<(), ParamTableError> {
        let table_name = self.name();
        let mut entries: Vec<(&String, &toml::Value)> = table.iter().collect();
        entries.sort_by_key(|(k, _)| k.contains('.'));
        for (key, value) in entries {
            let Some(components) = self.components(key) else {
                let mut known: String = ERROR_KEYS.iter().map(|(k, _)| *k).collect::<Vec<_>>().join(", ");
                if self == ParamTable::Typical {
                    known.push_str(", or a component such as 'boresight.yaw'");
                }
                return Err(ParamTableError::UnknownKey {
                    table: table_name,
                    key: key.clone(),
                    known,
                });
            };
            let numbers: Vec<f64> = match (components.len(), value) {
                (1, v) => vec![number(v).ok_or_else(|| ParamTableError::NotANumber {
                    table: table_name,
                    key: key.clone(),
                    value: v.to_string(),
                })?],
                (n, toml::Value::Array(a)) if a.len() == n && a.iter().all(|v| number(v).is_some()) => {
                    a.iter().filter_map(number).collect()
                }
                (n, _) => {
                    return Err(ParamTableError::NotAnArray {
                        table: table_name,
                        key: key.clone(),
                        len: n,
                        components: components.iter().map(|p| p.name()).collect::<Vec<_>>().join(", "),
                    })
                }
            };
            for (p, x) in components.iter().zip(numbers) {
                if !x.is_finite() {
                    return Err(ParamTableError::NotFinite {
                        table: table_name,
                        key: key.clone(),
                        value: x,
                    });
                }
                if self == ParamTable::Typical && x < 0.0 {
                    return Err(ParamTableError::Negative {
                        table: table_name,
                        key: key.clone(),
                        value: x,
                    });
                }
                values[*p] = x;
            }
        }
        Ok(())
    }
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn every_registry_key_is_read_in_its_components_order() {
        let mut text = String::new();
        for (k, (key, comps)) in ERROR_KEYS.iter().enumerate() {
            if comps.len() == 1 {
                text.push_str(&format!("{key} = {k}\n"));
            } else {
                text.push_str(&format!("{key} = [{k}, {}.5, -{k}]\n", k));
            }
        }
        let e = ParamTable::Errors.parse(&table(&text)).unwrap();
        for (k, (_, comps)) in ERROR_KEYS.iter().enumerate() {
            let k = k as f64;
            if comps.len() == 1 {
                assert_eq!(e[comps[0]], k);
            } else {
                assert_eq!([e[comps[0]], e[comps[1]], e[comps[2]]], [k, k + 0.5, -k]);
            }
        }
        // Left-out keys are zero.
        assert_eq!(ParamTable::Errors.parse(&table("")).unwrap(), ErrorParams::zero());
    }

    #[test]
    fn typical_sizes_take_components_which_win() {
        let mut t = ErrorParams::typical();
        ParamTable::Typical
            .apply(
                &table("\"boresight.yaw\" = 0.5\nboresight = [0.01, 0.02, 0.03]\n"),
                &mut t,
            )
            .unwrap();
        assert_eq!(
            [
                t[Param::BoresightRoll],
                t[Param::BoresightPitch],
                t[Param::BoresightYaw]
            ],
            [0.01, 0.02, 0.5]
        );
        assert_eq!(t[Param::RangeBias], Param::RangeBias.typical());
        // A component name is not an [errors] key.
        assert!(matches!(
            ParamTable::Errors.parse(&table("\"boresight.yaw\" = 0.5")),
            Err(ParamTableError::UnknownKey { .. })
        ));
    }

    #[test]
    fn bad_keys_and_values_are_named() {
        for (kind, text, message) in [
            (
                ParamTable::Errors,
                "boresight = [0, 0]",
                "errors.boresight must be an array of 3 numbers (boresight.roll, boresight.pitch, boresight.yaw)",
            ),
            (
                ParamTable::Errors,
                "boresight = 1.0",
                "errors.boresight must be an array of 3",
            ),
            (
                ParamTable::Errors,
                "boresight = [0, \"a\", 0]",
                "errors.boresight must be an array of 3",
            ),
            (
                ParamTable::Errors,
                "range_bias = nan",
                "errors.range_bias is not finite (NaN)",
            ),
            (
                ParamTable::Errors,
                "range_bias = [1]",
                "errors.range_bias must be a number, got [1]",
            ),
            (ParamTable::Errors, "range_bias = -1.0", ""),
            (
                ParamTable::Typical,
                "range_bias = -1.0",
                "typical.range_bias must be a size >= 0, got -1",
            ),
            (
                ParamTable::Typical,
                "\"boresight.twist\" = 1.0",
                "unknown key 'typical.boresight.twist'",
            ),
            (
                ParamTable::Typical,
                "gnss_bias_ned = [0, inf, 0]",
                "typical.gnss_bias_ned is not finite (inf)",
            ),
        ] {
            let r = kind.parse(&table(text));
            if message.is_empty() {
                assert!(r.is_ok(), "{text}: {r:?}");
            } else {
                let e = r.unwrap_err().to_string();
                assert!(e.starts_with(message), "{text}: {e}");
            }
        }
    }
}
