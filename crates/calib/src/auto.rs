//! `--method auto`, the default: the best-posed method the log's columns
//! allow, with the reason in words.
//!
//! In order of preference (measured on the simulated car: batch with dip
//! 0.70 deg heading RMSE, vector 1.4 deg and fragile, see `vector`; on the
//! simulated route through the CLI, with gravity from the accelerometer:
//! batch sym with dip 1.29 deg, vector sym 1.33 deg, and both 4.2 to 4.5 deg
//! with the diag model, which cannot absorb the sensor's misalignment):
//! 1. the model's vector and an accelerometer with quasi-static samples:
//!    `batch` with the dip constraint (pins the vertical axis), `sym` model;
//! 2. the model's vector, GPS course and speed, with enough straight driving
//!    over enough headings: `vector` (three equations per sample), `sym`;
//! 3. the model's magnitude only: `batch`, `diag` when the orientation
//!    coverage is good, else `bias` (a level log cannot separate the z
//!    scale from the z bias);
//! 4. no location (`--reference sphere`): `batch` against a fitted radius,
//!    `sym` with good coverage, `diag` with some, else `bias`.
//!
//! If the preferred method fails (e.g. the sensor was not fixed to the
//! vehicle, so the course says nothing of its heading), the next one is
//! tried and the reason says so.

#![allow(
    clippy::needless_range_loop,
    clippy::too_many_arguments,
    clippy::neg_cmp_op_on_partial_ord
)]

use nalgebra::Vector3;

use crate::batch::{self, fit_batch, BatchOptions, Fit, Model};
use crate::vector::{self, fit_vector, VectorOptions};
use crate::{CalibError, Inputs};

/// A method [`fit_auto`] can pick: [`Method::Batch`] or [`Method::Vector`]
/// (the fits' own vocabulary, [`crate::batch::FitMethod`]).
pub use crate::batch::FitMethod as Method;

/// What `auto` chose, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// The method.
    pub method: Method,
    /// The soft-iron model.
    pub model: Model,
    /// Whether the dip constraint is used.
    pub use_dip: bool,
    /// One or two sentences for the user.
    pub reason: String,
}

/// Orientation coverage of the raw samples, 0 to 1: the fraction of 26
/// direction cells (the faces, edges and corners of a cube around the data's
/// centre) that hold at least 0.2% of the samples. A flat 360-degree turn
/// gives about 0.3, an upper hemisphere about 0.65, a full tumble 1.
///
/// ```
/// let ring: Vec<[f64; 3]> = (0..360).map(|d| { let a = (d as f64).to_radians(); [a.cos(), a.sin(), 0.0] }).collect();
/// let c = calib::auto::orientation_coverage(&ring);
/// assert!((c - 8.0 / 26.0).abs() < 1e-9);
/// ```
pub fn orientation_coverage(mag: &[[f64; 3]]) -> f64 {
    let pts: Vec<Vector3<f64>> = mag
        .iter()
        .map(|m| Vector3::from(*m))
        .filter(|m| m.iter().all(|v| v.is_finite()))
        .collect();
    if pts.is_empty() {
        return 0.0;
    }
    let (mut mn, mut mx) = (pts[0], pts[0]);
    for p in &pts {
        mn = mn.inf(p);
        mx = mx.sup(p);
    }
    let mid = (mn + mx) * 0.5;
    let mut counts = [0usize; 27];
    for p in &pts {
        let d = p - mid;
        let n = d.norm();
        if n == 0.0 {
            continue;
        }
        let cell = |x: f64| -> usize {
            let s = x / n;
            if s > 0.38 {
                2
            } else if s < -0.38 {
                0
            } else {
                1
            }
        };
        counts[cell(d.x) * 9 + cell(d.y) * 3 + cell(d.z)] += 1;
    }
    let min = (pts.len() / 500).max(1);
    let occupied = counts
        .iter()
        .enumerate()
        .filter(|&(c, &n)| c != 13 && n >= min)
        .count();
    occupied as f64 / 26.0
}

/// Heading sectors (of 8) covered by the straight samples' course.
fn heading_sectors(inputs: &Inputs, straight: &[usize]) -> usize {
    let Some(course) = inputs.course_deg else {
        return 0;
    };
    let mut seen = [0usize; 8];
    for &i in straight {
        seen[((course[i].rem_euclid(360.0) / 45.0) as usize).min(7)] += 1;
    }
    seen.iter().filter(|&&n| n >= 10).count()
}

/// Chooses the method from the columns present (see the module doc).
///
/// ```
/// let t: Vec<f64> = (0..100).map(|i| i as f64).collect();
/// let mag = vec![[0.2, 0.0, 0.5]; 100];
/// let inputs = calib::Inputs { mag: &mag, f_ref: &[0.54; 100], field_ned: None, accel: None,
///     course_deg: None, speed_mps: None, t_s: &t };
/// let c = calib::auto::choose(&inputs);
/// assert_eq!((c.method, c.model), (calib::auto::Method::Batch, calib::batch::Model::Bias));
/// assert!(c.reason.contains("sphere"));
/// ```
pub fn choose(inputs: &Inputs) -> Choice {
    let cov = orientation_coverage(inputs.mag);
    let statics = inputs
        .accel
        .map(|_| {
            batch::quasi_static(inputs, &Default::default())
                .map_or(0, |q| q.iter().filter(|s| **s).count())
        })
        .unwrap_or(0);
    let cov_text = format!("orientation coverage {:.0}%", cov * 100.0);
    // Enough quasi-static time for the dip: 2 s of samples (100 at 50 Hz),
    // and at least 10 of them, so a 1 Hz export qualifies as a 50 Hz log
    // does (a fixed 100 rows asked 100 s of it).
    let dip_ok = statics >= 10 && statics as f64 * row_interval_s(inputs.t_s) >= 1.999;
    if inputs.field_ned.is_none() {
        let model = if cov >= 0.6 {
            Model::Sym
        } else if cov >= 0.45 {
            Model::Diag
        } else {
            Model::Bias
        };
        return Choice {
            method: Method::Batch,
            model,
            use_dip: statics >= 3,
            reason: format!(
                "no location, so the reference is a sphere of fitted radius; {cov_text} allows the {} model{}",
                model.name(),
                if statics >= 3 { ", with a constant unknown dip from the accelerometer" } else { "" }
            ),
        };
    }
    // A moving vehicle: the GPS course on straight runs makes the whole
    // field vector a reference and gives the sensor's mount, without which
    // a phone in a holder reports the heading of its own frame.
    let straight = vector::straight_samples(inputs, &VectorOptions::default());
    let sectors = heading_sectors(inputs, &straight);
    if straight.len() >= 300 && sectors >= 4 {
        let model = Model::Sym;
        return Choice {
            method: Method::Vector,
            model,
            use_dip: dip_ok,
            reason: format!(
                "GPS course while moving straight ({} samples over {sectors} of 8 heading sectors) makes the model's whole vector a reference, which fixes the heading and the mount; {} model{}",
                straight.len(),
                model.name(),
                if dip_ok { ", with the dip of the quasi-static samples" } else { "" }
            ),
        };
    }
    if dip_ok {
        return Choice {
            method: Method::Batch,
            model: Model::Sym,
            use_dip: true,
            reason: format!("the accelerometer gives {statics} quasi-static samples whose dip angle pins the vertical axis; sym model, {cov_text}"),
        };
    }
    let model = if cov >= 0.45 {
        Model::Diag
    } else {
        Model::Bias
    };
    Choice {
        method: Method::Batch,
        model,
        use_dip: false,
        reason: format!(
            "only the model's magnitude is usable (no GPS course, no quasi-static accelerometer); {cov_text} {}",
            if model == Model::Diag { "allows the diag model" } else { "is too low to separate scale from bias, so bias only" }
        ),
    }
}

/// The median time between rows, seconds (0 with fewer than two).
fn row_interval_s(t_s: &[f64]) -> f64 {
    let mut gaps: Vec<f64> = t_s.windows(2).map(|w| w[1] - w[0]).collect();
    if gaps.is_empty() {
        return 0.0;
    }
    let mid = gaps.len() / 2;
    *gaps.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Runs the chosen method with `base`'s seed, limits and robust settings
/// (its model and dip choice are auto's own); when the vector method fails,
/// falls back to the batch fit and says why in the returned choice.
///
/// ```no_run
/// # let inputs: calib::Inputs = todo!();
/// let (choice, fit) = calib::auto::fit_auto(&inputs, &Default::default())?;
/// eprintln!("method {}: {}", choice.method.name(), choice.reason);
/// # Ok::<(), calib::CalibError>(())
/// ```
pub fn fit_auto(inputs: &Inputs, base: &BatchOptions) -> Result<(Choice, Fit), CalibError> {
    let mut choice = choose(inputs);
    let bopts = BatchOptions {
        model: choice.model,
        use_dip: choice.use_dip,
        ..base.clone()
    };
    if choice.method == Method::Vector {
        match fit_vector(
            inputs,
            &VectorOptions {
                batch: bopts.clone(),
                ..Default::default()
            },
        ) {
            Ok(fit) => return Ok((choice, fit)),
            Err(e) => {
                let statics = inputs.accel.is_some();
                let model = if statics { Model::Sym } else { Model::Diag };
                choice = Choice {
                    method: Method::Batch,
                    model,
                    use_dip: statics,
                    reason: format!(
                        "the vector fit failed ({e}); fell back to batch, {} model{}",
                        model.name(),
                        if statics {
                            " with the dip constraint"
                        } else {
                            ""
                        }
                    ),
                };
            }
        }
    }
    let opts = BatchOptions {
        model: choice.model,
        use_dip: choice.use_dip,
        ..bopts
    };
    match fit_batch(inputs, &opts) {
        Ok(fit) => Ok((choice, fit)),
        // The last step never needs coverage: the centre alone, W at its
        // prior (identity: a sphere reference's radius is already the
        // data's). Only a log without enough finite samples ends here.
        Err(e) if choice.model != Model::Bias => {
            let mut fit = fit_batch(
                inputs,
                &BatchOptions {
                    model: Model::Bias,
                    iso_scale: Some(false),
                    ..opts
                },
            )?;
            for h in &mut fit.held {
                h.why = format!(
                    "the {} soft-iron fit failed ({e}): W stays at its prior, the identity",
                    choice.model.name()
                );
            }
            choice.reason = format!(
                "{}; that fit failed ({e}), so the centre alone was fitted and the soft iron stays at its prior (identity, the sphere's own radius): not observed",
                choice.reason
            );
            choice.model = Model::Bias;
            Ok((choice, fit))
        }
        Err(e) => Err(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::{Determined, Plausibility};

    /// When the soft-iron fit fails (here: a condition-number limit the
    /// ellipsoid breaks), the centre alone is fitted and every entry of `W`
    /// says that it is fixed because that fit failed.
    #[test]
    fn a_failed_soft_iron_fit_says_why_w_is_fixed() {
        let (mut mag, mut t) = (vec![], vec![]);
        for i in 0..800 {
            let (a, e) = (i as f64 * 0.37, ((i * 7 % 800) as f64 / 800.0 - 0.5) * 3.0);
            let u = [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()];
            mag.push([0.5 * u[0] + 0.1, 0.5 * u[1], 1.0 * u[2] - 0.05]);
            t.push(i as f64 * 0.02);
        }
        let f = vec![0.5; mag.len()];
        let inputs = Inputs {
            mag: &mag,
            f_ref: &f,
            field_ned: None,
            accel: None,
            course_deg: None,
            speed_mps: None,
            t_s: &t,
        };
        let base = BatchOptions {
            bounds: Plausibility {
                cond_max: 1.5,
                ..Default::default()
            },
            ..Default::default()
        };
        let (choice, fit) = fit_auto(&inputs, &base).unwrap();
        assert_eq!(choice.model, Model::Bias, "{}", choice.reason);
        let fixed: Vec<_> = fit
            .observability()
            .into_iter()
            .filter(|p| p.determined == Determined::Fixed)
            .collect();
        assert_eq!(fixed.len(), 6, "{fixed:?}");
        for p in &fixed {
            assert!(
                p.why.starts_with("the sym soft-iron fit failed"),
                "{}: {}",
                p.name,
                p.why
            );
        }
    }
}
