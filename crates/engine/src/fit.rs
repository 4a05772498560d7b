//! Method choice and fit: the rows a fit sees, the methods, and `auto`.

use calib::batch::{self, BatchOptions, Fit};
use calib::motion::{GravityWindow, MotionBuilder, MotionTrack};
use calib::per_sample::{PerSampleOptions, PerSampleRunner};
use calib::{Calibration, Inputs};
use logio::{MagUnit, SparseColumn};

use crate::reference::{RefAt, Reference};
use crate::samples::Samples;
use crate::settings::CalibrateSettings;
use crate::EngineError;

/// The calibration methods (`calibrate --method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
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
    /// Every method, in the order of `--method`'s help.
    pub const ALL: [Method; 6] = [
        Method::Auto,
        Method::PerSample,
        Method::Batch,
        Method::Window,
        Method::Ellipsoid,
        Method::Vector,
    ];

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

impl From<batch::FitMethod> for Method {
    /// The method that made a fit.
    fn from(m: batch::FitMethod) -> Method {
        match m {
            batch::FitMethod::Batch => Method::Batch,
            batch::FitMethod::Vector => Method::Vector,
            batch::FitMethod::Window => Method::Window,
        }
    }
}

impl std::str::FromStr for Method {
    type Err = String;

    /// The CLI spelling back to the method.
    ///
    /// ```
    /// assert_eq!("per-sample".parse::<engine::Method>(), Ok(engine::Method::PerSample));
    /// ```
    fn from_str(s: &str) -> Result<Method, String> {
        from_spelling("method", &Method::ALL, Method::name, s)
    }
}

/// The one of `all` whose CLI spelling (`name`) is `s`, or a message naming
/// `what` and every spelling: the parse of each of the settings' enums.
pub(crate) fn from_spelling<T: Copy>(
    what: &str,
    all: &[T],
    name: fn(T) -> &'static str,
    s: &str,
) -> Result<T, String> {
    all.iter().copied().find(|&v| name(v) == s).ok_or_else(|| {
        let names: Vec<_> = all.iter().map(|&v| name(v)).collect();
        format!("unknown {what} {s:?}: one of {}", names.join(", "))
    })
}

/// Everything a calibration needs besides the samples and the reference.
#[derive(Debug, Clone)]
pub struct Options {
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
    /// Window length of the window method, seconds.
    pub window_s: f64,
    /// Disturbance threshold of the window method, robust sigmas.
    pub disturbance_k: f64,
    /// Plausibility limits of the one-set fits (`--limits`): the sensor's
    /// own by default, [`batch::Plausibility::autopilot`] for trimmed sensors.
    pub limits: batch::Plausibility,
}

impl Options {
    /// The binary's defaults for data in `unit` ([`CalibrateSettings`]'s
    /// defaults): `auto`, seed 1, the paper's per-sample PSO (improved rule,
    /// 2 G bias box), 60 s windows, 4 sigmas.
    ///
    /// ```
    /// let o = engine::Options::new(logio::MagUnit::MicroTesla).with_seed(7);
    /// assert_eq!((o.method, o.seed, o.per_sample.seed), (engine::Method::Auto, 7, 7));
    /// assert_eq!(o.per_sample.bias_half_width, 200.0); // 2 G in uT
    /// ```
    pub fn new(unit: MagUnit) -> Options {
        CalibrateSettings::default().build(unit)
    }

    /// The same options with `method`.
    pub fn with_method(mut self, method: Method) -> Options {
        self.method = method;
        self
    }

    /// The same options with `seed` for every random choice (the batch search
    /// and the per-sample PSO).
    pub fn with_seed(mut self, seed: u64) -> Options {
        self.seed = seed;
        self.per_sample.seed = seed;
        self
    }
}

/// Units per gauss of a magnetometer unit (the paper's box is in gauss).
pub fn units_per_gauss(unit: MagUnit) -> f64 {
    100_000.0 / unit.nt_per_unit()
}

/// A one-set fit sees every row of a log up to this many rows; a longer log
/// is fitted on a spread subset of about this many ([`fit_rows`]). The fit's
/// time grows with its rows (about 17 us a row on the shared machine), while
/// a million rows of a drive say little more about one parameter set than
/// sixty thousand chosen across its orientations and its time.
pub const FIT_MAX_ROWS: usize = 65_536;

/// The subset of a long log is made of whole blocks of this many seconds, so
/// that the fit's sliding windows (quasi-static accelerometer, GPS rates)
/// still see their neighbouring rows.
pub const FIT_BLOCK_S: f64 = 2.0;

/// GPS speed and course are filled between fixes only across gaps up to this, seconds.
pub const GPS_FILL_MAX_GAP_S: f64 = 2.0;

/// The rows a fit sees, as owned columns for [`Inputs`].
struct FitSet {
    mag: Vec<[f64; 3]>,
    f_ref: Vec<f64>,
    ned: Option<Vec<[f64; 3]>>,
    accel: Option<Vec<[f64; 3]>>,
    course: Option<Vec<f64>>,
    speed: Option<Vec<f64>>,
    t_s: Vec<f64>,
}

impl FitSet {
    /// Takes every row, or the spread subset of [`fit_rows`].
    fn new(s: &Samples, reference: &Reference, max_rows: usize) -> FitSet {
        let t = s.t_s();
        let rows = fit_rows(t, max_rows);
        let mut hint = 0;
        let refs: Vec<RefAt> = rows
            .iter()
            .map(|&r| reference.at(&mut hint, t[r]))
            .collect();
        let gps = |c: Option<&SparseColumn>, circular: bool| {
            c.map(|v| fill_between_fixes(v, t, &rows, circular))
        };
        FitSet {
            mag: rows.iter().map(|&r| s.mag().get(r)).collect(),
            f_ref: refs.iter().map(|p| p.f).collect(),
            ned: reference.has_vector().then(|| {
                refs.iter()
                    .map(|p| p.ned.unwrap_or([f64::NAN; 3]))
                    .collect()
            }),
            accel: s.has_accel().then(|| {
                let motion = motion_track(s);
                let gravity = GravityWindow::new(true, &motion, None).smooth(t, |r| s.accel(r));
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
            course: gps(s.course_deg(), true),
            speed: gps(s.speed_mps(), false),
            t_s: rows.iter().map(|&r| t[r]).collect(),
        }
    }

    fn inputs(&self) -> Inputs<'_> {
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

/// The rows a one-set fit sees: all `n` up to `max_rows`; above, about
/// `max_rows` of them in whole blocks of [`FIT_BLOCK_S`] taken at even steps
/// through the log's time, so that the subset weighs the orientations and
/// the stretches of the drive as the log does. (Sharing the blocks among
/// bins of the field's direction instead was tried: on the 1M-row route it
/// gave 1.36 deg RMS heading against 1.29 for even steps and 1.30 for the
/// whole log at a stride.) Ascending, and the same for the same log.
///
/// ```
/// let t: Vec<f64> = (0..200_000).map(|k| k as f64 * 0.02).collect();
/// let rows = engine::fit_rows(&t, 65_536);
/// assert!(rows.len() <= 65_536 && rows.len() > 60_000);
/// assert!(rows.windows(2).all(|w| w[0] < w[1]));
/// assert_eq!(engine::fit_rows(&t[..1000], 65_536).len(), 1000);
/// ```
pub fn fit_rows(t_s: &[f64], max_rows: usize) -> Vec<usize> {
    let n = t_s.len();
    if n <= max_rows {
        return (0..n).collect();
    }
    let mut blocks: Vec<(usize, usize)> = Vec::new();
    let mut start = 0;
    for r in 1..=n {
        if r == n || t_s[r] - t_s[start] >= FIT_BLOCK_S {
            blocks.push((start, r));
            start = r;
        }
    }
    // Blocks to keep, about max_rows rows' worth, each at the middle of its
    // even share of the blocks.
    let total = blocks.len();
    let want = (max_rows as f64 * total as f64 / n as f64).floor() as usize;
    (0..want)
        .map(|i| blocks[(2 * i + 1) * total / (2 * want)])
        .flat_map(|(lo, hi)| lo..hi)
        .collect()
}

/// The vehicle's own acceleration from the samples' GPS speed and course
/// (empty without them), its gravity window spanning at least
/// [`calib::motion::GRAVITY_WINDOW_FIXES`] fix intervals.
pub fn motion_track(s: &Samples) -> MotionTrack {
    match (s.speed_mps(), s.course_deg()) {
        (Some(v), Some(c)) => {
            // Only the rows with a speed: the builder skips the others.
            let (t, mut course) = (s.t_s(), c.cursor());
            let mut track = MotionBuilder::default();
            for (r, speed) in v.present() {
                track.push(t[r], speed, course.at(r));
            }
            track
                .finish()
                .with_fix_interval(s.positions().fix_interval_s())
        }
        _ => MotionTrack::default(),
    }
}

/// A GPS column (given on fix rows, NaN between) at `rows` (ascending),
/// interpolated linearly in time between the fixes around each row (course on
/// the circle), across gaps up to [`GPS_FILL_MAX_GAP_S`]; NaN elsewhere.
fn fill_between_fixes(
    column: &SparseColumn,
    t_s: &[f64],
    rows: &[usize],
    circular: bool,
) -> Vec<f64> {
    let mut given = column.present().filter(|(_, v)| v.is_finite()).peekable();
    let mut prev = None::<(usize, f32)>;
    rows.iter()
        .map(|&r| {
            while let Some(&(i, v)) = given.peek().filter(|(i, _)| *i <= r) {
                prev = Some((i, v));
                given.next();
            }
            match (prev, given.peek()) {
                (Some((p, a)), _) if p == r => f64::from(a),
                (Some((p, a)), Some(&(next, b))) if t_s[next] - t_s[p] <= GPS_FILL_MAX_GAP_S => {
                    let (a, b) = (f64::from(a), f64::from(b));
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
    /// The paper's per-sample PSO, which runs row by row in the output pass.
    PerSample(Box<PerSampleRunner>),
    /// One parameter set (batch, ellipsoid, vector) or one per window.
    Set {
        /// The fit's details (None for the ellipsoid fit).
        fit: Option<Box<Fit>>,
        /// The calibration in the sensor frame.
        calibration: Calibration,
        /// The calibration into the vehicle frame, for heading (vector method).
        heading_calibration: Option<Calibration>,
    },
}

/// The method actually run, why, and the limits its fit was judged by.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// The method run (never [`Method::Auto`]).
    pub method: Method,
    /// One sentence for the user.
    pub reason: String,
    /// The plausibility limits of the one-set fits (`--limits`).
    pub limits: batch::Plausibility,
}

/// Runs the method of `options` on `samples`; for `auto`, the method
/// [`calib::auto`] finds best posed for the samples' columns. Returns the
/// fit and the method actually run.
///
/// ```
/// use engine::{fit, Method, Options, Reference, Samples};
/// // A sensor turned through every direction in a 0.5 G field, with a bias.
/// let (t, mag): (Vec<f64>, Vec<[f64; 3]>) = (0..400).map(|k| {
///     let (a, b) = (k as f64 * 0.1, k as f64 * 0.0131);
///     (k as f64 * 0.1, [0.5 * a.cos() * b.sin() + 0.1, 0.5 * a.sin() * b.sin(), 0.5 * b.cos() - 0.05])
/// }).unzip();
/// let samples = Samples::new("turned", logio::MagUnit::Gauss, t, mag)?;
/// let reference = Reference::sphere(0.5);
/// let (fitted, choice) = fit(&samples, &reference, &Options::new(logio::MagUnit::Gauss).with_method(Method::Batch))?;
/// assert_eq!(choice.method, Method::Batch);
/// let engine::Fitted::Set { calibration, .. } = fitted else { unreachable!() };
/// assert!((calibration.bias[0] - 0.1).abs() < 1e-3);
/// # Ok::<(), engine::EngineError>(())
/// ```
pub fn fit(
    samples: &Samples,
    reference: &Reference,
    options: &Options,
) -> Result<(Fitted, Choice), EngineError> {
    let failed = |method: &'static str| {
        move |source| EngineError::Fit {
            name: samples.name().to_string(),
            method,
            source,
        }
    };
    let mut choice = Choice {
        method: options.method,
        reason: "asked for with --method".into(),
        limits: options.limits,
    };
    let model = options.model.unwrap_or(match choice.method {
        Method::Vector => batch::Model::Sym,
        _ => batch::Model::Diag,
    });
    let batch_options = || BatchOptions {
        model,
        seed: options.seed,
        bounds: options.limits,
        ..BatchOptions::default()
    };
    let with_mounting = |fit: Fit| {
        let heading = fit
            .mounting
            .as_ref()
            .map(|m| calib::vector::vehicle_calibration(&fit.calibration, m));
        set(fit, heading)
    };
    let max_rows = if options.method == Method::Window {
        usize::MAX
    } else {
        FIT_MAX_ROWS
    };
    let data = FitSet::new(samples, reference, max_rows);
    let inputs = data.inputs();
    let fitted = match choice.method {
        Method::PerSample => {
            let runner = PerSampleRunner::new(options.per_sample.clone())
                .map_err(|source| EngineError::PerSampleSettings { source })?;
            Fitted::PerSample(Box::new(runner))
        }
        Method::Ellipsoid => Fitted::Set {
            fit: None,
            calibration: calib::ellipsoid::calibrate(&inputs).map_err(failed("ellipsoid"))?,
            heading_calibration: None,
        },
        Method::Auto => {
            let (auto, fit) =
                calib::auto::fit_auto(&inputs, &batch_options()).map_err(failed("automatic"))?;
            choice = Choice {
                method: auto.method.into(),
                reason: auto.reason,
                limits: options.limits,
            };
            with_mounting(fit)
        }
        Method::Batch => set(
            batch::fit_batch(&inputs, &batch_options()).map_err(failed("batch"))?,
            None,
        ),
        Method::Vector => {
            let opts = calib::vector::VectorOptions {
                batch: batch_options(),
                ..Default::default()
            };
            with_mounting(calib::vector::fit_vector(&inputs, &opts).map_err(failed("vector"))?)
        }
        Method::Window => {
            let opts = calib::window::WindowOptions {
                batch: batch_options(),
                window_s: options.window_s,
                k_sigma: options.disturbance_k,
                ..Default::default()
            };
            set(
                calib::window::fit_window(&inputs, &opts).map_err(failed("window"))?,
                None,
            )
        }
    };
    Ok((fitted, choice))
}

fn set(fit: Fit, heading_calibration: Option<Calibration>) -> Fitted {
    Fitted::Set {
        calibration: fit.calibration,
        heading_calibration,
        fit: Some(Box::new(fit)),
    }
}
