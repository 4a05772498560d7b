//! The calibration pipeline shared by `calibrate`, `apply` and `demo`:
//! log -> reference field -> fit -> one streaming pass that writes the
//! calibrated rows and accumulates the metrics.
//!
//! Memory: the fit sees at most [`FIT_MAX_ROWS`] rows (an even stride through
//! the log) for the methods that estimate one parameter set; the output pass
//! streams in chunks, so the only per-row storage is the log's own columns.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{bail, Context, Result};
use calib::batch::{self, BatchOptions, Fit};
use calib::heading::{magnetic_heading_deg, true_heading_deg};
use calib::metrics::{ErrorStats, SectionStats};
use calib::motion::{GravitySmoother, MotionTrack};
use calib::per_sample::{Init, PerSampleOptions, PerSampleRunner, CHUNK};
use calib::quality::{Quality, QualityAccumulator, QualitySample};
use calib::reference::{FixTime, Interpolator, ReferenceTrack, SphereReference};
use calib::{Calibration, Inputs};
use geomag::Geodetic;
use logio::{CalibratedWriter, MagUnit, SensorLog};

/// The methods of `calibrate --method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// The best-posed method the log's columns allow.
    Auto,
    /// The paper's method: one PSO per sample against the model magnitude.
    PerSample,
    /// One parameter set for the log, robust, with the dip constraint when there is an accelerometer.
    Batch,
    /// A batch fit per sliding window, with a disturbance detector.
    Window,
    /// Li & Griffiths (2004) ellipsoid fit scaled to the reference magnitude.
    Ellipsoid,
    /// Full-vector fit against the model rotated by GPS course, with the mounting rotation.
    Vector,
}

impl Method {
    /// The CLI spelling.
    pub fn name(self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::PerSample => "per-sample",
            Method::Batch => "batch",
            Method::Window => "window",
            Method::Ellipsoid => "ellipsoid",
            Method::Vector => "vector",
        }
    }
}

/// Where `F_ref` comes from.
#[derive(Debug, Clone)]
pub enum ReferenceSpec {
    /// A geomagnetic model, with the name the params file records.
    Model(geomag::Model, String),
    /// A constant radius: fitted (`None`) or given (from a params file), data unit.
    Sphere(Option<f64>),
}

impl ReferenceSpec {
    /// The name for the params and summary files.
    pub fn name(&self) -> String {
        match self {
            ReferenceSpec::Model(_, name) => name.clone(),
            ReferenceSpec::Sphere(_) => "sphere".into(),
        }
    }
}

/// Everything a calibration run needs besides the log.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The method asked for.
    pub method: Method,
    /// Soft-iron model of the one-set methods; None: the method's own default
    /// (diag, as the paper, for batch and window; sym for vector, which the
    /// full-vector reference constrains).
    pub model: Option<batch::Model>,
    /// The paper's per-sample settings (PSO rule and every setting).
    pub per_sample: PerSampleOptions,
    /// Seed of the batch methods' global search.
    pub seed: u64,
    /// Window length of `--method window`, seconds.
    pub window_s: f64,
    /// Disturbance threshold of `--method window`, robust sigmas.
    pub disturbance_k: f64,
    /// The reference.
    pub reference: ReferenceSpec,
    /// Keep each row's calibrated vector and heading in memory (the demo's truth comparison).
    pub keep_rows: bool,
}

/// The reference field of a log, evaluated at its fixes.
pub enum Reference {
    /// The model along the track (nT), and the data unit's nT factor.
    Track(ReferenceTrack, f64),
    /// A constant magnitude, data unit.
    Sphere(f64),
}

/// What the reference gives at one row, in the data unit.
#[derive(Debug, Clone, Copy)]
pub struct RefAt {
    /// Reference magnitude.
    pub f: f64,
    /// The model field vector, NED (None for a sphere).
    pub ned: Option<[f64; 3]>,
    /// Declination, degrees.
    pub d_deg: Option<f64>,
    /// Inclination, degrees.
    pub i_deg: Option<f64>,
}

/// A forward cursor over the reference (O(1) per row in time order).
pub enum RefCursor<'a> {
    /// Model track.
    Track(Interpolator<'a>, f64),
    /// Constant.
    Sphere(f64),
}

impl RefCursor<'_> {
    /// The reference at time `t_s`.
    pub fn at(&mut self, t_s: f64) -> RefAt {
        match self {
            RefCursor::Track(it, nt_per_unit) => {
                let p = it.at(t_s);
                let k = 1.0 / *nt_per_unit;
                RefAt {
                    f: p.f_nt * k,
                    ned: Some(p.ned_nt.map(|v| v * k)),
                    d_deg: Some(p.d_deg),
                    i_deg: Some(p.i_deg),
                }
            }
            RefCursor::Sphere(r) => RefAt {
                f: *r,
                ned: None,
                d_deg: None,
                i_deg: None,
            },
        }
    }
}

impl Reference {
    /// Evaluates the reference for `log`: the model at each GPS fix (or at the
    /// fixed location at the first and last time), or the sphere radius.
    pub fn build(log: &SensorLog, spec: &ReferenceSpec) -> Result<Reference> {
        let file = log.source.name().to_string();
        match spec {
            ReferenceSpec::Sphere(Some(r)) => Ok(Reference::Sphere(*r)),
            ReferenceSpec::Sphere(None) => {
                let fit = SphereReference::fit(&log.mag).with_context(|| {
                    format!("{file}: cannot fit a sphere radius to the magnetometer data")
                })?;
                Ok(Reference::Sphere(fit.radius))
            }
            ReferenceSpec::Model(model, name) => model_reference(
                model,
                name,
                &file,
                log.unit,
                log.time.unix_s0,
                log.fixes.iter().map(|f| GpsFix {
                    t_s: log.t_s[f.row as usize],
                    lat_deg: f.lat_deg,
                    lon_deg: f.lon_deg,
                    height_m: f.height_m,
                    line: f.row as u64 + 2,
                }),
                log.fixed_location,
                (log.t_s[0], log.t_s[log.len() - 1]),
            ),
        }
    }

    /// A cursor from the first row on.
    pub fn cursor(&self) -> RefCursor<'_> {
        match self {
            Reference::Track(t, k) => RefCursor::Track(t.interpolator(), *k),
            Reference::Sphere(r) => RefCursor::Sphere(*r),
        }
    }
}

/// A GPS fix as the reference needs it.
pub struct GpsFix {
    /// Time, seconds.
    pub t_s: f64,
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Height above the ellipsoid, metres.
    pub height_m: f32,
    /// The line of the file it came from.
    pub line: u64,
}

/// The model evaluated at each fix (or at the fixed location at the first and
/// last time), for `calibrate` and the streaming `apply` alike.
#[allow(clippy::too_many_arguments)]
pub fn model_reference(
    model: &geomag::Model,
    name: &str,
    file: &str,
    unit: MagUnit,
    unix_s0: Option<f64>,
    gps: impl Iterator<Item = GpsFix>,
    fixed_location: Option<logio::Position>,
    (first_t_s, last_t_s): (f64, f64),
) -> Result<Reference> {
    let mut gps = gps.peekable();
    if gps.peek().is_none() && fixed_location.is_none() {
        bail!(
            "{file}: no GPS columns and no fixed location: give --lat --lon --height-m, \
             or calibrate to a fitted radius with --reference sphere"
        );
    }
    let unix0 = unix_s0.ok_or_else(|| logio::LogError::NoDate {
        file: file.to_string(),
    })?;
    let mut fixes = Vec::new();
    for f in gps {
        let position = Geodetic::new(f.lat_deg, f.lon_deg, f64::from(f.height_m) / 1000.0)
            .with_context(|| format!("{file}: line {}: GPS fix", f.line))?;
        fixes.push(FixTime {
            t_s: f.t_s,
            unix_s: unix0 + f.t_s,
            position,
        });
    }
    if let (true, Some(p)) = (fixes.is_empty(), fixed_location) {
        let position = Geodetic::new(p.lat_deg, p.lon_deg, p.height_m / 1000.0)
            .context("the fixed location (--lat --lon --height-m)")?;
        for t_s in [first_t_s, last_t_s] {
            fixes.push(FixTime {
                t_s,
                unix_s: unix0 + t_s,
                position,
            });
        }
    }
    let track = ReferenceTrack::from_fixes(model, &fixes)
        .with_context(|| format!("{file}: the reference field ({name})"))?;
    Ok(Reference::Track(track, unit.nt_per_unit()))
}

/// At most this many rows go into a one-set fit (an even stride through the log).
pub const FIT_MAX_ROWS: usize = 400_000;

/// The rows a fit sees, as owned columns for [`Inputs`].
pub struct FitSet {
    mag: Vec<[f64; 3]>,
    f_ref: Vec<f64>,
    ned: Option<Vec<[f64; 3]>>,
    accel: Option<Vec<[f64; 3]>>,
    course: Option<Vec<f64>>,
    speed: Option<Vec<f64>>,
    t_s: Vec<f64>,
}

impl FitSet {
    /// Takes every row, or an even stride of at most `max_rows`.
    pub fn new(log: &SensorLog, reference: &Reference, max_rows: usize) -> FitSet {
        let n = log.len();
        let stride = n.div_ceil(max_rows.max(1)).max(1);
        let rows: Vec<usize> = (0..n).step_by(stride).collect();
        let mut cursor = reference.cursor();
        let refs: Vec<RefAt> = rows.iter().map(|&r| cursor.at(log.t_s[r])).collect();
        let has_vec = matches!(reference, Reference::Track(..));
        let gps = |c: &Option<Vec<f32>>, circular: bool| {
            c.as_ref()
                .map(|v| fill_between_fixes(v, &log.t_s, &rows, circular))
        };
        FitSet {
            mag: rows.iter().map(|&r| log.mag[r]).collect(),
            f_ref: refs.iter().map(|p| p.f).collect(),
            ned: has_vec.then(|| {
                refs.iter()
                    .map(|p| p.ned.unwrap_or([f64::NAN; 3]))
                    .collect()
            }),
            accel: log.accel.as_ref().map(|_| {
                let motion = motion_track(log);
                let gravity = GravitySmoother::new(&log.t_s, |r| log.accel_f64(r), &motion, None);
                let mut want = rows.iter().peekable();
                let mut out = Vec::with_capacity(rows.len());
                for (r, g) in gravity.enumerate() {
                    if want.peek() == Some(&&r) {
                        out.push(g.unwrap_or([f64::NAN; 3]));
                        want.next();
                    }
                }
                out
            }),
            course: gps(&log.course_deg, true),
            speed: gps(&log.speed_mps, false),
            t_s: rows.iter().map(|&r| log.t_s[r]).collect(),
        }
    }

    /// The columns as the methods' [`Inputs`].
    pub fn inputs(&self) -> Inputs<'_> {
        Inputs {
            mag: &self.mag,
            f_ref: &self.f_ref,
            field_ned: self.ned.as_deref(),
            accel: self.accel.as_deref(),
            course_deg: self.course.as_deref(),
            speed_mps: self.speed.as_deref(),
            t_s: &self.t_s,
        }
    }
}

/// The vehicle's own acceleration from the log's GPS speed and course (empty without them).
pub fn motion_track(log: &SensorLog) -> MotionTrack {
    match (&log.speed_mps, &log.course_deg) {
        (Some(v), Some(c)) => MotionTrack::from_gps(&log.t_s, v, c),
        _ => MotionTrack::default(),
    }
}

/// GPS speed and course are filled between fixes only across gaps up to this, seconds.
pub const GPS_FILL_MAX_GAP_S: f64 = 2.0;

/// A GPS column (given on fix rows, NaN between) at `rows` (ascending),
/// interpolated linearly in time between the fixes around each row (course on
/// the circle), across gaps up to [`GPS_FILL_MAX_GAP_S`]; NaN elsewhere.
fn fill_between_fixes(column: &[f32], t_s: &[f64], rows: &[usize], circular: bool) -> Vec<f64> {
    let finite = |i: usize| column[i].is_finite();
    let (mut prev, mut next) = (None::<usize>, 0usize);
    let mut scanned = 0usize;
    rows.iter()
        .map(|&r| {
            while scanned <= r {
                if finite(scanned) {
                    prev = Some(scanned);
                }
                scanned += 1;
            }
            if next < r {
                next = r;
            }
            while next < column.len() && !finite(next) {
                next += 1;
            }
            match prev {
                Some(p) if p == r => f64::from(column[r]),
                Some(p) if next < column.len() && t_s[next] - t_s[p] <= GPS_FILL_MAX_GAP_S => {
                    let (a, b) = (f64::from(column[p]), f64::from(column[next]));
                    let u = (t_s[r] - t_s[p]) / (t_s[next] - t_s[p]);
                    if circular {
                        (a + u * calib::heading::wrap_180(b - a)).rem_euclid(360.0)
                    } else {
                        a + u * (b - a)
                    }
                }
                _ => f64::NAN,
            }
        })
        .collect()
}

/// What was fitted.
pub enum Fitted {
    /// The paper's per-sample PSO, run in the output pass.
    PerSample(Box<PerSampleRunner>),
    /// One parameter set (batch, ellipsoid, vector) or one per window.
    Set {
        /// The fit's details (None for the ellipsoid fit and saved parameters).
        fit: Option<Box<Fit>>,
        /// The calibration in the sensor frame.
        calibration: Calibration,
        /// The calibration into the vehicle frame, for heading (vector method).
        heading_calibration: Option<Calibration>,
    },
}

/// The method actually run and why.
#[derive(Debug, Clone)]
pub struct Choice {
    /// The method run.
    pub method: Method,
    /// One sentence for the user.
    pub reason: String,
}

/// Runs the method of `options` on `log`; for `auto`, the method
/// [`calib::auto`] finds best posed for the log's columns. Returns the fit
/// and the method actually run.
pub fn fit(
    log: &SensorLog,
    reference: &Reference,
    options: &RunOptions,
) -> Result<(Fitted, Choice)> {
    let file = log.source.name();
    let mut choice = Choice {
        method: options.method,
        reason: "asked for with --method".into(),
    };
    let model = options.model.unwrap_or(match choice.method {
        Method::Vector => batch::Model::Sym,
        _ => batch::Model::Diag,
    });
    let batch_options = || BatchOptions {
        model,
        seed: options.seed,
        ..BatchOptions::default()
    };
    let set = |fit: Fit, heading_calibration: Option<Calibration>| Fitted::Set {
        calibration: fit.calibration,
        heading_calibration,
        fit: Some(Box::new(fit)),
    };
    let max_rows = if options.method == Method::Window {
        usize::MAX
    } else {
        FIT_MAX_ROWS
    };
    let data = FitSet::new(log, reference, max_rows);
    let inputs = data.inputs();
    let fitted = match choice.method {
        Method::PerSample => {
            let runner = PerSampleRunner::new(options.per_sample.clone())
                .context("the per-sample PSO settings")?;
            Fitted::PerSample(Box::new(runner))
        }
        Method::Ellipsoid => {
            let calibration = calib::ellipsoid::calibrate(&inputs)
                .with_context(|| format!("{file}: the ellipsoid fit"))?;
            Fitted::Set {
                fit: None,
                calibration,
                heading_calibration: None,
            }
        }
        Method::Auto => {
            let (auto, fit) = calib::auto::fit_auto(&inputs, options.seed)
                .with_context(|| format!("{file}: the automatic fit"))?;
            choice = Choice {
                method: match auto.method {
                    calib::auto::Method::Batch => Method::Batch,
                    calib::auto::Method::Vector => Method::Vector,
                },
                reason: auto.reason,
            };
            let heading = fit
                .mounting
                .as_ref()
                .map(|m| calib::vector::vehicle_calibration(&fit.calibration, m));
            set(fit, heading)
        }
        Method::Batch => {
            let fit = batch::fit_batch(&inputs, &batch_options())
                .with_context(|| format!("{file}: the batch fit"))?;
            set(fit, None)
        }
        Method::Vector => {
            let opts = calib::vector::VectorOptions {
                batch: batch_options(),
                ..Default::default()
            };
            let fit = calib::vector::fit_vector(&inputs, &opts)
                .with_context(|| format!("{file}: the vector fit"))?;
            let heading = fit
                .mounting
                .as_ref()
                .map(|m| calib::vector::vehicle_calibration(&fit.calibration, m));
            set(fit, heading)
        }
        Method::Window => {
            let opts = calib::window::WindowOptions {
                batch: batch_options(),
                window_s: options.window_s,
                k_sigma: options.disturbance_k,
                ..Default::default()
            };
            let fit = calib::window::fit_window(&inputs, &opts)
                .with_context(|| format!("{file}: the window fit"))?;
            set(fit, None)
        }
    };
    Ok((fitted, choice))
}

/// One calibrated row, kept for the demo's comparison with the truth.
#[derive(Debug, Clone, Copy)]
pub struct RowOut {
    /// Calibrated field, sensor frame, data unit.
    pub m_cal: [f64; 3],
    /// Reference magnitude, data unit.
    pub f_ref: f64,
    /// Signed magnitude error, data unit.
    pub err: f64,
    /// True heading, degrees (NaN without declination).
    pub heading_true_deg: f64,
}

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
}

/// At most this many points per series are kept for drawing.
pub const SERIES_MAX_POINTS: usize = 100_000;

/// The result of the output pass.
pub struct Calibrated {
    /// The method run and why.
    pub choice: Choice,
    /// `err` over all rows.
    pub overall: Option<ErrorStats>,
    /// `err` per section label.
    pub sections: BTreeMap<String, ErrorStats>,
    /// Quality figures.
    pub quality: Quality,
    /// The one parameter set, if the method gives one.
    pub calibration: Option<Calibration>,
    /// The fit details, if any.
    pub fit: Option<Box<Fit>>,
    /// Rows written.
    pub rows_written: u64,
    /// Each row (only with `keep_rows`).
    pub rows: Option<Vec<RowOut>>,
    /// The drawn series.
    pub series: Series,
    /// Per-sample parameters of the drawn rows (per-sample method): bias, scale.
    pub per_sample_params: Vec<[f64; 6]>,
    /// Rows with |err| above this were scored as disturbed (the fit's outlier
    /// limit, data unit); None without a fit.
    pub disturbance_limit: Option<f64>,
}

/// The extra output columns after the input's own.
pub fn output_columns(per_sample: bool, flags: bool) -> Vec<&'static str> {
    let mut c = vec![
        "mx_cal",
        "my_cal",
        "mz_cal",
        "F_ref",
        "err",
        "heading_deg",
        "heading_true_deg",
    ];
    if per_sample {
        c.extend(["bx", "by", "bz", "sx", "sy", "sz", "fitness"]);
    }
    if flags {
        c.push("flags");
    }
    c
}

/// The output pass: calibrates every row in order, writes it (when `output`
/// is given), accumulates the metrics and keeps the drawn series.
pub fn calibrate_rows(
    log: &SensorLog,
    reference: &Reference,
    fitted: Fitted,
    choice: Choice,
    options: &RunOptions,
    output: Option<&Path>,
    mut progress: impl FnMut(u64),
) -> Result<Calibrated> {
    let per_sample = matches!(fitted, Fitted::PerSample(_));
    let window = match &fitted {
        Fitted::Set { fit: Some(f), .. } => f.window.is_some(),
        _ => false,
    };
    let columns = output_columns(per_sample, window);
    let ncols = columns.len();
    // The output is written on its own thread, a chunk behind the
    // calibration: reading the input's second pass and formatting the rows
    // stay off the critical path.
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, Vec<f64>)>(2);
        let writer = output.map(|path| {
            let columns = &columns;
            scope.spawn(move || -> Result<u64> {
                let mut w = CalibratedWriter::create(&log.source, path, columns)?;
                for (first, values) in rx {
                    for (k, row) in values.chunks(ncols).enumerate() {
                        w.write_row(first + k, row)?;
                    }
                }
                Ok(w.finish()?)
            })
        });
        let tx = writer.is_some().then_some(tx);
        let result = output_pass(
            log,
            reference,
            fitted,
            choice,
            options,
            window,
            tx,
            &mut progress,
        );
        let written = match writer {
            Some(handle) => Some(handle.join().expect("the writer thread does not panic")?),
            None => None,
        };
        let mut out = result?;
        if let Some(n) = written {
            out.rows_written = n;
        }
        Ok(out)
    })
}

/// The calibration of every row, in order; each chunk's output columns go to `tx`.
#[allow(clippy::too_many_arguments)]
fn output_pass(
    log: &SensorLog,
    reference: &Reference,
    mut fitted: Fitted,
    choice: Choice,
    options: &RunOptions,
    window: bool,
    tx: Option<std::sync::mpsc::SyncSender<(usize, Vec<f64>)>>,
    progress: &mut impl FnMut(u64),
) -> Result<Calibrated> {
    let n = log.len();
    let stride = n.div_ceil(SERIES_MAX_POINTS).max(1);
    let mut cursor = reference.cursor();
    let motion = motion_track(log);
    let mounting = match &fitted {
        Fitted::Set { fit: Some(f), .. } => f.mounting.map(|m| m.sensor_to_vehicle),
        _ => None,
    };
    let mut gravity = GravitySmoother::new(&log.t_s, |r| log.accel_f64(r), &motion, mounting);
    // The fit's own outlier rule: beyond `reject_k` robust sigmas of the
    // magnitude error a row is an external disturbance, scored apart.
    let disturbance_limit = match &fitted {
        Fitted::Set { fit: Some(f), .. }
            if f.sigma_magnitude.is_finite() && f.sigma_magnitude > 0.0 =>
        {
            Some(batch::Robust::default().reject_k * f.sigma_magnitude)
        }
        _ => None,
    };
    let mut sections = SectionStats::default();
    let mut quality = QualityAccumulator::default();
    let mut series = Series::default();
    let mut per_sample_params = Vec::new();
    let mut kept = options.keep_rows.then(|| Vec::with_capacity(n));
    let mut extra = Vec::with_capacity(CHUNK * 16);
    let mut refs = Vec::with_capacity(CHUNK);
    let mut f_chunk = Vec::with_capacity(CHUNK);
    for start in (0..n).step_by(CHUNK) {
        let end = (start + CHUNK).min(n);
        refs.clear();
        refs.extend((start..end).map(|r| cursor.at(log.t_s[r])));
        let fits = match &mut fitted {
            Fitted::PerSample(runner) => {
                f_chunk.clear();
                f_chunk.extend(refs.iter().map(|p| p.f));
                Some(runner.run_chunk(&log.mag[start..end], &f_chunk, start)?)
            }
            Fitted::Set { .. } => None,
        };
        for (k, row) in (start..end).enumerate() {
            let p = refs[k];
            let m = log.mag[row];
            // Gravity in the sensor frame: the vehicle's own acceleration
            // (from GPS) taken out through the mounting, vibration averaged out.
            let accel = gravity.next().flatten();
            let accel_heading = accel.map(|a| mounting.map_or(a, |r| mul(&r, a)));
            let (m_cal, m_heading, flags) = match &fitted {
                Fitted::PerSample(_) => {
                    let f = fits.as_ref().expect("per-sample fits")[k];
                    let m_cal = f.apply(m);
                    (m_cal, m_cal, None)
                }
                Fitted::Set {
                    fit,
                    calibration,
                    heading_calibration,
                } => {
                    let c = match fit.as_deref().and_then(|f| f.window.as_ref()) {
                        Some(w) => window_calibration(w, log.t_s[row]).unwrap_or(*calibration),
                        None => *calibration,
                    };
                    let m_cal = c.apply(m);
                    let m_heading = heading_calibration.map_or(m_cal, |h| h.apply(m));
                    (
                        m_cal,
                        m_heading,
                        fit.as_deref().map(|f| flag_at(f, log, row)),
                    )
                }
            };
            let err = norm(m_cal) - p.f;
            let heading = magnetic_heading_deg(m_heading, accel_heading).unwrap_or(f64::NAN);
            let heading_true = match p.d_deg {
                Some(d) if heading.is_finite() => true_heading_deg(heading, d),
                _ => f64::NAN,
            };
            let label = log.section.as_ref().map_or(0, |s| s[row]);
            sections.push(err, label);
            quality.push(&QualitySample {
                m_cal,
                f_ref: p.f,
                heading_deg: heading_true.is_finite().then_some(heading_true),
                course_deg: log.course_deg.as_ref().map(|c| f64::from(c[row])),
                speed_mps: log.speed_mps.as_ref().map(|s| f64::from(s[row])),
                accel,
                inclination_deg: p.i_deg,
                disturbed: disturbance_limit.is_some_and(|l| err.abs() > l),
            });
            if tx.is_some() {
                extra.extend_from_slice(&m_cal);
                extra.extend([p.f, err, heading, heading_true]);
                if let Some(fits) = &fits {
                    let f = fits[k];
                    extra.extend_from_slice(&f.bias);
                    extra.extend_from_slice(&f.scale);
                    extra.push(f.fitness);
                }
                if let Some(fl) = flags.filter(|_| window) {
                    extra.push(f64::from(fl));
                }
            }
            if let Some(kept) = kept.as_mut() {
                kept.push(RowOut {
                    m_cal,
                    f_ref: p.f,
                    err,
                    heading_true_deg: heading_true,
                });
            }
            if row % stride == 0 {
                series.rows.push(row);
                series.raw.push(m);
                series.cal.push(m_cal);
                series.f_ref.push(p.f);
                if let Some(ned) = p.ned {
                    series.ned.push(ned);
                }
                series.heading_deg.push(heading);
                series.heading_true_deg.push(heading_true);
                if let Some(fits) = &fits {
                    let f = fits[k];
                    per_sample_params.push([
                        f.bias[0], f.bias[1], f.bias[2], f.scale[0], f.scale[1], f.scale[2],
                    ]);
                }
            }
        }
        if let Some(tx) = &tx {
            // A closed channel means the writer failed: its error is reported.
            let values = std::mem::replace(&mut extra, Vec::with_capacity(CHUNK * 16));
            if tx.send((start, values)).is_err() {
                break;
            }
        }
        progress(end as u64);
    }
    let rows_written = n as u64;
    let (calibration, fit) = match fitted {
        Fitted::Set {
            fit, calibration, ..
        } => {
            let single = fit.as_ref().is_none_or(|f| f.window.is_none());
            (single.then_some(calibration), fit)
        }
        Fitted::PerSample(_) => (None, None),
    };
    let section_stats = sections
        .sections()
        .into_iter()
        .filter(|(label, _)| *label != 0)
        .map(|(label, s)| (log.section_labels[label as usize].clone(), s))
        .collect();
    Ok(Calibrated {
        choice,
        overall: sections.overall(),
        sections: section_stats,
        quality: quality.finish(calibration.as_ref()),
        calibration,
        fit,
        rows_written,
        rows: kept,
        series,
        per_sample_params,
        disturbance_limit,
    })
}

/// The window calibration whose span centre is nearest `t_s`.
fn window_calibration(w: &batch::WindowTrack, t_s: f64) -> Option<Calibration> {
    let k = w.spans_s.partition_point(|s| 0.5 * (s[0] + s[1]) <= t_s);
    let centre = |i: usize| 0.5 * (w.spans_s[i][0] + w.spans_s[i][1]);
    let best = match k {
        0 => 0,
        k if k >= w.spans_s.len() => w.spans_s.len().checked_sub(1)?,
        k => {
            if (t_s - centre(k - 1)).abs() <= (centre(k) - t_s).abs() {
                k - 1
            } else {
                k
            }
        }
    };
    w.calibrations.get(best).copied()
}

/// The fit's flags for a log row (the fit saw every row for the window method).
fn flag_at(fit: &Fit, log: &SensorLog, row: usize) -> u8 {
    if fit.flags.len() == log.len() {
        fit.flags[row]
    } else {
        0
    }
}

fn mul(r: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Units per gauss of a magnetometer unit (the paper's box is in gauss).
pub fn units_per_gauss(unit: MagUnit) -> f64 {
    100_000.0 / unit.nt_per_unit()
}

/// The per-sample init flag's spelling.
pub fn init_from_carry(carry_over: bool) -> Init {
    if carry_over {
        Init::CarryOver
    } else {
        Init::Reinitialize
    }
}
