//! The whole job on in-memory samples: reference, fit, every row through one
//! [`RowCalibrator`], metrics and verdict; and the summary and params files
//! of the result.

use calib::batch::{Fit, Mounting};
use calib::motion::GravityWindow;
use calib::per_sample::CHUNK;
use calib::quality::{Quality, Thresholds, Verdict};
use calib::Calibration;
use logio::{ErrorMetrics, LogCounts, MagUnit, Params};
use serde_json::json;

use crate::fit::{fit, motion_track, Choice, Fitted, Options};
use crate::reference::{Reference, ReferenceSpec};
use crate::row::{RowCalibrator, RowOut, Sample, Scores};
use crate::samples::Samples;
use crate::EngineError;

/// Drawn series for the report: an even stride of the rows.
#[derive(Debug, Default, Clone)]
pub struct Series {
    /// Row index of each kept point.
    pub rows: Vec<usize>,
    /// Raw magnetometer.
    pub raw: Vec<[f64; 3]>,
    /// Calibrated.
    pub cal: Vec<[f64; 3]>,
    /// Reference magnitude.
    pub f_ref: Vec<f64>,
    /// Model field NED (empty for a sphere reference).
    pub ned: Vec<[f64; 3]>,
    /// Magnetic heading.
    pub heading_deg: Vec<f64>,
    /// True heading.
    pub heading_true_deg: Vec<f64>,
    /// Gravity the row was levelled with (specific force, sensor frame,
    /// m/s²; NaN without an accelerometer).
    pub gravity: Vec<[f64; 3]>,
    /// GPS ground speed the row was scored with, m/s (NaN where none).
    pub speed_mps: Vec<f64>,
    /// GPS course the row was scored with, degrees (NaN where none).
    pub course_deg: Vec<f64>,
    /// Scored apart as disturbed.
    pub disturbed: Vec<bool>,
    /// Counted in the heading-against-course figure.
    pub heading_scored: Vec<bool>,
}

/// At most this many points per series are kept for drawing.
pub const SERIES_MAX_POINTS: usize = 100_000;

/// A calibrated log: what was run, the scores, the verdict.
#[derive(Debug, Clone)]
pub struct Calibrated {
    /// The method run and why.
    pub choice: Choice,
    /// The rows' scores.
    pub scores: Scores,
    /// The verdict on the scores.
    pub verdict: Verdict,
    /// The one parameter set, if the method gives one.
    pub calibration: Option<Calibration>,
    /// The fit details, if any.
    pub fit: Option<Box<Fit>>,
    /// The drawn series.
    pub series: Series,
    /// Per-sample parameters of the drawn rows (per-sample method): bias, scale.
    pub per_sample_params: Vec<[f64; 6]>,
    /// Rows with |err| above this were scored as disturbed (the fit's outlier
    /// limit, data unit); None without a fit.
    pub disturbance_limit: Option<f64>,
    /// The reference's name.
    pub reference: String,
    /// True for a constant radius (its value is the quality's mean `F_ref`).
    pub sphere: bool,
}

/// Calibrates `samples`: the reference, the fit, then every row through
/// [`calibrate_rows`] (which see for `on_chunk`).
///
/// ```
/// use engine::{calibrate, Options, ReferenceSpec, Samples};
/// // A sensor turned through every direction in a 0.5 G field, with a bias.
/// let (t, mag): (Vec<f64>, Vec<[f64; 3]>) = (0..400).map(|k| {
///     let (a, b) = (k as f64 * 0.1, k as f64 * 0.0131);
///     (k as f64 * 0.1, [0.5 * a.cos() * b.sin() + 0.1, 0.5 * a.sin() * b.sin(), 0.5 * b.cos() - 0.05])
/// }).unzip();
/// let samples = Samples::new("turned", logio::MagUnit::Gauss, t, mag)?;
/// let mut m_cal = Vec::new();
/// let cal = calibrate(&samples, &ReferenceSpec::Sphere(None), &Options::new(samples.unit()), |_, rows| {
///     m_cal.extend(rows.iter().map(|r| r.m_cal));
///     true
/// })?;
/// assert_eq!(m_cal.len(), 400);
/// assert!(cal.verdict.pass, "{:?}", cal.verdict.reasons);
/// let summary = cal.summary(samples.unit(), samples.counts()).to_json().unwrap();
/// assert!(summary.contains("\"verdict\": \"pass\""));
/// # Ok::<(), engine::EngineError>(())
/// ```
pub fn calibrate(
    samples: &Samples,
    reference: &ReferenceSpec,
    options: &Options,
    on_chunk: impl FnMut(usize, &[RowOut]) -> bool,
) -> Result<Calibrated, EngineError> {
    let reference = Reference::build(samples, reference)?;
    let (fitted, choice) = fit(samples, &reference, options)?;
    calibrate_rows(samples, reference, fitted, choice, on_chunk)
}

/// The output pass: every row in order through one [`RowCalibrator`], with
/// gravity from the accelerometer (the vehicle's own acceleration taken out,
/// averaged over [`calib::motion::GRAVITY_WINDOW_S`] on a moving vehicle).
/// `on_chunk(first_row, rows)` gets the calibrated rows a chunk at a time
/// and returns false to stop early (a writer that failed).
pub fn calibrate_rows(
    samples: &Samples,
    reference: Reference,
    mut fitted: Fitted,
    choice: Choice,
    mut on_chunk: impl FnMut(usize, &[RowOut]) -> bool,
) -> Result<Calibrated, EngineError> {
    let n = samples.len();
    let t = samples.t_s();
    let stride = n.div_ceil(SERIES_MAX_POINTS).max(1);
    let (reference_name, sphere) = (reference.name().to_string(), !reference.has_vector());
    let mut rows = RowCalibrator::from_fitted(&fitted, reference);
    let disturbance_limit = rows.disturbance_limit();
    let motion = motion_track(samples);
    let mut gravity =
        GravityWindow::new(true, &motion, rows.sensor_to_vehicle()).smooth(t, |r| samples.accel(r));
    let mut series = Series::default();
    let mut per_sample_params = Vec::new();
    let mut out = Vec::with_capacity(CHUNK);
    let (mut hint, mut f_chunk, mut m_chunk) = (0, Vec::with_capacity(CHUNK), Vec::new());
    let mag = samples.mag();
    let mut speed = samples.speed_mps().map(|c| c.cursor());
    let mut course = samples.course_deg().map(|c| c.cursor());
    let mut section = samples.section().map(|c| c.cursor());
    let gps = |c: &mut Option<logio::SparseCursor>, row| {
        c.as_mut().map_or(f64::NAN, |c| f64::from(c.at(row)))
    };
    for start in (0..n).step_by(CHUNK) {
        let end = (start + CHUNK).min(n);
        let fits = match &mut fitted {
            Fitted::PerSample(runner) => {
                f_chunk.clear();
                f_chunk.extend((start..end).map(|r| rows.reference().at(&mut hint, t[r]).f));
                m_chunk.clear();
                m_chunk.extend((start..end).map(|r| mag.get(r)));
                Some(
                    runner
                        .run_chunk(&m_chunk, &f_chunk, start)
                        .map_err(|source| EngineError::PerSample {
                            name: samples.name().to_string(),
                            source,
                        })?,
                )
            }
            Fitted::Set { .. } => None,
        };
        out.clear();
        for (k, row) in (start..end).enumerate() {
            let s = Sample {
                t_s: t[row],
                mag: mag.get(row),
                gravity: gravity.next().flatten(),
                speed_mps: gps(&mut speed, row),
                course_deg: gps(&mut course, row),
                section: section.as_mut().map_or(0, |c| c.at(row)),
            };
            let r = match &fits {
                Some(fits) => rows.push_fitted(&s, &fits[k]),
                None => rows.push(&s),
            };
            if row % stride == 0 {
                series.rows.push(row);
                series.raw.push(s.mag);
                series.cal.push(r.m_cal);
                series.f_ref.push(r.reference.f);
                series.ned.extend(r.reference.ned);
                series.heading_deg.push(r.heading_deg);
                series.heading_true_deg.push(r.heading_true_deg);
                series.gravity.push(s.gravity.unwrap_or([f64::NAN; 3]));
                series.speed_mps.push(s.speed_mps);
                series.course_deg.push(s.course_deg);
                series.disturbed.push(r.disturbed);
                series.heading_scored.push(r.heading_scored);
                if let Some(f) = &r.sample_fit {
                    per_sample_params.push([
                        f.bias[0], f.bias[1], f.bias[2], f.scale[0], f.scale[1], f.scale[2],
                    ]);
                }
            }
            out.push(r);
        }
        if !on_chunk(start, &out) {
            break;
        }
    }
    // The verdict's heading figure also leaves out the rows turning fast,
    // which the rows after them decide: the drawn rows' flags say so too.
    if let (Some(course), Some(speed)) = (samples.course_deg(), samples.speed_mps()) {
        let (mut course, mut speed) = (course.cursor(), speed.cursor());
        let rows = (0..n).map(|r| (t[r], f64::from(course.at(r)), f64::from(speed.at(r))));
        calib::quality::for_each_turning(rows, |r| {
            if r % stride == 0 {
                if let Some(scored) = series.heading_scored.get_mut(r / stride) {
                    *scored = false;
                }
            }
        });
    }
    let scores = rows.finish(samples.section_labels());
    let (calibration, fit) = match fitted {
        Fitted::Set {
            fit, calibration, ..
        } => {
            let single = fit.as_ref().is_none_or(|f| f.window.is_none());
            (single.then_some(calibration), fit)
        }
        Fitted::PerSample(_) => (None, None),
    };
    let thresholds = thresholds(constrained(
        choice.method.name(),
        samples.has_accel(),
        &scores.quality,
    ));
    Ok(Calibrated {
        verdict: calib::quality::verdict(&scores.quality, &thresholds),
        choice,
        scores,
        calibration,
        fit,
        series,
        per_sample_params,
        disturbance_limit,
        reference: reference_name,
        sphere,
    })
}

/// True when the method named `method` (as [`crate::Method::name`], or the params
/// file's `method`) rests on more than the magnitude: the vector fit, or a
/// batch or window fit with the dip of an accelerometer. `calibrate` and
/// `apply` judge by the same rule, so they agree on one log.
///
/// ```
/// let q = calib::quality::QualityAccumulator::default().finish(None);
/// assert!(engine::constrained("vector", true, &q));
/// assert!(!engine::constrained("batch", true, &q)); // no dip figure
/// assert!(!engine::constrained("per-sample", true, &q));
/// ```
pub fn constrained(method: &str, has_accel: bool, quality: &Quality) -> bool {
    match method {
        "vector" => true,
        "per-sample" | "ellipsoid" => false,
        _ => has_accel && quality.dip.is_some(),
    }
}

/// The verdict's thresholds: orientation coverage is required only of fits
/// that rest on the magnitude alone (`constrained` false); the vector, dip and
/// course constraints do not need the sensor tumbled.
pub fn thresholds(constrained: bool) -> Thresholds {
    Thresholds {
        min_coverage: if constrained {
            None
        } else {
            Thresholds::default().min_coverage
        },
        ..Default::default()
    }
}

/// The verdict on `quality`; `constrained` as in [`thresholds`].
pub fn verdict(quality: &Quality, constrained: bool) -> Verdict {
    calib::quality::verdict(quality, &thresholds(constrained))
}

impl Calibrated {
    /// The params file of a one-set calibration (`--save-params`), with the
    /// mounting, the outlier limit and the parameters' sigmas.
    pub fn params(&self, unit: MagUnit) -> Result<Params, EngineError> {
        let calibration = self.calibration.ok_or(EngineError::NoParameterSet(
            "this method gave no single parameter set",
        ))?;
        let reference = match self.reference.as_str() {
            _ if self.sphere => logio::Reference::Sphere {
                radius: (self.scores.quality.mean_f_ref)
                    .ok_or(EngineError::NoParameterSet("no reference radius"))?,
            },
            "igrf14" => logio::Reference::Igrf14,
            "wmm2025" => logio::Reference::Wmm2025,
            path => logio::Reference::ModelFile(path.into()),
        };
        let mut params = Params::new(calibration, unit, self.choice.method.name(), reference);
        params.disturbance_limit = self.disturbance_limit;
        if let Some(fit) = &self.fit {
            params.model = Some(fit.model);
            params.mounting = fit.mounting;
            let sigma: serde_json::Map<String, serde_json::Value> = fit
                .param_names
                .iter()
                .zip(&fit.param_sigma)
                .map(|(n, s)| (n.to_string(), json!(s.is_finite().then_some(*s))))
                .collect();
            params.extra.insert("param_sigma".into(), sigma.into());
        }
        Ok(params)
    }

    /// The summary file (`--summary`) of samples in `unit` with `counts`.
    pub fn summary(&self, unit: MagUnit, counts: LogCounts) -> logio::Summary {
        self.scores.summary(
            &RunInfo {
                unit,
                counts,
                calibration: self.calibration,
                method: self.choice.method.name().into(),
                reason: self.choice.reason.clone(),
                reference: self.reference.clone(),
                mounting: self.fit.as_ref().and_then(|f| f.mounting),
                disturbance_limit: self.disturbance_limit,
                limits: Some(self.choice.limits),
            },
            &self.verdict,
        )
    }
}

/// What a summary says of a run besides its scores.
#[derive(Debug, Clone)]
pub struct RunInfo {
    /// The data unit.
    pub unit: MagUnit,
    /// What the read counted.
    pub counts: LogCounts,
    /// The one parameter set, if any.
    pub calibration: Option<Calibration>,
    /// The method, as the summary names it.
    pub method: String,
    /// Why that method.
    pub reason: String,
    /// The reference's name.
    pub reference: String,
    /// The sensor's mount, if fitted or saved.
    pub mounting: Option<Mounting>,
    /// Rows with |err| above this were scored as disturbed (data unit).
    pub disturbance_limit: Option<f64>,
    /// The plausibility limits the fit was judged by (None: not fitted here).
    pub limits: Option<calib::batch::Plausibility>,
}

/// Every threshold behind the scores and the verdict, as the summary
/// writes them: `t`, the fixed rules of [`calib::quality`] and the fit's
/// plausibility limits (`fit_limits`; an unbounded limit is null).
///
/// ```
/// let autopilot = calib::batch::Plausibility::autopilot();
/// let j = engine::thresholds_json(&engine::thresholds(true), Some(0.01), Some(&autopilot));
/// assert_eq!(j["heading_min_speed_mps"], 5.0);
/// assert_eq!(j["disturbance_limit"], 0.01);
/// assert_eq!(j["fit_limits"]["soft_iron_elementwise"], true);
/// let sensor = engine::thresholds_json(&engine::thresholds(true), None, Some(&Default::default()));
/// assert!(sensor["fit_limits"]["bias_max_f"].is_null()); // no limit on |b|
/// ```
pub fn thresholds_json(
    t: &Thresholds,
    disturbance_limit: Option<f64>,
    limits: Option<&calib::batch::Plausibility>,
) -> serde_json::Value {
    use calib::quality as q;
    let finite = |v: f64| v.is_finite().then_some(v);
    json!({
        "verdict": t,
        "disturbance_limit": disturbance_limit,
        "fit_limits": limits.map(|p| json!({
            "soft_iron_elementwise": p.elementwise,
            "soft_iron_scale_min": p.diag_min,
            "soft_iron_scale_max": p.diag_max,
            "soft_iron_offdiag_max": finite(p.offdiag_max),
            "soft_iron_cond_max": finite(p.cond_max),
            "bias_max_f": finite(p.bias_max_f),
            "centre_max_radii": finite(p.centre_max_radii),
            "radius_ratio_max": finite(p.radius_ratio_max),
        })),
        "heading_min_speed_mps": q::MIN_COURSE_SPEED_MPS,
        "heading_max_course_rate_dps": q::MAX_COURSE_RATE_DPS,
        "course_rate_half_window_s": q::COURSE_RATE_HALF_WINDOW_S,
        "heading_excludes_disturbed": true,
        "dip_quasi_static_tol_mps2": q::QUASI_STATIC_TOL_MPS2,
        "coverage_bins": q::COVERAGE_BINS,
        "coverage_min_bin_share": q::MIN_BIN_SHARE,
    })
}

fn metrics(s: &calib::metrics::ErrorStats) -> ErrorMetrics {
    ErrorMetrics {
        rmse: s.rmse,
        std: s.std,
        mean: s.mean,
        samples: s.n as u64,
    }
}

impl Scores {
    /// The summary file of these scores.
    pub fn summary(&self, run: &RunInfo, verdict: &Verdict) -> logio::Summary {
        let overall = self.overall.as_ref().map(metrics).unwrap_or(ErrorMetrics {
            rmse: 0.0,
            std: 0.0,
            mean: 0.0,
            samples: 0,
        });
        let mut s = logio::Summary::new(self.rows, run.unit, overall);
        s.sections = self
            .sections
            .iter()
            .map(|(k, v)| (k.clone(), metrics(v)))
            .collect();
        s.method = Some(run.method.clone());
        s.reference = Some(run.reference.clone());
        s.verdict = Some(if verdict.pass { "pass" } else { "fail" }.into());
        s.reasons = verdict.reasons.clone();
        s.heading = self.quality.heading.map(|h| logio::HeadingMetrics {
            rms_vs_course_deg: h.rms_deg,
            mean_offset_deg: h.offset_deg,
            samples: h.n as u64,
            min_speed_mps: calib::quality::MIN_COURSE_SPEED_MPS,
            max_course_rate_dps: calib::quality::MAX_COURSE_RATE_DPS,
            turning_rows: h.turning as u64,
            disturbed_rows: h.disturbed as u64,
        });
        if let Some(m) = &run.mounting {
            // The verdict removes the mean of heading minus course, so it
            // cannot see a wrong mount yaw: that offset goes beside the mount.
            s.extra.insert(
                "mount".into(),
                json!({
                    "roll_pitch_yaw_deg": m.roll_pitch_yaw_deg,
                    "sensor_to_vehicle": m.sensor_to_vehicle,
                    "heading_minus_course_mean_deg": self.quality.heading.map(|h| h.offset_deg),
                }),
            );
        }
        s.extra.insert(
            "thresholds".into(),
            thresholds_json(
                &verdict.thresholds,
                run.disturbance_limit,
                run.limits.as_ref(),
            ),
        );
        if let Some(c) = run.calibration {
            s.parameters = Some(json!({"bias": c.bias, "soft_iron": c.soft_iron}));
        }
        s.input = Some(run.counts);
        s.extra
            .insert("method_reason".into(), json!(run.reason.clone()));
        s.extra.insert("quality".into(), json!(self.quality));
        s
    }
}
