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

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::lm::{self, Problem};
use crate::{CalibError, Calibration, Inputs};

/// Standard gravity, m/s^2.
pub const G_MPS2: f64 = 9.80665;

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

/// The soft-iron model fitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// Bias only (`W = I`; with a sphere reference, `W = k I`).
    Bias,
    /// Bias and a diagonal `W` (the paper's model): six parameters.
    #[default]
    Diag,
    /// Bias and a symmetric `W`: nine parameters.
    Sym,
}

impl Model {
    /// The CLI spelling: `bias`, `diag` or `sym`.
    pub fn name(self) -> &'static str {
        match self {
            Model::Bias => "bias",
            Model::Diag => "diag",
            Model::Sym => "sym",
        }
    }
}

impl std::str::FromStr for Model {
    type Err = CalibError;
    fn from_str(s: &str) -> Result<Self, CalibError> {
        match s {
            "bias" => Ok(Model::Bias),
            "diag" => Ok(Model::Diag),
            "sym" => Ok(Model::Sym),
            _ => Err(CalibError::FitFailed {
                method: "batch",
                why: format!("unknown --model {s:?}: use bias, diag or sym"),
            }),
        }
    }
}

/// When a sample counts as quasi-static (its accelerometer then measures
/// gravity alone, so the dip constraint holds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticOptions {
    /// `| |a| - g |` at most this, m/s^2.
    pub magnitude_tol_mps2: f64,
    /// Every sample within `half_window_s` within this of the sample, m/s^2.
    pub deviation_tol_mps2: f64,
    /// Half width of the window for the deviation and GPS rates, seconds.
    pub half_window_s: f64,
    /// With GPS speed and course: lateral (speed x course rate) and
    /// longitudinal (speed rate) acceleration each at most this, m/s^2.
    /// A car turning at 15 deg/s at 15 m/s pulls 4 m/s^2: 20 degrees of
    /// apparent tilt, which `|a| ~ g` alone would not catch.
    pub vehicle_accel_tol_mps2: f64,
}

impl Default for StaticOptions {
    fn default() -> Self {
        StaticOptions {
            magnitude_tol_mps2: 0.3,
            deviation_tol_mps2: 0.4,
            half_window_s: 0.25,
            vehicle_accel_tol_mps2: 0.05,
        }
    }
}

/// Plausibility bounds on a fitted calibration (ArduPilot's
/// `CompassCalibrator` uses the same kind of limits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plausibility {
    /// Smallest allowed diagonal of `W`.
    pub diag_min: f64,
    /// Largest allowed diagonal of `W`.
    pub diag_max: f64,
    /// Largest allowed `|W_jk|`, `j != k`.
    pub offdiag_max: f64,
    /// Largest allowed condition number of `W`.
    pub cond_max: f64,
    /// Largest allowed `|b|`, in multiples of the mean reference magnitude.
    pub bias_max_f: f64,
    /// The raw data's fitted radius (`F / mean scale of W`) over the reference
    /// must lie in `[1 / radius_ratio_max, radius_ratio_max]`.
    pub radius_ratio_max: f64,
}

impl Default for Plausibility {
    fn default() -> Self {
        Plausibility {
            diag_min: 0.2,
            diag_max: 5.0,
            offdiag_max: 1.0,
            cond_max: 10.0,
            bias_max_f: 4.0,
            radius_ratio_max: 5.0,
        }
    }
}

/// The robust loss `rho(z)`, `z` in robust sigmas.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Loss {
    /// Huber: quadratic to `k`, then linear. Every outlier still pulls with
    /// a constant force, so a long distortion section still drags a weakly
    /// determined direction (on a level drive, `W_zz` against `b_z`).
    Huber,
    /// Cauchy (Lorentzian): `k^2/2 ln(1 + (z/k)^2)`, redescending: a sample
    /// 40 sigmas out pulls 20 times less than Huber's. The default.
    #[default]
    Cauchy,
}

/// Robust re-weighting shared by every method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robust {
    /// The loss.
    pub loss: Loss,
    /// Loss scale in robust sigmas (Huber 1.345 and Cauchy 2.385 give 95%
    /// efficiency on clean Gaussian noise; `Robust::default()` sets the
    /// Cauchy one).
    pub huber_k: f64,
    /// Samples beyond this many robust sigmas get zero weight and a flag.
    pub reject_k: f64,
    /// Maximum re-weighting passes.
    pub passes: usize,
    /// Sigma of the weak prior that keeps each entry of `W` near its nominal
    /// value (1 on the diagonal, 0 off it), relative: it only decides what
    /// the data leave free, such as `W_zz` against `b_z` on a level log.
    /// Infinity turns it off.
    pub w_prior_sigma: f64,
}

impl Default for Robust {
    fn default() -> Self {
        Robust {
            loss: Loss::Cauchy,
            huber_k: 2.385,
            reject_k: 6.0,
            passes: 8,
            w_prior_sigma: 0.25,
        }
    }
}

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

/// The sensor's mounting found by the vector method.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mounting {
    /// Row-major rotation taking sensor-frame vectors to the vehicle frame
    /// (x forward, y right, z down).
    pub sensor_to_vehicle: [[f64; 3]; 3],
    /// The same as ZYX Euler angles (roll, pitch, yaw), degrees.
    pub roll_pitch_yaw_deg: [f64; 3],
}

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
    /// `batch`, `vector` or `window`.
    pub method: &'static str,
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

// ---------------------------------------------------------------------------
// Shared machinery (used by vector and window too).

/// The finite samples of a log, prepared once.
pub(crate) struct Data {
    /// Number of input samples.
    pub n_in: usize,
    /// Input index of each prepared sample.
    pub idx: Vec<usize>,
    pub m: Vec<Vector3<f64>>,
    pub f: Vec<f64>,
    /// Unit "down" in the sensor frame, for quasi-static samples.
    pub down: Vec<Option<Vector3<f64>>>,
    /// Inclination of the model field (radians), when there is a model vector.
    pub inc: Option<Vec<f64>>,
    pub f_mean: f64,
    pub t: Vec<f64>,
}

pub(crate) fn check_lengths(inputs: &Inputs) -> Result<(), CalibError> {
    let n = inputs.mag.len();
    let check = |what: &'static str, got: usize| {
        if got == n {
            Ok(())
        } else {
            Err(CalibError::LengthMismatch {
                what,
                expected: n,
                got,
            })
        }
    };
    check("f_ref", inputs.f_ref.len())?;
    check("t_s", inputs.t_s.len())?;
    if let Some(v) = inputs.field_ned {
        check("field_ned", v.len())?;
    }
    if let Some(v) = inputs.accel {
        check("accel", v.len())?;
    }
    if let Some(v) = inputs.course_deg {
        check("course_deg", v.len())?;
    }
    if let Some(v) = inputs.speed_mps {
        check("speed_mps", v.len())?;
    }
    Ok(())
}

/// Index range `[lo, hi]` of samples within `h` seconds of `t[i]`, for each i.
fn windows(t: &[f64], h: f64) -> Vec<(usize, usize)> {
    let mut out = Vec::with_capacity(t.len());
    let (mut lo, mut hi) = (0, 0);
    for i in 0..t.len() {
        while lo < i && t[lo] < t[i] - h {
            lo += 1;
        }
        if hi < i {
            hi = i;
        }
        while hi + 1 < t.len() && t[hi + 1] <= t[i] + h {
            hi += 1;
        }
        out.push((lo, hi));
    }
    out
}

fn wrap_deg(d: f64) -> f64 {
    (d + 180.0).rem_euclid(360.0) - 180.0
}

/// GPS kinematics per sample: course rate (deg/s) and speed rate (m/s^2) by
/// central differences over `half_window_s`; NaN where not available.
pub(crate) fn gps_rates(inputs: &Inputs, half_window_s: f64) -> Option<(Vec<f64>, Vec<f64>)> {
    let course = inputs.course_deg?;
    let speed = inputs.speed_mps?;
    let w = windows(inputs.t_s, half_window_s);
    let mut course_rate = vec![f64::NAN; course.len()];
    let mut speed_rate = vec![f64::NAN; course.len()];
    for (i, &(lo, hi)) in w.iter().enumerate() {
        let dt = inputs.t_s[hi] - inputs.t_s[lo];
        if hi > lo && dt > 0.0 {
            course_rate[i] = wrap_deg(course[hi] - course[lo]) / dt;
            speed_rate[i] = (speed[hi] - speed[lo]) / dt;
        }
    }
    Some((course_rate, speed_rate))
}

/// Which samples are quasi-static (see [`StaticOptions`]); `None` without an
/// accelerometer.
///
/// ```
/// use calib::batch::{quasi_static, StaticOptions, G_MPS2};
/// let t: Vec<f64> = (0..10).map(|i| i as f64 * 0.1).collect();
/// let mut accel = vec![[0.0, 0.0, -G_MPS2]; 10];
/// accel[9] = [3.0, 0.0, -G_MPS2]; // a jolt
/// let inputs = calib::Inputs { mag: &[[0.2, 0.0, 0.5]; 10], f_ref: &[0.54; 10], field_ned: None,
///     accel: Some(&accel), course_deg: None, speed_mps: None, t_s: &t };
/// let s = quasi_static(&inputs, &StaticOptions::default()).unwrap();
/// assert!(s[0] && !s[9]);
/// ```
pub fn quasi_static(inputs: &Inputs, opts: &StaticOptions) -> Option<Vec<bool>> {
    let accel = inputs.accel?;
    let w = windows(inputs.t_s, opts.half_window_s);
    let rates = gps_rates(inputs, opts.half_window_s);
    let mut out = vec![false; accel.len()];
    for (i, &(lo, hi)) in w.iter().enumerate() {
        let a = Vector3::from(accel[i]);
        if !a.iter().all(|v| v.is_finite()) || (a.norm() - G_MPS2).abs() > opts.magnitude_tol_mps2 {
            continue;
        }
        let steady = (lo..=hi).all(|j| {
            let b = Vector3::from(accel[j]);
            b.iter().all(|v| v.is_finite()) && (b - a).norm() <= opts.deviation_tol_mps2
        });
        if !steady {
            continue;
        }
        if let (Some((cr, sr)), Some(speed)) = (&rates, inputs.speed_mps) {
            let v = speed[i];
            if v.is_finite() && v > 0.5 {
                let lateral = v * cr[i].to_radians();
                if !(lateral.abs() <= opts.vehicle_accel_tol_mps2
                    && sr[i].abs() <= opts.vehicle_accel_tol_mps2)
                {
                    continue;
                }
            }
        }
        out[i] = true;
    }
    Some(out)
}

impl Data {
    pub(crate) fn prepare(
        inputs: &Inputs,
        use_dip: bool,
        statics: &StaticOptions,
    ) -> Result<Data, CalibError> {
        check_lengths(inputs)?;
        let qs = if use_dip {
            quasi_static(inputs, statics)
        } else {
            None
        };
        let mut d = Data {
            n_in: inputs.mag.len(),
            idx: vec![],
            m: vec![],
            f: vec![],
            down: vec![],
            inc: inputs.field_ned.map(|_| vec![]),
            f_mean: 0.0,
            t: vec![],
        };
        for i in 0..inputs.mag.len() {
            let m = Vector3::from(inputs.mag[i]);
            let f = inputs.f_ref[i];
            if !m.iter().all(|v| v.is_finite()) || !f.is_finite() || f <= 0.0 {
                continue;
            }
            let inc = match inputs.field_ned {
                Some(ned) => {
                    let v = Vector3::from(ned[i]);
                    if !v.iter().all(|x| x.is_finite()) || v.norm() == 0.0 {
                        continue;
                    }
                    Some((v.z / v.norm()).clamp(-1.0, 1.0).asin())
                }
                None => None,
            };
            let down = match (&qs, inputs.accel) {
                (Some(q), Some(a)) if q[i] => Some(-Vector3::from(a[i]).normalize()),
                _ => None,
            };
            d.idx.push(i);
            d.m.push(m);
            d.f.push(f);
            d.down.push(down);
            d.t.push(inputs.t_s[i]);
            if let (Some(s), Some(v)) = (&mut d.inc, inc) {
                s.push(v);
            }
        }
        if d.m.len() < 12 {
            return Err(CalibError::TooFewSamples {
                what: "finite magnetometer samples",
                needed: 12,
                got: d.m.len(),
            });
        }
        d.f_mean = d.f.iter().sum::<f64>() / d.f.len() as f64;
        Ok(d)
    }

    pub(crate) fn dip_count(&self) -> usize {
        self.down.iter().filter(|d| d.is_some()).count()
    }
}

/// Parameter layout: `b (3)`, then W (`iso` 1 / diag 3 / sym 6), then an
/// unknown constant dip angle (sphere reference with an accelerometer), then
/// a mounting rotation vector (3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Layout {
    pub model: Model,
    pub iso: bool,
    pub free_dip: bool,
    pub mounting: bool,
}

impl Layout {
    fn n_w(&self) -> usize {
        match self.model {
            Model::Bias => usize::from(self.iso),
            Model::Diag => 3,
            Model::Sym => 6,
        }
    }
    pub fn n(&self) -> usize {
        3 + self.n_w() + usize::from(self.free_dip) + if self.mounting { 3 } else { 0 }
    }
    pub fn b(&self, p: &[f64]) -> Vector3<f64> {
        Vector3::new(p[0], p[1], p[2])
    }
    pub fn w(&self, p: &[f64]) -> Matrix3<f64> {
        match self.model {
            Model::Bias if self.iso => Matrix3::identity() * p[3],
            Model::Bias => Matrix3::identity(),
            Model::Diag => Matrix3::from_diagonal(&Vector3::new(p[3], p[4], p[5])),
            Model::Sym => Matrix3::new(p[3], p[6], p[7], p[6], p[4], p[8], p[7], p[8], p[5]),
        }
    }
    pub fn dip(&self, p: &[f64]) -> Option<f64> {
        self.free_dip.then(|| p[3 + self.n_w()])
    }
    pub fn rotvec(&self, p: &[f64]) -> Option<Vector3<f64>> {
        self.mounting.then(|| {
            let k = 3 + self.n_w() + usize::from(self.free_dip);
            Vector3::new(p[k], p[k + 1], p[k + 2])
        })
    }
    /// The calibration's parameters in this layout (dip and rotation
    /// zero; the caller sets them).
    pub fn encode(&self, c: &Calibration) -> Vec<f64> {
        let w = &c.soft_iron;
        let mut p = c.bias.to_vec();
        match self.model {
            Model::Bias if self.iso => p.push((w[0][0] + w[1][1] + w[2][2]) / 3.0),
            Model::Bias => {}
            Model::Diag => p.extend([w[0][0], w[1][1], w[2][2]]),
            Model::Sym => p.extend([
                w[0][0],
                w[1][1],
                w[2][2],
                0.5 * (w[0][1] + w[1][0]),
                0.5 * (w[0][2] + w[2][0]),
                0.5 * (w[1][2] + w[2][1]),
            ]),
        }
        p.resize(self.n(), 0.0);
        p
    }
    pub fn calibration(&self, p: &[f64]) -> Calibration {
        let w = self.w(p);
        let b = self.b(p);
        Calibration {
            bias: [b.x, b.y, b.z],
            soft_iron: [
                [w[(0, 0)], w[(0, 1)], w[(0, 2)]],
                [w[(1, 0)], w[(1, 1)], w[(1, 2)]],
                [w[(2, 0)], w[(2, 1)], w[(2, 2)]],
            ],
        }
    }
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = vec!["bx", "by", "bz"];
        match self.model {
            Model::Bias if self.iso => v.push("w"),
            Model::Bias => {}
            Model::Diag => v.extend(["w11", "w22", "w33"]),
            Model::Sym => v.extend(["w11", "w22", "w33", "w12", "w13", "w23"]),
        }
        if self.free_dip {
            v.push("dip");
        }
        if self.mounting {
            v.extend(["rot_x", "rot_y", "rot_z"]);
        }
        v
    }
}

/// A full-vector observation (vector method): sample position `k` in
/// [`Data`] and the reference in the vehicle frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct VecRef {
    pub k: usize,
    pub v: Vector3<f64>,
}

/// A Gaussian prior on the parameters (window method's bounded change).
#[derive(Debug, Clone)]
pub(crate) struct Prior {
    pub centre: Vec<f64>,
    pub sigma: Vec<f64>,
}

/// Residual kinds, normalised by their own robust sigma.
struct Weighted<'a> {
    data: &'a Data,
    layout: Layout,
    mag: Vec<(usize, f64)>,
    dip: Vec<(usize, f64)>,
    vec: Vec<(VecRef, f64)>,
    r0: Matrix3<f64>,
    prior: Option<&'a Prior>,
    typical: Vec<f64>,
    /// The solver works on `o = W (mbar - b)` instead of `b`: the calibrated
    /// mean field is well determined even when `b_z` and `W_zz` are not
    /// separately (a level log), which turns their long curved valley into
    /// a straight one.
    mbar: Vector3<f64>,
}

impl Weighted<'_> {
    /// Solver parameters (`o`, rest) to layout parameters (`b`, rest).
    fn to_x(&self, q: &[f64]) -> Vec<f64> {
        let mut x = q.to_vec();
        let w = self.layout.w(q);
        let o = Vector3::new(q[0], q[1], q[2]);
        let b = self.mbar - w.try_inverse().unwrap_or_else(Matrix3::identity) * o;
        x[..3].copy_from_slice(b.as_slice());
        x
    }
    /// Layout parameters to solver parameters.
    fn to_q(&self, x: &[f64]) -> Vec<f64> {
        let mut q = x.to_vec();
        let o = self.layout.w(x) * (self.mbar - self.layout.b(x));
        q[..3].copy_from_slice(o.as_slice());
        q
    }
    fn rotation(&self, p: &[f64]) -> Matrix3<f64> {
        match self.layout.rotvec(p) {
            Some(rv) => Rotation3::new(rv).matrix() * self.r0,
            None => self.r0,
        }
    }
}

/// The magnitude misfit of raw sample `d = m - b` as a distance in the raw
/// sensor space, where the noise is: `(|W d| - F) / |W^T u_hat|`, the first-
/// order (Sampson) distance from `m` to the surface `|W (m - b)| = F`.
/// Plain `|W d| - F` rewards shrinking W along the noisiest direction (an
/// errors-in-variables bias that, on a level drive, halves `W_zz`); this
/// form does not, since it is invariant to the scale of W.
pub(crate) fn magnitude_residual(w: &Matrix3<f64>, d: &Vector3<f64>, f: f64) -> f64 {
    let u = w * d;
    let n = u.norm();
    let g = (w.transpose() * u).norm() / n;
    (n - f) / g
}

/// The angle of `u` below the plane normal to `down`, radians (the dip, or
/// inclination, of a field vector).
pub(crate) fn dip_angle(u: &Vector3<f64>, down: &Vector3<f64>) -> f64 {
    (u.dot(down) / u.norm()).clamp(-1.0, 1.0).asin()
}

pub(crate) fn dip_target(data: &Data, layout: &Layout, p: &[f64], k: usize) -> Option<f64> {
    layout.dip(p).or_else(|| data.inc.as_ref().map(|s| s[k]))
}

impl Problem for Weighted<'_> {
    fn n_params(&self) -> usize {
        self.layout.n()
    }
    fn n_residuals(&self) -> usize {
        self.mag.len()
            + self.dip.len()
            + 3 * self.vec.len()
            + self.prior.map_or(0, |p| p.centre.len())
    }
    fn typical(&self, j: usize) -> f64 {
        self.typical[j]
    }
    fn residuals(&self, q: &[f64], r: &mut [f64]) {
        let x = self.to_x(q);
        let p = &x[..];
        let (b, w) = (self.layout.b(p), self.layout.w(p));
        let mut o = 0;
        for &(k, s) in &self.mag {
            r[o] = s * magnitude_residual(&w, &(self.data.m[k] - b), self.data.f[k]);
            o += 1;
        }
        for &(k, s) in &self.dip {
            let u = w * (self.data.m[k] - b);
            let target = dip_target(self.data, &self.layout, p, k).unwrap_or(0.0);
            let down = self.data.down[k].unwrap_or_else(Vector3::z);
            r[o] = s * (dip_angle(&u, &down) - target);
            o += 1;
        }
        if !self.vec.is_empty() {
            let rw = self.rotation(p) * w;
            for (v, s) in &self.vec {
                let e = rw * (self.data.m[v.k] - b) - v.v;
                r[o] = s * e.x;
                r[o + 1] = s * e.y;
                r[o + 2] = s * e.z;
                o += 3;
            }
        }
        if let Some(pr) = self.prior {
            for j in 0..pr.centre.len() {
                r[o] = (p[j] - pr.centre[j]) / pr.sigma[j];
                o += 1;
            }
        }
    }
}

/// 1.4826 x median absolute deviation from the median; 0 for no data.
pub fn robust_sigma(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    let med = median(&mut v);
    let mut dev: Vec<f64> = v.iter().map(|x| (x - med).abs()).collect();
    1.4826 * median(&mut dev)
}

fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    v.sort_by(|a, b| a.total_cmp(b));
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn cauchy_rho(z: f64, k: f64) -> f64 {
    0.5 * k * k * (1.0 + (z / k) * (z / k)).ln()
}

impl Robust {
    /// The IRLS weight `rho'(z) / z`.
    fn weight(&self, z: f64) -> f64 {
        match self.loss {
            Loss::Huber => huber_weight(z, self.huber_k),
            Loss::Cauchy => 1.0 / (1.0 + (z / self.huber_k) * (z / self.huber_k)),
        }
    }
    fn rho(&self, z: f64) -> f64 {
        match self.loss {
            Loss::Huber => huber_rho(z, self.huber_k),
            Loss::Cauchy => cauchy_rho(z, self.huber_k),
        }
    }
}

fn huber_weight(z: f64, k: f64) -> f64 {
    let a = z.abs();
    if a <= k {
        1.0
    } else {
        k / a
    }
}

fn huber_rho(z: f64, k: f64) -> f64 {
    let a = z.abs();
    if a <= k {
        0.5 * z * z
    } else {
        k * (a - 0.5 * k)
    }
}

/// The polished result on the prepared samples.
pub(crate) struct Polished {
    pub x: Vec<f64>,
    pub cost: f64,
    pub iterations: usize,
    pub sigma_mag: f64,
    pub sigma_dip: Option<f64>,
    /// Flags per prepared sample.
    pub flags: Vec<u8>,
    pub param_sigma: Vec<f64>,
    pub dip_used: usize,
}

/// The raw residuals at `p` for the `active` samples: magnitude (data unit),
/// dip (radians, quasi-static samples), vector norm (data unit).
struct Raw {
    mag: Vec<(usize, f64)>,
    dip: Vec<(usize, f64)>,
    vec: Vec<(VecRef, f64)>,
}

fn raw_residuals(
    data: &Data,
    layout: &Layout,
    p: &[f64],
    active: &[usize],
    vecs: &[VecRef],
    r0: &Matrix3<f64>,
) -> Raw {
    let (b, w) = (layout.b(p), layout.w(p));
    let mut raw = Raw {
        mag: Vec::with_capacity(active.len()),
        dip: vec![],
        vec: vec![],
    };
    for &k in active {
        let d = data.m[k] - b;
        let u = w * d;
        raw.mag.push((k, magnitude_residual(&w, &d, data.f[k])));
        if let (Some(down), Some(t)) = (data.down[k], dip_target(data, layout, p, k)) {
            raw.dip.push((k, dip_angle(&u, &down) - t));
        }
    }
    let r = match layout.rotvec(p) {
        Some(rv) => Rotation3::new(rv).matrix() * r0,
        None => *r0,
    };
    for v in vecs {
        raw.vec.push((*v, (r * w * (data.m[v.k] - b) - v.v).norm()));
    }
    raw
}

fn q_of(p: &Weighted, x: &[f64]) -> Vec<f64> {
    p.to_q(x)
}

/// `d x / d q` at `q` by central differences (to carry the covariance from
/// the solver's parameters back to `b`).
fn transform_jacobian(p: &Weighted, q: &[f64]) -> nalgebra::DMatrix<f64> {
    let n = q.len();
    let mut jt = nalgebra::DMatrix::<f64>::zeros(n, n);
    let mut qp = q.to_vec();
    for j in 0..n {
        let h = f64::EPSILON.cbrt() * q[j].abs().max(p.typical[j]);
        qp[j] = q[j] + h;
        let xp = p.to_x(&qp);
        qp[j] = q[j] - h;
        let xm = p.to_x(&qp);
        qp[j] = q[j];
        for i in 0..n {
            jt[(i, j)] = (xp[i] - xm[i]) / (2.0 * h);
        }
    }
    jt
}

/// The weak prior that settles directions the data leave free (on a level
/// log, `W_zz` against `b_z`): the diagonal of `W` near 1 (the data and the
/// reference share a unit), the off-diagonals near 0, each with sigma `sigma`. `None` when
/// `sigma` is infinite or not positive.
fn weak_prior(data: &Data, layout: &Layout, x0: &[f64], sigma: f64) -> Option<Prior> {
    if !(sigma > 0.0 && sigma.is_finite()) {
        return None;
    }
    let n = layout.n();
    let w0 = layout.w(x0);
    let scale = if data.inc.is_some() {
        1.0
    } else {
        w0.trace() / 3.0
    };
    let mut centre = x0.to_vec();
    let mut sig = vec![1e6 * data.f_mean.max(1.0); n];
    let n_w = match layout.model {
        Model::Bias => usize::from(layout.iso),
        Model::Diag => 3,
        Model::Sym => 6,
    };
    for j in 3..3 + n_w {
        centre[j] = if j < 6 { scale } else { 0.0 };
        sig[j] = sigma * scale;
    }
    if n_w == 0 {
        return None;
    }
    Some(Prior { centre, sigma: sig })
}

/// Iteratively re-weighted Levenberg-Marquardt from `x0` on the `active`
/// samples (positions in `data`), plus full-vector observations `vecs` (with
/// the mounting `r0 * exp(rotvec)`) and an optional prior.
pub(crate) fn polish(
    data: &Data,
    layout: Layout,
    x0: Vec<f64>,
    active: &[usize],
    vecs: &[VecRef],
    r0: Matrix3<f64>,
    prior: Option<&Prior>,
    robust: &Robust,
) -> Result<Polished, CalibError> {
    let weak;
    let prior = match prior {
        Some(p) => Some(p),
        None => {
            weak = weak_prior(data, &layout, &x0, robust.w_prior_sigma);
            weak.as_ref()
        }
    };
    let mut x = x0;
    let mut iterations = 0;
    let floor = 1e-9 * data.f_mean;
    let mbar = active.iter().map(|&k| data.m[k]).sum::<Vector3<f64>>() / active.len().max(1) as f64;
    let mut last_jt = nalgebra::DMatrix::<f64>::identity(layout.n(), layout.n());
    let mut typical = vec![data.f_mean; 3];
    typical.resize(layout.n(), 1.0);
    let mut last: Option<lm::Report> = None;
    let mut sig = (0.0, 0.0, 0.0);
    for pass in 0..robust.passes.max(1) {
        let raw = raw_residuals(data, &layout, &x, active, vecs, &r0);
        let sm = robust_sigma(&raw.mag.iter().map(|r| r.1).collect::<Vec<_>>()).max(floor);
        let sd = robust_sigma(&raw.dip.iter().map(|r| r.1).collect::<Vec<_>>()).max(1e-9);
        let sv = robust_sigma(&raw.vec.iter().map(|r| r.1).collect::<Vec<_>>()).max(floor);
        sig = (sm, sd, sv);
        // Vector residual norms are chi(3)-like: their MAD-sigma is about 1.6
        // times the per-axis sigma; normalise per axis.
        let sv_axis = sv / 1.6;
        // Convex first (Huber), then the chosen loss from the third pass:
        // a redescending loss from a poor start can call most samples
        // outliers and collapse W.
        let stage = if pass < 2 {
            Robust {
                loss: Loss::Huber,
                huber_k: 1.345,
                ..*robust
            }
        } else {
            *robust
        };
        let weight = |z: f64| {
            if z.abs() > robust.reject_k {
                0.0
            } else {
                stage.weight(z).sqrt()
            }
        };
        let prob = Weighted {
            data,
            layout,
            mag: raw
                .mag
                .iter()
                .map(|&(k, r)| (k, weight(r / sm) / sm))
                .filter(|v| v.1 > 0.0)
                .collect(),
            dip: raw
                .dip
                .iter()
                .map(|&(k, r)| (k, weight(r / sd) / sd))
                .filter(|v| v.1 > 0.0)
                .collect(),
            vec: raw
                .vec
                .iter()
                .map(|&(v, r)| (v, weight(r / sv) / sv_axis))
                .filter(|v| v.1 > 0.0)
                .collect(),
            r0,
            prior,
            typical: typical.clone(),
            mbar,
        };
        let q0 = prob.to_q(&x);
        let mut rep = lm::minimize(&prob, &q0, &lm::Settings::default())?;
        rep.x = prob.to_x(&rep.x);
        last_jt = transform_jacobian(&prob, &q_of(&prob, &rep.x));
        iterations += rep.iterations;
        let change = rep
            .x
            .iter()
            .zip(&x)
            .zip(&typical)
            .map(|((a, b), t)| (a - b).abs() / t)
            .fold(0.0, f64::max);
        x = rep.x.clone();
        last = Some(rep);
        if pass > 0 && change < 1e-9 {
            break;
        }
    }
    let rep = last.ok_or_else(|| CalibError::FitFailed {
        method: "batch",
        why: "no pass ran".into(),
    })?;
    let raw = raw_residuals(data, &layout, &x, active, vecs, &r0);
    let (sm, sd, sv) = sig;
    let mut flags = vec![0u8; data.m.len()];
    let mut cost = 0.0;
    let mut count = 0usize;
    for &(k, r) in &raw.mag {
        let z = r / sm;
        cost += robust.rho(z);
        count += 1;
        if z.abs() > robust.reject_k {
            flags[k] |= FLAG_MAGNITUDE;
        }
    }
    for &(k, r) in &raw.dip {
        let z = r / sd;
        cost += robust.rho(z);
        count += 1;
        flags[k] |= FLAG_STATIC;
        if z.abs() > robust.reject_k {
            flags[k] |= FLAG_DIP;
        }
    }
    for &(v, r) in &raw.vec {
        let z = r / sv;
        cost += robust.rho(z);
        count += 1;
        if z.abs() > robust.reject_k {
            flags[v.k] |= FLAG_VECTOR;
        }
    }
    let cov_q = lm::covariance(&rep.jtj, 1.0);
    let cov = &last_jt * cov_q * last_jt.transpose();
    let param_sigma = (0..layout.n())
        .map(|j| cov[(j, j)].max(0.0).sqrt())
        .collect();
    Ok(Polished {
        x,
        cost: cost / count.max(1) as f64,
        iterations,
        sigma_mag: sm,
        sigma_dip: (!raw.dip.is_empty()).then_some(sd),
        flags,
        param_sigma,
        dip_used: raw.dip.len(),
    })
}

/// Checks a fitted calibration against the plausibility bounds.
pub(crate) fn check_plausible(
    method: &'static str,
    c: &Calibration,
    f_mean: f64,
    bounds: &Plausibility,
) -> Result<(), CalibError> {
    let fail = |why: String| Err(CalibError::FitFailed { method, why });
    if !c.is_finite() {
        return fail("the fit is not finite: check the input for outliers".into());
    }
    let w = &c.soft_iron;
    for j in 0..3 {
        if !(bounds.diag_min..=bounds.diag_max).contains(&w[j][j]) {
            return fail(format!(
                "soft-iron diagonal W{0}{0} = {1:.3} is outside {2}..{3}: the log lacks orientation coverage for this model (try --model bias or a log with more turns)",
                j + 1,
                w[j][j],
                bounds.diag_min,
                bounds.diag_max
            ));
        }
        for k in 0..3 {
            if j != k && w[j][k].abs() >= bounds.offdiag_max {
                return fail(format!("soft-iron off-diagonal W{}{} = {:.3} is not below {} in size (try --model diag)", j + 1, k + 1, w[j][k], bounds.offdiag_max));
            }
        }
    }
    let cond = c.condition_number();
    if cond > bounds.cond_max {
        return fail(format!("cond(W) = {cond:.1} exceeds {}: one axis was stretched to absorb something else (try --model diag or bias)", bounds.cond_max));
    }
    let bn = c.bias_norm();
    if bn > bounds.bias_max_f * f_mean {
        return fail(format!("|b| = {bn:.4} is more than {} times the reference field {f_mean:.4}: the centre left the data", bounds.bias_max_f));
    }
    let scale = (w[0][0] + w[1][1] + w[2][2]) / 3.0;
    let ratio = 1.0 / scale;
    if ratio > bounds.radius_ratio_max || ratio < 1.0 / bounds.radius_ratio_max {
        return fail(format!(
            "the data's radius is {ratio:.2} times the reference field: check --mag-unit"
        ));
    }
    Ok(())
}

/// A PSO over a box, dispatched to the swarm's const dimension.
fn pso_dyn(
    obj: &dyn Fn(&[f64]) -> f64,
    lo: &[f64],
    hi: &[f64],
    settings: &swarm::Settings,
    seed: u64,
) -> Result<(Vec<f64>, f64), CalibError> {
    fn run<const D: usize>(
        obj: &dyn Fn(&[f64]) -> f64,
        lo: &[f64],
        hi: &[f64],
        settings: &swarm::Settings,
        seed: u64,
    ) -> Result<(Vec<f64>, f64), CalibError> {
        let mut l = [0.0; D];
        let mut h = [0.0; D];
        l.copy_from_slice(lo);
        h.copy_from_slice(hi);
        let mut s = swarm::Swarm::<D>::new(settings.clone(), swarm::Bounds::new(l, h)?, seed)?;
        let out = s.minimize(&|x: &[f64; D]| obj(x));
        Ok((out.best_position.to_vec(), out.best_fitness))
    }
    match lo.len() {
        3 => run::<3>(obj, lo, hi, settings, seed),
        4 => run::<4>(obj, lo, hi, settings, seed),
        6 => run::<6>(obj, lo, hi, settings, seed),
        9 => run::<9>(obj, lo, hi, settings, seed),
        n => Err(CalibError::FitFailed {
            method: "batch",
            why: format!("no global search for {n} parameters"),
        }),
    }
}

/// The global search: PSO over the plausibility box on a decimated subset,
/// minimising Huber on the magnitude (relative to F) and the dip (radians)
/// residuals. Returns the best of the swarm and a data-centred guess.
pub(crate) fn global_search(
    data: &Data,
    layout: Layout,
    opts: &BatchOptions,
) -> Result<Vec<f64>, CalibError> {
    if layout.model == Model::Sym {
        // Search the six diagonal parameters globally, start the cross terms
        // at zero: a 9-D box search wastes the swarm on a small correction.
        let diag = Layout {
            model: Model::Diag,
            ..layout
        };
        let xd = global_search(data, diag, opts)?;
        let mut x = xd[..6].to_vec();
        x.extend([0.0; 3]);
        x.extend_from_slice(&xd[6..]);
        x.resize(layout.n(), 0.0);
        return Ok(x);
    }
    let n = data.m.len();
    let step = (n / opts.pso_samples.max(12)).max(1);
    let sub: Vec<usize> = (0..n).step_by(step).collect();
    let (mut mn, mut mx) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for m in &data.m {
        mn = mn.inf(m);
        mx = mx.sup(m);
    }
    let mid = (mn + mx) * 0.5;
    let mut radii: Vec<f64> = data.m.iter().map(|m| (m - mid).norm()).collect();
    let raw_radius = median(&mut radii).max(1e-12 * data.f_mean);
    // The data and the model share a unit, so W is near 1; only a sphere
    // reference (radius unknown to the caller) needs the data's own scale.
    let s0 = if data.inc.is_none() {
        (data.f_mean / raw_radius).clamp(opts.bounds.diag_min, opts.bounds.diag_max)
    } else {
        1.0
    };
    let fm = data.f_mean;
    let pso_layout = Layout {
        free_dip: false,
        mounting: false,
        ..layout
    };
    let np = pso_layout.n();
    let mut lo = vec![0.0; np];
    let mut hi = vec![0.0; np];
    for j in 0..3 {
        lo[j] = mn[j] - 1.5 * fm / s0;
        hi[j] = mx[j] + 1.5 * fm / s0;
    }
    for j in 3..np {
        let diag = match layout.model {
            Model::Sym => j < 6,
            _ => true,
        };
        if diag {
            lo[j] = (0.5 * s0).max(opts.bounds.diag_min);
            hi[j] = (2.0 * s0).min(opts.bounds.diag_max);
        } else {
            lo[j] = -0.3 * s0;
            hi[j] = 0.3 * s0;
        }
    }
    const DELTA: f64 = 0.02;
    let has_dip = data.inc.is_some();
    let obj = |p: &[f64]| -> f64 {
        let (b, w) = (pso_layout.b(p), pso_layout.w(p));
        let mut c = 0.0;
        for &k in &sub {
            let u = w * (data.m[k] - b);
            let un = u.norm();
            c += huber_rho((un - data.f[k]) / (DELTA * data.f[k]), 1.0);
            if has_dip {
                if let (Some(d), Some(t)) = (data.down[k], data.inc.as_ref().map(|s| s[k])) {
                    c += huber_rho((dip_angle(&u, &d) - t) / DELTA, 1.0);
                }
            }
        }
        if c.is_finite() {
            c
        } else {
            f64::INFINITY
        }
    };
    let pso = opts.pso.clone();
    let (best, fit) = pso_dyn(&obj, &lo, &hi, &pso, opts.seed)?;
    let mut guess = mid.as_slice().to_vec();
    for j in 3..np {
        let diag = match layout.model {
            Model::Sym => j < 6,
            _ => true,
        };
        guess.push(if diag { s0 } else { 0.0 });
    }
    // Data-centred candidates beside the swarm's best: W = s0 I with the
    // centre at the middle of the data, or, for a level log whose vertical
    // axis barely varies, shifted by the model's vertical field along each
    // axis (either sign: sensors differ on which way is up).
    let z_field = data.inc.as_ref().map_or(0.0, |inc| {
        fm * (inc.iter().sum::<f64>() / inc.len() as f64).sin().abs()
    });
    let mean = data.m.iter().sum::<Vector3<f64>>() / n as f64;
    let mut x = best;
    let mut x_cost = fit;
    let mut consider = |c: Vec<f64>| {
        let v = obj(&c);
        if v < x_cost {
            x_cost = v;
            x = c;
        }
    };
    consider(guess.clone());
    if let Some(c) = algebraic_start(data, &pso_layout) {
        consider(c);
    }
    if z_field > 0.0 {
        for j in 0..3 {
            for sign in [-1.0, 1.0] {
                let mut c = guess.clone();
                c[j] = mean[j] + sign * z_field / s0;
                consider(c);
            }
        }
    }
    x.resize(layout.n(), 0.0);
    if layout.free_dip {
        x[pso_layout.n()] = initial_dip(data, &layout, &x);
    }
    Ok(x)
}

/// The linear least-squares axis-aligned ellipsoid
/// `A x^2 + B y^2 + C z^2 + D x + E y + G z = 1`, as a start in `layout`
/// (centre, and `W_jj` scaled to the mean reference). `None` when the data
/// do not make it an ellipsoid (a level log, an upper hemisphere).
fn algebraic_start(data: &Data, layout: &Layout) -> Option<Vec<f64>> {
    let n = data.m.len();
    let mut a = nalgebra::DMatrix::<f64>::zeros(n, 6);
    let mut scale = 0.0f64;
    for m in &data.m {
        scale = scale.max(m.amax());
    }
    if !(scale > 0.0) {
        return None;
    }
    for (i, m) in data.m.iter().enumerate() {
        let v = m / scale;
        a.row_mut(i)
            .copy_from_slice(&[v.x * v.x, v.y * v.y, v.z * v.z, v.x, v.y, v.z]);
    }
    let ones = nalgebra::DVector::<f64>::from_element(n, 1.0);
    let p = a.svd(true, true).solve(&ones, 1e-12).ok()?;
    let (q, l) = ([p[0], p[1], p[2]], [p[3], p[4], p[5]]);
    if q.iter().any(|v| !(*v > 0.0)) {
        return None;
    }
    let c: [f64; 3] = std::array::from_fn(|j| -l[j] / (2.0 * q[j]));
    let k = 1.0 + (0..3).map(|j| q[j] * c[j] * c[j]).sum::<f64>();
    if !(k > 0.0) {
        return None;
    }
    let mut x: Vec<f64> = c.iter().map(|v| v * scale).collect();
    let w: [f64; 3] = std::array::from_fn(|j| (q[j] / k).sqrt() / scale * data.f_mean);
    match layout.model {
        Model::Bias if layout.iso => x.push((w[0] + w[1] + w[2]) / 3.0),
        Model::Bias => {}
        Model::Diag => x.extend(w),
        Model::Sym => x.extend([w[0], w[1], w[2], 0.0, 0.0, 0.0]),
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// The median calibrated dip over quasi-static samples (the starting
/// value of an unknown constant dip).
fn initial_dip(data: &Data, layout: &Layout, x: &[f64]) -> f64 {
    let (b, w) = (layout.b(x), layout.w(x));
    let mut v: Vec<f64> = (0..data.m.len())
        .filter_map(|k| {
            data.down[k].map(|d| {
                let u = w * (data.m[k] - b);
                dip_angle(&u, &d)
            })
        })
        .collect();
    if v.is_empty() {
        0.0
    } else {
        median(&mut v)
    }
}

pub(crate) fn to_input_flags(data: &Data, local: &[u8]) -> Vec<u8> {
    let mut flags = vec![FLAG_SKIPPED; data.n_in];
    for (k, &i) in data.idx.iter().enumerate() {
        flags[i] = local[k];
    }
    flags
}

pub(crate) fn layout_for(data: &Data, model: Model, iso_scale: Option<bool>) -> Layout {
    let sphere = data.inc.is_none();
    Layout {
        model,
        iso: model == Model::Bias && iso_scale.unwrap_or(sphere),
        free_dip: sphere && data.dip_count() >= 3,
        mounting: false,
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
    check_plausible("batch", &calibration, data.f_mean, &opts.bounds)?;
    Ok(package("batch", data, layout, pol, calibration))
}

pub(crate) fn package(
    method: &'static str,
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
        flags: to_input_flags(data, &pol.flags),
        mounting: None,
        window: None,
    }
}
