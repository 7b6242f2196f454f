//! Shared CSV helpers: header lookup and field parsing with record-numbered errors.

use crate::error::{FormatError, Result};
use std::path::Path;

/// Finds the column of each required name in a header (trimmed, case-sensitive).
pub(crate) fn find_columns(path: &Path, header: &csv::StringRecord, names: &[&str]) -> Result<Vec<usize>> {
    names
        .iter()
        .map(|n| {
            header.iter().position(|h| h.trim() == *n).ok_or_else(|| {
                FormatError::invalid(
                    path,
                    format!(
                        "header lacks column '{n}' (required: {}; found: {})",
                        names.join(","),
                        header.iter().collect::<Vec<_>>().join(",")
                    ),
                )
            })
        })
        .collect()
}

/// Position of an optional column.
pub(crate) fn find_optional(header: &csv::StringRecord, name: &str) -> Option<usize> {
    header.iter().position(|h| h.trim() == name)
}

/// Parses a finite `f64` from field `col` of a record.
pub(crate) fn field_f64(path: &Path, rec: &csv::StringRecord, record: u64, col: usize, name: &str) -> Result<f64> {
    let s = rec
        .get(col)
        .ok_or_else(|| FormatError::record(path, record, format!("missing field '{name}'")))?
        .trim();
    let v: f64 = s
        .parse()
        .map_err(|_| FormatError::record(path, record, format!("{name} '{s}' is not a number")))?;
    if !v.is_finite() {
        return Err(FormatError::record(path, record, format!("{name} is not finite ({s})")));
    }
    Ok(v)
}

/// Parses an unsigned integer that fits `max`.
pub(crate) fn field_uint(
    path: &Path,
    rec: &csv::StringRecord,
    record: u64,
    col: usize,
    name: &str,
    max: u64,
) -> Result<u64> {
    let s = rec
        .get(col)
        .ok_or_else(|| FormatError::record(path, record, format!("missing field '{name}'")))?
        .trim();
    let v: u64 = s
        .parse()
        .map_err(|_| FormatError::record(path, record, format!("{name} '{s}' is not a non-negative integer")))?;
    if v > max {
        return Err(FormatError::record(path, record, format!("{name} {v} exceeds {max}")));
    }
    Ok(v)
}

/// Maps a csv crate error to one naming the file and record.
pub(crate) fn csv_error(path: &Path, record: u64, e: csv::Error) -> FormatError {
    match e.kind() {
        csv::ErrorKind::Io(_) => FormatError::invalid(path, format!("read error: {e}")),
        csv::ErrorKind::Utf8 { .. } => FormatError::record(path, record, "not valid UTF-8 text"),
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => FormatError::record(
            path,
            record,
            format!("{len} fields where the header has {expected_len}"),
        ),
        _ => FormatError::record(path, record, e.to_string()),
    }
}
