//! The local polish: iteratively re-weighted Levenberg-Marquardt on the
//! magnitude, dip and full-vector residuals, with the weak prior on `W`.

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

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

/// The sigma the weak prior gives a parameter it leaves free (the prior is
/// dense, one residual per parameter): a million mean fields, no prior at
/// all in effect, and reported as none ([`Polished::prior_sigma`]).
fn free_sigma(data: &Data) -> f64 {
    1e6 * data.f_mean.max(1.0)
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
    /// The exact Jacobian. The solver's `o = W (mbar - b)` makes the
    /// calibrated field `u = W (m - mbar) + o` linear in `o` and `W`, so each
    /// residual's derivatives follow from `du` in closed form; the rotation
    /// enters through the left Jacobian of the exponential map. Central
    /// differences took two residual passes per parameter (24 for the
    /// vector fit's 12) and most of the fit's time.
    fn jacobian(&self, q: &[f64], jac: &mut DMatrix<f64>) {
        let lin = self.linearise(q);
        let mut o = 0;
        self.for_each_block(&lin, 0..self.blocks(), |_, rows| {
            for row in rows {
                for (j, &d) in row[..lin.n].iter().enumerate() {
                    jac[(o, j)] = d;
                }
                o += 1;
            }
        });
    }
    /// `J^T J` and `J^T r` without the Jacobian: the rows' outer products
    /// summed over chunks of a fixed size in parallel, and the chunks' sums
    /// added in order, so the bits do not depend on the threads.
    fn normal_equations(&self, q: &[f64], r: &[f64]) -> (DMatrix<f64>, DVector<f64>) {
        use rayon::prelude::*;
        const CHUNK: usize = 2048;
        let lin = self.linearise(q);
        let n = lin.n;
        let blocks = self.blocks();
        let partial: Vec<(GradSquare, GradRow)> = (0..blocks.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut jtj = [[0.0; MAX_PARAMS]; MAX_PARAMS];
                let mut g = [0.0; MAX_PARAMS];
                let range = c * CHUNK..((c + 1) * CHUNK).min(blocks);
                self.for_each_block(&lin, range, |first, rows| {
                    for (k, row) in rows.iter().enumerate() {
                        let ri = r[first + k];
                        for a in 0..n {
                            let ra = row[a];
                            g[a] += ra * ri;
                            for (acc, rb) in jtj[a][a..n].iter_mut().zip(&row[a..n]) {
                                *acc += ra * rb;
                            }
                        }
                    }
                });
                (jtj, g)
            })
            .collect();
        let (mut jtj, mut g) = (DMatrix::zeros(n, n), DVector::zeros(n));
        for (pj, pg) in &partial {
            for a in 0..n {
                g[a] += pg[a];
                for b in a..n {
                    jtj[(a, b)] += pj[a][b];
                }
            }
        }
        for a in 0..n {
            for b in 0..a {
                jtj[(a, b)] = jtj[(b, a)];
            }
        }
        (jtj, g)
    }
}

/// The most parameters a layout has: b, a symmetric W, the dip, the mount.
const MAX_PARAMS: usize = 13;

/// One residual's derivatives, by parameter.
type GradRow = [f64; MAX_PARAMS];

/// A sum of the rows' outer products (upper triangle).
type GradSquare = [[f64; MAX_PARAMS]; MAX_PARAMS];

/// What every residual's derivatives share at one point `q`.
struct Lin {
    n: usize,
    b: Vector3<f64>,
    w: Matrix3<f64>,
    basis: Vec<WParam>,
    dip_col: Option<usize>,
    rot_col: Option<usize>,
    rot: Matrix3<f64>,
    left: Option<Matrix3<f64>>,
    /// `d b / d q` for the prior on `b`: rows of `-W^-1` and the W columns.
    db: Option<[GradRow; 3]>,
}

impl Weighted<'_> {
    fn linearise(&self, q: &[f64]) -> Lin {
        let x = self.to_x(q);
        let layout = &self.layout;
        let n = layout.n();
        let basis = w_basis(layout);
        let n_w = basis.len();
        let w = layout.w(&x);
        // b = mbar - W^-1 o (to_x), so db/do = -W^-1 and
        // db/dW_l = W^-1 E_l W^-1 o; with W singular to_x takes W^-1 = I.
        let db = self.prior.map(|_| {
            let mut rows = [[0.0; MAX_PARAMS]; 3];
            match w.try_inverse() {
                Some(winv) => {
                    let wo = winv * Vector3::new(q[0], q[1], q[2]);
                    for (i, row) in rows.iter_mut().enumerate() {
                        for l in 0..3 {
                            row[l] = -winv[(i, l)];
                        }
                        for (l, e) in basis.iter().enumerate() {
                            row[3 + l] = (winv * e.apply(&wo))[i];
                        }
                    }
                }
                None => (0..3).for_each(|i| rows[i][i] = -1.0),
            }
            rows
        });
        Lin {
            n,
            b: layout.b(&x),
            w,
            basis,
            dip_col: layout.free_dip.then_some(3 + n_w),
            rot_col: layout
                .mounting
                .then_some(3 + n_w + usize::from(layout.free_dip)),
            rot: self.rotation(&x),
            left: layout.rotvec(&x).map(|rv| left_jacobian(&rv)),
            db,
        }
    }

    /// Residual blocks: one per magnitude, dip and vector observation (its
    /// three axes) and one per prior term.
    fn blocks(&self) -> usize {
        self.mag.len() + self.dip.len() + self.vec.len() + self.prior.map_or(0, |p| p.centre.len())
    }

    /// Calls `f(first_residual, rows)` with the derivative rows of each
    /// block in `range`, in order.
    fn for_each_block(
        &self,
        lin: &Lin,
        range: std::ops::Range<usize>,
        mut f: impl FnMut(usize, &[GradRow]),
    ) {
        let (n_mag, n_dip, n_vec) = (self.mag.len(), self.dip.len(), self.vec.len());
        let mut rows = [[0.0; MAX_PARAMS]; 3];
        for block in range {
            rows.iter_mut().for_each(|r| r.fill(0.0));
            if block < n_mag {
                self.mag_row(lin, self.mag[block], &mut rows[0]);
                f(block, &rows[..1]);
            } else if block < n_mag + n_dip {
                let i = block - n_mag;
                self.dip_row(lin, self.dip[i], &mut rows[0]);
                f(block, &rows[..1]);
            } else if block < n_mag + n_dip + n_vec {
                let i = block - n_mag - n_dip;
                self.vec_rows(lin, &self.vec[i], &mut rows);
                f(n_mag + n_dip + 3 * i, &rows);
            } else {
                let j = block - n_mag - n_dip - n_vec;
                let sigma = self
                    .prior
                    .expect("prior blocks exist only with a prior")
                    .sigma[j];
                match (&lin.db, j < 3) {
                    (Some(db), true) => rows[0] = db[j],
                    _ => rows[0][j] = 1.0,
                }
                rows[0].iter_mut().for_each(|d| *d /= sigma);
                f(n_mag + n_dip + 3 * n_vec + j, &rows[..1]);
            }
        }
    }

    fn mag_row(&self, lin: &Lin, (k, s): (usize, f64), row: &mut GradRow) {
        let c = self.data.m[k] - self.mbar;
        let u = lin.w * (self.data.m[k] - lin.b);
        let a = lin.w.transpose() * u;
        let (n, na, f) = (u.norm(), a.norm(), self.data.f[k]);
        // r = s (n - f) n / |a| with n = |u|, a = W^T u, and du = e_j (o)
        // or E c (W): dr = gu . du - beta a^T E u.
        let alpha = s * (2.0 * n - f) / (n * na);
        let beta = s * (n - f) * n / (na * na * na);
        let gu = alpha * u - beta * (lin.w * a);
        row[..3].copy_from_slice(gu.as_slice());
        for (d, e) in row[3..].iter_mut().zip(&lin.basis) {
            *d = e.form(&gu, &c) - beta * e.form(&a, &u);
        }
    }

    fn dip_row(&self, lin: &Lin, (k, s): (usize, f64), row: &mut GradRow) {
        let c = self.data.m[k] - self.mbar;
        let u = lin.w * (self.data.m[k] - lin.b);
        let down = self.data.down[k].unwrap_or_else(Vector3::z);
        let n = u.norm();
        let cos = u.dot(&down) / n;
        if cos.abs() < 1.0 {
            // d cos = gu . du.
            let gu = s / (1.0 - cos * cos).sqrt() * (down / n - cos / (n * n) * u);
            row[..3].copy_from_slice(gu.as_slice());
            for (d, e) in row[3..].iter_mut().zip(&lin.basis) {
                *d = e.form(&gu, &c);
            }
        }
        if let Some(j) = lin.dip_col {
            row[j] = -s;
        }
    }

    fn vec_rows(&self, lin: &Lin, (v, s): &(VecRef, f64), rows: &mut [GradRow; 3]) {
        let c = self.data.m[v.k] - self.mbar;
        for j in 0..3 {
            for i in 0..3 {
                rows[i][j] = *s * lin.rot[(i, j)];
            }
        }
        for (l, e) in lin.basis.iter().enumerate() {
            let d = *s * (lin.rot * e.apply(&c));
            for i in 0..3 {
                rows[i][3 + l] = d[i];
            }
        }
        if let (Some(col), Some(left)) = (lin.rot_col, &lin.left) {
            let u = lin.w * (self.data.m[v.k] - lin.b);
            let d = -*s * (lin.rot * u).cross_matrix() * left;
            for i in 0..3 {
                for l in 0..3 {
                    rows[i][col + l] = d[(i, l)];
                }
            }
        }
    }
}

/// `dW / dq_j` for one of the layout's W parameters: the identity (one
/// isotropic scale), or the symmetric pair `E_ik + E_ki` (a diagonal entry
/// when `i == k`).
#[derive(Debug, Clone, Copy)]
enum WParam {
    Iso,
    Pair(usize, usize),
}

impl WParam {
    /// `E v`.
    fn apply(self, v: &Vector3<f64>) -> Vector3<f64> {
        match self {
            WParam::Iso => *v,
            WParam::Pair(i, k) => {
                let mut out = Vector3::zeros();
                out[i] = v[k];
                if i != k {
                    out[k] = v[i];
                }
                out
            }
        }
    }
    /// `x^T E y`.
    fn form(self, x: &Vector3<f64>, y: &Vector3<f64>) -> f64 {
        match self {
            WParam::Iso => x.dot(y),
            WParam::Pair(i, k) if i == k => x[i] * y[i],
            WParam::Pair(i, k) => x[i] * y[k] + x[k] * y[i],
        }
    }
}

/// The layout's W parameters, in its order.
fn w_basis(layout: &Layout) -> Vec<WParam> {
    use WParam::Pair;
    match layout.model {
        Model::Bias if layout.iso => vec![WParam::Iso],
        Model::Bias => vec![],
        Model::Diag => vec![Pair(0, 0), Pair(1, 1), Pair(2, 2)],
        Model::Sym => vec![
            Pair(0, 0),
            Pair(1, 1),
            Pair(2, 2),
            Pair(0, 1),
            Pair(0, 2),
            Pair(1, 2),
        ],
    }
}

/// The left Jacobian of SO(3)'s exponential map at rotation vector `v`:
/// `exp(v + dv) = exp(J dv) exp(v)` to first order.
fn left_jacobian(v: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = v.norm_squared();
    let t = t2.sqrt();
    let k = v.cross_matrix();
    let (a, b) = if t < 1e-4 {
        (0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0)
    } else {
        ((1.0 - t.cos()) / t2, (t - t.sin()) / (t2 * t))
    };
    Matrix3::identity() + k * a + k * k * b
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
    /// The prior's sigma on each parameter; infinite where there was none.
    pub prior_sigma: Vec<f64>,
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
    let mut sig = vec![free_sigma(data); n];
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
    let prior_sigma = match prior {
        Some(p) => p
            .sigma
            .iter()
            .map(|&s| {
                if s < free_sigma(data) {
                    s
                } else {
                    f64::INFINITY
                }
            })
            .collect(),
        None => vec![f64::INFINITY; layout.n()],
    };
    Ok(Polished {
        x,
        cost: cost / count.max(1) as f64,
        iterations,
        sigma_mag: sm,
        sigma_dip: (!raw.dip.is_empty()).then_some(sd),
        flags,
        param_sigma,
        prior_sigma,
        dip_used: raw.dip.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Calibration;

    /// Samples scattered around a sphere, with gravity on every third and a
    /// model inclination when `inc`.
    fn data(inc: bool) -> Data {
        let mut m = vec![];
        let mut down = vec![];
        let mut rng = swarm::SplitMix64::new(7);
        let mut next = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
        for k in 0..40 {
            let v = Vector3::new(next(), next(), next()).normalize();
            m.push(Vector3::new(300.0, -120.0, 80.0) + 480.0 * v);
            down.push((k % 3 == 0).then(|| Vector3::new(next(), next(), 3.0).normalize()));
        }
        let n = m.len();
        Data {
            n_in: n,
            idx: (0..n).collect(),
            f: (0..n).map(|k| 500.0 + k as f64).collect(),
            m_mean: m.iter().sum::<Vector3<f64>>() / n as f64,
            m,
            down,
            inc: inc.then(|| (0..n).map(|k| 1.0 + 0.001 * k as f64).collect()),
            f_mean: 520.0,
            t: (0..n).map(|k| k as f64).collect(),
        }
    }

    #[test]
    fn the_jacobian_matches_central_differences_in_every_layout() {
        for (model, iso, free_dip, mounting, inc) in [
            (Model::Bias, false, false, false, true),
            (Model::Bias, true, true, false, false),
            (Model::Diag, false, true, false, false),
            (Model::Diag, false, false, true, true),
            (Model::Sym, false, false, true, true),
            (Model::Sym, false, true, true, false),
        ] {
            let data = data(inc);
            let layout = Layout {
                model,
                iso,
                free_dip,
                mounting,
            };
            let n = layout.n();
            let mut x = layout.encode(&Calibration {
                bias: [290.0, -110.0, 85.0],
                soft_iron: [[1.05, 0.02, -0.03], [0.02, 0.97, 0.01], [-0.03, 0.01, 1.02]],
            });
            if let Some(j) = layout.names().iter().position(|&p| p == "dip") {
                x[j] = 1.1;
            }
            if mounting {
                x[n - 3..].copy_from_slice(&[0.03, -0.02, 0.05]);
            }
            let vec: Vec<(VecRef, f64)> = (0..data.m.len())
                .step_by(2)
                .map(|k| {
                    (
                        VecRef {
                            k,
                            v: Vector3::new(200.0, 10.0, 450.0),
                        },
                        0.7,
                    )
                })
                .collect();
            let prob = Weighted {
                data: &data,
                layout,
                mag: (0..data.m.len())
                    .map(|k| (k, 1.0 + 0.01 * k as f64))
                    .collect(),
                dip: (0..data.m.len())
                    .filter(|&k| data.down[k].is_some())
                    .map(|k| (k, 2.0))
                    .collect(),
                vec: if mounting { vec } else { vec![] },
                r0: Rotation3::new(Vector3::new(0.1, 0.2, -0.3)).into_inner(),
                prior: None,
                typical: {
                    let mut t = vec![data.f_mean; 3];
                    t.resize(n, 1.0);
                    t
                },
                mbar: data.m_mean,
            };
            let prior = weak_prior(&data, &layout, &x, 0.25);
            let prob = Weighted {
                prior: prior.as_ref(),
                ..prob
            };
            let q = prob.to_q(&x);
            let m = prob.n_residuals();
            let (mut exact, mut numeric) = (DMatrix::zeros(m, n), DMatrix::zeros(m, n));
            prob.jacobian(&q, &mut exact);
            lm::central_differences(&prob, &q, &mut numeric);
            for j in 0..n {
                let scale = numeric.column(j).amax().max(1e-12);
                let err = (exact.column(j) - numeric.column(j)).amax() / scale;
                assert!(
                    err < 1e-6,
                    "{model:?} iso {iso} dip {free_dip} mounting {mounting}: column {j} ({}) off by {err:e} of its size",
                    layout.names()[j]
                );
            }
            // The summed normal equations are those of the Jacobian.
            let mut r = vec![0.0; m];
            prob.residuals(&q, &mut r);
            let (jtj, g) = prob.normal_equations(&q, &r);
            let want_jtj = exact.tr_mul(&exact);
            let want_g = exact.tr_mul(&DVector::from_column_slice(&r));
            assert!((&jtj - &want_jtj).amax() <= 1e-12 * want_jtj.amax());
            assert!((&g - &want_g).amax() <= 1e-12 * want_g.amax());
        }
    }
}
