//! The whole calibration job on typed samples: the reference along the
//! trajectory, the method choice, the fit, the per-row calibration, the
//! metrics and the verdict. The `magswarm` binary, the Python package and an
//! embedder's own program are front ends to this crate: they convert their
//! input into [`Samples`] and the results into their own output.
//!
//! The steps, each public so that a front end can report between them:
//! 1. [`Samples`]: the columns, validated once (units and frames in their docs).
//! 2. [`Reference::build`]: the model at each GPS fix, interpolated in time,
//!    or a constant radius ([`ReferenceSpec`]).
//! 3. [`fit`]: the method of [`Options`] ([`Method::Auto`] picks the best
//!    posed one for the columns given), giving [`Fitted`] and a [`Choice`];
//!    [`CalibrateSettings`] (the `calibrate` command's flags) validates
//!    into [`Options`].
//! 4. [`calibrate_rows`]: every row through one [`RowCalibrator`], with
//!    gravity smoothed from the accelerometer; the rows go to a callback a
//!    chunk at a time, the scores and the verdict come back in [`Calibrated`];
//!    [`calibrate_to_log`] also writes them beside the input's columns.
//! 5. [`Calibrated::summary`] and [`Calibrated::params`]: the summary and
//!    params files.
//!
//! [`calibrate`] runs steps 2 to 4. [`RowCalibrator`] also calibrates rows
//! one at a time with saved parameters ([`RowCalibrator::from_params`]), as
//! the streaming `apply` does; see `examples/embed.rs` for an embedder's loop.
//!
//! ```
//! use engine::{calibrate, Options, ReferenceSpec, RowCalibrator, Sample, Samples};
//! // A sensor turned by hand in a 50 uT field, with 20 uT of hard iron on x.
//! let (t, mag): (Vec<f64>, Vec<[f64; 3]>) = (0..2000).map(|k| {
//!     let (a, b) = (k as f64 * 0.05, k as f64 * 0.0017);
//!     (k as f64 * 0.02, [50.0 * a.cos() * b.sin() + 20.0, 50.0 * a.sin() * b.sin(), 50.0 * b.cos()])
//! }).unzip();
//! let samples = Samples::new("hand", logio::MagUnit::MicroTesla, t, mag)?;
//! let cal = calibrate(&samples, &ReferenceSpec::Sphere(None), &Options::new(samples.unit()), |_, _| true)?;
//! let params = cal.params(samples.unit())?;
//! assert!((params.calibration.bias[0] - 20.0).abs() < 0.1);
//! // Later, on the device: the saved parameters, one row at a time.
//! let mut rows = RowCalibrator::from_params(&params, engine::Reference::sphere(50.0));
//! let out = rows.push(&Sample::new(0.0, [70.0, 0.0, 0.0]));
//! assert!((out.m_cal[0] - 50.0).abs() < 0.5);
//! # Ok::<(), engine::EngineError>(())
//! ```

mod error;
mod fit;
pub mod live;
mod log_out;
mod reference;
mod row;
mod run;
mod samples;
mod settings;

pub use error::EngineError;
pub use fit::{
    fit, fit_rows, motion_track, units_per_gauss, Choice, Fitted, Method, Options, FIT_BLOCK_S,
    FIT_MAX_ROWS, GPS_FILL_MAX_GAP_S,
};
pub use log_out::calibrate_to_log;
pub use reference::{RefAt, Reference, ReferenceSpec};
pub use row::{output_columns, RowCalibrator, RowOut, Sample, Scores};
pub use run::{
    calibrate, calibrate_rows, constrained, thresholds, thresholds_json, verdict, Calibrated,
    RunInfo, Series, SERIES_MAX_POINTS,
};
pub use samples::{DerivedMotion, Positions, Samples};
pub use settings::{CalibrateSettings, Limits, PsoRule};
