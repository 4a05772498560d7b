//! The report's plain data ([`report::ReportData`]) from the engine's
//! results: the drawn series, the metrics, the parameters, the verdict and
//! the per-sample PSO's convergence.

use calib::per_sample::{sample_seed, PerSampleOptions, SampleObjective};
use engine::{Calibrated, Samples};
use report::{Curve, MetricRow, ParamRow, ReportData, RunData};
use swarm::{Bounds, Observer, Swarm, SwarmError};

/// The report's run for one calibrated log: the drawn rows of `out.series`.
pub fn run_data(name: &str, log: &Samples, out: &Calibrated) -> RunData {
    let s = &out.series;
    let rows = &s.rows;
    let norm = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let section = match log.section() {
        Some(sec) => rows
            .iter()
            .map(|&r| sec.get(r).checked_sub(1))
            .collect::<Vec<_>>(),
        None => Vec::new(),
    };
    let positions: Vec<_> = rows.iter().map(|&r| log.position(r)).collect();
    let located = !log.positions().fixes.is_empty();
    let heading = s
        .heading_true_deg
        .iter()
        .zip(&s.heading_deg)
        .map(|(t, m)| if t.is_finite() { *t } else { *m })
        .collect();
    // The speed and course the rows were scored with (the log's, or derived).
    let moving = s.speed_mps.iter().any(|v| v.is_finite());
    let gps_course_deg = if moving && s.course_deg.iter().any(|c| c.is_finite()) {
        s.course_deg
            .iter()
            .zip(&s.speed_mps)
            .map(|(&c, &v)| {
                (c.is_finite() && v > calib::quality::MIN_COURSE_SPEED_MPS).then_some(c)
            })
            .collect()
    } else {
        Vec::new()
    };
    let some = |v: &[bool]| v.iter().any(|&b| b);
    let q = &out.scores.quality;
    let mut metrics = Vec::new();
    if let Some(o) = &out.scores.overall {
        metrics.push(metric_row("all rows", o));
    }
    for (label, st) in &out.scores.sections {
        metrics.push(metric_row(&format!("section {label}"), st));
    }
    RunData {
        name: name.to_string(),
        t_s: rows.iter().map(|&r| log.t_s()[r]).collect(),
        model_ned: if s.ned.len() == rows.len() {
            s.ned.clone()
        } else {
            Vec::new()
        },
        raw: s.raw.clone(),
        calibrated: s.cal.clone(),
        f_ref: s.f_ref.clone(),
        err: s
            .cal
            .iter()
            .zip(&s.f_ref)
            .map(|(c, f)| norm(c) - f)
            .collect(),
        section,
        section_labels: log.section_labels().iter().skip(1).cloned().collect(),
        heading_deg: heading,
        true_heading_deg: Vec::new(),
        gps_course_deg,
        lat_deg: if located {
            positions
                .iter()
                .map(|p| p.map_or(f64::NAN, |p| p.lat_deg))
                .collect()
        } else {
            Vec::new()
        },
        lon_deg: if located {
            positions
                .iter()
                .map(|p| p.map_or(f64::NAN, |p| p.lon_deg))
                .collect()
        } else {
            Vec::new()
        },
        truth: Vec::new(),
        level_span: None,
        convergence: Vec::new(),
        metrics,
        params: out
            .calibration
            .map(|c| param_rows(&c, None, log.unit().name()))
            .unwrap_or_default(),
        verdict: None,
        gravity: if s.gravity.iter().any(|g| g[0].is_finite()) {
            s.gravity.clone()
        } else {
            Vec::new()
        },
        speed_mps: if moving {
            s.speed_mps.clone()
        } else {
            Vec::new()
        },
        disturbed: if some(&s.disturbed) {
            s.disturbed.clone()
        } else {
            Vec::new()
        },
        heading_scored: if some(&s.heading_scored) {
            s.heading_scored.clone()
        } else {
            Vec::new()
        },
        mount: out
            .fit
            .as_ref()
            .and_then(|f| f.mounting.as_ref())
            .map(|m| report::Mount {
                sensor_to_vehicle: m.sensor_to_vehicle,
                roll_pitch_yaw_deg: m.roll_pitch_yaw_deg,
            }),
        heading_check: q.heading.map(|h| report::HeadingCheck {
            min_speed_mps: calib::quality::MIN_COURSE_SPEED_MPS,
            offset_deg: h.offset_deg,
            rms_deg: h.rms_deg,
            n: h.n,
        }),
        fit_params: out
            .fit
            .as_ref()
            .map_or_else(Vec::new, |f| fit_params(f, log.unit().name())),
        checks: checks(
            q,
            &out.verdict.thresholds,
            out.disturbance_limit,
            log.unit().name(),
        ),
    }
}

/// The fit's observability spectrum ([`calib::batch::Fit::observability`]):
/// each parameter with its sigma and its prior's, pinned by the data or held
/// at its prior (or by the model), and why. The bias terms are in the data's
/// unit, the soft-iron terms dimensionless, the dip and the mount's rotation
/// in radians.
fn fit_params(fit: &calib::batch::Fit, unit: &str) -> Vec<report::FitParam> {
    use calib::batch::Determined;
    fit.observability()
        .into_iter()
        .map(|p| report::FitParam {
            name: p.name.to_string(),
            value: p.value,
            sigma: p.sigma,
            prior_sigma: p.prior_sigma,
            estimated: Some(matches!(
                p.determined,
                Determined::Pinned | Determined::Loose
            )),
            why: p.why,
            unit: match p.name.as_bytes()[0] {
                b'b' => unit.to_string(),
                b'w' => String::new(),
                _ => "rad".to_string(),
            },
        })
        .collect()
}

/// Every verdict threshold beside the figure it was checked against, and
/// over which rows by which rule (`limit`: the fit's disturbance limit on
/// |err|, in `unit`).
fn checks(
    q: &calib::quality::Quality,
    t: &calib::quality::Thresholds,
    limit: Option<f64>,
    unit: &str,
) -> Vec<report::Check> {
    use calib::quality as cq;
    let check = |name: &str,
                 measured: Option<f64>,
                 limit: Option<f64>,
                 at_most: bool,
                 unit: &str,
                 basis: String| report::Check {
        name: name.to_string(),
        measured,
        limit,
        at_most,
        unit: unit.to_string(),
        basis,
    };
    let scored = q.magnitude_undisturbed.or(q.magnitude);
    let rows = q.magnitude.map(|m| (m.n + m.skipped).max(1));
    // Four significant digits, as the page's numbers.
    let rule = limit.map_or("no disturbance limit (no fit)".to_string(), |l| {
        let digits = (3 - l.abs().log10().floor() as i32).max(0) as usize;
        format!("|err| above {l:.digits$} {unit} (the fit's outlier limit)")
    });
    vec![
        check(
            "magnitude RMSE / mean F (undisturbed rows)",
            scored.zip(q.mean_f_ref).map(|(m, f)| 100.0 * m.rmse / f),
            Some(100.0 * t.max_rmse_fraction),
            true,
            "%",
            scored.map_or(String::new(), |m| {
                format!("{} rows; those with {rule} left out", m.n)
            }),
        ),
        check(
            "rows flagged as disturbed",
            rows.map(|n| 100.0 * q.disturbed_samples as f64 / n as f64),
            Some(100.0 * t.max_disturbed_fraction),
            true,
            "%",
            rows.map_or(String::new(), |n| {
                format!("{} of {n} rows have {rule}", q.disturbed_samples)
            }),
        ),
        check(
            "cond(W)",
            q.condition_number,
            Some(t.max_condition_number),
            true,
            "",
            "largest over smallest singular value of the fitted W".to_string(),
        ),
        check(
            "heading − GPS course, RMS after the offset",
            q.heading.map(|h| h.rms_deg),
            Some(t.max_heading_rms_deg),
            true,
            "deg",
            match q.heading {
                Some(h) => format!(
                    "{} rows above {} m/s with the course turning below {} deg/s ({} turning and {} disturbed rows left out); their circular mean, {:.2} deg, removed",
                    h.n, cq::MIN_COURSE_SPEED_MPS, cq::MAX_COURSE_RATE_DPS, h.turning, h.disturbed, h.offset_deg
                ),
                None => format!("needs a GPS course on rows above {} m/s", cq::MIN_COURSE_SPEED_MPS),
            },
        ),
        check(
            "dip angle spread (quasi-static rows)",
            q.dip.map(|d| d.std_deg),
            Some(t.max_dip_std_deg),
            true,
            "deg",
            match q.dip {
                Some(d) => format!(
                    "{} quasi-static rows (|a| within {} m/s² of g)",
                    d.n, cq::QUASI_STATIC_TOL_MPS2
                ),
                None => "needs an accelerometer's quasi-static rows and a field model's inclination".to_string(),
            },
        ),
        check(
            "orientation coverage",
            Some(100.0 * q.coverage.fraction),
            t.min_coverage.map(|c| 100.0 * c),
            false,
            "%",
            format!(
                "{} of {} direction bins hold at least {}% of the rows{}",
                q.coverage.bins_visited,
                q.coverage.bins,
                100.0 * cq::MIN_BIN_SHARE,
                if t.min_coverage.is_none() {
                    "; not required of a fit with the vector, dip or course constraint"
                } else {
                    ""
                }
            ),
        ),
    ]
}

fn metric_row(label: &str, s: &calib::metrics::ErrorStats) -> MetricRow {
    MetricRow {
        label: label.to_string(),
        rmse: s.rmse,
        std: s.std,
        mean: s.mean,
        n: s.n,
    }
}

/// Parameter rows: bias and W, beside the truth when known.
///
/// ```
/// let c = calib::Calibration::from_bias_scale([0.1, 0.0, 0.0], [1.0, 1.0, 1.0]);
/// let rows = experiments::report_data::param_rows(&c, None, "G");
/// assert_eq!(rows.len(), 12);
/// assert_eq!((rows[0].name.as_str(), rows[0].estimate), ("bias x", 0.1));
/// ```
pub fn param_rows(
    c: &calib::Calibration,
    truth: Option<&calib::Calibration>,
    unit: &str,
) -> Vec<ParamRow> {
    let mut rows = Vec::new();
    for (j, axis) in ["x", "y", "z"].iter().enumerate() {
        rows.push(ParamRow {
            name: format!("bias {axis}"),
            estimate: c.bias[j],
            truth: truth.map(|t| t.bias[j]),
            unit: unit.to_string(),
        });
    }
    for i in 0..3 {
        for j in 0..3 {
            rows.push(ParamRow {
                name: format!("W[{i}][{j}]"),
                estimate: c.soft_iron[i][j],
                truth: truth.map(|t| t.soft_iron[i][j]),
                unit: String::new(),
            });
        }
    }
    rows
}

struct Recorder(Vec<f64>);

impl<const D: usize> Observer<D> for Recorder {
    fn observe(&mut self, _iteration: usize, best_fitness: f64, _best: &[f64; D]) {
        self.0.push(best_fitness);
    }
}

/// The per-sample PSO's convergence on sample `row` (raw field `m`), replayed
/// with that sample's own seed (the same run the calibration made).
///
/// ```
/// let options = engine::Options::new(logio::MagUnit::Gauss).per_sample;
/// let curve = experiments::report_data::convergence([0.3, 0.2, 0.4], 0.55, 7, &options, "sample 7".into())?;
/// assert_eq!(curve.best_fitness.len(), options.settings.max_iterations);
/// assert!(curve.best_fitness.windows(2).all(|w| w[1] <= w[0]), "the best only improves");
/// # Ok::<(), swarm::SwarmError>(())
/// ```
pub fn convergence(
    m: [f64; 3],
    f_ref: f64,
    row: usize,
    options: &PerSampleOptions,
    label: String,
) -> Result<Curve, SwarmError> {
    let h = options.bias_half_width;
    let (lo, hi) = options.scale_range;
    let bounds = Bounds::new([-h, -h, -h, lo, lo, lo], [h, h, h, hi, hi, hi])?;
    let mut swarm = Swarm::new(options.settings.clone(), bounds, options.seed)?;
    swarm.reinitialize(sample_seed(options.seed, row as u64));
    let mut rec = Recorder(Vec::new());
    swarm.minimize_observed(&SampleObjective { m, f_ref }, &mut rec);
    Ok(Curve {
        label,
        best_fitness: rec.0,
    })
}

/// The verdict in the report's form.
pub fn verdict(v: &calib::quality::Verdict) -> report::Verdict {
    report::Verdict {
        pass: v.pass,
        reasons: v.reasons.clone(),
    }
}

/// The report of one calibrated log (`calibrate --report`), made by
/// `tool_version`.
///
/// ```
/// use engine::{calibrate, Options, ReferenceSpec, Samples};
/// let (t, mag): (Vec<f64>, Vec<[f64; 3]>) = (0..400).map(|k| {
///     let (a, b) = (k as f64 * 0.1, k as f64 * 0.0131);
///     (k as f64 * 0.1, [0.5 * a.cos() * b.sin() + 0.1, 0.5 * a.sin() * b.sin(), 0.5 * b.cos() - 0.05])
/// }).unzip();
/// let samples = Samples::new("turned", logio::MagUnit::Gauss, t, mag)?;
/// let cal = calibrate(&samples, &ReferenceSpec::Sphere(None), &Options::new(samples.unit()), |_, _| true)?;
/// let data = experiments::report_data::for_log(&samples, &cal, "my tool 1.0");
/// assert_eq!(data.runs[0].t_s.len(), 400);
/// assert!(data.runs[0].verdict.as_ref().unwrap().pass);
/// assert!(report::render_html(&data).unwrap().contains("my tool 1.0"));
/// # Ok::<(), engine::EngineError>(())
/// ```
pub fn for_log(log: &Samples, out: &Calibrated, tool_version: &str) -> ReportData {
    let mut run = run_data(log.name(), log, out);
    run.verdict = Some(verdict(&out.verdict));
    ReportData {
        title: "magswarm calibration report".into(),
        meta: report::Meta {
            tool_version: tool_version.to_string(),
            input: log.name().to_string(),
            method: format!("{} ({})", out.choice.method.name(), out.choice.reason),
            reference: out.reference.clone(),
            unit: log.unit().name().to_string(),
            generated: String::new(),
            extra: Vec::new(),
        },
        runs: vec![run],
        comparison: Vec::new(),
        notes: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use engine::{calibrate, Method, Options, ReferenceSpec, Samples};

    /// A level drive through the engine: the sensor's z axis never turns, so
    /// the report says the data did not pin `w33` (at its prior, and why),
    /// pinned `w11`, and that the diag model fixes the cross-axis terms.
    #[test]
    fn a_level_drive_leaves_w33_at_its_prior_in_the_report() {
        let noise = |k: f64| 0.002 * ((k * 12.9898).sin() * 43758.5453).fract();
        let (t, mag): (Vec<f64>, Vec<[f64; 3]>) = (0..1500)
            .map(|i| {
                let (a, k) = (i as f64 * 0.02, i as f64 * 3.0);
                let m = [
                    1.1 * 0.2 * a.cos() + 0.1 + noise(k),
                    0.9 * 0.2 * a.sin() - 0.05 + noise(k + 1.0),
                    0.5 + 0.02 + noise(k + 2.0),
                ];
                (i as f64 * 0.1, m)
            })
            .unzip();
        let samples = Samples::new("level", logio::MagUnit::Gauss, t, mag).unwrap();
        let mut options = Options::new(samples.unit()).with_method(Method::Batch);
        options.model = Some(calib::batch::Model::Diag);
        let radius = (0.2f64.powi(2) + 0.5f64.powi(2)).sqrt();
        let out = calibrate(
            &samples,
            &ReferenceSpec::Sphere(Some(radius)),
            &options,
            |_, _| true,
        )
        .unwrap();
        let data = super::for_log(&samples, &out, "test");
        let rows = &data.runs[0].fit_params;
        let of = |name: &str| rows.iter().find(|r| r.name == name).unwrap();
        let (w11, w33, w12) = (of("w11"), of("w33"), of("w12"));
        assert_eq!(w11.estimated, Some(true), "{w11:?}");
        assert_eq!(w33.estimated, Some(false), "{w33:?}");
        assert!(w33.sigma.unwrap() >= 0.5 * w33.prior_sigma.unwrap());
        assert!(w33.why.contains("z axis barely turns"), "{}", w33.why);
        assert_eq!((w12.estimated, w12.sigma), (Some(false), None));
        let html = report::render_html(&data).unwrap();
        assert!(html.contains("<td>at its prior</td>") && html.contains("<td>fixed</td>"));
    }
}
