//! A calibration report a person would rather look at: one self-contained
//! HTML page (inline CSS and SVG, no fonts or links) with the paper's
//! figures, drawn by plotters' SVG backend, the figures of a real drive
//! (the field levelled by gravity and the mount, heading against GPS
//! course), the tables of metrics, parameters, the fit's uncertainties and
//! the verdict's checks, and a 3-D cloud to turn, drawn on a canvas by one
//! small inline script (the page reads the same without it).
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
mod drive;
mod error;
mod figures;
mod html;
mod level;
pub mod sample;
mod turn;

pub use data::{
    Check, ComparisonRow, Curve, FitParam, HeadingCheck, Meta, MetricRow, Mount, ParamRow,
    ReportData, RunData, Verdict,
};
pub use error::ReportError;
pub use figures::{figures, Figure, FigureContent};
pub use level::{
    fit_circle, heading_against_course, levelled, CircleFit, CourseDifference, Levelled,
};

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
