//! `magswarm.calibrate`: numpy columns into engine's typed samples, the
//! engine's job, and its per-row output back as arrays.

use std::path::PathBuf;

use engine::{CalibrateSettings, Calibrated, ReferenceSpec, Samples};
use pyo3::prelude::*;

use crate::arrays::{
    column, datetime64_unix_s, is_datetime64, rows3, rows_to_numpy, shape_of, to_numpy,
};
use crate::field::load_model;
use crate::log::parse_unit;
use crate::params::Params;
use crate::{bad, value_error};

/// The result of [`calibrate`]: the parameters (the base class, when the
/// method gives one set), the per-row columns, the summary and the verdict.
#[pyclass(module = "magswarm", extends = Params, frozen)]
pub(crate) struct Calibration {
    method: &'static str,
    pass: bool,
    reasons: Vec<String>,
    summary_json: String,
    calibrated: Vec<[f64; 3]>,
    f_ref: Vec<f64>,
    err: Vec<f64>,
    heading_deg: Vec<f64>,
    heading_true_deg: Vec<f64>,
}

#[pymethods]
impl Calibration {
    /// The method that ran (`auto` resolved: `batch`, `vector`, ...).
    #[getter]
    fn method(&self) -> &'static str {
        self.method
    }
    /// `"pass"` or `"fail"`.
    #[getter]
    fn verdict(&self) -> &'static str {
        if self.pass {
            "pass"
        } else {
            "fail"
        }
    }
    /// One sentence per broken threshold of the verdict.
    #[getter]
    fn reasons(&self) -> Vec<String> {
        self.reasons.clone()
    }
    /// The `--summary` JSON as a dict.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py.import("json")?
            .call_method1("loads", (&self.summary_json,))
    }
    /// Calibrated field per row, (n, 3), in the data unit (`mx_cal..mz_cal`).
    #[getter]
    fn calibrated<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(rows_to_numpy(py, &self.calibrated)?.into_any())
    }
    /// The reference magnitude per row, data unit (`F_ref`).
    #[getter(F_ref)]
    fn f_ref<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, self.f_ref.clone(), &[self.f_ref.len()])
    }
    /// `|calibrated| - F_ref` per row, data unit (`err`).
    #[getter]
    fn err<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, self.err.clone(), &[self.err.len()])
    }
    /// Magnetic heading per row, degrees in [0, 360), NaN where undefined.
    #[getter]
    fn heading_deg<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, self.heading_deg.clone(), &[self.heading_deg.len()])
    }
    /// True heading per row (magnetic plus the model's declination), degrees.
    #[getter]
    fn heading_true_deg<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(
            py,
            self.heading_true_deg.clone(),
            &[self.heading_true_deg.len()],
        )
    }
    fn __repr__(&self) -> String {
        format!(
            "magswarm.Calibration(method={:?}, verdict={:?}, rows={})",
            self.method,
            self.verdict(),
            self.calibrated.len()
        )
    }
}

/// A fixed place or one position per row, as the caller gave them.
fn positions(
    samples: Samples,
    lat: Option<&Bound<'_, PyAny>>,
    lon: Option<&Bound<'_, PyAny>>,
    height: Option<&Bound<'_, PyAny>>,
) -> PyResult<Samples> {
    let (lat, lon) = match (lat, lon) {
        (None, None) if height.is_none() => return Ok(samples),
        (Some(lat), Some(lon)) => (lat, lon),
        _ => return Err(bad("give lat_deg and lon_deg together (and height_m)")),
    };
    let n = samples.len();
    if shape_of(lat)?.is_empty() {
        // Scalars: a fixed place, as --lat --lon --height-m.
        let one = |obj: Option<&Bound<'_, PyAny>>, name: &str| -> PyResult<f64> {
            match obj {
                None => Ok(0.0),
                Some(o) if shape_of(o)?.is_empty() => o.extract::<f64>(),
                Some(_) => Err(bad(format!(
                    "{name}: a scalar with a scalar lat_deg (a fixed place)"
                ))),
            }
        };
        let p = logio::Position {
            lat_deg: one(Some(lat), "lat_deg")?,
            lon_deg: one(Some(lon), "lon_deg")?,
            height_m: one(height, "height_m")?,
        };
        return samples.with_fixed_location(p).map_err(|e| value_error(&e));
    }
    let height = match height {
        Some(h) => column(h, "height_m", n)?,
        None => vec![0.0; n],
    };
    samples
        .with_positions(
            &column(lat, "lat_deg", n)?,
            &column(lon, "lon_deg", n)?,
            &height,
        )
        .map_err(|e| value_error(&e))
}

/// Calibrates magnetometer samples with the library the CLI uses: the same
/// samples and seed give the CLI's `mx_cal, my_cal, mz_cal` to the bit.
///
/// `mag` (n, 3) sensor frame in `unit` (None: inferred as the CLI does);
/// `t_s` seconds, increasing; `start_utc` the UTC of `t_s = 0` (RFC 3339 or
/// datetime64); `lat_deg, lon_deg, height_m` one per row (NaN: no fix in that
/// row) or scalars for a fixed place; `accel` (n, 3) m/s^2; `speed_mps`,
/// `course_deg` per row (NaN: none); `section` a label per row. `reference`
/// `igrf14`, `wmm2025`, a coefficient file or `sphere`; `name` stands for the
/// samples in messages. The rest are the CLI's `calibrate` flags, `_` for
/// `-`, with their defaults ([`CalibrateSettings`]): `method`, `model` (soft
/// iron), `pso`, `seed`, `particles`, `iterations`, `w`, `c1`, `c2`,
/// `inertial_control`, `dt`, `bias_box_gauss`, `carry_over`, `window_s`,
/// `disturbance_k`, `limits` (`sensor` or `autopilot`).
#[pyfunction]
#[pyo3(signature = (
    mag, t_s, start_utc = None, lat_deg = None, lon_deg = None, height_m = None,
    accel = None, speed_mps = None, course_deg = None, section = None,
    unit = Some("gauss"), method = CalibrateSettings::default().method.name(),
    reference = PathBuf::from("igrf14"), seed = CalibrateSettings::default().seed,
    model = None, pso = CalibrateSettings::default().pso.name(), name = "samples",
    particles = CalibrateSettings::default().particles,
    iterations = CalibrateSettings::default().iterations,
    w = CalibrateSettings::default().w, c1 = CalibrateSettings::default().c1,
    c2 = CalibrateSettings::default().c2,
    inertial_control = CalibrateSettings::default().inertial_control,
    dt = CalibrateSettings::default().dt,
    bias_box_gauss = CalibrateSettings::default().bias_box_gauss,
    carry_over = CalibrateSettings::default().carry_over,
    window_s = CalibrateSettings::default().window_s,
    disturbance_k = CalibrateSettings::default().disturbance_k,
    limits = CalibrateSettings::default().limits.name(),
))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn calibrate<'py>(
    py: Python<'py>,
    mag: &Bound<'py, PyAny>,
    t_s: &Bound<'py, PyAny>,
    start_utc: Option<&Bound<'py, PyAny>>,
    lat_deg: Option<&Bound<'py, PyAny>>,
    lon_deg: Option<&Bound<'py, PyAny>>,
    height_m: Option<&Bound<'py, PyAny>>,
    accel: Option<&Bound<'py, PyAny>>,
    speed_mps: Option<&Bound<'py, PyAny>>,
    course_deg: Option<&Bound<'py, PyAny>>,
    section: Option<&Bound<'py, PyAny>>,
    unit: Option<&str>,
    method: &str,
    reference: PathBuf,
    seed: u64,
    model: Option<&str>,
    pso: &str,
    name: &str,
    particles: usize,
    iterations: usize,
    w: f64,
    c1: f64,
    c2: f64,
    inertial_control: f64,
    dt: f64,
    bias_box_gauss: f64,
    carry_over: bool,
    window_s: f64,
    disturbance_k: f64,
    limits: &str,
) -> PyResult<Bound<'py, Calibration>> {
    let rows = rows3(mag, "mag", None)?;
    let n = rows.len();
    let t = column(t_s, "t_s", n)?;
    let unit = match unit {
        Some(u) => parse_unit(u)?,
        None => {
            logio::infer_unit(&rows, name)
                .map_err(|e| value_error(&e))?
                .0
        }
    };
    let mut samples = build_samples(
        Samples::new(name, unit, t, rows).map_err(|e| value_error(&e))?,
        start_utc,
        [lat_deg, lon_deg, height_m],
        accel,
        [speed_mps, course_deg],
        section,
    )?;
    // As the CLI: speed and course from the fixes where they are not given.
    samples.derive_motion();
    let settings = CalibrateSettings {
        method: method.parse().map_err(bad)?,
        pso: pso.parse().map_err(bad)?,
        model: model
            .map(|m| m.parse::<calib::batch::Model>())
            .transpose()
            .map_err(|e| value_error(&e))?,
        seed,
        particles,
        iterations,
        w,
        c1,
        c2,
        inertial_control,
        dt,
        bias_box_gauss,
        carry_over,
        window_s,
        disturbance_k,
        limits: limits.parse().map_err(bad)?,
    };
    let options = settings.options(unit).map_err(|e| value_error(&e))?;
    let spec = if reference.as_os_str() == "sphere" {
        ReferenceSpec::Sphere(None)
    } else {
        ReferenceSpec::Model(load_model(&reference)?, reference.display().to_string())
    };
    let mut out = Columns::with_capacity(n);
    let calibrated = py
        .detach(|| {
            engine::calibrate(&samples, &spec, &options, |_, chunk| {
                out.extend(chunk);
                true
            })
        })
        .map_err(|e| value_error(&e))?;
    result(py, &samples, calibrated, out)
}

/// The rest of the columns onto the samples.
fn build_samples(
    mut samples: Samples,
    start_utc: Option<&Bound<'_, PyAny>>,
    [lat, lon, height]: [Option<&Bound<'_, PyAny>>; 3],
    accel: Option<&Bound<'_, PyAny>>,
    [speed, course]: [Option<&Bound<'_, PyAny>>; 2],
    section: Option<&Bound<'_, PyAny>>,
) -> PyResult<Samples> {
    let n = samples.len();
    let e = |e: engine::EngineError| value_error(&e);
    if let Some(start) = start_utc {
        samples = if is_datetime64(start)? {
            match datetime64_unix_s(start, "start_utc")?[..] {
                [s] => samples.with_start_unix_s(s),
                _ => return Err(bad("start_utc: one time, the UTC of t_s = 0")),
            }
        } else {
            samples
                .with_start_utc(&start.extract::<String>()?)
                .map_err(e)?
        };
    }
    samples = positions(samples, lat, lon, height)?;
    if let Some(a) = accel {
        samples = samples
            .with_accel(&rows3(a, "accel", Some(n))?)
            .map_err(e)?;
    }
    if let Some(v) = speed {
        samples = samples
            .with_speed_mps(&column(v, "speed_mps", n)?)
            .map_err(e)?;
    }
    if let Some(v) = course {
        samples = samples
            .with_course_deg(&column(v, "course_deg", n)?)
            .map_err(e)?;
    }
    if let Some(labels) = section {
        let np = labels.py().import("numpy")?;
        let labels: Vec<String> = np
            .call_method1("asarray", (labels, "str"))?
            .call_method0("tolist")?
            .extract()
            .map_err(|_| bad("section: one label (str) per row"))?;
        samples = samples.with_sections(&labels).map_err(e)?;
    }
    Ok(samples)
}

/// The per-row columns the engine hands out a chunk at a time.
struct Columns {
    calibrated: Vec<[f64; 3]>,
    f_ref: Vec<f64>,
    err: Vec<f64>,
    heading_deg: Vec<f64>,
    heading_true_deg: Vec<f64>,
}

impl Columns {
    fn with_capacity(n: usize) -> Columns {
        Columns {
            calibrated: Vec::with_capacity(n),
            f_ref: Vec::with_capacity(n),
            err: Vec::with_capacity(n),
            heading_deg: Vec::with_capacity(n),
            heading_true_deg: Vec::with_capacity(n),
        }
    }
    fn extend(&mut self, rows: &[engine::RowOut]) {
        for r in rows {
            self.calibrated.push(r.m_cal);
            self.f_ref.push(r.reference.f);
            self.err.push(r.err);
            self.heading_deg.push(r.heading_deg);
            self.heading_true_deg.push(r.heading_true_deg);
        }
    }
}

fn result<'py>(
    py: Python<'py>,
    samples: &Samples,
    cal: Calibrated,
    out: Columns,
) -> PyResult<Bound<'py, Calibration>> {
    let unit = samples.unit();
    let summary_json = cal.summary(unit, samples.counts()).to_json().map_err(bad)?;
    let params = Params {
        inner: cal.params(unit).map_err(|e| e.to_string()),
    };
    let this = Calibration {
        method: cal.choice.method.name(),
        pass: cal.verdict.pass,
        reasons: cal.verdict.reasons.clone(),
        summary_json,
        calibrated: out.calibrated,
        f_ref: out.f_ref,
        err: out.err,
        heading_deg: out.heading_deg,
        heading_true_deg: out.heading_true_deg,
    };
    Bound::new(py, PyClassInitializer::from(params).add_subclass(this))
}
