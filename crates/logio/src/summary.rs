//! The summary JSON (`calibrate --summary`): plain data the CLI fills.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::error::JsonFileError;
use crate::log::LogCounts;
use crate::params::write_text;
use crate::unit::MagUnit;

/// The signed magnitude error `err = |m_cal| - F_ref` over a set of rows, in
/// the log's unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ErrorMetrics {
    /// Root mean square of `err`.
    pub rmse: f64,
    /// Standard deviation of `err`.
    pub std: f64,
    /// Mean of `err`.
    pub mean: f64,
    /// Rows the figures are over.
    pub samples: u64,
}

/// Heading quality, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HeadingMetrics {
    /// Circular RMS of heading minus GPS course after removing the mean
    /// difference, degrees; rows at speed above `min_speed_mps`.
    pub rms_vs_course_deg: f64,
    /// The mean difference removed (the mounting yaw), degrees.
    pub mean_offset_deg: f64,
    /// Rows used.
    pub samples: u64,
    /// Speed threshold, m/s.
    pub min_speed_mps: f64,
    /// Rows turning faster than this (course rate, deg/s) are left out.
    #[serde(default)]
    pub max_course_rate_dps: f64,
    /// Rows above the speed left out as turning hard.
    #[serde(default)]
    pub turning_rows: u64,
    /// Rows above the speed left out as flagged disturbed.
    #[serde(default)]
    pub disturbed_rows: u64,
}

/// The summary file. Required by INTERFACE.md: `samples`, `unit`, `metrics`,
/// `sections` (when labels exist); the rest is optional and omitted when empty.
///
/// ```
/// use logio::{ErrorMetrics, MagUnit, Summary};
/// let metrics = ErrorMetrics { rmse: 0.002, std: 0.0015, mean: 0.001, samples: 3 };
/// let summary = Summary::new(3, MagUnit::Gauss, metrics);
/// let json = summary.to_json().unwrap();
/// assert!(json.contains("\"rmse\": 0.002"));
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Rows calibrated.
    pub samples: u64,
    /// The magnetometer unit of every magnitude in the file.
    pub unit: MagUnit,
    /// `err` over all rows.
    pub metrics: ErrorMetrics,
    /// `err` per section label.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub sections: BTreeMap<String, ErrorMetrics>,
    /// The method run (`batch`, `per-sample`, ...).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<String>,
    /// The reference (`igrf14`, `sphere`, a model file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<String>,
    /// `pass` or `fail`, when a quality check ran.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verdict: Option<String>,
    /// Why, one sentence each.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub reasons: Vec<String>,
    /// Heading against GPS course, where the log has it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<HeadingMetrics>,
    /// The fitted parameters (the params file's content), when one set was fitted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parameters: Option<Value>,
    /// What the read counted (rejected rows, GPS 0,0 rows...).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input: Option<LogCounts>,
    /// Further keys (cond(W), |b|, coverage, dip spread...).
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

impl Summary {
    /// A summary with the required fields only.
    pub fn new(samples: u64, unit: MagUnit, metrics: ErrorMetrics) -> Summary {
        Summary {
            samples,
            unit,
            metrics,
            sections: BTreeMap::new(),
            method: None,
            reference: None,
            verdict: None,
            reasons: Vec::new(),
            heading: None,
            parameters: None,
            input: None,
            extra: Map::new(),
        }
    }

    /// Pretty JSON; refuses a NaN or infinite metric (JSON would write `null`
    /// and hide it) and names the field.
    pub fn to_json(&self) -> Result<String, String> {
        let mut checks: Vec<(String, &ErrorMetrics)> = vec![("metrics".into(), &self.metrics)];
        checks.extend(
            self.sections
                .iter()
                .map(|(k, m)| (format!("sections.{k}"), m)),
        );
        for (name, m) in checks {
            for (field, v) in [("rmse", m.rmse), ("std", m.std), ("mean", m.mean)] {
                if !v.is_finite() {
                    return Err(format!("{name}.{field} is {v}, not a finite number"));
                }
            }
        }
        let mut text = serde_json::to_string_pretty(self).map_err(|e| e.to_string())?;
        text.push('\n');
        Ok(text)
    }

    /// Writes the file (`-` for stdout).
    pub fn save(&self, path: &Path) -> Result<(), JsonFileError> {
        let text = self.to_json().map_err(|what| JsonFileError::Invalid {
            file: path.to_path_buf(),
            key: "metrics",
            what,
        })?;
        write_text(path, &text)
    }
}
