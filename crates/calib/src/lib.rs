//! Magnetometer calibration: the paper's per-sample PSO, the well-posed fits,
//! metrics, the verdict and heading.
//!
//! The methods: [`per_sample`] (the paper's), [`batch`] (one calibration for
//! the log; it also holds the fit vocabulary the others share), [`window`],
//! [`vector`] (with the mounting), [`ellipsoid`], and [`auto`], which picks
//! one. Around them: [`reference`](mod@reference) (the model field per sample), [`lm`] (the
//! solver), [`motion`] (vehicle acceleration from GPS), [`metrics`],
//! [`quality`] (the verdict) and [`heading`]. The calibration itself,
//! `m_cal = W (m - b)`, is [`magtypes::Calibration`], re-exported here.

pub mod auto;
pub mod batch;
pub mod ellipsoid;
pub mod error;
pub mod heading;
pub mod kinematics;
pub mod lm;
pub mod metrics;
pub mod model;
pub mod motion;
pub mod per_sample;
pub mod quality;
pub mod reference;
pub mod vector;
pub mod window;

pub use error::CalibError;
pub use model::Calibration;

/// What a calibration method sees of a log, one entry per sample (all slices
/// the same length). Units: the magnetometer's own (`mag`, `f_ref`,
/// `field_ned`), m/s^2 (`accel`), degrees, m/s, seconds.
#[derive(Debug, Clone, Copy)]
pub struct Inputs<'a> {
    /// Raw magnetometer, sensor frame.
    pub mag: &'a [[f64; 3]],
    /// Reference magnitude |me| per sample (the model's F, or the sphere radius).
    pub f_ref: &'a [f64],
    /// The model's field vector per sample in the local NED frame, when the
    /// reference is a model (None for `--reference sphere`).
    pub field_ned: Option<&'a [[f64; 3]]>,
    /// Accelerometer, sensor frame, m/s^2 including gravity (specific force).
    pub accel: Option<&'a [[f64; 3]]>,
    /// GPS course over ground, degrees from true north; NaN where absent.
    pub course_deg: Option<&'a [f64]>,
    /// GPS ground speed, m/s; NaN where absent.
    pub speed_mps: Option<&'a [f64]>,
    /// Time of each sample, seconds, increasing.
    pub t_s: &'a [f64],
}
