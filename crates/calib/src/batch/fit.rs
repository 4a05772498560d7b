//! The vocabulary every fit method shares: the result ([`Fit`]), which
//! method made it, the soft-iron [`Model`], the mounting, the window track
//! and the per-sample flags.

use serde::{Deserialize, Serialize};

use super::Held;
use crate::Calibration;

/// Sample flag: the calibrated magnitude departs from the reference by more
/// than `reject_k` robust sigmas (a disturbance); kept out of the fit.
pub const FLAG_MAGNITUDE: u8 = 1;
/// Sample flag: quasi-static, and the dip angle departs by more than
/// `reject_k` robust sigmas; kept out of the fit.
pub const FLAG_DIP: u8 = 2;
/// Sample flag (vector method): the full-vector residual departs by more than
/// `reject_k` robust sigmas.
pub const FLAG_VECTOR: u8 = 4;
/// Sample flag: a non-finite input (magnetometer or reference); not used.
pub const FLAG_SKIPPED: u8 = 8;
/// Sample flag (informational): quasi-static, so it carried a dip residual.
pub const FLAG_STATIC: u8 = 16;

pub use magtypes::Model;

/// A fit method that returns a [`Fit`]. Serialises as its CLI spelling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FitMethod {
    /// [`crate::batch::fit_batch`]: one calibration for the whole log.
    Batch,
    /// [`crate::vector::fit_vector`]: full vector with the mounting.
    Vector,
    /// [`crate::window::fit_window`]: one calibration per sliding window.
    Window,
}

impl FitMethod {
    /// The CLI spelling: `batch`, `vector` or `window`.
    ///
    /// ```
    /// assert_eq!(calib::batch::FitMethod::Window.name(), "window");
    /// ```
    pub fn name(self) -> &'static str {
        match self {
            FitMethod::Batch => "batch",
            FitMethod::Vector => "vector",
            FitMethod::Window => "window",
        }
    }
}

impl std::fmt::Display for FitMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

pub use magtypes::Mounting;

/// The window method's per-window track.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowTrack {
    /// One calibration per window, in time order.
    pub calibrations: Vec<Calibration>,
    /// Start and end time of each window, seconds.
    pub spans_s: Vec<[f64; 2]>,
    /// For each sample, the index into `calibrations` applied to it (the
    /// window whose centre is nearest).
    pub index: Vec<u32>,
}

/// The result of every fit method.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The method that made it.
    pub method: FitMethod,
    /// The soft-iron model.
    pub model: Model,
    /// The calibration (sensor frame: `m_cal = W (m - b)`). For `window`, the
    /// fit over the whole log that seeded the windows.
    pub calibration: Calibration,
    /// Final robust cost per residual (`sum rho(z) / n`, `z` in robust sigmas).
    pub cost: f64,
    /// Levenberg-Marquardt iterations, all passes together.
    pub iterations: usize,
    /// Robust sigma of `|m_cal| - F` over the samples kept, data unit.
    pub sigma_magnitude: f64,
    /// Robust sigma of the dip angle error, degrees (with an accelerometer).
    pub sigma_dip_deg: Option<f64>,
    /// Quasi-static samples that carried a dip residual.
    pub dip_samples: usize,
    /// Parameter names, in the order of `params` and `param_sigma`.
    pub param_names: Vec<&'static str>,
    /// The fitted parameters.
    pub params: Vec<f64>,
    /// One-sigma uncertainty of each parameter from the final Jacobian (huge
    /// for a direction the data leave unconstrained).
    pub param_sigma: Vec<f64>,
    /// The prior's sigma on each parameter (the weak prior on `W`, see
    /// [`crate::batch::Robust::w_prior_sigma`]); infinite where there was
    /// none. A `param_sigma` not well below it means the data did not pin
    /// the parameter: its value is the prior's (see [`Fit::observability`]).
    pub param_prior_sigma: Vec<f64>,
    /// The entries of `W` the model holds fixed instead of fitting, and why.
    pub held: Vec<Held>,
    /// How far the raw field turned along each sensor axis: the standard
    /// deviation of its x, y, z component over the mean reference magnitude
    /// (a level drive leaves the vertical axis near 0).
    pub axis_spread: [f64; 3],
    /// Mean reference magnitude of the fitted samples, data unit.
    pub mean_f_ref: f64,
    /// Per-sample bit flags (`FLAG_*`), one per input sample.
    pub flags: Vec<u8>,
    /// The mounting (vector method).
    pub mounting: Option<Mounting>,
    /// The per-window calibrations (window method).
    pub window: Option<WindowTrack>,
}

impl Fit {
    /// The calibration applied to sample `i`: the window's for `window`,
    /// else the one calibration.
    pub fn calibration_for(&self, i: usize) -> Calibration {
        match &self.window {
            Some(w) => w
                .index
                .get(i)
                .and_then(|&k| w.calibrations.get(k as usize))
                .copied()
                .unwrap_or(self.calibration),
            None => self.calibration,
        }
    }
}
