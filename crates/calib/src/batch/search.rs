//! The global search: the paper's improved PSO over a box around the data,
//! on a decimated subset, beside data-centred and algebraic starts.

use nalgebra::Vector3;

use super::polish::dip_angle;
use super::robust::{huber_rho, median};
use super::{BatchOptions, Data, Layout, Model};
use crate::CalibError;

/// A PSO over a box, dispatched to the swarm's const dimension. The
/// particles of an iteration are scored in parallel ([`Parallel`]): the
/// swarm is synchronous, so the result is the same, bit for bit, with one
/// thread or many.
fn pso_dyn(
    obj: &(dyn Fn(&[f64]) -> f64 + Sync),
    lo: &[f64],
    hi: &[f64],
    settings: &swarm::Settings,
    seed: u64,
) -> Result<(Vec<f64>, f64), CalibError> {
    fn run<const D: usize>(
        obj: &(dyn Fn(&[f64]) -> f64 + Sync),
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
        let out = s.minimize(&Parallel(obj));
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

/// An objective whose particles are scored on rayon's threads, each by
/// itself: the same values as one by one, in a fraction of the time (each
/// particle's cost runs over the whole search subset).
struct Parallel<'a>(&'a (dyn Fn(&[f64]) -> f64 + Sync));

impl<const D: usize> swarm::Objective<D> for Parallel<'_> {
    fn eval(&self, x: &[f64; D]) -> f64 {
        (self.0)(x)
    }

    fn eval_batch(&self, batch: swarm::Batch<'_, D>, out: &mut [f64]) {
        use rayon::prelude::*;
        out.par_iter_mut()
            .enumerate()
            .for_each(|(i, o)| *o = (self.0)(&batch.position(i)));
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
