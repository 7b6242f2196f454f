//! Progress bars on stderr, hidden when stderr is not a terminal or with `--quiet`.

use alscal_formats::progress::Progress;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// A bar of `total` items (or a spinner when unknown) labelled `what`.
pub fn bar(total: Option<u64>, what: &str, quiet: bool) -> ProgressBar {
    let pb = match total {
        Some(n) => ProgressBar::new(n),
        None => ProgressBar::new_spinner(),
    };
    if quiet || !std::io::stderr().is_terminal() {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    let template = if total.is_some() {
        "{msg:>12} [{bar:40}] {human_pos}/{human_len} ({per_sec}, {eta})"
    } else {
        "{msg:>12} {spinner} {human_pos} ({per_sec})"
    };
    pb.set_style(
        ProgressStyle::with_template(template)
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

/// A library run's progress as a bar labelled `what` (created when the run starts); its warnings
/// on stderr, `--quiet` or not.
pub struct Bar {
    what: &'static str,
    quiet: bool,
    bar: Option<ProgressBar>,
}

impl Bar {
    /// A bar for a run labelled `what`, hidden with `quiet`.
    pub fn new(what: &'static str, quiet: bool) -> Self {
        Self { what, quiet, bar: None }
    }
}

impl Progress for Bar {
    fn start(&mut self, total: Option<u64>) {
        self.bar = Some(bar(total, self.what, self.quiet));
    }
    fn set_position(&mut self, done: u64) {
        if let Some(b) = &self.bar {
            b.set_position(done);
        }
    }
    fn finish(&mut self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
    fn warning(&mut self, message: &str) {
        eprintln!("warning: {message}");
    }
}
