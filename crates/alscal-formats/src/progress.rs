//! Progress of a long run over a file (georeferencing, measurement recovery, propagation),
//! reported to whoever runs it: a progress bar, a log, or nothing.
//!
//! The libraries call [`Progress::start`] once the number of items is known, then
//! [`Progress::set_position`] as chunks complete and [`Progress::finish`] when the items are done;
//! [`Progress::warning`] says something the user should know that does not stop the run. Every
//! method does nothing by default, so [`Silent`] (or `()`) reports nothing.

/// Receives the progress of a run.
pub trait Progress {
    /// The run is about to process `total` items (`None`: not known in advance).
    fn start(&mut self, total: Option<u64>) {
        let _ = total;
    }
    /// `done` items are processed.
    fn set_position(&mut self, done: u64) {
        let _ = done;
    }
    /// The items are processed (the run may still be writing its last outputs).
    fn finish(&mut self) {}
    /// Something the user should know, which does not stop the run (a fallback taken, ...).
    fn warning(&mut self, message: &str) {
        let _ = message;
    }
}

/// Reports nothing.
#[derive(Copy, Clone, Debug, Default)]
pub struct Silent;

impl Progress for Silent {}
impl Progress for () {}
