//! The report's input: plain, serialisable data, filled by the CLI from any
//! calibrated log or by the demo from several simulated runs.
//!
//! Conventions: every per-sample series has one entry per sample (the length
//! of [`RunData::t_s`]) or is empty, meaning "not available"; an empty series
//! makes the figures that need it say so instead of being drawn. Field values
//! are in the run's [`RunData::unit`]; non-finite values are not drawn (the
//! caption counts them), they never fail the report.

use serde::{Deserialize, Serialize};

use crate::ReportError;

/// Everything one report shows.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ReportData {
    /// Page title, e.g. "magswarm calibration report".
    pub title: String,
    /// Provenance shown under the title.
    pub meta: Meta,
    /// One section of the page per run (a route test, a rotation test, a log).
    pub runs: Vec<RunData>,
    /// Method comparison (the paper's Table III); empty: not shown.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub comparison: Vec<ComparisonRow>,
    /// Free-text notes shown after the comparison (e.g. caveats).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// Provenance of the report.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// Version of the tool that produced the numbers, e.g. "magswarm 0.1.0".
    pub tool_version: String,
    /// Input file name(s) as the user gave them.
    pub input: String,
    /// Calibration method, e.g. "per-sample, improved PSO".
    pub method: String,
    /// Reference field, e.g. "IGRF-14" or "sphere (radius 0.52 G)".
    pub reference: String,
    /// Magnetometer unit of every field value in the report, e.g. "G", "nT".
    pub unit: String,
    /// When the report was made (free text, the caller's clock); empty: omitted.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub generated: String,
    /// Further `(name, value)` lines, e.g. the seed or the PSO settings.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extra: Vec<(String, String)>,
}

/// One recording (or simulation) and its calibration.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunData {
    /// Name shown as the run's heading, e.g. "route test".
    pub name: String,
    /// Time since the start of the run, seconds, one per sample.
    pub t_s: Vec<f64>,
    /// Model field in NED (north, east, down), for Fig. 4 of the paper.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub model_ned: Vec<[f64; 3]>,
    /// Raw magnetometer, sensor frame (Fig. 5).
    pub raw: Vec<[f64; 3]>,
    /// Calibrated magnetometer, sensor frame.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub calibrated: Vec<[f64; 3]>,
    /// Reference magnitude per sample (model F or sphere radius).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub f_ref: Vec<f64>,
    /// Signed magnitude error `|m_cal| - F_ref` per sample.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub err: Vec<f64>,
    /// Section of each sample: an index into `section_labels`, or `None`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub section: Vec<Option<u16>>,
    /// Names of the sections `section` refers to, e.g. "Section 1".
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub section_labels: Vec<String>,
    /// Heading from the calibrated field, degrees clockwise from north, [0, 360).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub heading_deg: Vec<f64>,
    /// True heading (simulation truth), degrees.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub true_heading_deg: Vec<f64>,
    /// GPS course over ground, degrees; `None` where undefined (standstill).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gps_course_deg: Vec<Option<f64>>,
    /// GPS latitude, degrees.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lat_deg: Vec<f64>,
    /// GPS longitude, degrees.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lon_deg: Vec<f64>,
    /// The true, undistorted field in the sensor frame (simulation truth).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub truth: Vec<[f64; 3]>,
    /// Half-open sample range `[start, end)` where the sensor was level
    /// (Z down), used for the X-Y circle; `None`: all samples.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level_span: Option<[usize; 2]>,
    /// PSO convergence curves (best fitness per iteration) of a few samples.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub convergence: Vec<Curve>,
    /// Error statistics per section (and overall), as measured on all samples.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub metrics: Vec<MetricRow>,
    /// Estimated calibration parameters, beside the truth when known.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub params: Vec<ParamRow>,
    /// The quality check's outcome.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verdict: Option<Verdict>,
    /// Gravity as the accelerometer saw it at each sample (specific force,
    /// sensor frame, m/s², the vehicle's own acceleration taken out; it
    /// points up), for the levelled figure; a non-finite row has none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gravity: Vec<[f64; 3]>,
    /// GPS ground speed, m/s (NaN where unknown).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub speed_mps: Vec<f64>,
    /// Rows the fit flagged as an external disturbance and scored apart.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub disturbed: Vec<bool>,
    /// Rows the verdict's heading-against-course figure is computed over
    /// (moving fast enough, not disturbed); empty: those with a GPS course
    /// above the check's speed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub heading_scored: Vec<bool>,
    /// How the sensor sits in the vehicle, when it was estimated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mount: Option<Mount>,
    /// The verdict's heading-against-course figure, as the verdict computed it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_check: Option<HeadingCheck>,
    /// The fit's parameters with their uncertainty: what the data pinned.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fit_params: Vec<FitParam>,
    /// Every verdict threshold beside the figure it was checked against.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub checks: Vec<Check>,
}

/// The sensor's attitude in the vehicle (x forward, y right, z down).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Mount {
    /// Row-major rotation taking sensor-frame vectors to the vehicle frame.
    pub sensor_to_vehicle: [[f64; 3]; 3],
    /// The same as Z-Y-X Euler angles (roll, pitch, yaw), degrees.
    pub roll_pitch_yaw_deg: [f64; 3],
}

/// The verdict's heading against GPS course.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct HeadingCheck {
    /// Rows slower than this were not scored, m/s.
    pub min_speed_mps: f64,
    /// The circular mean of heading − course that was removed, degrees.
    pub offset_deg: f64,
    /// Circular RMS of the rest, degrees.
    pub rms_deg: f64,
    /// Rows scored (all rows of the log, not only the drawn ones).
    pub n: usize,
}

/// One parameter of the fit and how well the data determined it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FitParam {
    /// Name, e.g. "b_x", "W_xy".
    pub name: String,
    /// Fitted (or prior) value.
    pub value: f64,
    /// Posterior standard deviation; None where not finite (unconstrained).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<f64>,
    /// Prior standard deviation, when the fit had a prior.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior_sigma: Option<f64>,
    /// Estimated from the data (true) or held at its prior (false); None: not said.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimated: Option<bool>,
    /// Why, in a few words (e.g. "level drive: the vertical scale is not seen").
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub why: String,
    /// Unit, "" for dimensionless.
    #[serde(default)]
    pub unit: String,
}

/// One verdict threshold and the figure measured against it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// What is checked, e.g. "magnitude RMSE / mean F".
    pub name: String,
    /// The measured figure; None: not measured (no column for it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measured: Option<f64>,
    /// The limit; None: not checked for this method.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit: Option<f64>,
    /// True: the figure must be at most the limit; false: at least.
    pub at_most: bool,
    /// Unit of both numbers, e.g. "deg", "%".
    #[serde(default)]
    pub unit: String,
    /// How the figure was reached: over which rows, by which rule (e.g.
    /// "42366 rows above 5 m/s, turning below 5 deg/s"); empty: not said.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub basis: String,
}

impl Check {
    /// Whether the figure meets the limit; None when either is absent.
    pub fn pass(&self) -> Option<bool> {
        match (self.measured, self.limit) {
            (Some(m), Some(l)) => Some(if self.at_most { m <= l } else { m >= l }),
            _ => None,
        }
    }
}

/// One PSO convergence curve.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    /// Legend text, e.g. "sample 1200 (Section 1)".
    pub label: String,
    /// Best fitness after each iteration (field unit); must be > 0 to show on
    /// the log axis, zeros are drawn at the axis floor.
    pub best_fitness: Vec<f64>,
}

/// Error statistics of one set of samples (field unit).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MetricRow {
    /// What was measured, e.g. "all", "Section 1".
    pub label: String,
    /// Root mean square of the signed error.
    pub rmse: f64,
    /// Standard deviation of the signed error.
    pub std: f64,
    /// Mean of the signed error.
    pub mean: f64,
    /// Number of samples measured.
    pub n: usize,
}

/// One calibration parameter.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ParamRow {
    /// Parameter name, e.g. "bias x", "scale y", "W[0][1]".
    pub name: String,
    /// Estimated value.
    pub estimate: f64,
    /// True value when simulated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<f64>,
    /// Unit, e.g. "G", "" for dimensionless.
    #[serde(default)]
    pub unit: String,
}

/// The quality check's verdict and why.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// Whether the calibration passed.
    pub pass: bool,
    /// Plain-language reasons, one per check.
    pub reasons: Vec<String>,
}

/// One line of the method comparison (the paper's Table III).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ComparisonRow {
    /// Test, e.g. "Section 1", "360° rotation".
    pub test: String,
    /// Method, e.g. "standard PSO".
    pub method: String,
    /// Magnitude error RMSE (field unit).
    pub rmse: f64,
    /// Magnitude error standard deviation (field unit).
    pub std: f64,
    /// Magnitude error mean (field unit).
    pub mean: f64,
    /// Heading error RMSE, degrees, when a true heading is known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_rmse_deg: Option<f64>,
}

impl RunData {
    /// Number of samples (the length of `t_s`).
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether the run has no samples.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Checks that every non-empty series has one entry per sample and that
    /// section indices and the level span are in range.
    pub fn validate(&self) -> Result<(), ReportError> {
        let n = self.len();
        let lens = [
            ("raw", self.raw.len()),
            ("model_ned", self.model_ned.len()),
            ("calibrated", self.calibrated.len()),
            ("f_ref", self.f_ref.len()),
            ("err", self.err.len()),
            ("section", self.section.len()),
            ("heading_deg", self.heading_deg.len()),
            ("true_heading_deg", self.true_heading_deg.len()),
            ("gps_course_deg", self.gps_course_deg.len()),
            ("lat_deg", self.lat_deg.len()),
            ("lon_deg", self.lon_deg.len()),
            ("truth", self.truth.len()),
            ("gravity", self.gravity.len()),
            ("speed_mps", self.speed_mps.len()),
            ("disturbed", self.disturbed.len()),
            ("heading_scored", self.heading_scored.len()),
        ];
        for (series, found) in lens {
            // `raw` is required; the others may be empty.
            if found != n && (found != 0 || series == "raw") {
                return Err(ReportError::LengthMismatch {
                    run: self.name.clone(),
                    series,
                    expected: n,
                    found,
                });
            }
        }
        if let Some(&bad) = self
            .section
            .iter()
            .flatten()
            .find(|&&s| usize::from(s) >= self.section_labels.len())
        {
            return Err(ReportError::SectionOutOfRange {
                run: self.name.clone(),
                index: bad,
                labels: self.section_labels.len(),
            });
        }
        if let Some([start, end]) = self.level_span {
            if start >= end || end > n {
                return Err(ReportError::LevelSpanOutOfRange {
                    run: self.name.clone(),
                    start,
                    end,
                    samples: n,
                });
            }
        }
        Ok(())
    }

    /// `(label, first sample, last sample)` of each labelled section, in order
    /// of first appearance; a label used in several stretches spans them all.
    pub(crate) fn section_spans(&self) -> Vec<(String, usize, usize)> {
        let mut spans: Vec<(u16, usize, usize)> = Vec::new();
        for (i, s) in self.section.iter().enumerate() {
            if let Some(s) = *s {
                match spans.iter_mut().find(|(k, _, _)| *k == s) {
                    Some(span) => span.2 = i,
                    None => spans.push((s, i, i)),
                }
            }
        }
        spans
            .into_iter()
            .map(|(k, a, b)| (self.section_labels[usize::from(k)].clone(), a, b))
            .collect()
    }
}
