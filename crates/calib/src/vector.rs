//! `--method vector`: the model's whole field vector as the reference.
//!
//! While the vehicle moves straight (speed above `min_speed_mps`, course
//! rate below `max_course_rate_dps`), its heading is the GPS course, so the
//! model's NED vector rotated into the vehicle frame (yaw = course; roll and
//! pitch from the accelerometer, after removing the vehicle's own
//! acceleration known from GPS, or level without one) is a full-vector
//! observation of `R W (m - b)`, with `R` the sensor's mounting
//! (sensor -> vehicle). Three equations per sample instead of one: the
//! heading is fitted directly instead of inferred.
//!
//! The fit starts from the batch fit, finds the mounting by orthogonal
//! Procrustes (alternating with the vehicle tilt that depends on it), then
//! polishes `b`, `W` and the mounting together with Levenberg-Marquardt on
//! the vector, magnitude and dip residuals, robustly re-weighted.
//!
//! The returned [`Fit::calibration`] is in the sensor frame
//! (`m_cal = W (m - b)`); [`vehicle_calibration`] folds the mounting in, for
//! headings of the vehicle rather than of the sensor.

#![allow(
    clippy::needless_range_loop,
    clippy::too_many_arguments,
    clippy::neg_cmp_op_on_partial_ord
)]

use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::batch::{self, BatchOptions, Data, Fit, Layout, Mounting, VecRef, G_MPS2};
use crate::{CalibError, Calibration, Inputs};

/// At most this many straight samples serve as vector observations.
pub const MAX_VECTOR_OBSERVATIONS: usize = 6000;

/// Options of [`fit_vector`].
#[derive(Debug, Clone, PartialEq)]
pub struct VectorOptions {
    /// Model, robust loss, bounds and the starting batch fit's settings.
    pub batch: BatchOptions,
    /// Minimum GPS speed for a vector observation, m/s (the course of a
    /// slow or stopped vehicle is noise).
    pub min_speed_mps: f64,
    /// Maximum course rate for "moving straight", deg/s.
    pub max_course_rate_dps: f64,
    /// Half width of the window for GPS rates, seconds.
    pub half_window_s: f64,
    /// Minimum number of vector observations.
    pub min_observations: usize,
    /// Procrustes / tilt alternations.
    pub alternations: usize,
}

impl Default for VectorOptions {
    fn default() -> Self {
        VectorOptions {
            batch: BatchOptions::default(),
            min_speed_mps: 5.0,
            max_course_rate_dps: 3.0,
            half_window_s: 0.5,
            min_observations: 100,
            alternations: 3,
        }
    }
}

/// The samples usable as vector observations: moving straight with a
/// finite course, speed and model vector. Empty without those columns.
pub fn straight_samples(inputs: &Inputs, opts: &VectorOptions) -> Vec<usize> {
    let (Some(course), Some(speed), Some(ned)) =
        (inputs.course_deg, inputs.speed_mps, inputs.field_ned)
    else {
        return vec![];
    };
    let Some((rate, _)) = batch::gps_rates(inputs, opts.half_window_s) else {
        return vec![];
    };
    (0..inputs.mag.len())
        .filter(|&i| {
            course[i].is_finite()
                && speed[i] > opts.min_speed_mps
                && rate[i].abs() <= opts.max_course_rate_dps
                && ned[i].iter().all(|v| v.is_finite())
        })
        .collect()
}

/// The calibration whose output is in the vehicle frame: `R W (m - b)`.
///
/// ```
/// use calib::batch::Mounting;
/// let m = Mounting { sensor_to_vehicle: [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], roll_pitch_yaw_deg: [0.0, 0.0, -90.0] };
/// let v = calib::vector::vehicle_calibration(&calib::Calibration::IDENTITY, &m);
/// assert_eq!(v.apply([1.0, 0.0, 0.0]), [0.0, -1.0, 0.0]);
/// ```
pub fn vehicle_calibration(c: &Calibration, m: &Mounting) -> Calibration {
    let r = Matrix3::from_fn(|i, j| m.sensor_to_vehicle[i][j]);
    let w = Matrix3::from_fn(|i, j| c.soft_iron[i][j]);
    let rw = r * w;
    Calibration {
        bias: c.bias,
        soft_iron: std::array::from_fn(|i| std::array::from_fn(|j| rw[(i, j)])),
    }
}

/// The vehicle-frame reference vectors for the straight samples, with the
/// vehicle's down direction from `r * accel` minus the GPS-known
/// acceleration (level without an accelerometer).
fn references(
    inputs: &Inputs,
    data: &Data,
    straight: &[usize],
    r: &Matrix3<f64>,
    opts: &VectorOptions,
) -> Vec<VecRef> {
    let (Some(course), Some(speed), Some(ned)) =
        (inputs.course_deg, inputs.speed_mps, inputs.field_ned)
    else {
        return vec![];
    };
    let rates = batch::gps_rates(inputs, opts.half_window_s);
    // Position of each input sample in `data` (or none if it was skipped).
    let mut pos = vec![usize::MAX; data.n_in];
    for (k, &i) in data.idx.iter().enumerate() {
        pos[i] = k;
    }
    // The vehicle's tilt per sample from the accelerometer in the current
    // vehicle frame. Only its changes are used (road grade and bank): its
    // mean holds the mount's own roll and pitch error and the accelerometer's
    // bias, which the magnetometer must find, from how the field's vertical
    // part varies with heading.
    let mut tilts = Vec::with_capacity(straight.len());
    for &i in straight {
        let k = pos[i];
        if k == usize::MAX {
            continue;
        }
        let mut roll_pitch = None;
        if let (Some(acc), Some((cr, sr))) = (inputs.accel, &rates) {
            let f_v = r * Vector3::from(acc[i]);
            let a_v = Vector3::new(
                if sr[i].is_finite() { sr[i] } else { 0.0 },
                if cr[i].is_finite() {
                    speed[i] * cr[i].to_radians()
                } else {
                    0.0
                },
                0.0,
            );
            let g_v = a_v - f_v;
            if g_v.iter().all(|v| v.is_finite()) && (g_v.norm() - G_MPS2).abs() < 0.2 * G_MPS2 {
                let d = g_v.normalize();
                roll_pitch = Some((d.y.atan2(d.z), (-d.x).clamp(-1.0, 1.0).asin()));
            }
        }
        tilts.push((i, k, roll_pitch));
    }
    let (mut sum, mut n) = ((0.0, 0.0), 0usize);
    for (_, _, t) in &tilts {
        if let Some((r, p)) = t {
            sum = (sum.0 + r, sum.1 + p);
            n += 1;
        }
    }
    let mean = (sum.0 / n.max(1) as f64, sum.1 / n.max(1) as f64);
    let mut out = Vec::with_capacity(tilts.len());
    for (i, k, t) in tilts {
        let (roll, pitch) = t.map_or((0.0, 0.0), |(r, p)| (r - mean.0, p - mean.1));
        let c_nv = Rotation3::from_euler_angles(roll, pitch, course[i].to_radians());
        let v = c_nv.inverse() * Vector3::from(ned[i]);
        out.push(VecRef { k, v });
    }
    out
}

/// Orthogonal Procrustes: the rotation `R` minimising `sum |R u_k - v_k|^2`.
fn procrustes(pairs: impl Iterator<Item = (Vector3<f64>, Vector3<f64>)>) -> Option<Matrix3<f64>> {
    let mut h = Matrix3::zeros();
    for (u, v) in pairs {
        h += v * u.transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let d = (u * vt).determinant().signum();
    let r = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt;
    r.iter().all(|x| x.is_finite()).then_some(r)
}

/// Fits `b`, `W` and the sensor's mounting against the model's vector along
/// straight GPS segments (see the module doc).
///
/// ```no_run
/// # let inputs: calib::Inputs = todo!();
/// let fit = calib::vector::fit_vector(&inputs, &Default::default())?;
/// let vehicle = calib::vector::vehicle_calibration(&fit.calibration, &fit.mounting.unwrap());
/// # Ok::<(), calib::CalibError>(())
/// ```
pub fn fit_vector(inputs: &Inputs, opts: &VectorOptions) -> Result<Fit, CalibError> {
    let missing = |what: &str| CalibError::FitFailed {
        method: "vector",
        why: format!("the log has no {what}: use --method batch"),
    };
    inputs
        .field_ned
        .ok_or_else(|| missing("model field vector (a location)"))?;
    inputs
        .course_deg
        .ok_or_else(|| missing("course_deg column"))?;
    inputs
        .speed_mps
        .ok_or_else(|| missing("speed_mps column"))?;
    let bopts = &opts.batch;
    let data = Data::prepare(inputs, bopts.use_dip, &bopts.statics)?;
    let straight = straight_samples(inputs, opts);
    if straight.len() < opts.min_observations {
        return Err(CalibError::TooFewSamples {
            what: "samples moving straight above the minimum speed",
            needed: opts.min_observations,
            got: straight.len(),
        });
    }
    // At 50 Hz neighbouring observations repeat each other: an even stride
    // of at most `MAX_VECTOR_OBSERVATIONS` carries the same information at a
    // fraction of the cost (route: 42,563 straight samples).
    let stride = straight.len().div_ceil(MAX_VECTOR_OBSERVATIONS).max(1);
    let straight: Vec<usize> = straight.into_iter().step_by(stride).collect();
    let base = batch::layout_for(&data, bopts.model, bopts.iso_scale);
    // Start from the diagonal magnitude (and dip) fit, the best-posed one
    // without the vector; if it is implausible on its own (a level log
    // without an accelerometer), the vector residuals fix it.
    let mut start_layout = if base.model == batch::Model::Sym {
        Layout {
            model: batch::Model::Diag,
            ..base
        }
    } else {
        base
    };
    // The magnitude and dip residuals, of the start and of the vector
    // polish, on an even stride of at most `MAX_VECTOR_OBSERVATIONS`
    // samples: the vector observations carry the fit, and every 50 Hz row
    // adds little.
    let keep = data.m.len().div_ceil(MAX_VECTOR_OBSERVATIONS).max(1);
    let thinned: Vec<usize> = (0..data.m.len()).step_by(keep).collect();
    let start_from = |layout: Layout| -> Result<batch::Polished, CalibError> {
        let x0 = batch::global_search(&data, layout, bopts)?;
        batch::polish(
            &data,
            layout,
            x0,
            &thinned,
            &[],
            Matrix3::identity(),
            None,
            &bopts.robust,
        )
    };
    let mut start = start_from(start_layout)?;
    // A level drive cannot pin the scales from the magnitude alone: when
    // they come out implausible, start from the centre with W at its prior
    // (identity) and let the vector residuals find W.
    let implausible = batch::check_plausible(
        batch::FitMethod::Vector,
        &start_layout.calibration(&start.x),
        &data,
        &bopts.bounds,
    )
    .is_err();
    if implausible && start_layout.model != batch::Model::Bias {
        start_layout = Layout {
            model: batch::Model::Bias,
            iso: false,
            ..start_layout
        };
        start = start_from(start_layout)?;
    }
    let mut x = base.encode(&start_layout.calibration(&start.x));
    if base.free_dip {
        x[base.n() - 1] = start.x[start_layout.n() - 1];
    }
    let mut r = Matrix3::identity();
    for _ in 0..opts.alternations.max(1) {
        let refs = references(inputs, &data, &straight, &r, opts);
        let (b, w) = (base.b(&x), base.w(&x));
        r = procrustes(refs.iter().map(|v| (w * (data.m[v.k] - b), v.v))).ok_or_else(|| {
            CalibError::FitFailed {
                method: "vector",
                why: "no mounting rotation fits the straight segments".into(),
            }
        })?;
    }
    let layout = Layout {
        mounting: true,
        ..base
    };
    x.resize(layout.n(), 0.0);
    let mut pol = None;
    for _ in 0..2 {
        let refs = references(inputs, &data, &straight, &r, opts);
        let p = batch::polish(
            &data,
            layout,
            x.clone(),
            &thinned,
            &refs,
            r,
            None,
            &bopts.robust,
        )?;
        if let Some(rv) = layout.rotvec(&p.x) {
            r = Rotation3::new(rv).matrix() * r;
        }
        x = p.x.clone();
        let n = x.len();
        x[n - 3..].fill(0.0);
        pol = Some(p);
    }
    let mut pol = pol.ok_or_else(|| CalibError::FitFailed {
        method: "vector",
        why: "no pass ran".into(),
    })?;
    // Report the mounting as a whole; the rotation-vector parameters are
    // relative to it and now zero.
    let n = pol.x.len();
    pol.x[n - 3..].fill(0.0);
    let calibration = layout.calibration(&pol.x);
    batch::check_plausible(batch::FitMethod::Vector, &calibration, &data, &bopts.bounds)?;
    let rot = Rotation3::from_matrix_unchecked(r);
    let (roll, pitch, yaw) = rot.euler_angles();
    let mounting = Mounting {
        sensor_to_vehicle: std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)])),
        roll_pitch_yaw_deg: [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()],
    };
    let mut fit = batch::package(batch::FitMethod::Vector, &data, layout, pol, calibration);
    fit.mounting = Some(mounting);
    Ok(fit)
}
