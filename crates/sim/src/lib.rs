//! The paper's two experiments simulated with known truth: a 22 km drive
//! through Montreal on 2015-05-25 with two strongly disturbed tunnel sections
//! ([`route`]), and a hand rotation at a fixed place ([`rotation`]); and the
//! same drive as a phone in a dashboard holder records it ([`phone`]).
//!
//! # Conventions
//! - Sensor frame = vehicle body frame: **x forward, y right, z down**. The
//!   attitude is the aerospace yaw-pitch-roll sequence; yaw is the heading,
//!   clockwise from north; positive pitch raises the nose; positive roll
//!   lowers the right side. For [`phone`] the sensor frame is the phone's,
//!   turned by the mount ([`Mount`]) from the vehicle's; the attitude and
//!   heading columns are the vehicle's.
//! - The accelerometer reads the **specific force** `f = a - g` (m/s^2) in
//!   the sensor frame: at rest and level it reads `(0, 0, -9.81)`.
//! - The magnetometer (gauss) is `m = S (me + d) + b + n`, quantised to the
//!   ADC step and clipped to +-1.3 G: `me` the undistorted Earth field
//!   (IGRF-14) in the sensor frame, `d` the tunnel disturbance (zero outside
//!   sections), `S` soft iron, scale and misalignment, `b` hard iron,
//!   `n` white noise. The calibration that undoes it is
//!   `m_cal = W (m - b)` with `W = S^-1` ([`Truth::calibration`]).
//! - `true_heading_deg` is the TRUE heading (from geographic north);
//!   `true_mag_heading_deg` is from magnetic north (true minus the model's
//!   declination).
//! - Same seed, same bytes: the generator is built in (xoshiro256**), all
//!   transcendental functions come from `libm`, nothing is parallel.
//!
//! # The log (gauss, m/s^2, degrees; one row per 50 Hz sample)
//! | column | meaning |
//! |---|---|
//! | `utc`, `t_s` | RFC 3339 time with milliseconds; seconds since the first row |
//! | `mx, my, mz` | raw magnetometer (quantised, clipped) |
//! | `lat_deg, lon_deg, height_m` | GPS fix (with its error) on fix rows only, empty between: route 5 Hz and none in the tunnel; rotation every row (the fixed place) |
//! | `ax, ay, az` | accelerometer, specific force |
//! | `speed_mps, course_deg` | on fix rows; course empty below 1 m/s |
//! | `section` | `1`, `2` (route, the disturbed tunnel stretches; other rows empty); `flat`, `tumble` (rotation, every row) |
//! | `true_mx, true_my, true_mz` | undistorted model field, sensor frame, no sensor error |
//! | `true_heading_deg`, `true_mag_heading_deg` | yaw from true and from magnetic north |
//! | `true_roll_deg, true_pitch_deg` | attitude |
//! | `true_f` | model F (`= |true_m|`) |
//! | `dist_mx, dist_my, dist_mz` | the disturbance `d`, sensor frame (zero outside sections) |
//!
//! The model field is IGRF-14 at the true position, evaluated once a second
//! and interpolated linearly between.
//!
//! The phone's log ([`PHONE_COLUMNS`]) is in microtesla: no `speed_mps` or
//! `course_deg` (its GPS gives position only, at 1 Hz), the vehicle's
//! attitude and heading in the `true_` columns, and `true_speed_mps`, the
//! vehicle's ground speed. The truth adds the mount and the accelerometer bias.
//!
//! ```
//! let sim = sim::rotation(7)?;
//! let mut csv = Vec::new();
//! sim.write_csv(&mut csv)?;
//! assert_eq!(sim.truth.samples, sim.rows.len());
//! // the true calibration undoes the sensor errors, down to the noise
//! let row = &sim.rows[0];
//! let cal = sim.truth.calibration().apply(row.mag_gauss);
//! assert!((cal[2] - row.true_mag_gauss[2]).abs() < 0.03);
//! # Ok::<(), sim::SimError>(())
//! ```

mod field;
mod linalg;
mod phone;
mod rng;
mod rotation;
mod route;
mod sensor;
mod time;

use std::io::Write;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

pub use magtypes::{Position, STANDARD_GRAVITY_MPS2};
pub use sensor::{SensorSpec, LSM303DLHC, PHONE};

use linalg::Vec3;
use rng::{Rng, Stream};
use sensor::SensorErrors;

/// Why a simulation could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The field model refused a point of the path (a bug in the path).
    #[error("field model: {0}")]
    Field(#[from] geomag::GeomagError),
    /// The CSV writer failed (disk full, closed pipe...).
    #[error("cannot write the simulated log: {0}")]
    Csv(#[from] csv::Error),
    /// The JSON writer failed.
    #[error("cannot write the truth json: {0}")]
    Json(#[from] serde_json::Error),
    /// A test name other than `route`, `rotation` or `phone`.
    #[error("unknown test {0:?}: use `route`, `rotation` or `phone`")]
    UnknownTest(String),
    /// [`Options::errors`] with a singular or non-finite `W`.
    #[error("the given sensor errors' soft-iron matrix W is singular or not finite")]
    SingularErrors,
    /// [`Options::rate_hz`] that is not a divisor of the sensor's rate and
    /// a multiple of the GPS rate.
    #[error("rate {rate_hz} Hz: give a divisor of the sensor's {sensor_hz} Hz that is a multiple of the GPS's {gps_hz} Hz (e.g. {gps_hz} or 10)")]
    BadRate {
        /// The rate asked for.
        rate_hz: f64,
        /// The sensor's rate.
        sensor_hz: f64,
        /// The GPS fix rate.
        gps_hz: f64,
    },
    /// [`Options::hard_iron`] not finite.
    #[error("the given hard iron {0:?} is not finite")]
    BadHardIron([f64; 3]),
}

/// Which experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Test {
    /// The 22 km drive ([`route`]).
    Route,
    /// The 360-degree flat turn and free rotation ([`rotation`]).
    Rotation,
    /// The route's drive recorded by a phone in a dashboard holder ([`phone`]).
    Phone,
}

impl Test {
    /// `route`, `rotation` or `phone`.
    pub fn name(self) -> &'static str {
        match self {
            Test::Route => "route",
            Test::Rotation => "rotation",
            Test::Phone => "phone",
        }
    }
}

impl FromStr for Test {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Test, SimError> {
        match s {
            "route" => Ok(Test::Route),
            "rotation" => Ok(Test::Rotation),
            "phone" => Ok(Test::Phone),
            other => Err(SimError::UnknownTest(other.to_string())),
        }
    }
}

/// What the GPS receiver reports on a fix row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// Reported position (with the receiver's error).
    pub position: Position,
    /// Horizontal ground speed, m/s.
    pub speed_mps: f64,
    /// Course over ground, degrees from true north; `None` when too slow
    /// for the receiver to give one (below 1 m/s).
    pub course_deg: Option<f64>,
}

/// One magnetometer sample with everything known about it.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Seconds since the first row.
    pub t_s: f64,
    /// UTC, milliseconds since 1970-01-01T00:00:00Z.
    pub unix_ms: i64,
    /// Raw magnetometer, sensor frame, gauss (quantised, clipped).
    pub mag_gauss: [f64; 3],
    /// Accelerometer, sensor frame, m/s^2 (specific force).
    pub accel_mps2: [f64; 3],
    /// The GPS fix, on fix rows only.
    pub fix: Option<Fix>,
    /// Section label (`1`, `2` on the route; `flat`, `tumble` in rotation).
    pub section: Option<&'static str>,
    /// The undistorted Earth field in the sensor frame, gauss, no sensor error.
    pub true_mag_gauss: [f64; 3],
    /// The same field in the local NED frame, gauss (the model's vector).
    pub true_field_ned_gauss: [f64; 3],
    /// The model's total intensity F here, gauss (`|true_mag_gauss|`).
    pub true_f_gauss: f64,
    /// The external disturbance in the sensor frame, gauss (zero outside sections).
    pub disturbance_gauss: [f64; 3],
    /// True heading (yaw), degrees from geographic north, [0, 360).
    pub true_heading_deg: f64,
    /// Heading from magnetic north, degrees, [0, 360).
    pub true_mag_heading_deg: f64,
    /// True roll, degrees.
    pub true_roll_deg: f64,
    /// True pitch, degrees.
    pub true_pitch_deg: f64,
    /// True ground speed, m/s.
    pub true_speed_mps: f64,
    /// True position (what the fix measures, without its error).
    pub position: Position,
    /// Some axis of the magnetometer clipped at the range.
    pub clipped: bool,
}

/// A labelled stretch and the disturbance inside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SectionTruth {
    /// The label written in the `section` column.
    pub label: String,
    /// `t_s` of the first row.
    pub start_s: f64,
    /// `t_s` just after the last row (exclusive).
    pub end_s: f64,
    /// Rows carrying the label.
    pub rows: usize,
    /// Smallest `|d|` inside, gauss.
    pub disturbance_min_gauss: f64,
    /// Largest `|d|` inside, gauss.
    pub disturbance_max_gauss: f64,
}

/// The range of the model field over the test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FieldRange {
    /// `"igrf14"`.
    pub model: String,
    /// Smallest F, gauss.
    pub f_min_gauss: f64,
    /// Largest F, gauss.
    pub f_max_gauss: f64,
    /// Smallest declination, degrees.
    pub declination_min_deg: f64,
    /// Largest declination, degrees.
    pub declination_max_deg: f64,
}

/// What `simulate --truth truth.json` writes: the true calibration and the
/// shape of the test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// Which test.
    pub test: Test,
    /// The seed.
    pub seed: u64,
    /// `"gauss"` (route, rotation) or `"uT"` (phone): the unit of the log
    /// and of `bias`; values named `_gauss` are in gauss whatever this says.
    pub unit: String,
    /// Hard-iron bias `b`, sensor frame, in `unit`.
    pub bias: [f64; 3],
    /// Row-major `W = S^-1`, so that `m_cal = W (m - bias)` (INTERFACE.md).
    pub soft_iron: [[f64; 3]; 3],
    /// Row-major forward matrix `S` of `m = S me + b`.
    pub s_matrix: [[f64; 3]; 3],
    /// The misalignment folded into `S`: rotations about x, y, z, degrees.
    pub misalignment_deg: [f64; 3],
    /// The sensor's fixed characteristics.
    pub sensor: SensorSpec,
    /// The frame convention, in words.
    pub frame: String,
    /// UTC of the first row, RFC 3339.
    pub start_utc: String,
    /// Time from the first row to the end of the last, seconds.
    pub duration_s: f64,
    /// Rows in the log.
    pub samples: usize,
    /// GPS fix rate, Hz.
    pub gps_rate_hz: f64,
    /// Distance driven, metres (0 for the rotation).
    pub distance_m: f64,
    /// The fixed place of the rotation test; the start of the route.
    pub location: Position,
    /// The model field over the test.
    pub field: FieldRange,
    /// The labelled sections.
    pub sections: Vec<SectionTruth>,
    /// Rows where some magnetometer axis clipped.
    pub clipped_samples: usize,
    /// How the sensor sits in the vehicle ([`phone`] only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mount: Option<Mount>,
    /// The accelerometer's bias, sensor frame, m/s^2 ([`phone`] only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_bias_mps2: Option<[f64; 3]>,
    /// A hard-iron jump ([`Options::jump`]): `bias` holds before it, `bias +
    /// delta_bias` from `at_s` on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jump: Option<Jump>,
}

/// How a sensor sits in the vehicle (the shared [`magtypes::Mounting`]).
pub use magtypes::Mounting as Mount;

/// What a simulation may change from the test's own sensor, for experiments
/// and for the calibration crate's tests. `Options::default()` changes
/// nothing: the same bytes as [`simulate`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Options {
    /// The magnetometer's errors, as the calibration that undoes them
    /// (`m = W^-1 me + b`, gauss), instead of the seed's draw. The truth
    /// then reports no misalignment (it is part of the given `W`).
    pub errors: Option<magtypes::Calibration>,
    /// Magnetometer white noise per axis, gauss, instead of the sensor's.
    pub noise_std_gauss: Option<f64>,
    /// How the sensor sits in the vehicle, instead of the test's own.
    pub mount: Option<Mount>,
    /// A hard-iron jump (a magnet clipped on, the phone moved in its
    /// holder): the bias changes by this from this time on.
    pub jump: Option<Jump>,
    /// The log's rate, Hz, instead of the sensor's: every k-th row of the
    /// sensor's rate is kept (a phone app's 1 or 10 Hz export). It must
    /// divide the sensor's rate and be a multiple of the GPS rate, so that
    /// every fix stays on a row.
    pub rate_hz: Option<f64>,
    /// The hard-iron bias, sensor frame, in the log's unit (gauss; uT for
    /// `phone`), instead of the seed's draw (the rest of the errors kept).
    pub hard_iron: Option<[f64; 3]>,
}

/// A step in the hard iron from `at_s` on (`simulate --jump-at-s --jump`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Jump {
    /// `t_s` of the first row with the new bias, seconds.
    pub at_s: f64,
    /// The change of the bias, sensor frame, in the log's unit (gauss, or
    /// microtesla for the phone).
    pub delta_bias: [f64; 3],
}

impl Truth {
    /// The calibration that undoes the simulated errors (`W`, `b`).
    pub fn calibration(&self) -> magtypes::Calibration {
        magtypes::Calibration {
            bias: self.bias,
            soft_iron: self.soft_iron,
        }
    }
}

/// A simulated log and its truth.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// One row per magnetometer sample, 50 Hz (or [`Options::rate_hz`]).
    pub rows: Vec<Row>,
    /// The true parameters and the shape of the test.
    pub truth: Truth,
}

/// The 22 km Montreal drive of 2015-05-25, from 14:00:00Z, about 20 minutes
/// (see the `route` module notes in the crate docs).
///
/// ```
/// let sim = sim::route(1)?;
/// assert_eq!(sim.truth.sections.len(), 2);
/// assert!((sim.truth.distance_m - 22_000.0).abs() < 2_000.0);
/// # Ok::<(), sim::SimError>(())
/// ```
pub fn route(seed: u64) -> Result<Simulation, SimError> {
    route::simulate(seed, &Options::default())
}

/// The hand rotation in Montreal on 2015-05-25 from 13:30:00Z: 3 s at rest,
/// a 360-degree turn on a flat table in 20 s, 3 s at rest (section `flat`),
/// then 120 s of free rotation about all three axes and 4 s at rest
/// (section `tumble`): 150 s, 7500 rows. Every row carries the fixed place
/// as its fix (speed 0, no course).
///
/// ```
/// let sim = sim::rotation(1)?;
/// assert_eq!(sim.rows.len(), 7500);
/// # Ok::<(), sim::SimError>(())
/// ```
pub fn rotation(seed: u64) -> Result<Simulation, SimError> {
    rotation::simulate(seed, &Options::default())
}

/// The route's drive as a phone in a dashboard holder records it (see the
/// `phone` module notes): the same drive as [`route`] for a seed, the phone
/// at a drawn mount, its raw magnetometer in microtesla with a phone's hard
/// iron, position-only GPS at 1 Hz. The log has no `speed_mps` or
/// `course_deg` and adds `true_speed_mps` ([`PHONE_COLUMNS`]).
///
/// ```
/// let sim = sim::phone(1)?;
/// assert_eq!(sim.truth.unit, "uT");
/// let mount = sim.truth.mount.unwrap();
/// assert!((-75.0..=-50.0).contains(&mount.roll_pitch_yaw_deg[1]));
/// # Ok::<(), sim::SimError>(())
/// ```
pub fn phone(seed: u64) -> Result<Simulation, SimError> {
    phone::simulate(seed, &Options::default())
}

/// Any test by name.
///
/// ```
/// let sim = sim::simulate("rotation".parse()?, 3)?;
/// assert_eq!(sim.truth.test, sim::Test::Rotation);
/// # Ok::<(), sim::SimError>(())
/// ```
pub fn simulate(test: Test, seed: u64) -> Result<Simulation, SimError> {
    simulate_with(test, seed, &Options::default())
}

/// Any test with [`Options`].
///
/// ```
/// let quiet = sim::Options { noise_std_gauss: Some(0.0), ..Default::default() };
/// let sim = sim::simulate_with(sim::Test::Rotation, 1, &quiet)?;
/// assert_eq!(sim.truth.sensor.noise_std_gauss, 0.0);
/// # Ok::<(), sim::SimError>(())
/// ```
pub fn simulate_with(test: Test, seed: u64, options: &Options) -> Result<Simulation, SimError> {
    match test {
        Test::Route => route::simulate(seed, options),
        Test::Rotation => rotation::simulate(seed, options),
        Test::Phone => phone::simulate(seed, options),
    }
}

/// The columns every log starts with: time, magnetometer, fix, accelerometer.
const HEAD_COLUMNS: [&str; 11] = [
    "utc", "t_s", "mx", "my", "mz", "lat_deg", "lon_deg", "height_m", "ax", "ay", "az",
];
/// The section label and the truth.
const TRUTH_COLUMNS: [&str; 12] = [
    "section",
    "true_mx",
    "true_my",
    "true_mz",
    "true_heading_deg",
    "true_mag_heading_deg",
    "true_roll_deg",
    "true_pitch_deg",
    "true_f",
    "dist_mx",
    "dist_my",
    "dist_mz",
];

/// The parts in order, as one array (checked at compile time).
const fn join<const N: usize>(parts: &[&[&'static str]]) -> [&'static str; N] {
    let mut out = [""; N];
    let (mut k, mut p) = (0, 0);
    while p < parts.len() {
        let mut i = 0;
        while i < parts[p].len() {
            out[k] = parts[p][i];
            k += 1;
            i += 1;
        }
        p += 1;
    }
    assert!(k == N, "the column count");
    out
}

/// The columns of the route and rotation logs, in order.
pub const COLUMNS: [&str; 25] =
    join(&[&HEAD_COLUMNS, &["speed_mps", "course_deg"], &TRUTH_COLUMNS]);

/// The columns of the [`phone`] log, in order: no GPS speed or course, and
/// the vehicle's true ground speed at the end.
pub const PHONE_COLUMNS: [&str; 24] = join(&[&HEAD_COLUMNS, &TRUTH_COLUMNS, &["true_speed_mps"]]);

/// Fixed-point text without a `-0.000` (the sign of a printed zero is noise).
fn fixed(x: f64, decimals: usize) -> String {
    let s = format!("{x:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
        _ => s,
    }
}

impl Simulation {
    /// The log's columns: [`PHONE_COLUMNS`] for the phone, else [`COLUMNS`].
    pub fn columns(&self) -> &'static [&'static str] {
        match self.truth.test {
            Test::Phone => &PHONE_COLUMNS,
            Test::Route | Test::Rotation => &COLUMNS,
        }
    }

    /// Writes the log as CSV (header first; [`Simulation::columns`]).
    /// Magnetometer and field values in the truth's unit: gauss with 7
    /// decimals for the raw readings (their step is 1/1100 G) and 9 for the
    /// truth (1e-4 nT); microtesla (the phone) with 3 and 7; positions to
    /// 1e-8 degree.
    ///
    /// ```
    /// let sim = sim::rotation(1)?;
    /// let mut out = Vec::new();
    /// sim.write_csv(&mut out)?;
    /// let text = String::from_utf8(out).unwrap();
    /// assert!(text.starts_with("utc,t_s,mx,my,mz,lat_deg"));
    /// assert_eq!(text.lines().count(), 1 + sim.rows.len());
    /// # Ok::<(), sim::SimError>(())
    /// ```
    pub fn write_csv(&self, w: impl Write) -> Result<(), SimError> {
        let mut out = csv::Writer::from_writer(w);
        let columns = self.columns();
        out.write_record(columns)?;
        let phone = self.truth.test == Test::Phone;
        let (k, raw, exact) = if phone { (100.0, 3, 7) } else { (1.0, 7, 9) };
        let mut rec: Vec<String> = Vec::with_capacity(columns.len());
        for r in &self.rows {
            rec.clear();
            rec.push(time::rfc3339_ms(r.unix_ms));
            rec.push(fixed(r.t_s, 2));
            rec.extend(r.mag_gauss.iter().map(|&v| fixed(k * v, raw)));
            match &r.fix {
                Some(f) => {
                    rec.push(fixed(f.position.lat_deg, 8));
                    rec.push(fixed(f.position.lon_deg, 8));
                    rec.push(fixed(f.position.height_m, 3));
                }
                None => rec.extend(std::iter::repeat_n(String::new(), 3)),
            }
            rec.extend(r.accel_mps2.iter().map(|&v| fixed(v, 5)));
            match &r.fix {
                _ if phone => {}
                Some(f) => {
                    rec.push(fixed(f.speed_mps, 3));
                    rec.push(f.course_deg.map(|c| fixed(c, 3)).unwrap_or_default());
                }
                None => rec.extend(std::iter::repeat_n(String::new(), 2)),
            }
            rec.push(r.section.unwrap_or("").to_string());
            rec.extend(r.true_mag_gauss.iter().map(|&v| fixed(k * v, exact)));
            rec.push(fixed(r.true_heading_deg, 4));
            rec.push(fixed(r.true_mag_heading_deg, 4));
            rec.push(fixed(r.true_roll_deg, 4));
            rec.push(fixed(r.true_pitch_deg, 4));
            rec.push(fixed(k * r.true_f_gauss, exact));
            rec.extend(r.disturbance_gauss.iter().map(|&v| fixed(k * v, exact)));
            if phone {
                rec.push(fixed(r.true_speed_mps, 3));
            }
            out.write_record(&rec)?;
        }
        out.flush().map_err(csv::Error::from)?;
        Ok(())
    }

    /// Writes the [`Truth`] as pretty JSON.
    ///
    /// ```
    /// let sim = sim::rotation(1)?;
    /// let mut out = Vec::new();
    /// sim.write_truth(&mut out)?;
    /// let back: sim::Truth = serde_json::from_slice(&out).unwrap();
    /// assert_eq!(back, sim.truth);
    /// # Ok::<(), sim::SimError>(())
    /// ```
    pub fn write_truth(&self, w: impl Write) -> Result<(), SimError> {
        serde_json::to_writer_pretty(w, &self.truth)?;
        Ok(())
    }
}

/// What a test's motion gives for one row, before the sensor sees it.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub position: Position,
    /// The vehicle's roll, pitch, yaw, radians.
    pub attitude: [f64; 3],
    /// Ground speed, m/s.
    pub speed_mps: f64,
    /// Specific force, NED, m/s^2.
    pub specific_force_ned: Vec3,
    /// Accelerometer noise (sensor plus vibration), m/s^2.
    pub accel_noise_std_mps2: f64,
    /// External disturbance, NED, gauss.
    pub disturbance_ned: Vec3,
    pub section: Option<&'static str>,
    pub fix: Option<Fix>,
}

/// A test's motion, ready for the sensor.
pub(crate) struct Scenario {
    pub test: Test,
    pub seed: u64,
    pub start_unix_ms: i64,
    pub states: Vec<State>,
    pub gps_rate_hz: f64,
    pub distance_m: f64,
    pub location: Position,
    /// Section labels in order of appearance.
    pub labels: Vec<&'static str>,
    /// The sensor and how it sits in the vehicle.
    pub device: Device,
}

/// The unit a test's log and truth are written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Unit {
    Gauss,
    Microtesla,
}

/// A sensor with the errors of a seed, at its mount.
pub(crate) struct Device {
    pub spec: SensorSpec,
    pub errors: SensorErrors,
    pub accel_bias_mps2: Vec3,
    /// None: the sensor frame is the vehicle's.
    pub mount: Option<Mount>,
    pub unit: Unit,
}

impl Device {
    /// The paper's LSM303DLHC, fixed to the vehicle, logging in gauss.
    pub(crate) fn lsm303dlhc(seed: u64) -> Device {
        Device {
            spec: LSM303DLHC,
            errors: SensorErrors::draw(&mut Rng::new(seed, Stream::Sensor)),
            accel_bias_mps2: [0.0; 3],
            mount: None,
            unit: Unit::Gauss,
        }
    }
}

/// Model field at one-second knots.
const FIELD_KNOT_ROWS: usize = 50;

fn wrap_360(deg: f64) -> f64 {
    let w = deg.rem_euclid(360.0);
    if w >= 360.0 {
        0.0
    } else {
        w
    }
}

/// Puts the sensor on a motion: field, errors, noise, ADC; then the truth.
pub(crate) fn assemble(sc: Scenario, options: &Options) -> Result<Simulation, SimError> {
    let Device {
        mut spec,
        mut errors,
        accel_bias_mps2,
        mut mount,
        unit,
    } = sc.device;
    if let Some(c) = &options.errors {
        errors = SensorErrors::given(c).ok_or(SimError::SingularErrors)?;
    }
    if let Some(noise) = options.noise_std_gauss {
        spec.noise_std_gauss = noise;
    }
    if options.mount.is_some() {
        mount = options.mount;
    }
    let (unit_name, units_per_gauss) = match unit {
        Unit::Gauss => ("gauss", 1.0),
        Unit::Microtesla => ("uT", 100.0),
    };
    if let Some(b) = options.hard_iron {
        if !b.iter().all(|v| v.is_finite()) {
            return Err(SimError::BadHardIron(b));
        }
        errors.bias = b.map(|v| v / units_per_gauss);
    }
    let keep_every = match options.rate_hz {
        None => 1,
        Some(rate_hz) => {
            let k = spec.rate_hz / rate_hz;
            let per_fix = rate_hz / sc.gps_rate_hz;
            let whole = |x: f64| x.is_finite() && x >= 1.0 && (x - x.round()).abs() < 1e-9;
            if !(whole(k) && whole(per_fix)) {
                return Err(SimError::BadRate {
                    rate_hz,
                    sensor_hz: spec.rate_hz,
                    gps_hz: sc.gps_rate_hz,
                });
            }
            k.round() as usize
        }
    };
    let jumped = options.jump.map(|j| {
        let mut e = errors;
        e.bias = std::array::from_fn(|k| e.bias[k] + j.delta_bias[k] / units_per_gauss);
        (j.at_s, e)
    });
    let dt_ms = (1000.0 / spec.rate_hz) as i64;
    let mut mag_rng = Rng::new(sc.seed, Stream::MagNoise);
    let mut acc_rng = Rng::new(sc.seed, Stream::AccelNoise);
    let unix: Vec<i64> = (0..sc.states.len())
        .map(|i| sc.start_unix_ms + i as i64 * dt_ms)
        .collect();
    let positions: Vec<Position> = sc.states.iter().map(|s| s.position).collect();
    let model = geomag::Model::igrf14();
    let field_ned = field::along_rows(&model, &positions, &unix, FIELD_KNOT_ROWS)?;

    let mut rows = Vec::with_capacity(sc.states.len());
    let (mut f_min, mut f_max) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut d_min, mut d_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for (i, (st, f_ned)) in sc.states.iter().zip(&field_ned).enumerate() {
        let [roll, pitch, yaw] = st.attitude;
        let c_nv = linalg::body_to_ned(roll, pitch, yaw);
        // Sensor to NED: through the mount when the sensor is not the vehicle.
        let c_nb = match &mount {
            Some(m) => linalg::mul_mm(&c_nv, &m.sensor_to_vehicle),
            None => c_nv,
        };
        let true_b = linalg::mul_mtv(&c_nb, *f_ned);
        let dist_b = linalg::mul_mtv(&c_nb, st.disturbance_ned);
        let t_s = i as f64 / spec.rate_hz;
        let errors_now = match &jumped {
            Some((at_s, e)) if t_s >= *at_s => e,
            _ => &errors,
        };
        let (mag, clipped) =
            spec.magnetometer(errors_now, linalg::add(true_b, dist_b), &mut mag_rng);
        let f_sensor = linalg::mul_mtv(&c_nb, st.specific_force_ned);
        let accel = spec.accelerometer(
            linalg::add(f_sensor, accel_bias_mps2),
            st.accel_noise_std_mps2,
            &mut acc_rng,
        );
        let f = linalg::norm(*f_ned);
        let decl_deg = libm::atan2(f_ned[1], f_ned[0]).to_degrees();
        f_min = f_min.min(f);
        f_max = f_max.max(f);
        d_min = d_min.min(decl_deg);
        d_max = d_max.max(decl_deg);
        rows.push(Row {
            t_s,
            unix_ms: unix[i],
            mag_gauss: mag,
            accel_mps2: accel,
            fix: st.fix,
            section: st.section,
            true_mag_gauss: true_b,
            true_field_ned_gauss: *f_ned,
            true_f_gauss: f,
            disturbance_gauss: dist_b,
            true_heading_deg: wrap_360(yaw.to_degrees()),
            true_mag_heading_deg: wrap_360(yaw.to_degrees() - decl_deg),
            true_roll_deg: roll.to_degrees(),
            true_pitch_deg: pitch.to_degrees(),
            true_speed_mps: st.speed_mps,
            position: st.position,
            clipped,
        });
    }

    if keep_every > 1 {
        rows = rows.into_iter().step_by(keep_every).collect();
        spec.rate_hz /= keep_every as f64;
    }
    let dt = 1.0 / spec.rate_hz;
    let sections = sc
        .labels
        .iter()
        .map(|&label| {
            let inside: Vec<&Row> = rows.iter().filter(|r| r.section == Some(label)).collect();
            let mags = inside.iter().map(|r| linalg::norm(r.disturbance_gauss));
            SectionTruth {
                label: label.to_string(),
                start_s: inside.first().map_or(0.0, |r| r.t_s),
                end_s: inside.last().map_or(0.0, |r| r.t_s + dt),
                rows: inside.len(),
                disturbance_min_gauss: if inside.is_empty() {
                    0.0
                } else {
                    mags.clone().fold(f64::INFINITY, f64::min)
                },
                disturbance_max_gauss: mags.fold(0.0, f64::max),
            }
        })
        .collect();

    let frame = match mount {
        None => {
            "sensor frame = body frame: x forward, y right, z down; \
                 accelerometer reads specific force (az = -9.81 m/s^2 at rest, level)"
        }
        Some(_) => {
            "sensor frame = the phone's, turned from the vehicle frame (x forward, \
                    y right, z down) by the mount: v_vehicle = sensor_to_vehicle v_sensor; \
                    accelerometer reads specific force (|a| = 9.81 m/s^2 at rest); \
                    true_heading_deg, true_roll_deg, true_pitch_deg are the vehicle's"
        }
    };
    let truth = Truth {
        test: sc.test,
        seed: sc.seed,
        unit: unit_name.to_string(),
        bias: errors.bias.map(|b| b * units_per_gauss),
        soft_iron: errors.w,
        s_matrix: errors.s,
        misalignment_deg: errors.misalignment_deg,
        sensor: spec,
        frame: frame.to_string(),
        start_utc: time::rfc3339_ms(sc.start_unix_ms),
        duration_s: rows.len() as f64 / spec.rate_hz,
        samples: rows.len(),
        gps_rate_hz: sc.gps_rate_hz,
        distance_m: sc.distance_m,
        location: sc.location,
        field: FieldRange {
            model: model.name().to_string(),
            f_min_gauss: f_min,
            f_max_gauss: f_max,
            declination_min_deg: d_min,
            declination_max_deg: d_max,
        },
        sections,
        clipped_samples: rows.iter().filter(|r| r.clipped).count(),
        mount,
        accel_bias_mps2: mount.map(|_| accel_bias_mps2),
        jump: options.jump,
    };
    Ok(Simulation { rows, truth })
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops over the three axes
mod tests {
    use super::*;

    #[test]
    fn fixed_drops_the_sign_of_zero() {
        assert_eq!(fixed(-0.000_000_01, 7), "0.0000000");
        assert_eq!(fixed(-0.5, 2), "-0.50");
        assert_eq!(fixed(1.0 / 3.0, 3), "0.333");
    }

    #[test]
    fn test_names_round_trip() {
        for t in [Test::Route, Test::Rotation] {
            assert_eq!(t.name().parse::<Test>().unwrap(), t);
        }
        assert!(matches!(
            "spin".parse::<Test>(),
            Err(SimError::UnknownTest(_))
        ));
    }

    #[test]
    fn wrap_360_stays_in_range() {
        assert_eq!(wrap_360(-1e-17), 0.0);
        assert_eq!(wrap_360(360.0), 0.0);
        assert_eq!(wrap_360(-90.0), 270.0);
    }
}
