//! Autopilot parameters out (`calibrate --save-params p.param
//! --params-format ardupilot|px4`): a calibration `m_cal = W (m - b)` as the
//! autopilot's own compass parameters, in its own signs and units.
//!
//! - ArduPilot (`AP_Compass_Backend::correct_field`): `corrected = M (scale
//!   (raw + Ofs)) + motor`, with `raw` already rotated into the body frame,
//!   `Ofs` in milligauss, `M` symmetric (diagonal `COMPASS_DIA*_X..Z`,
//!   off-diagonal `COMPASS_ODI*_X..Z` = xy, xz, yz). So `Ofs = -b` in mG,
//!   `COMPASS_SCALE* = 1` and `M = W`. Motor compensation is left alone.
//! - PX4 (`sensor_calibration::Magnetometer::Correct`): `corrected = R (S
//!   (raw - offset))`, with `raw` in the sensor's own frame, `offset`
//!   (`CAL_MAGn_XOFF..ZOFF`) in gauss, `S` symmetric (diagonal
//!   `CAL_MAGn_XSCALE..ZSCALE`, off-diagonal `CAL_MAGn_XODIAG..ZODIAG` = xy,
//!   xz, yz) and `R` the mounting rotation into the body frame. A calibration
//!   fitted in the body frame (`W`, `b` of `R raw`) becomes `S = R^T W R`,
//!   `offset = R^T b`.
//!
//! Both autopilots hold a symmetric matrix only. A fitted `W` that is not
//! symmetric is `Q P` (polar decomposition: `Q` a rotation, `P` symmetric
//! positive definite); the parameters hold `P`, so the autopilot's field is
//! the calibrated field turned by `Q^T`: the same magnitude, headings off by
//! up to the angle of `Q`, which [`AutopilotParams::notes`] states.

use std::fmt::Write as _;
use std::path::Path;
use std::str::FromStr;

use magtypes::Calibration;
use nalgebra::{Matrix3, Vector3};

use crate::MagUnit;

/// Which autopilot's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AutopilotFormat {
    /// ArduPilot `COMPASS_OFS*`, `COMPASS_DIA*`, `COMPASS_ODI*`, `COMPASS_SCALE*`.
    ArduPilot,
    /// PX4 `CAL_MAGn_XOFF..`, `XSCALE..`, `XODIAG..`.
    Px4,
}

impl FromStr for AutopilotFormat {
    type Err = AutopilotError;
    fn from_str(s: &str) -> Result<AutopilotFormat, AutopilotError> {
        match s {
            "ardupilot" => Ok(AutopilotFormat::ArduPilot),
            "px4" => Ok(AutopilotFormat::Px4),
            other => Err(AutopilotError::UnknownFormat(other.to_string())),
        }
    }
}

/// The calibration cannot be written as autopilot parameters.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AutopilotError {
    /// `--params-format` is neither `ardupilot` nor `px4`.
    #[error("--params-format {0}: give ardupilot or px4")]
    UnknownFormat(String),
    /// The autopilot has no calibration slot for this instance.
    #[error(
        "--mag-instance {instance}: {format} holds calibrations for instances 0 to {max} only"
    )]
    NoSlot {
        /// The autopilot.
        format: &'static str,
        /// The instance asked.
        instance: u8,
        /// The last instance it holds.
        max: u8,
    },
    /// `W` is singular, a reflection, or not finite.
    #[error(
        "the calibration's soft-iron matrix W is {0}: it cannot be written as autopilot parameters"
    )]
    BadMatrix(&'static str),
    /// Writing the file failed.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
}

/// Parameters to set on the autopilot, in order, and what to know.
#[derive(Debug, Clone, PartialEq)]
pub struct AutopilotParams {
    /// Which autopilot.
    pub format: AutopilotFormat,
    /// `(name, value)` in the autopilot's units.
    pub values: Vec<(String, f64)>,
    /// One sentence each (the symmetric part taken, what is left alone).
    pub notes: Vec<String>,
}

/// The parameter-name stem of an instance: ArduPilot `""`, `"2"`, `"3"`;
/// PX4 `"0"`..`"3"`.
fn slot(format: AutopilotFormat, instance: u8) -> Result<String, AutopilotError> {
    let (name, max) = match format {
        AutopilotFormat::ArduPilot => ("ArduPilot", 2),
        AutopilotFormat::Px4 => ("PX4", 3),
    };
    if instance > max {
        return Err(AutopilotError::NoSlot {
            format: name,
            instance,
            max,
        });
    }
    Ok(match format {
        AutopilotFormat::ArduPilot if instance == 0 => String::new(),
        AutopilotFormat::ArduPilot => (instance + 1).to_string(),
        AutopilotFormat::Px4 => instance.to_string(),
    })
}

impl AutopilotParams {
    /// The parameters of `cal` (in `unit`, fitted in the body frame) for
    /// magnetometer `instance`. `sensor_to_body` is PX4's mounting rotation
    /// `R` (`CAL_MAGn_ROT`/`SENS_BOARD_ROT`) when the fit was on the raw
    /// field rotated into the body frame; None for the identity.
    ///
    /// ```
    /// use logio::autopilot::{AutopilotFormat, AutopilotParams};
    /// let cal = magtypes::Calibration { bias: [0.1, -0.2, 0.05], soft_iron: magtypes::Calibration::IDENTITY.soft_iron };
    /// let p = AutopilotParams::new(&cal, logio::MagUnit::Gauss, AutopilotFormat::ArduPilot, 0, None).unwrap();
    /// assert_eq!(p.values[0], ("COMPASS_OFS_X".to_string(), -100.0)); // mG, the negative of the bias
    /// ```
    pub fn new(
        cal: &Calibration,
        unit: MagUnit,
        format: AutopilotFormat,
        instance: u8,
        sensor_to_body: Option<[[f64; 3]; 3]>,
    ) -> Result<AutopilotParams, AutopilotError> {
        let s = slot(format, instance)?;
        let w = Matrix3::from_fn(|i, j| cal.soft_iron[i][j]);
        let b = Vector3::from(cal.bias);
        if !w.iter().chain(b.iter()).all(|x| x.is_finite()) {
            return Err(AutopilotError::BadMatrix("not finite"));
        }
        let det = w.determinant();
        if det == 0.0 {
            return Err(AutopilotError::BadMatrix("singular"));
        }
        if det < 0.0 {
            return Err(AutopilotError::BadMatrix(
                "a reflection (negative determinant)",
            ));
        }
        let mut notes = Vec::new();
        let svd = w.svd(true, true);
        let (u, vt) = (svd.u.unwrap_or_default(), svd.v_t.unwrap_or_default());
        let q = u * vt;
        let p = vt.transpose() * Matrix3::from_diagonal(&svd.singular_values) * vt;
        let p = (p + p.transpose()) * 0.5;
        let angle = ((q.trace() - 1.0) / 2.0)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        if angle > 1e-6 {
            notes.push(format!(
                "W is not symmetric: it turns the field by {angle:.3} deg, which the autopilot's symmetric matrix cannot hold; the parameters hold W's symmetric part (the field's magnitude is kept, headings may be off by up to {angle:.3} deg)"
            ));
        }
        let to = |u: MagUnit| unit.nt_per_unit() / u.nt_per_unit();
        let axes = ["X", "Y", "Z"];
        let mut values = Vec::new();
        match format {
            AutopilotFormat::ArduPilot => {
                let ofs = -b * to(MagUnit::MilliGauss);
                for (a, x) in axes.iter().zip(ofs.iter()) {
                    values.push((format!("COMPASS_OFS{s}_{a}"), *x));
                }
                for (a, k) in axes.iter().zip(0..3) {
                    values.push((format!("COMPASS_DIA{s}_{a}"), p[(k, k)]));
                }
                for (a, (i, j)) in axes.iter().zip([(0, 1), (0, 2), (1, 2)]) {
                    values.push((format!("COMPASS_ODI{s}_{a}"), p[(i, j)]));
                }
                values.push((format!("COMPASS_SCALE{s}"), 1.0));
                notes.push(format!(
                    "ArduPilot compass {instance}: COMPASS_OFS{s}_* in mG (the negative of the hard iron), COMPASS_DIA{s}/ODI{s} the soft-iron matrix, COMPASS_SCALE{s} = 1; motor compensation (COMPASS_MOT*) is left as it is"
                ));
            }
            AutopilotFormat::Px4 => {
                let r = sensor_to_body
                    .map_or(Matrix3::identity(), |r| Matrix3::from_fn(|i, j| r[i][j]));
                let sp = r.transpose() * p * r;
                let sp = (sp + sp.transpose()) * 0.5;
                let off = r.transpose() * b * to(MagUnit::Gauss);
                for (a, x) in axes.iter().zip(off.iter()) {
                    values.push((format!("CAL_MAG{s}_{a}OFF"), *x));
                }
                for (a, k) in axes.iter().zip(0..3) {
                    values.push((format!("CAL_MAG{s}_{a}SCALE"), sp[(k, k)]));
                }
                for (a, (i, j)) in axes.iter().zip([(0, 1), (0, 2), (1, 2)]) {
                    values.push((format!("CAL_MAG{s}_{a}ODIAG"), sp[(i, j)]));
                }
                notes.push(format!(
                    "PX4 CAL_MAG{s}: offsets in gauss in the sensor's frame, the scale matrix S = R^T W R{}; CAL_MAG{s}_ID, _ROT and the power compensation are left as they are",
                    if sensor_to_body.is_some() { " with the log's mounting rotation R" } else { " (R = identity: the fit was in the sensor's frame)" }
                ));
            }
        }
        Ok(AutopilotParams {
            format,
            values,
            notes,
        })
    }

    /// The file, in the format the autopilot's ground station loads:
    /// ArduPilot `NAME,VALUE` lines (Mission Planner, MAVProxy); PX4
    /// QGroundControl's `1<TAB>1<TAB>NAME<TAB>VALUE<TAB>9` (vehicle, component,
    /// name, value, type 9 = float). `#` lines are comments in both.
    pub fn to_text(&self) -> String {
        let mut text = String::from("# magswarm calibration\n");
        for n in &self.notes {
            let _ = writeln!(text, "# {n}");
        }
        for (name, v) in &self.values {
            let _ = match self.format {
                AutopilotFormat::ArduPilot => writeln!(text, "{name},{v}"),
                AutopilotFormat::Px4 => writeln!(text, "1\t1\t{name}\t{v}\t9"),
            };
        }
        text
    }

    /// Write [`AutopilotParams::to_text`] to `path`.
    pub fn save(&self, path: &Path) -> Result<(), AutopilotError> {
        std::fs::write(path, self.to_text()).map_err(|source| AutopilotError::Io {
            file: path.display().to_string(),
            source,
        })
    }
}
