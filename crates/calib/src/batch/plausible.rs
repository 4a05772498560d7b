//! Plausibility checks on a fitted calibration.

use super::FitMethod;
use crate::{CalibError, Calibration};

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

/// Checks a fitted calibration against the plausibility bounds.
pub(crate) fn check_plausible(
    method: FitMethod,
    c: &Calibration,
    f_mean: f64,
    bounds: &Plausibility,
) -> Result<(), CalibError> {
    let fail = |why: String| {
        Err(CalibError::FitFailed {
            method: method.name(),
            why,
        })
    };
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
