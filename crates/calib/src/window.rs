//! `--method window`: continuous calibration over a sliding window, for an
//! environment that changes (the paper's own motivation: a car's magnetic
//! signature drifts with its load, its wiring, its surroundings).
//!
//! The whole log is fitted once (the batch fit: global search then robust
//! polish); then each window of `window_s` seconds, stepped by `step_s`, is
//! re-fitted by Levenberg-Marquardt warm-started from the previous window,
//! with a Gaussian prior on the change (`max_change_*`) so a window with poor
//! orientation coverage cannot wander. Before each window's fit a
//! disturbance detector flags the samples whose magnitude (and, while
//! quasi-static, dip) departs from the previous calibration by more than
//! `k_sigma` robust sigmas and keeps them out of the fit.
//!
//! Output: the per-window calibrations, the window applied to each sample
//! (the one whose centre is nearest) and per-sample flags ([`crate::batch`]'s
//! `FLAG_*` bits: `FLAG_MAGNITUDE` 1, `FLAG_DIP` 2, `FLAG_SKIPPED` 8,
//! `FLAG_STATIC` 16), judged against the sample's own window.

#![allow(
    clippy::needless_range_loop,
    clippy::too_many_arguments,
    clippy::neg_cmp_op_on_partial_ord
)]

use nalgebra::Matrix3;

use crate::batch::{
    self, BatchOptions, Data, Fit, Prior, WindowTrack, FLAG_DIP, FLAG_MAGNITUDE, FLAG_STATIC,
};
use crate::{CalibError, Inputs};

/// Options of [`fit_window`].
#[derive(Debug, Clone, PartialEq)]
pub struct WindowOptions {
    /// Model, robust loss, bounds, the seed fit's settings.
    pub batch: BatchOptions,
    /// Window length, seconds.
    pub window_s: f64,
    /// Step between window starts, seconds (`None`: a quarter window).
    pub step_s: Option<f64>,
    /// Disturbance threshold, robust sigmas.
    pub k_sigma: f64,
    /// Prior sigma of the bias change from one window to the next, in
    /// multiples of the mean reference field.
    pub max_change_bias_f: f64,
    /// Prior sigma of the change of each `W` entry from one window to the next.
    pub max_change_w: f64,
    /// Windows with fewer usable samples keep the previous calibration.
    pub min_samples: usize,
}

impl Default for WindowOptions {
    fn default() -> Self {
        WindowOptions {
            batch: BatchOptions::default(),
            window_s: 120.0,
            step_s: None,
            k_sigma: 5.0,
            max_change_bias_f: 0.01,
            max_change_w: 0.01,
            min_samples: 50,
        }
    }
}

/// Residuals of one prepared sample under parameters `x`: magnitude (data
/// unit) and dip (radians, quasi-static samples only).
fn sample_residuals(
    data: &Data,
    layout: &batch::Layout,
    x: &[f64],
    k: usize,
) -> (f64, Option<f64>) {
    let d = data.m[k] - layout.b(x);
    let u = layout.w(x) * d;
    let dip = match (data.down[k], batch::dip_target(data, layout, x, k)) {
        (Some(d), Some(t)) => Some(batch::dip_angle(&u, &d) - t),
        _ => None,
    };
    (batch::magnitude_residual(&layout.w(x), &d, data.f[k]), dip)
}

fn flags_for(r: (f64, Option<f64>), sig: (f64, f64), k: f64) -> u8 {
    let mut f = 0;
    if (r.0 / sig.0).abs() > k {
        f |= FLAG_MAGNITUDE;
    }
    if let Some(d) = r.1 {
        f |= FLAG_STATIC;
        if (d / sig.1).abs() > k {
            f |= FLAG_DIP;
        }
    }
    f
}

/// Calibrates over a sliding window (see the module doc).
///
/// ```no_run
/// # let inputs: calib::Inputs = todo!();
/// let fit = calib::window::fit_window(&inputs, &calib::window::WindowOptions { window_s: 60.0, ..Default::default() })?;
/// let track = fit.window.as_ref().unwrap();
/// let cal_of_sample_0 = fit.calibration_for(0);
/// # Ok::<(), calib::CalibError>(())
/// ```
pub fn fit_window(inputs: &Inputs, opts: &WindowOptions) -> Result<Fit, CalibError> {
    let step = opts.step_s.unwrap_or(opts.window_s / 4.0);
    if !(opts.window_s > 0.0 && opts.window_s.is_finite()) {
        return Err(CalibError::BadOption {
            name: "--window-s",
            value: opts.window_s,
            why: "must be a positive number of seconds",
        });
    }
    if !(step > 0.0 && step <= opts.window_s) {
        return Err(CalibError::BadOption {
            name: "window step",
            value: step,
            why: "must be positive and at most the window",
        });
    }
    if !(opts.k_sigma > 0.0) {
        return Err(CalibError::BadOption {
            name: "k_sigma",
            value: opts.k_sigma,
            why: "must be positive",
        });
    }
    let bopts = &opts.batch;
    let data = Data::prepare(inputs, bopts.use_dip, &bopts.statics)?;
    let layout = batch::layout_for(&data, bopts.model, bopts.iso_scale);
    let x0 = batch::global_search(&data, layout, bopts)?;
    let all: Vec<usize> = (0..data.m.len()).collect();
    let global = batch::polish(
        &data,
        layout,
        x0,
        &all,
        &[],
        Matrix3::identity(),
        None,
        &bopts.robust,
    )?;
    let global_cal = layout.calibration(&global.x);
    batch::check_plausible(batch::FitMethod::Window, &global_cal, &data, &bopts.bounds)?;

    let n = layout.n();
    let mut sigma = vec![opts.max_change_w; n];
    for s in sigma.iter_mut().take(3) {
        *s = opts.max_change_bias_f * data.f_mean;
    }
    if layout.free_dip {
        sigma[n - 1] = 0.01;
    }
    let (t_first, t_last) = (data.t[0], data.t[data.t.len() - 1]);
    let mut spans = vec![];
    let mut s = t_first;
    loop {
        spans.push([s, s + opts.window_s]);
        if s + opts.window_s >= t_last {
            break;
        }
        s += step;
    }
    let mut x = global.x.clone();
    let mut sig = (global.sigma_mag, global.sigma_dip.unwrap_or(1.0));
    let mut params = Vec::with_capacity(spans.len());
    let mut sigmas = Vec::with_capacity(spans.len());
    let mut iterations = global.iterations;
    let mut cost = 0.0;
    let mut lo = 0;
    for span in &spans {
        while lo < data.t.len() && data.t[lo] < span[0] {
            lo += 1;
        }
        let mut hi = lo;
        while hi < data.t.len() && data.t[hi] <= span[1] {
            hi += 1;
        }
        // The detector, against the previous window's calibration.
        let active: Vec<usize> = (lo..hi)
            .filter(|&k| {
                flags_for(sample_residuals(&data, &layout, &x, k), sig, opts.k_sigma)
                    & (FLAG_MAGNITUDE | FLAG_DIP)
                    == 0
            })
            .collect();
        if active.len() >= opts.min_samples.max(n) {
            let prior = Prior {
                centre: x.clone(),
                sigma: sigma.clone(),
            };
            if let Ok(p) = batch::polish(
                &data,
                layout,
                x.clone(),
                &active,
                &[],
                Matrix3::identity(),
                Some(&prior),
                &bopts.robust,
            ) {
                if batch::check_plausible(
                    batch::FitMethod::Window,
                    &layout.calibration(&p.x),
                    &data,
                    &bopts.bounds,
                )
                .is_ok()
                {
                    iterations += p.iterations;
                    cost += p.cost;
                    x = p.x;
                    sig = (p.sigma_mag, p.sigma_dip.unwrap_or(sig.1));
                }
            }
        }
        params.push(x.clone());
        sigmas.push(sig);
    }
    // Each sample takes the window whose centre is nearest.
    let centres: Vec<f64> = spans.iter().map(|s| 0.5 * (s[0] + s[1])).collect();
    let mut index_local = Vec::with_capacity(data.m.len());
    let mut w = 0;
    for &t in &data.t {
        while w + 1 < centres.len() && (centres[w + 1] - t).abs() <= (centres[w] - t).abs() {
            w += 1;
        }
        index_local.push(w);
    }
    let flags_local: Vec<u8> = (0..data.m.len())
        .map(|k| {
            flags_for(
                sample_residuals(&data, &layout, &params[index_local[k]], k),
                sigmas[index_local[k]],
                opts.k_sigma,
            )
        })
        .collect();
    let mut index = vec![0u32; data.n_in];
    for (k, &i) in data.idx.iter().enumerate() {
        index[i] = index_local[k] as u32;
    }
    // Skipped samples take the window of the previous kept sample.
    let mut last = 0u32;
    let mut kept = vec![false; data.n_in];
    for &i in &data.idx {
        kept[i] = true;
    }
    for i in 0..data.n_in {
        if kept[i] {
            last = index[i];
        } else {
            index[i] = last;
        }
    }
    let calibrations = params.iter().map(|p| layout.calibration(p)).collect();
    let kept_mag: Vec<f64> = (0..data.m.len())
        .filter(|&k| flags_local[k] & FLAG_MAGNITUDE == 0)
        .map(|k| sample_residuals(&data, &layout, &params[index_local[k]], k).0)
        .collect();
    let sigma_magnitude = batch::robust_sigma(&kept_mag);
    let mut fit = batch::package(batch::FitMethod::Window, &data, layout, global, global_cal);
    fit.flags = batch::to_input_flags(&data, &flags_local);
    fit.cost = cost / spans.len() as f64;
    fit.iterations = iterations;
    fit.sigma_magnitude = sigma_magnitude;
    fit.window = Some(WindowTrack {
        calibrations,
        spans_s: spans,
        index,
    });
    Ok(fit)
}
