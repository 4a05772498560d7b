//! The report of a calibrated log ([`experiments::report_data`]), written.

use std::path::Path;

use anyhow::{Context, Result};
use engine::{Calibrated, Samples};
use report::ReportData;

/// The report of one calibrated log (`calibrate --report`).
pub fn for_log(log: &Samples, out: &Calibrated) -> ReportData {
    experiments::report_data::for_log(log, out, crate::TOOL_VERSION)
}

/// Renders and writes the report.
pub fn write(data: &ReportData, path: &Path) -> Result<()> {
    let html = report::render_html(data).context("rendering the report")?;
    std::fs::write(path, html).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}
