//! A progress bar on stderr for long runs, hidden when stderr is not a terminal.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Rows below which no bar is shown: the run is over before it would draw.
const MIN_ROWS_FOR_BAR: u64 = 20_000;

/// A bar over a known number of rows.
pub struct Progress(ProgressBar);

impl Progress {
    /// A bar for `total` rows, labelled `what`.
    pub fn new(total: u64, what: &'static str) -> Progress {
        // No bar while a fleet's file writes its lines to a buffer.
        let shown = std::io::stderr().is_terminal() && !crate::say::capturing();
        let bar = if shown && total >= MIN_ROWS_FOR_BAR {
            let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
            bar.set_style(
                ProgressStyle::with_template(
                    "{msg} [{bar:40}] {pos}/{len} rows, {per_sec}, eta {eta}",
                )
                .expect("a valid template")
                .progress_chars("=> "),
            );
            bar.set_message(what);
            bar
        } else {
            ProgressBar::hidden()
        };
        Progress(bar)
    }

    /// Rows done so far.
    pub fn set(&self, done: u64) {
        self.0.set_position(done);
    }

    /// Clears the bar.
    pub fn finish(&self) {
        self.0.finish_and_clear();
    }
}
