//! The local polish: iteratively re-weighted Levenberg-Marquardt on the
//! magnitude, dip and full-vector residuals, with the weak prior on `W`.

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::robust::robust_sigma;
use super::{
    Data, Layout, Loss, Model, Robust, FLAG_DIP, FLAG_MAGNITUDE, FLAG_STATIC, FLAG_VECTOR,
};
use crate::lm::{self, Problem};
use crate::CalibError;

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
