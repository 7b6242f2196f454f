//! # alscal-formats: the files surveyors have
//!
//! - [`sbet`]: Applanix SBET trajectories (read, write); [`smrmsg`]: their SMRMSG accuracy files;
//! - [`trajectory`]: trajectory CSV and the dispatch between CSV and SBET;
//! - [`measurements`]: laser measurements as CSV or the `.alsm` binary format;
//! - [`system`]: the system file (TOML), strict about unknown keys; [`param_table`]: its
//!   `[errors]` table, shared with the scenario's and the error budget's tables;
//! - [`las`]: LAS 1.4 / LAZ output (with extra bytes); [`las_read`]: LAS 1.0–1.4 / LAZ input, any
//!   point format, streamed; [`crs`]: coordinate systems (output fast path, input from LAS VLRs);
//! - [`gpstime`]: GPS seconds of the week and adjusted standard GPS time;
//! - [`atomic`]: every output is written to a temporary file and renamed when complete;
//! - [`progress`]: how a long run over a file reports its progress.
//!
//! Every error names the file, and the record where there is one ([`FormatError`]).
#![warn(missing_docs)]

pub mod atomic;
pub mod crs;
mod csvutil;
pub mod error;
pub mod gpstime;
pub mod las;
pub mod las_read;
pub mod measurements;
pub mod navnoise;
pub mod param_table;
pub mod progress;
pub mod sbet;
pub mod smrmsg;
pub mod system;
pub mod trajectory;

pub use error::FormatError;

/// A file's extension in lower case (`""` without one): how alscal tells its formats apart.
pub fn extension(path: &std::path::Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default()
}
