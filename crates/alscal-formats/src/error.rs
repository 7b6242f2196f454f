//! The formats' error type: every variant names the file, and the record where there is one.

use std::path::PathBuf;
use thiserror::Error;

/// An error reading or writing a file.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum FormatError {
    /// The operating system refused (missing file, permissions, full disk, ...).
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// One record (row, binary record) is malformed.
    #[error("{}: record {record}: {message}", path.display())]
    Record {
        /// The file.
        path: PathBuf,
        /// 1-based record number (for CSV, the data row; the header is row 0).
        record: u64,
        /// What is wrong with it.
        message: String,
    },
    /// A parameter table (`[errors]`) of the file has an unknown key or a bad value.
    #[error("{}: {source}", path.display())]
    Table {
        /// The file.
        path: PathBuf,
        /// The key and what is wrong with it.
        #[source]
        source: crate::param_table::ParamTableError,
    },
    /// The file as a whole is malformed (bad header, truncated, unknown key, ...).
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl FormatError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        FormatError::Io {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn invalid(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        FormatError::Invalid {
            path: path.into(),
            message: message.into(),
        }
    }
    /// A TOML parse error of `text` (read from `path`), with the line it points at.
    pub(crate) fn toml(path: impl Into<PathBuf>, text: &str, e: &toml::de::Error) -> Self {
        let line = e.span().map(|s| {
            text.as_bytes()[..s.start.min(text.len())]
                .iter()
                .filter(|b| **b == b'\n')
                .count()
                + 1
        });
        let message = match line {
            Some(l) => format!("line {l}: {}", e.message()),
            None => e.message().to_string(),
        };
        FormatError::invalid(path, message)
    }
    pub(crate) fn record(path: impl Into<PathBuf>, record: u64, message: impl Into<String>) -> Self {
        FormatError::Record {
            path: path.into(),
            record,
            message: message.into(),
        }
    }
}

/// Result alias of this crate.
pub type Result<T, E = FormatError> = std::result::Result<T, E>;
