//! Live calibration on a stream of rows: the `no_std` estimator of the
//! [`live`] crate with the field model evaluated at each GPS fix as it
//! arrives (held until the next: causal), seeded from saved parameters, and
//! the rows scored as [`RowCalibrator`](crate::RowCalibrator) scores them.
//!
//! ```
//! use engine::live::{LiveCalibrator, LiveSample};
//! let mut rows = LiveCalibrator::new(
//!     "stream", &engine::ReferenceSpec::Sphere(Some(0.5)), logio::MagUnit::Gauss, None, None,
//!     live::Config::new(live::Model::Bias), &live::Seed::COLD,
//! )?;
//! let out = rows.push(&LiveSample::new(0.0, [0.6, 0.0, 0.0]))?;
//! assert!((out.row.reference.f - 0.5).abs() < 1e-12 && out.row.m_cal[0] > 0.5);
//! # Ok::<(), engine::EngineError>(())
//! ```

use geomag::{DecimalYear, Geodetic};
use logio::{MagUnit, Params, Position};
use serde_json::json;

use crate::reference::{RefAt, ReferenceSpec};
use crate::row::RowOut;
use crate::EngineError;

/// Fixes further apart than this give no speed and course
/// ([`LiveSample`]s without them), seconds.
pub const FIX_MOTION_MAX_GAP_S: f64 = 3.0;

/// What a stream can teach the mounting, from its columns: it decides
/// [`follow_config`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StreamKind {
    /// A vehicle's receiver gives speed and course, and a field model the
    /// vector: the sensor is fixed to the vehicle near the seed's mounting.
    Vehicle,
    /// Positions only (a phone in a holder): the mount is large and
    /// unknown, learnt whole from the speed and course between fixes.
    Positions,
    /// No vector reference (a sphere, a fixed place, no GPS): nothing can
    /// teach the mounting.
    Still,
}

impl StreamKind {
    /// The kind of a stream with these columns: GPS speed and course, GPS
    /// positions; against a field model (not a sphere) and moving (no fixed place).
    ///
    /// ```
    /// use engine::live::StreamKind;
    /// assert_eq!(StreamKind::of(true, true, true, true), StreamKind::Vehicle);
    /// assert_eq!(StreamKind::of(false, true, true, true), StreamKind::Positions);
    /// assert_eq!(StreamKind::of(true, true, false, true), StreamKind::Still);
    /// ```
    pub fn of(speed_and_course: bool, positions: bool, model: bool, moving: bool) -> StreamKind {
        match (model && moving, speed_and_course, positions) {
            (true, true, _) => StreamKind::Vehicle,
            (true, false, true) => StreamKind::Positions,
            _ => StreamKind::Still,
        }
    }
}

/// The estimator's configuration for `model` on a stream of `kind` (what
/// `calibrate --follow` runs, measured in the `live` tests of this crate):
/// - [`StreamKind::Vehicle`]: the mounting's yaw learnt on straight road
///   ([`live::Config::mount_yaw_only`]): the warm-up's first two minutes put
///   it 0.2-0.4 deg off the whole log's on the route, and the yaw turns the
///   heading; roll and pitch trade with the causal gravity's tilt error, and
///   learning them moved the mounting away from the batch fit's.
/// - [`StreamKind::Positions`]: the whole mount learnt, on curves too (the
///   course rate from 1 Hz positions is too noisy for the vehicle's 0.2
///   deg/s limit: the mount would learn on 2,000 rows of 60,000).
/// - [`StreamKind::Still`]: no mounting.
///
/// ```
/// use engine::live::{follow_config, StreamKind};
/// let c = follow_config(live::Model::Sym, StreamKind::Vehicle);
/// assert!(c.learn_mount && c.mount_yaw_only);
/// assert!(!follow_config(live::Model::Sym, StreamKind::Still).learn_mount);
/// ```
pub fn follow_config(model: live::Model, kind: StreamKind) -> live::Config {
    let base = live::Config::new(model);
    match kind {
        StreamKind::Vehicle => live::Config {
            learn_mount: true,
            mount_yaw_only: true,
            ..base
        },
        StreamKind::Positions => live::Config {
            learn_mount: true,
            mount_max_course_rate_dps: 3.0,
            ..base
        },
        StreamKind::Still => base,
    }
}

/// One row in: units and frames as [`crate::Samples`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveSample {
    /// Time, seconds, increasing.
    pub t_s: f64,
    /// Raw magnetometer, sensor frame, data unit.
    pub mag: [f64; 3],
    /// Accelerometer (specific force), sensor frame, m/s^2.
    pub accel: Option<[f64; 3]>,
    /// GPS ground speed on the rows that carry one, else NaN.
    pub speed_mps: f64,
    /// GPS course over ground on the rows that carry one, else NaN.
    pub course_deg: f64,
    /// The GPS fix on the rows that carry one.
    pub fix: Option<Position>,
}

impl LiveSample {
    /// A row with a time and a field only.
    pub fn new(t_s: f64, mag: [f64; 3]) -> LiveSample {
        LiveSample {
            t_s,
            mag,
            accel: None,
            speed_mps: f64::NAN,
            course_deg: f64::NAN,
            fix: None,
        }
    }
}

/// One row out: the calibrated log's columns and the estimator's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveRow {
    /// The contract's columns.
    pub row: RowOut,
    /// The estimator's `live::FLAG_*` bits for the row.
    pub flags: u8,
    /// The estimator's state after the row.
    pub state: live::State,
    /// A jump declared at this row.
    pub jump: Option<live::Jump>,
    /// The causal gravity the heading was levelled with (sensor frame, m/s^2).
    pub gravity: Option<[f64; 3]>,
}

/// The extra columns of a live row after [`crate::output_columns`]`(false, false)`:
/// the state, the flags, the hard iron and every parameter's sigma.
pub fn live_columns<F: live::Real>(config: &live::Config<F>) -> Vec<String> {
    let probe = live::Live::new(*config);
    let mut c = vec!["cal_state".to_string(), "cal_flags".into()];
    c.extend(["bx", "by", "bz"].map(String::from));
    c.extend((0..probe.param_count()).map(|k| format!("sigma_{}", probe.param_name(k))));
    c
}

/// The live estimator with its reference (see the module docs), computing
/// in `F`: `f64`, or `f32` to measure the single-precision path of a device
/// (the reference, the motion between fixes and the warm-up fit stay `f64`;
/// each row goes in and out through [`live::Input::cast`] and
/// [`live::Output::cast`], the identity for `f64`).
#[derive(Debug, Clone)]
pub struct LiveCalibrator<F = f64> {
    core: live::Live<F>,
    name: String,
    unit: MagUnit,
    spec: ReferenceSpec,
    unix_s0: Option<f64>,
    fixed_location: Option<Position>,
    field: FieldSource,
    /// The field at the last fix, data unit, and its declination and inclination.
    here: Option<([f64; 3], f64, f64)>,
    /// The last fix of a stream without GPS speed and course (time,
    /// position), from which [`LiveCalibrator::push`] derives them.
    last_fix: Option<(f64, Position)>,
    /// The last speed and course derived from them, for their rates.
    last_motion: Option<(f64, f64)>,
    /// The last course between fixes while moving, degrees (NaN: none yet).
    travel_deg: f64,
    /// When the reference's place was last fixed, seconds.
    fix_t_s: Option<f64>,
    rows: u64,
    warmup: Option<Warmup>,
    /// What the warm-up fit gave, once run: the method, or why it failed.
    warmup_result: Option<Result<String, String>>,
}

/// The first seconds held for a batch fit that seeds the estimator.
#[derive(Debug, Clone)]
struct Warmup {
    seconds: f64,
    options: crate::Options,
    held: Vec<LiveSample>,
}

#[derive(Debug, Clone)]
enum FieldSource {
    Model {
        model: geomag::Model,
        unix_s0: f64,
        per_nt: f64,
    },
    Sphere(f64),
}

impl<F: live::Real> LiveCalibrator<F> {
    /// For samples named `name` in `unit`, against `spec` (a sphere needs its
    /// radius), with `t_s = 0` at Unix time `unix_s0` (a model needs it) and
    /// an optional fixed place (rows without fixes).
    pub fn new(
        name: &str,
        spec: &ReferenceSpec,
        unit: MagUnit,
        unix_s0: Option<f64>,
        fixed_location: Option<Position>,
        config: live::Config<F>,
        seed: &live::Seed<F>,
    ) -> Result<LiveCalibrator<F>, EngineError> {
        let field = match spec {
            ReferenceSpec::Sphere(Some(r)) => FieldSource::Sphere(*r),
            ReferenceSpec::Sphere(None) => {
                return Err(EngineError::NoParameterSet(
                    "a live sphere reference needs its radius (give --params with one)",
                ))
            }
            ReferenceSpec::Model(model, _) => FieldSource::Model {
                model: model.clone(),
                unix_s0: unix_s0.ok_or_else(|| logio::LogError::NoDate {
                    file: name.to_string(),
                })?,
                per_nt: 1.0 / unit.nt_per_unit(),
            },
        };
        let mut out = LiveCalibrator {
            core: live::Live::seeded(config, seed),
            name: name.to_string(),
            unit,
            spec: spec.clone(),
            unix_s0,
            fixed_location,
            field,
            here: None,
            last_fix: None,
            last_motion: None,
            travel_deg: f64::NAN,
            fix_t_s: None,
            rows: 0,
            warmup: None,
            warmup_result: None,
        };
        if let Some(p) = fixed_location {
            out.at_fix(&p, 0.0)
                .map_err(|source| EngineError::BadFixedLocation { source })?;
        }
        Ok(out)
    }

    /// Holds the first `seconds` of rows (calibrated meanwhile from the
    /// seed) and then seeds the estimator from a batch fit on them with
    /// `options` (`vector` recommended: on the route's first two minutes the
    /// magnitude-and-dip batch fit is loose; without a GPS course it falls
    /// back to `auto`). The rows are replayed through the new estimator, so
    /// that it also learns from them. The only allocation of the live path: the
    /// held rows, once.
    pub fn with_warmup(mut self, seconds: f64, options: crate::Options) -> LiveCalibrator<F> {
        self.warmup = Some(Warmup {
            seconds,
            options,
            held: Vec::new(),
        });
        self
    }

    /// The warm-up fit's outcome once run: the method it used, or why it failed
    /// (the estimator then goes on from its seed).
    pub fn warmup_result(&self) -> Option<&Result<String, String>> {
        self.warmup_result.as_ref()
    }

    /// The estimator.
    pub fn core(&self) -> &live::Live<F> {
        &self.core
    }

    /// The warm-up's batch fit on the held rows, as a seed.
    fn warmup_seed(&self, w: &Warmup) -> Result<(live::Seed, String), EngineError> {
        let mut samples = samples_of(&self.name, self.unit, self.unix_s0, &w.held)?;
        if let Some(p) = self.fixed_location {
            samples = samples.with_fixed_location(p)?;
        }
        let reference = crate::Reference::build(&samples, &self.spec)?;
        let (fitted, choice) = crate::fit(&samples, &reference, &w.options)?;
        let crate::Fitted::Set {
            fit, calibration, ..
        } = fitted
        else {
            return Err(EngineError::NoParameterSet(
                "the warm-up method gave no single parameter set",
            ));
        };
        let mut seed = live::Seed {
            bias: calibration.bias,
            soft_iron: calibration.soft_iron,
            ..live::Seed::COLD
        };
        if let Some(f) = &fit {
            if let Some(m) = &f.mounting {
                seed.sensor_to_vehicle = m.sensor_to_vehicle;
            }
            let sigma = |name: &str| {
                f.param_names
                    .iter()
                    .position(|n| *n == name)
                    .map_or(f64::NAN, |k| f.param_sigma[k])
            };
            seed.bias_sigma = ["bx", "by", "bz"].map(sigma);
            let w = ["w11", "w22", "w33"].map(sigma);
            if w.iter().all(|v| v.is_finite()) {
                seed.soft_iron_sigma = w.iter().cloned().fold(0.0, f64::max);
            }
        }
        Ok((seed, choice.method.name().to_string()))
    }

    fn end_warmup(&mut self) {
        let Some(w) = self.warmup.take() else { return };
        let mut seeded = self.warmup_seed(&w);
        if seeded.is_err() && w.options.method == crate::Method::Vector {
            // No course to align with: the best-posed fit the columns allow.
            let auto = Warmup {
                options: w.options.clone().with_method(crate::Method::Auto),
                ..w.clone()
            };
            seeded = self.warmup_seed(&auto);
        }
        match seeded {
            Ok((seed, method)) => {
                self.core = live::Live::seeded(*self.core.config(), &seed.cast());
                for s in &w.held {
                    // The rows went through once already: a fix the model refused then was an error.
                    let _ = self.step(s);
                }
                self.warmup_result = Some(Ok(method));
            }
            Err(e) => {
                let mut text = e.to_string();
                let mut cause = std::error::Error::source(&e);
                while let Some(c) = cause {
                    text = format!("{text}: {c}");
                    cause = c.source();
                }
                self.warmup_result = Some(Err(text));
            }
        }
    }

    fn at_fix(&mut self, p: &Position, t_s: f64) -> Result<(), geomag::GeomagError> {
        if let FieldSource::Model {
            model,
            unix_s0,
            per_nt,
        } = &self.field
        {
            let position = Geodetic::new(p.lat_deg, p.lon_deg, p.height_m / 1000.0)?;
            let b = model.field(&position, DecimalYear::from_unix_seconds(unix_s0 + t_s)?)?;
            self.here = Some((b.ned_nt().map(|v| v * per_nt), b.d_deg, b.i_deg));
        }
        Ok(())
    }

    /// The next row. A fix the model refuses is an error naming the row.
    pub fn push(&mut self, s: &LiveSample) -> Result<LiveRow, EngineError> {
        self.rows += 1;
        let out = self.step(s)?;
        if let Some(w) = &mut self.warmup {
            w.held.push(*s);
            if s.t_s - w.held[0].t_s >= w.seconds {
                self.end_warmup();
            }
        }
        Ok(out)
    }

    fn step(&mut self, s: &LiveSample) -> Result<LiveRow, EngineError> {
        if let Some(p) = &s.fix {
            self.at_fix(p, s.t_s)
                .map_err(|source| EngineError::BadFix {
                    name: self.name.clone(),
                    place: format!("row {}", self.rows),
                    source,
                })?;
            self.fix_t_s = Some(s.t_s);
        }
        let reference_age_s = match (&self.field, self.fixed_location, self.fix_t_s) {
            (FieldSource::Sphere(_), _, _) | (_, Some(_), _) => 0.0,
            (_, None, Some(t)) => s.t_s - t,
            (_, None, None) => f64::INFINITY,
        };
        let (reference, at) = match (&self.field, self.here) {
            (FieldSource::Sphere(r), _) => (
                live::Reference::Magnitude(*r),
                RefAt {
                    f: *r,
                    ned: None,
                    d_deg: None,
                    i_deg: None,
                },
            ),
            (FieldSource::Model { .. }, Some((ned, d, i))) => (
                live::Reference::Vector(ned),
                RefAt {
                    f: ned.iter().map(|v| v * v).sum::<f64>().sqrt(),
                    ned: Some(ned),
                    d_deg: Some(d),
                    i_deg: Some(i),
                },
            ),
            (FieldSource::Model { .. }, None) => (
                live::Reference::None,
                RefAt {
                    f: f64::NAN,
                    ned: None,
                    d_deg: None,
                    i_deg: None,
                },
            ),
        };
        let (speed_mps, course_deg, fix_step) = match s.fix {
            Some(p) if s.speed_mps.is_nan() && s.course_deg.is_nan() => {
                let (v, c, step) = self.fix_motion(s.t_s, p);
                (v, c, Some(step))
            }
            _ => (s.speed_mps, s.course_deg, None),
        };
        let input = live::Input {
            t_s: s.t_s,
            mag: s.mag,
            accel: s.accel,
            speed_mps,
            course_deg,
            fix_step,
            reference,
            reference_age_s,
        };
        let out: live::Output = self.core.push(&input.cast()).cast();
        let heading_true_deg = match at.d_deg {
            Some(d) if out.heading_deg.is_finite() => {
                calib::heading::true_heading_deg(out.heading_deg, d)
            }
            _ => f64::NAN,
        };
        Ok(LiveRow {
            row: RowOut {
                m_cal: out.m_cal,
                reference: at,
                err: out.err,
                heading_deg: out.heading_deg,
                heading_true_deg,
                flags: None,
                sample_fit: None,
                disturbed: out.flags & live::FLAG_DISTURBED != 0,
                heading_scored: false,
            },
            flags: out.flags,
            state: out.state,
            jump: out.jump,
            gravity: out.gravity,
        })
    }

    /// Speed and course from this fix and the last one (a phone's
    /// position-only log), causal: the mean over the last fix interval,
    /// carried forward half an interval to this fix by the change since the
    /// previous mean (the mean is half an interval late: a turn's course
    /// lagged 0.5 s at 1 Hz and a false jump was declared entering a
    /// ramp); given while the fixes are at most [`FIX_MOTION_MAX_GAP_S`]
    /// apart; NaN otherwise. Third, the step from the last fix, for the
    /// estimator's gravity filter ([`live::FixStep`]).
    fn fix_motion(&mut self, t_s: f64, p: Position) -> (f64, f64, live::FixStep) {
        let last = self.last_fix.replace((t_s, p));
        let previous = self.last_motion.take();
        let Some((t0, p0)) = last else {
            return (f64::NAN, f64::NAN, live::FixStep::UNKNOWN);
        };
        let dt = t_s - t0;
        if !(dt > 0.0 && dt <= FIX_MOTION_MAX_GAP_S) {
            return (f64::NAN, f64::NAN, live::FixStep::UNKNOWN);
        }
        // Flat earth over one interval (metres per degree at this latitude).
        let r = 6_371_000.0f64.to_radians();
        let north = (p.lat_deg - p0.lat_deg) * r;
        let east = (p.lon_deg - p0.lon_deg) * r * p.lat_deg.to_radians().cos();
        let chord = north.hypot(east);
        let speed = chord / dt;
        let course = if speed >= calib::motion::MIN_TURN_SPEED_MPS {
            east.atan2(north).to_degrees().rem_euclid(360.0)
        } else {
            f64::NAN
        };
        // The distance: the chord when moving (shorter than the arc by
        // 0.1 % in a 200 m curve at 30 m/s); slower, the chord of the noise
        // alone is a speed (0.5 m/s at rest), so its part along the last
        // course, signed.
        let distance = if course.is_finite() {
            self.travel_deg = course;
            chord
        } else if self.travel_deg.is_finite() {
            let (s, c) = self.travel_deg.to_radians().sin_cos();
            north * c + east * s
        } else {
            chord
        };
        self.last_motion = Some((speed, course));
        let (v, c) = match previous {
            Some((v0, c0)) => {
                let turn = calib::heading::wrap_180(course - c0);
                let c = course + 0.5 * if turn.is_finite() { turn } else { 0.0 };
                (speed + 0.5 * (speed - v0), c.rem_euclid(360.0))
            }
            None => (speed, course),
        };
        let step = live::FixStep {
            dt_s: dt,
            distance_m: distance,
            climb_m: p.height_m - p0.height_m,
            course_deg: course,
        };
        (v, c, step)
    }

    /// Appends the values of [`live_columns`] for the current state.
    pub fn extend_state_columns(&self, row: &LiveRow, out: &mut Vec<f64>) {
        out.push(f64::from(row.state as u8));
        out.push(f64::from(row.flags));
        out.extend(self.core.bias().map(F::to_f64));
        out.extend((0..self.core.param_count()).map(|k| self.core.sigma(k).to_f64()));
    }

    /// The latest calibration as a params file (`method` `online`), with the
    /// model, the mounting, the parameters' sigmas and the jumps seen.
    pub fn params(&self, unit: MagUnit, reference: logio::Reference) -> Params {
        let c = &self.core;
        let calibration = calib::Calibration {
            bias: c.bias().map(F::to_f64),
            soft_iron: c.soft_iron().map(|r| r.map(F::to_f64)),
        };
        let mut params = Params::new(calibration, unit, "online", reference);
        params.model = Some(match c.config().model {
            live::Model::Bias => calib::batch::Model::Bias,
            live::Model::Diag => calib::batch::Model::Diag,
            live::Model::Sym => calib::batch::Model::Sym,
        });
        let r = c.sensor_to_vehicle().map(|r| r.map(F::to_f64));
        if r != [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] {
            let m = nalgebra::Matrix3::from_fn(|i, j| r[i][j]);
            let (roll, pitch, yaw) = nalgebra::Rotation3::from_matrix_unchecked(m).euler_angles();
            let mounting = calib::batch::Mounting {
                sensor_to_vehicle: r,
                roll_pitch_yaw_deg: [roll, pitch, yaw].map(f64::to_degrees),
            };
            params.mounting = Some(mounting);
        }
        let sigma: serde_json::Map<String, serde_json::Value> = (0..c.param_count())
            .map(|k| {
                let s = c.sigma(k).to_f64();
                (
                    c.param_name(k).to_string(),
                    json!(s.is_finite().then_some(s)),
                )
            })
            .collect();
        params.extra.insert("param_sigma".into(), sigma.into());
        params.extra.insert("online_rows".into(), json!(c.rows()));
        params.extra.insert("online_jumps".into(), json!(c.jumps()));
        params
    }
}

/// Rows of a stream as batch [`crate::Samples`] (what the warm-up fits,
/// and what a test compares the online parameters on): a stream without GPS
/// speed and course gets them from its smoothed fixes
/// ([`crate::Samples::derive_motion`]).
///
/// ```
/// use engine::live::{samples_of, LiveSample};
/// let rows: Vec<LiveSample> = (0..10).map(|k| LiveSample::new(k as f64, [0.5, 0.0, 0.0])).collect();
/// let samples = samples_of("stream", logio::MagUnit::Gauss, None, &rows)?;
/// assert_eq!(samples.len(), 10);
/// # Ok::<(), engine::EngineError>(())
/// ```
pub fn samples_of(
    name: &str,
    unit: MagUnit,
    unix_s0: Option<f64>,
    rows: &[LiveSample],
) -> Result<crate::Samples, EngineError> {
    let col = |f: &dyn Fn(&LiveSample) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
    let fix =
        |f: &dyn Fn(&Position) -> f64| col(&|s: &LiveSample| s.fix.as_ref().map_or(f64::NAN, f));
    let mut samples = crate::Samples::new(
        name.to_string(),
        unit,
        col(&|s| s.t_s),
        rows.iter().map(|s| s.mag).collect(),
    )?;
    // A log without the GPS columns (a phone's positions) keeps them
    // absent, so that they are derived from the smoothed fixes.
    if rows.iter().any(|s| s.speed_mps.is_finite()) {
        samples = samples.with_speed_mps(&col(&|s| s.speed_mps))?;
    }
    if rows.iter().any(|s| s.course_deg.is_finite()) {
        samples = samples.with_course_deg(&col(&|s| s.course_deg))?;
    }
    if rows.iter().any(|s| s.accel.is_some()) {
        let accel: Vec<[f64; 3]> = rows
            .iter()
            .map(|s| s.accel.unwrap_or([f64::NAN; 3]))
            .collect();
        samples = samples.with_accel(&accel)?;
    }
    if let Some(u) = unix_s0 {
        samples = samples.with_start_unix_s(u);
    }
    samples = samples.with_positions(
        &fix(&|p| p.lat_deg),
        &fix(&|p| p.lon_deg),
        &fix(&|p| p.height_m),
    )?;
    samples.derive_motion();
    Ok(samples)
}

/// The estimator's seed from saved parameters: their calibration, mounting
/// and sigmas (`param_sigma`; a missing sigma gets the cold start's).
///
/// ```
/// let params = logio::Params::new(calib::Calibration::IDENTITY, logio::MagUnit::Gauss, "batch", logio::Reference::Igrf14);
/// let seed = engine::live::seed_from_params(&params);
/// assert!(seed.bias_sigma[0].is_nan());
/// ```
pub fn seed_from_params(params: &Params) -> live::Seed {
    let mut seed = live::Seed {
        bias: params.calibration.bias,
        soft_iron: params.calibration.soft_iron,
        ..live::Seed::COLD
    };
    if let Some(m) = &params.mounting {
        seed.sensor_to_vehicle = m.sensor_to_vehicle;
    }
    if let Some(s) = params.extra.get("param_sigma").and_then(|v| v.as_object()) {
        let get = |k: &str| {
            s.get(k)
                .and_then(serde_json::Value::as_f64)
                .unwrap_or(f64::NAN)
        };
        seed.bias_sigma = ["bx", "by", "bz"].map(get);
        let w: Vec<f64> = ["w11", "w22", "w33", "w12", "w13", "w23"]
            .iter()
            .map(|k| get(k))
            .filter(|v| v.is_finite())
            .collect();
        if !w.is_empty() {
            seed.soft_iron_sigma = w.iter().cloned().fold(0.0, f64::max);
        }
    }
    seed
}
