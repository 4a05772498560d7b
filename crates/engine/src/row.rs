//! One row at a time: the calibrated field, `F_ref`, the magnitude error and
//! the heading, with the metrics accumulated. The in-memory calibration, the
//! streaming `apply` and an embedder's own loop all use this one
//! [`RowCalibrator`].

use std::collections::BTreeMap;

use calib::batch::{Mounting, WindowTrack};
use calib::heading::{magnetic_heading_deg, true_heading_deg};
use calib::metrics::{ErrorStats, SectionStats};
use calib::per_sample::PerSampleFit;
use calib::quality::{Quality, QualityAccumulator, QualitySample};
use calib::Calibration;
use nalgebra::{Matrix3, Vector3};

use crate::fit::Fitted;
use crate::reference::{RefAt, Reference};

/// One row in: units and frames as [`crate::Samples`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time, seconds (the axis of the reference; rows in increasing time).
    pub t_s: f64,
    /// Raw magnetometer, sensor frame, data unit.
    pub mag: [f64; 3],
    /// Gravity as the accelerometer sees it (specific force, sensor frame,
    /// m/s^2), for tilt compensation; None: the heading is taken level.
    pub gravity: Option<[f64; 3]>,
    /// GPS ground speed, m/s; NaN where absent.
    pub speed_mps: f64,
    /// GPS course over ground, degrees from true north; NaN where absent.
    pub course_deg: f64,
    /// Section label index (0: none), for the per-section errors.
    pub section: u16,
}

impl Sample {
    /// A row with only a time and a field: no gravity, GPS or section.
    pub fn new(t_s: f64, mag: [f64; 3]) -> Sample {
        Sample {
            t_s,
            mag,
            gravity: None,
            speed_mps: f64::NAN,
            course_deg: f64::NAN,
            section: 0,
        }
    }
}

/// One row out: the calibrated log's columns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowOut {
    /// Calibrated field, sensor frame, data unit (`mx_cal, my_cal, mz_cal`).
    pub m_cal: [f64; 3],
    /// The reference here (`F_ref` is `reference.f`).
    pub reference: RefAt,
    /// Signed magnitude error `|m_cal| - F_ref`, data unit (`err`).
    pub err: f64,
    /// Magnetic heading, degrees in [0, 360); NaN where undefined.
    pub heading_deg: f64,
    /// True heading (magnetic plus the model's declination); NaN without one.
    pub heading_true_deg: f64,
    /// The window method's flags for the row.
    pub flags: Option<u8>,
    /// The per-sample method's own parameters for the row.
    pub sample_fit: Option<PerSampleFit>,
    /// Flagged as an external disturbance (|err| above the fit's outlier
    /// limit) and scored apart.
    pub disturbed: bool,
    /// Fast enough and undisturbed for the verdict's heading-against-course
    /// figure, which also leaves out rows whose course turns faster than
    /// [`calib::quality::MAX_COURSE_RATE_DPS`]: the rows after decide that
    /// ([`calib::quality::for_each_turning`]).
    pub heading_scored: bool,
}

/// The extra output columns after the input's own.
pub fn output_columns(per_sample: bool, flags: bool) -> Vec<&'static str> {
    let mut c = vec![
        "mx_cal",
        "my_cal",
        "mz_cal",
        "F_ref",
        "err",
        "heading_deg",
        "heading_true_deg",
    ];
    if per_sample {
        c.extend(["bx", "by", "bz", "sx", "sy", "sz", "fitness"]);
    }
    if flags {
        c.push("flags");
    }
    c
}

impl RowOut {
    /// Appends the row's values in the order of [`output_columns`].
    pub fn extend_columns(&self, out: &mut Vec<f64>) {
        out.extend_from_slice(&self.m_cal);
        out.extend([
            self.reference.f,
            self.err,
            self.heading_deg,
            self.heading_true_deg,
        ]);
        if let Some(f) = &self.sample_fit {
            out.extend_from_slice(&f.bias);
            out.extend_from_slice(&f.scale);
            out.push(f.fitness);
        }
        if let Some(fl) = self.flags {
            out.push(f64::from(fl));
        }
    }
}

/// What the rows scored.
#[derive(Debug, Clone, PartialEq)]
pub struct Scores {
    /// Rows calibrated.
    pub rows: u64,
    /// `err` over all rows.
    pub overall: Option<ErrorStats>,
    /// `err` per section label.
    pub sections: BTreeMap<String, ErrorStats>,
    /// Quality figures.
    pub quality: Quality,
}

/// How the calibration of a row is found.
#[derive(Debug, Clone)]
enum Params {
    /// One set (`single`: the quality's cond(W) and |b| are of it).
    One { single: bool },
    /// The window method: the set of the window whose centre is nearest,
    /// and the fit's flags per row.
    Window(WindowTrack, Vec<u8>),
    /// The per-sample method: the caller gives each row's fit.
    PerSample,
}

/// Calibrates rows one at a time, in time order, and scores them.
///
/// ```
/// use engine::{Reference, RowCalibrator, Sample};
/// let c = calib::Calibration::from_bias_scale([0.1, 0.0, 0.0], [1.0; 3]);
/// let mut rows = RowCalibrator::new(c, Reference::sphere(0.5));
/// let out = rows.push(&Sample::new(0.0, [0.6, 0.0, 0.0]));
/// assert!((out.m_cal[0] - 0.5).abs() < 1e-12 && out.err.abs() < 1e-12);
/// assert_eq!(rows.finish(&[]).rows, 1);
/// ```
#[derive(Debug, Clone)]
pub struct RowCalibrator {
    calibration: Calibration,
    params: Params,
    heading_calibration: Option<Calibration>,
    sensor_to_vehicle: Option<Matrix3<f64>>,
    reference: Reference,
    hint: usize,
    disturbance_limit: Option<f64>,
    sections: SectionStats,
    quality: QualityAccumulator,
    row: usize,
}

impl RowCalibrator {
    /// One calibration for every row, against `reference`.
    pub fn new(calibration: Calibration, reference: Reference) -> RowCalibrator {
        RowCalibrator {
            calibration,
            params: Params::One { single: true },
            heading_calibration: None,
            sensor_to_vehicle: None,
            reference,
            hint: 0,
            disturbance_limit: None,
            sections: SectionStats::default(),
            quality: QualityAccumulator::default(),
            row: 0,
        }
    }

    /// A vector fit's mounting: heading and gravity are taken in the vehicle
    /// frame through it.
    pub fn with_mounting(mut self, mounting: &Mounting) -> RowCalibrator {
        self.heading_calibration = Some(calib::vector::vehicle_calibration(
            &self.calibration,
            mounting,
        ));
        self.sensor_to_vehicle = Some(rotation(mounting));
        self
    }

    /// Rows whose |err| exceeds `limit` (data unit) are scored as disturbed.
    pub fn with_disturbance_limit(mut self, limit: Option<f64>) -> RowCalibrator {
        self.disturbance_limit = limit;
        self
    }

    /// Saved parameters (`calibrate --save-params`), with their mounting and
    /// disturbance limit, against `reference`.
    ///
    /// ```
    /// let params = logio::Params::new(calib::Calibration::IDENTITY, logio::MagUnit::Gauss, "batch", logio::Reference::Sphere { radius: 0.5 });
    /// let mut rows = engine::RowCalibrator::from_params(&params, engine::Reference::sphere(0.5));
    /// assert_eq!(rows.push(&engine::Sample::new(0.0, [0.3, 0.4, 0.0])).err, 0.0);
    /// ```
    pub fn from_params(params: &logio::Params, reference: Reference) -> RowCalibrator {
        let rows = RowCalibrator::new(params.calibration, reference)
            .with_disturbance_limit(params.disturbance_limit);
        match &params.mounting {
            Some(mounting) => rows.with_mounting(mounting),
            None => rows,
        }
    }

    /// The rows of a fit: its calibration (or windows), mounting and outlier
    /// limit (beyond the fit's `reject_k` robust sigmas of the magnitude
    /// error a row is an external disturbance, scored apart).
    pub fn from_fitted(fitted: &Fitted, reference: Reference) -> RowCalibrator {
        let Fitted::Set {
            fit,
            calibration,
            heading_calibration,
        } = fitted
        else {
            let mut rows = RowCalibrator::new(Calibration::IDENTITY, reference);
            rows.params = Params::PerSample;
            return rows;
        };
        let mut rows = RowCalibrator::new(*calibration, reference);
        rows.heading_calibration = *heading_calibration;
        if let Some(f) = fit {
            rows.sensor_to_vehicle = f.mounting.as_ref().map(rotation);
            if f.sigma_magnitude.is_finite() && f.sigma_magnitude > 0.0 {
                rows.disturbance_limit =
                    Some(calib::batch::Robust::default().reject_k * f.sigma_magnitude);
            }
            if let Some(w) = &f.window {
                rows.params = Params::Window(w.clone(), f.flags.clone());
            }
        }
        rows
    }

    /// The reference the rows are scored against.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// The rotation from the sensor to the vehicle frame, if a mounting is known.
    pub fn sensor_to_vehicle(&self) -> Option<[[f64; 3]; 3]> {
        self.sensor_to_vehicle
            .map(|r| std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)])))
    }

    /// The outlier limit on |err| in use, data unit.
    pub fn disturbance_limit(&self) -> Option<f64> {
        self.disturbance_limit
    }

    /// The next row. For the per-sample method use [`RowCalibrator::push_fitted`].
    pub fn push(&mut self, s: &Sample) -> RowOut {
        let p = self.reference.at(&mut self.hint, s.t_s);
        let (c, flags) = match &self.params {
            Params::Window(w, flags) => (
                window_calibration(w, s.t_s).unwrap_or(self.calibration),
                Some(flags.get(self.row).copied().unwrap_or(0)),
            ),
            _ => (self.calibration, None),
        };
        let m_cal = c.apply(s.mag);
        let m_heading = self.heading_calibration.map_or(m_cal, |h| h.apply(s.mag));
        self.score(s, p, m_cal, m_heading, flags, None)
    }

    /// The next row with its own per-sample parameters.
    pub fn push_fitted(&mut self, s: &Sample, fit: &PerSampleFit) -> RowOut {
        let p = self.reference.at(&mut self.hint, s.t_s);
        let m_cal = fit.apply(s.mag);
        self.score(s, p, m_cal, m_cal, None, Some(*fit))
    }

    fn score(
        &mut self,
        s: &Sample,
        p: RefAt,
        m_cal: [f64; 3],
        m_heading: [f64; 3],
        flags: Option<u8>,
        sample_fit: Option<PerSampleFit>,
    ) -> RowOut {
        self.row += 1;
        let gravity_vehicle = s.gravity.map(|a| match &self.sensor_to_vehicle {
            Some(r) => (r * Vector3::from(a)).into(),
            None => a,
        });
        let err = Vector3::from(m_cal).norm() - p.f;
        let heading = magnetic_heading_deg(m_heading, gravity_vehicle).unwrap_or(f64::NAN);
        let heading_true = match p.d_deg {
            Some(d) if heading.is_finite() => true_heading_deg(heading, d),
            _ => f64::NAN,
        };
        self.sections.push(err, s.section);
        let quality = QualitySample {
            m_cal,
            f_ref: p.f,
            t_s: s.t_s,
            heading_deg: heading_true.is_finite().then_some(heading_true),
            course_deg: Some(s.course_deg),
            speed_mps: Some(s.speed_mps),
            accel: s.gravity,
            inclination_deg: p.i_deg,
            disturbed: self.disturbance_limit.is_some_and(|l| err.abs() > l),
        };
        self.quality.push(&quality);
        RowOut {
            m_cal,
            reference: p,
            err,
            heading_deg: heading,
            heading_true_deg: heading_true,
            flags,
            sample_fit,
            disturbed: quality.disturbed,
            heading_scored: quality.heading_difference_deg().is_some(),
        }
    }

    /// The scores of the rows pushed; `section_labels` name the section
    /// indices (index 0, the empty label, is not reported apart).
    pub fn finish(self, section_labels: &[String]) -> Scores {
        let single = matches!(self.params, Params::One { single: true });
        Scores {
            rows: self.row as u64,
            overall: self.sections.overall(),
            sections: self
                .sections
                .sections()
                .into_iter()
                .filter(|(label, _)| *label != 0)
                .map(|(label, s)| (section_labels[label as usize].clone(), s))
                .collect(),
            quality: self.quality.finish(single.then_some(&self.calibration)),
        }
    }
}

fn rotation(m: &Mounting) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| m.sensor_to_vehicle[i][j])
}

/// The window calibration whose span centre is nearest `t_s`.
fn window_calibration(w: &WindowTrack, t_s: f64) -> Option<Calibration> {
    let k = w.spans_s.partition_point(|s| 0.5 * (s[0] + s[1]) <= t_s);
    let centre = |i: usize| 0.5 * (w.spans_s[i][0] + w.spans_s[i][1]);
    let best = match k {
        0 => 0,
        k if k >= w.spans_s.len() => w.spans_s.len().checked_sub(1)?,
        k => {
            if (t_s - centre(k - 1)).abs() <= (centre(k) - t_s).abs() {
                k - 1
            } else {
                k
            }
        }
    };
    w.calibrations.get(best).copied()
}
