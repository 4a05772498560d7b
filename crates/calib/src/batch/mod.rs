//! `--method batch`: one calibration for the whole log.
//!
//! Minimises `sum rho(d_i)`, `d_i` the distance from raw sample `m_i` to the
//! surface `||W (m - b)|| = F_i` (see `magnitude_residual`: plain
//! `||W (m_i - b)|| - F_i` rewards shrinking `W` along the noisiest axis),
//! with `rho` robust and scaled by a robust sigma (1.4826 x MAD): Huber for
//! the first two re-weighting passes, then Cauchy (redescending) by default.
//! Samples beyond `reject_k` robust sigmas get no weight at all and
//! are flagged. With an accelerometer, quasi-static samples add the dip
//! constraint: the angle between the calibrated field and gravity must equal
//! the model's inclination. On a level vehicle this is what pins the vertical
//! axis: a magnitude-only fit leaves `W_zz (m_z - b_z)` free, and the heading
//! with it.
//!
//! The search is global first (the paper's improved PSO on a decimated
//! subset, in a box around the data), then Levenberg-Marquardt polishes it
//! with iteratively re-weighted least squares. The result must pass
//! plausibility bounds like ArduPilot's `CompassCalibrator` (diagonal 0.2 to
//! 5, off-diagonal below 1, condition number, field radius and bias size).

#![allow(
    clippy::needless_range_loop,
    clippy::too_many_arguments,
    clippy::neg_cmp_op_on_partial_ord
)]

mod fit;
mod observe;
mod plausible;
mod polish;
mod prepare;
mod robust;
mod search;

pub use fit::{
    Fit, FitMethod, Model, Mounting, WindowTrack, FLAG_DIP, FLAG_MAGNITUDE, FLAG_SKIPPED,
    FLAG_STATIC, FLAG_VECTOR,
};
pub use observe::{Determined, Held, ParamStatus};
pub use plausible::Plausibility;
pub use prepare::{quasi_static, StaticOptions, G_MPS2};
pub use robust::{robust_sigma, Loss, Robust};

pub(crate) use plausible::check_plausible;
pub(crate) use polish::{
    dip_angle, dip_target, magnitude_residual, polish, Polished, Prior, VecRef,
};
pub(crate) use prepare::{gps_rates, layout_for, to_input_flags, Data, Layout};
pub(crate) use search::global_search;

use nalgebra::Matrix3;

use crate::{CalibError, Calibration, Inputs};

/// Options of [`fit_batch`].
#[derive(Debug, Clone, PartialEq)]
pub struct BatchOptions {
    /// The soft-iron model (default diag, as the paper).
    pub model: Model,
    /// Seed of the global search.
    pub seed: u64,
    /// Add the dip constraint when there is an accelerometer.
    pub use_dip: bool,
    /// Quasi-static detection for the dip constraint.
    pub statics: StaticOptions,
    /// Robust loss.
    pub robust: Robust,
    /// Plausibility bounds.
    pub bounds: Plausibility,
    /// Samples in the decimated subset the PSO evaluates.
    pub pso_samples: usize,
    /// PSO settings: the paper's improved rule with a larger swarm and more
    /// iterations than the per-sample method, since this is a global search
    /// over the whole box.
    pub pso: swarm::Settings,
    /// For `Model::Bias`: also fit an isotropic scale `W = k I`. `None`: only
    /// when there is no model vector (`--reference sphere`, where the radius
    /// is not known in advance).
    pub iso_scale: Option<bool>,
}

impl Default for BatchOptions {
    fn default() -> Self {
        let pso = swarm::Settings {
            particles: 40,
            max_iterations: 250,
            stall: None,
            target_fitness: None,
            ..swarm::Settings::paper_improved()
        };
        BatchOptions {
            model: Model::Diag,
            seed: 1,
            use_dip: true,
            statics: StaticOptions::default(),
            robust: Robust::default(),
            bounds: Plausibility::default(),
            pso_samples: 600,
            pso,
            iso_scale: None,
        }
    }
}

/// Fits one calibration to the whole log (see the module doc).
///
/// ```
/// use calib::batch::{fit_batch, BatchOptions, Model};
/// // A sensor turned through many orientations; truth b = (0.1, -0.05, 0.02), W = I.
/// let mut mag = vec![];
/// for i in 0..400 {
///     let (a, e) = (i as f64 * 0.37, ((i * 7 % 400) as f64 / 400.0 - 0.5) * 3.0);
///     let me = [0.54 * e.cos() * a.cos(), 0.54 * e.cos() * a.sin(), 0.54 * e.sin()];
///     mag.push([me[0] + 0.1, me[1] - 0.05, me[2] + 0.02]);
/// }
/// let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.02).collect();
/// let inputs = calib::Inputs { mag: &mag, f_ref: &[0.54; 400], field_ned: None, accel: None,
///     course_deg: None, speed_mps: None, t_s: &t };
/// let fit = fit_batch(&inputs, &BatchOptions { model: Model::Bias, iso_scale: Some(false), ..Default::default() }).unwrap();
/// assert!((fit.calibration.bias[0] - 0.1).abs() < 1e-6);
/// ```
pub fn fit_batch(inputs: &Inputs, opts: &BatchOptions) -> Result<Fit, CalibError> {
    let data = Data::prepare(inputs, opts.use_dip, &opts.statics)?;
    let layout = layout_for(&data, opts.model, opts.iso_scale);
    let x0 = global_search(&data, layout, opts)?;
    fit_from(&data, layout, x0, opts)
}

/// Polishes `x0` on all samples and packages the result.
pub(crate) fn fit_from(
    data: &Data,
    layout: Layout,
    x0: Vec<f64>,
    opts: &BatchOptions,
) -> Result<Fit, CalibError> {
    let active: Vec<usize> = (0..data.m.len()).collect();
    let pol = polish(
        data,
        layout,
        x0,
        &active,
        &[],
        Matrix3::identity(),
        None,
        &opts.robust,
    )?;
    let calibration = layout.calibration(&pol.x);
    check_plausible(FitMethod::Batch, &calibration, data, &opts.bounds)?;
    Ok(package(FitMethod::Batch, data, layout, pol, calibration))
}

pub(crate) fn package(
    method: FitMethod,
    data: &Data,
    layout: Layout,
    pol: Polished,
    calibration: Calibration,
) -> Fit {
    Fit {
        method,
        model: layout.model,
        calibration,
        cost: pol.cost,
        iterations: pol.iterations,
        sigma_magnitude: pol.sigma_mag,
        sigma_dip_deg: pol.sigma_dip.map(|s| s.to_degrees()),
        dip_samples: pol.dip_used,
        param_names: layout.names(),
        params: pol.x,
        param_sigma: pol.param_sigma,
        param_prior_sigma: pol.prior_sigma,
        held: observe::held(layout),
        axis_spread: observe::axis_spread(data),
        mean_f_ref: data.f_mean,
        flags: to_input_flags(data, &pol.flags),
        mounting: None,
        window: None,
    }
}
