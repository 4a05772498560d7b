//! A calibration report a person would rather look at: one self-contained
//! HTML page (inline CSS and SVG, no scripts, fonts or links) with the
//! paper's figures, drawn by plotters' SVG backend, and the tables of
//! metrics, parameters and the verdict.
//!
//! The report takes plain data ([`ReportData`], serialisable) and rendering
//! is a pure function of it: no file I/O, no clock. Long logs are decimated
//! for drawing only (per-pixel min/max envelopes, one point per pixel cell);
//! the numbers in the tables are the caller's, measured on every sample.
//!
//! ```
//! let data = report::sample::sample_data(2_000, 600);
//! let html = report::render_html(&data)?;
//! assert!(html.starts_with("<!doctype html>"));
//! assert!(html.contains("data-figure=\"xy-circle\""));
//! # Ok::<(), report::ReportError>(())
//! ```

mod data;
mod decimate;
mod error;
mod figures;
mod html;
pub mod sample;

pub use data::{ComparisonRow, Curve, Meta, MetricRow, ParamRow, ReportData, RunData, Verdict};
pub use error::ReportError;
pub use figures::{figures, Figure, FigureContent};

/// Renders the whole report as one HTML document.
///
/// Every run is validated first (series lengths, section indices, level
/// span); a figure whose data is absent is replaced by a note saying what it
/// needs. The result opens offline in any browser.
///
/// ```
/// use report::{render_html, ReportData, RunData};
/// let run = RunData {
///     name: "bench log".into(),
///     t_s: vec![0.0, 1.0, 2.0],
///     raw: vec![[0.2, 0.0, 0.5], [0.0, 0.2, 0.5], [-0.2, 0.0, 0.5]],
///     ..RunData::default()
/// };
/// let data = ReportData { title: "log".into(), runs: vec![run], ..ReportData::default() };
/// let html = render_html(&data)?;
/// assert!(html.contains("data-figure=\"raw-field\""));
/// assert!(html.contains("data-skipped=\"model-field\""));
/// # Ok::<(), report::ReportError>(())
/// ```
pub fn render_html(data: &ReportData) -> Result<String, ReportError> {
    html::render(data)
}
