//! Plausibility checks on a fitted calibration.

use super::{Data, FitMethod};
use crate::{CalibError, Calibration};

/// Plausibility bounds on a fitted calibration, judged by the sensor rather
/// than the Earth: a raw phone magnetometer carries 40 to 2600 uT of hard
/// iron, 10 to 50 times the field, so the default sets no limit on `|b|` and
/// asks instead that the centre sits among the samples (every sample lies
/// one data radius from it). [`Plausibility::autopilot`] keeps the limits of
/// a drone autopilot, whose sensors are already trimmed (ArduPilot's
/// `CompassCalibrator`).
///
/// The soft iron is judged by its principal scales (the singular values of
/// `W`) and `cond(W)`, which do not depend on the sensor's axes; the
/// autopilot's limits judge `W`'s entries one by one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plausibility {
    /// Smallest allowed principal scale of `W` (with `elementwise`: diagonal entry).
    pub diag_min: f64,
    /// Largest allowed principal scale of `W` (with `elementwise`: diagonal entry).
    pub diag_max: f64,
    /// Largest allowed `|W_jk|`, `j != k` (with `elementwise` only).
    pub offdiag_max: f64,
    /// Judge `W` entry by entry (`diag_min..diag_max` on the diagonal,
    /// `offdiag_max` off it), as an autopilot does.
    pub elementwise: bool,
    /// Largest allowed condition number of `W`.
    pub cond_max: f64,
    /// Largest allowed `|b|`, in multiples of the mean reference magnitude
    /// (infinite by default).
    pub bias_max_f: f64,
    /// Largest allowed distance from the centre `b` to the samples' mean, in
    /// data radii, measured after calibration (`|W (mean - b)| / F`): the
    /// calibrated samples lie on a sphere of radius `F`, so their mean lies
    /// within one radius of the centre unless the fit left the data.
    pub centre_max_radii: f64,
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
            elementwise: false,
            cond_max: 10.0,
            bias_max_f: f64::INFINITY,
            centre_max_radii: 1.5,
            radius_ratio_max: 5.0,
        }
    }
}

impl Plausibility {
    /// A drone autopilot's limits (`--limits autopilot`): `W`'s entries one
    /// by one (diagonal 0.2 to 5, off-diagonal below 1) and `|b|` at most 4
    /// times the reference field.
    ///
    /// ```
    /// let p = calib::batch::Plausibility::autopilot();
    /// assert_eq!((p.bias_max_f, p.elementwise), (4.0, true));
    /// assert!(calib::batch::Plausibility::default().bias_max_f.is_infinite());
    /// ```
    pub fn autopilot() -> Plausibility {
        Plausibility {
            bias_max_f: 4.0,
            elementwise: true,
            ..Plausibility::default()
        }
    }
}

/// Checks a fitted calibration against the plausibility bounds.
pub(crate) fn check_plausible(
    method: FitMethod,
    c: &Calibration,
    data: &Data,
    bounds: &Plausibility,
) -> Result<(), CalibError> {
    let f_mean = data.f_mean;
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
    if !bounds.elementwise {
        let sv = nalgebra::Matrix3::from_fn(|i, j| w[i][j]).singular_values();
        for s in sv.iter() {
            if !(bounds.diag_min..=bounds.diag_max).contains(s) {
                return fail(format!(
                    "a principal scale of the soft iron W is {s:.3}, outside {}..{}: the log lacks orientation coverage along that direction (try --model bias or a log with more turns)",
                    bounds.diag_min, bounds.diag_max
                ));
            }
        }
    }
    for j in (0..3).filter(|_| bounds.elementwise) {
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
        return fail(format!("|b| = {bn:.4} is more than {} times the reference field {f_mean:.4} (the autopilot limits; the default has none)", bounds.bias_max_f));
    }
    // The samples' mean, seen through the calibration: calibrated samples
    // lie on the sphere of radius F, so their mean lies within it. Judged in
    // the calibrated space, not in raw units over W's mean scale, so that an
    // axis that W stretches (a long ellipsoid) is measured by its own length.
    let off = nalgebra::Vector3::from(c.apply(data.m_mean.into())).norm();
    if off > bounds.centre_max_radii * f_mean {
        return fail(format!(
            "the centre is {:.1} data radii from the samples' mean (limit {}): the centre left the data",
            off / f_mean,
            bounds.centre_max_radii
        ));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::StaticOptions;
    use crate::Inputs;

    /// A sensor turned through many orientations with `b` of 30 times F
    /// (a raw phone magnetometer's hard iron): plausible by default, not by
    /// the autopilot's limits; a centre away from the data is never.
    #[test]
    fn huge_hard_iron_is_plausible_but_a_centre_off_the_data_is_not() {
        let f = 50.0;
        let b = [1500.0, -200.0, 300.0];
        let mag: Vec<[f64; 3]> = (0..400)
            .map(|i| {
                let (a, e) = (i as f64 * 0.37, ((i * 7 % 400) as f64 / 400.0 - 0.5) * 3.0);
                [
                    b[0] + f * e.cos() * a.cos(),
                    b[1] + f * e.cos() * a.sin(),
                    b[2] + f * e.sin(),
                ]
            })
            .collect();
        let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.02).collect();
        let inputs = Inputs {
            mag: &mag,
            f_ref: &[f; 400],
            field_ned: None,
            accel: None,
            course_deg: None,
            speed_mps: None,
            t_s: &t,
        };
        let data = Data::prepare(&inputs, false, &StaticOptions::default()).unwrap();
        let good = Calibration {
            bias: b,
            ..Calibration::IDENTITY
        };
        let check =
            |c: &Calibration, p: &Plausibility| check_plausible(FitMethod::Batch, c, &data, p);
        assert!(check(&good, &Plausibility::default()).is_ok());
        let e = check(&good, &Plausibility::autopilot()).unwrap_err();
        assert!(e.to_string().contains("autopilot"), "{e}");
        let off = Calibration {
            bias: [b[0] + 3.0 * f, b[1], b[2]],
            ..Calibration::IDENTITY
        };
        let e = check(&off, &Plausibility::default()).unwrap_err();
        assert!(e.to_string().contains("left the data"), "{e}");
    }
}
