//! What can stop a report from being rendered.

use thiserror::Error;

/// Why [`render_html`](crate::render_html) refused or failed.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ReportError {
    /// A per-sample series is neither empty nor one entry per sample.
    #[error("run '{run}': series '{series}' has {found} values, expected {expected} (one per sample of t_s) or none")]
    LengthMismatch {
        /// Run name.
        run: String,
        /// Field name of the series in `RunData`.
        series: &'static str,
        /// Number of samples (length of `t_s`).
        expected: usize,
        /// Length found.
        found: usize,
    },
    /// A sample's section index names no entry of `section_labels`.
    #[error("run '{run}': section index {index} but only {labels} section labels")]
    SectionOutOfRange {
        /// Run name.
        run: String,
        /// The offending index.
        index: u16,
        /// Number of labels given.
        labels: usize,
    },
    /// `level_span` is empty or reaches past the last sample.
    #[error(
        "run '{run}': level_span [{start}, {end}) is not a non-empty range within 0..{samples}"
    )]
    LevelSpanOutOfRange {
        /// Run name.
        run: String,
        /// Start sample.
        start: usize,
        /// End sample (exclusive).
        end: usize,
        /// Number of samples.
        samples: usize,
    },
    /// The plotting library failed while drawing a figure.
    #[error("drawing figure '{figure}' of run '{run}': {message}")]
    Draw {
        /// Run name.
        run: String,
        /// Figure id.
        figure: &'static str,
        /// The plotting library's message.
        message: String,
    },
}
