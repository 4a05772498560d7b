//! Data preparation: the finite samples, quasi-static detection for the dip
//! constraint, GPS rates, and the parameter layout of each model.

use nalgebra::{Matrix3, Vector3};

use super::{Model, FLAG_SKIPPED};
use crate::{CalibError, Calibration, Inputs};

/// Standard gravity, m/s^2 (the name `batch` gave it).
pub use magtypes::STANDARD_GRAVITY_MPS2 as G_MPS2;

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
    /// Mean of the prepared raw samples.
    pub m_mean: Vector3<f64>,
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
/// central differences over `half_window_s`, widened to 1.25 intervals
/// between rows with a course so that the window holds the neighbouring
/// row on either side (a 1 Hz export holds no second row within +-0.5 s, nor
/// within +-0.75 s, which left it without a course rate, so without straight
/// samples or quasi-static ones); NaN where not available.
pub(crate) fn gps_rates(inputs: &Inputs, half_window_s: f64) -> Option<(Vec<f64>, Vec<f64>)> {
    let course = inputs.course_deg?;
    let speed = inputs.speed_mps?;
    let mut gaps: Vec<f64> = inputs
        .t_s
        .iter()
        .zip(course)
        .filter(|(_, c)| c.is_finite())
        .map(|(t, _)| *t)
        .collect::<Vec<f64>>()
        .windows(2)
        .map(|w| w[1] - w[0])
        .collect();
    let interval = if gaps.is_empty() {
        0.0
    } else {
        let mid = gaps.len() / 2;
        *gaps.select_nth_unstable_by(mid, f64::total_cmp).1
    };
    let w = windows(inputs.t_s, half_window_s.max(1.25 * interval));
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
            m_mean: Vector3::zeros(),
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
        d.m_mean = d.m.iter().sum::<Vector3<f64>>() / d.m.len() as f64;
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
