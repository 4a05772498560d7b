//! How good is a calibration? The figures of the summary and a verdict.
//!
//! Everything accumulates sample by sample ([`QualityAccumulator`]), so a
//! 10-million-row log is scored in one pass with bounded memory (8 bytes per
//! sample moving above the course speed, for the circular statistics).
//!
//! - Magnitude: [`ErrorStats`] of `||m_cal|| - F` (what every method
//!   minimises, so a small value alone proves little).
//! - Heading consistency: the calibrated true heading against GPS course,
//!   on rows above [`MIN_COURSE_SPEED_MPS`], not turning faster than
//!   [`MAX_COURSE_RATE_DPS`] (where the GPS latency and the course filter
//!   lag the heading) and not flagged as disturbed (as the magnitude check);
//!   the circular mean of the difference (mounting yaw, unknown declination
//!   error) is removed and the circular RMS of the rest is reported. The
//!   removed mean is reported too: the verdict cannot see a wrong mount yaw.
//! - Dip: with an accelerometer, while quasi-static, the angle between the
//!   calibrated field and the horizontal plane against the model's
//!   inclination; its spread shows a wrong vertical axis.
//! - Conditioning `cond(W)` and `|b|` of a single-parameter-set calibration.
//! - Orientation coverage: the share of 26 direction bins that the
//!   normalised calibrated field visits. A magnitude-only fit can only be
//!   trusted in directions it has seen.

use std::collections::VecDeque;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::heading::{wrap_180, STANDARD_GRAVITY_MPS2};
use crate::metrics::{ErrorStats, StatsAccumulator};
use crate::model::Calibration;

/// GPS course is a heading reference only above this ground speed.
pub const MIN_COURSE_SPEED_MPS: f64 = 5.0;
/// GPS course is a heading reference only while it turns slower than this,
/// deg/s: in a hard turn the receiver's latency and filter lag the heading
/// (0.3 s at 10 deg/s is 3 deg).
pub const MAX_COURSE_RATE_DPS: f64 = 5.0;
/// The course rate is taken over this half width either side of a row,
/// seconds: 2 s in all spans at least 1.5 fix intervals of a 1 Hz receiver.
pub const COURSE_RATE_HALF_WINDOW_S: f64 = 1.0;
/// A sample is quasi-static when `| |a| - g |` is below this. Sustained
/// horizontal acceleration passes the test (1 m/s^2 changes |a| by 0.05):
/// the dip spread on a car includes it.
pub const QUASI_STATIC_TOL_MPS2: f64 = 0.1;
/// Number of direction bins: the 26 neighbours of a cube's centre (faces,
/// edges and corners), each vector assigned to the nearest.
pub const COVERAGE_BINS: usize = 26;
/// A bin counts as visited when it holds at least this share of the samples
/// (and at least one), so a few stray samples do not count as coverage.
pub const MIN_BIN_SHARE: f64 = 0.001;

/// Heading against GPS course.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HeadingConsistency {
    /// Circular RMS of `heading - course` after removing its circular mean, degrees.
    pub rms_deg: f64,
    /// The removed circular mean of `heading - course`, degrees.
    pub offset_deg: f64,
    /// Samples used.
    pub n: usize,
    /// Samples above the speed left out because the course turned faster
    /// than [`MAX_COURSE_RATE_DPS`].
    #[serde(default)]
    pub turning: usize,
    /// Samples above the speed left out because they were flagged as disturbed.
    #[serde(default)]
    pub disturbed: usize,
}

/// Measured dip minus the model's inclination, quasi-static samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DipSpread {
    /// Population standard deviation, degrees.
    pub std_deg: f64,
    /// Mean, degrees.
    pub mean_deg: f64,
    /// Samples used.
    pub n: usize,
}

/// Direction bins visited by the normalised calibrated field.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Coverage {
    /// `bins_visited / bins`.
    pub fraction: f64,
    /// Bins holding at least [`MIN_BIN_SHARE`] of the samples.
    pub bins_visited: usize,
    /// Number of bins ([`COVERAGE_BINS`]).
    pub bins: usize,
}

/// The quality figures of one calibrated log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Quality {
    /// Magnitude error over all rows, data unit.
    pub magnitude: Option<ErrorStats>,
    /// Mean reference magnitude, data unit (the scale of the thresholds).
    pub mean_f_ref: Option<f64>,
    /// Against GPS course, when the log has it.
    pub heading: Option<HeadingConsistency>,
    /// With an accelerometer and a model inclination.
    pub dip: Option<DipSpread>,
    /// `cond(W)` when the method gives one parameter set.
    pub condition_number: Option<f64>,
    /// `|b|`, data unit, when the method gives one parameter set.
    pub bias_norm: Option<f64>,
    /// Orientation coverage.
    pub coverage: Coverage,
    /// Magnitude error over the samples not flagged as disturbed (None when
    /// none was flagged: then it is `magnitude`).
    pub magnitude_undisturbed: Option<ErrorStats>,
    /// Samples flagged as an external disturbance (a tunnel, power lines).
    pub disturbed_samples: usize,
}

/// What one sample contributes; absent columns are `None` (or NaN).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QualitySample {
    /// Calibrated field, sensor frame, data unit.
    pub m_cal: [f64; 3],
    /// Reference magnitude, data unit.
    pub f_ref: f64,
    /// Time, seconds (for the course rate; rows in time order).
    pub t_s: f64,
    /// Calibrated true heading, degrees.
    pub heading_deg: Option<f64>,
    /// GPS course over ground, degrees from true north.
    pub course_deg: Option<f64>,
    /// GPS ground speed, m/s.
    pub speed_mps: Option<f64>,
    /// Accelerometer, sensor frame, specific force, m/s^2.
    pub accel: Option<[f64; 3]>,
    /// The model's inclination here, degrees.
    pub inclination_deg: Option<f64>,
    /// Flagged as an external disturbance (its magnitude departs from the
    /// reference by more than the fit's outlier limit): scored apart.
    pub disturbed: bool,
}

impl QualitySample {
    /// `heading - course`, wrapped to [-180, 180), when the sample may count
    /// in the heading-against-course figure (moving above
    /// [`MIN_COURSE_SPEED_MPS`], both finite, not disturbed); the report
    /// marks those rows. The accumulator leaves out hard turns too
    /// ([`MAX_COURSE_RATE_DPS`]), which one row alone cannot tell.
    ///
    /// ```
    /// use calib::quality::QualitySample;
    /// let s = QualitySample { heading_deg: Some(355.0), course_deg: Some(5.0), speed_mps: Some(9.0), ..Default::default() };
    /// assert_eq!(s.heading_difference_deg(), Some(-10.0));
    /// assert_eq!(QualitySample { speed_mps: Some(1.0), ..s }.heading_difference_deg(), None);
    /// assert_eq!(QualitySample { disturbed: true, ..s }.heading_difference_deg(), None);
    /// ```
    pub fn heading_difference_deg(&self) -> Option<f64> {
        match (self.heading_deg, self.course_deg, self.speed_mps) {
            (Some(h), Some(c), Some(v))
                if h.is_finite()
                    && c.is_finite()
                    && v > MIN_COURSE_SPEED_MPS
                    && !self.disturbed =>
            {
                Some(wrap_180(h - c))
            }
            _ => None,
        }
    }
}

/// One-pass accumulation of [`Quality`].
#[derive(Debug, Clone, Default)]
pub struct QualityAccumulator {
    magnitude: StatsAccumulator,
    undisturbed: StatsAccumulator,
    disturbed: usize,
    f_sum: f64,
    f_n: usize,
    heading_diff_deg: Vec<f64>,
    course_rate: CourseRate,
    heading_turning: usize,
    heading_disturbed: usize,
    dip: StatsAccumulator,
    bins: [u64; COVERAGE_BINS],
    binned: u64,
}

impl QualityAccumulator {
    /// Adds one sample.
    pub fn push(&mut self, s: &QualitySample) {
        let e = Vector3::from(s.m_cal).norm() - s.f_ref;
        self.magnitude.push(e);
        if s.disturbed {
            self.disturbed += 1;
        } else {
            self.undisturbed.push(e);
        }
        if s.f_ref.is_finite() {
            self.f_sum += s.f_ref;
            self.f_n += 1;
        }
        if let (Some(c), Some(v)) = (s.course_deg, s.speed_mps) {
            if course_counted(s.t_s, c, v) {
                let diff = s.heading_difference_deg().unwrap_or(f64::NAN);
                self.heading_disturbed += usize::from(s.disturbed);
                let (scored, turning) = (&mut self.heading_diff_deg, &mut self.heading_turning);
                self.course_rate
                    .push(s.t_s, c, diff, |d, rate| gate(scored, turning, d, rate));
            }
        }
        if let (Some(a), Some(i_ref)) = (s.accel, s.inclination_deg) {
            if let Some(dip) = measured_dip_deg(s.m_cal, a) {
                self.dip.push(dip - i_ref);
            }
        }
        if let Some(k) = direction_bin(s.m_cal) {
            self.bins[k] += 1;
            self.binned += 1;
        }
    }

    /// The figures; `calibration` is the single parameter set, if any.
    pub fn finish(&self, calibration: Option<&Calibration>) -> Quality {
        // The rows still waiting for their course rate (a few seconds' worth).
        let (mut tail, mut turning) = (Vec::new(), self.heading_turning);
        self.course_rate
            .clone()
            .flush(|d, rate| gate(&mut tail, &mut turning, d, rate));
        let dip = self.dip.stats().map(|s| DipSpread {
            std_deg: s.std,
            mean_deg: s.mean,
            n: s.n,
        });
        let need = ((self.binned as f64 * MIN_BIN_SHARE).ceil() as u64).max(1);
        let visited = self.bins.iter().filter(|&&c| c >= need).count();
        Quality {
            magnitude: self.magnitude.stats(),
            mean_f_ref: (self.f_n > 0).then(|| self.f_sum / self.f_n as f64),
            heading: consistency_of(&[&self.heading_diff_deg, &tail]).map(|h| HeadingConsistency {
                turning,
                disturbed: self.heading_disturbed,
                ..h
            }),
            dip,
            condition_number: calibration.map(Calibration::condition_number),
            bias_norm: calibration.map(Calibration::bias_norm),
            coverage: Coverage {
                fraction: visited as f64 / COVERAGE_BINS as f64,
                bins_visited: visited,
                bins: COVERAGE_BINS,
            },
            magnitude_undisturbed: if self.disturbed > 0 {
                self.undisturbed.stats()
            } else {
                None
            },
            disturbed_samples: self.disturbed,
        }
    }
}

/// Whether a row's course enters the course rate: moving above
/// [`MIN_COURSE_SPEED_MPS`] with a course and a time.
fn course_counted(t_s: f64, course_deg: f64, speed_mps: f64) -> bool {
    course_deg.is_finite() && speed_mps > MIN_COURSE_SPEED_MPS && t_s.is_finite()
}

/// Calls `turning(i)` for each row `i` of `(t_s, course_deg, speed_mps)`
/// whose course turns faster than [`MAX_COURSE_RATE_DPS`], by the rule of
/// the heading figure of [`QualityAccumulator`] (the rate centred over
/// [`COURSE_RATE_HALF_WINDOW_S`], so it is known only after the rows that
/// follow): with [`QualitySample::heading_difference_deg`], the rows that
/// figure counts.
///
/// ```
/// // 10 m/s, straight for 10 s, then a 20 deg/s turn.
/// let rows = (0..200).map(|k| {
///     let t = k as f64 * 0.1;
///     (t, if t < 10.0 { 0.0 } else { 20.0 * (t - 10.0) }, 10.0)
/// });
/// let mut turning = Vec::new();
/// calib::quality::for_each_turning(rows, |i| turning.push(i));
/// assert!(turning.iter().all(|&i| i >= 95) && turning.contains(&150));
/// ```
pub fn for_each_turning(
    rows: impl IntoIterator<Item = (f64, f64, f64)>,
    mut turning: impl FnMut(usize),
) {
    let mut rate = CourseRate::default();
    // The row's index rides in the difference's place (exact below 2^53).
    let mut out = |i: f64, rate_dps: f64| {
        if rate_dps.abs() > MAX_COURSE_RATE_DPS {
            turning(i as usize)
        }
    };
    for (i, (t_s, c, v)) in rows.into_iter().enumerate() {
        if course_counted(t_s, c, v) {
            rate.push(t_s, c, i as f64, &mut out);
        }
    }
    rate.flush(out);
}

/// Keeps a scored difference `d` (NaN: not scored) unless its course turns
/// faster than [`MAX_COURSE_RATE_DPS`] (an unknown rate does not exclude it).
fn gate(scored: &mut Vec<f64>, turning: &mut usize, d: f64, rate_dps: f64) {
    if d.is_nan() {
        return;
    }
    if rate_dps.abs() > MAX_COURSE_RATE_DPS {
        *turning += 1;
    } else {
        scored.push(d);
    }
}

/// The course rate at each row, centred over
/// [`COURSE_RATE_HALF_WINDOW_S`] either side, in one pass: rows wait in a
/// queue until the window after them has passed (a few seconds of rows,
/// whatever the log's length).
#[derive(Debug, Clone, Default)]
struct CourseRate {
    /// Time, course unwrapped since the first row (degrees), and the row's
    /// heading difference (NaN: not scored).
    rows: VecDeque<(f64, f64, f64)>,
    /// The first row not yet given out.
    next: usize,
}

impl CourseRate {
    fn push(&mut self, t_s: f64, course_deg: f64, diff: f64, mut out: impl FnMut(f64, f64)) {
        let unwrapped = match self.rows.back() {
            Some(&(_, u, _)) => u + wrap_180(course_deg - u),
            None => course_deg,
        };
        self.rows.push_back((t_s, unwrapped, diff));
        while self.next < self.rows.len()
            && self.rows[self.next].0 + COURSE_RATE_HALF_WINDOW_S < t_s
        {
            self.emit(&mut out);
        }
        // Rows before the window of the next row to give out are not needed.
        if let Some(&(t_next, _, _)) = self.rows.get(self.next) {
            while self.next > 0 && self.rows[0].0 < t_next - COURSE_RATE_HALF_WINDOW_S {
                self.rows.pop_front();
                self.next -= 1;
            }
        }
    }

    /// Gives out the rows still waiting (their windows cut at the last row).
    fn flush(mut self, mut out: impl FnMut(f64, f64)) {
        while self.next < self.rows.len() {
            self.emit(&mut out);
        }
    }

    fn emit(&mut self, out: &mut impl FnMut(f64, f64)) {
        let (t, _, diff) = self.rows[self.next];
        let lo = self
            .rows
            .partition_point(|r| r.0 < t - COURSE_RATE_HALF_WINDOW_S);
        let hi = self
            .rows
            .partition_point(|r| r.0 <= t + COURSE_RATE_HALF_WINDOW_S)
            - 1;
        let ((t0, u0, _), (t1, u1, _)) = (self.rows[lo], self.rows[hi]);
        let rate = if t1 > t0 {
            (u1 - u0) / (t1 - t0)
        } else {
            f64::NAN
        };
        out(diff, rate);
        self.next += 1;
    }
}

/// The dip (inclination) the sensor sees: the angle of the field below the
/// horizontal plane, with "down" taken from the accelerometer. `None` unless
/// the sample is quasi-static ([`QUASI_STATIC_TOL_MPS2`]) and both vectors are
/// non-zero.
///
/// ```
/// // Level (az = -g), field 70 degrees below the horizon.
/// let (s, c) = 70f64.to_radians().sin_cos();
/// let dip = calib::quality::measured_dip_deg([0.2 * c, 0.0, 0.2 * s], [0.0, 0.0, -9.80665]).unwrap();
/// assert!((dip - 70.0).abs() < 1e-9);
/// ```
pub fn measured_dip_deg(m_cal: [f64; 3], accel: [f64; 3]) -> Option<f64> {
    let (na, nm) = (Vector3::from(accel).norm(), Vector3::from(m_cal).norm());
    if !((na - STANDARD_GRAVITY_MPS2).abs() < QUASI_STATIC_TOL_MPS2 && nm > 0.0 && nm.is_finite()) {
        return None;
    }
    // Specific force points up at rest: down = -a / |a|.
    let down = -(m_cal[0] * accel[0] + m_cal[1] * accel[1] + m_cal[2] * accel[2]) / (na * nm);
    Some(down.clamp(-1.0, 1.0).asin().to_degrees())
}

/// Circular RMS of angle differences (degrees) after removing their
/// circular mean; `None` for none (or when they cancel to no mean direction).
///
/// ```
/// let h = calib::quality::circular_consistency(&[359.0, 1.0, 3.0, 357.0]).unwrap();
/// assert!(h.offset_deg.abs() < 1e-9 && (h.rms_deg - 5f64.sqrt()).abs() < 1e-9);
/// ```
pub fn circular_consistency(diff_deg: &[f64]) -> Option<HeadingConsistency> {
    consistency_of(&[diff_deg])
}

/// [`circular_consistency`] of the differences in `parts` together.
fn consistency_of(parts: &[&[f64]]) -> Option<HeadingConsistency> {
    let all = || parts.iter().flat_map(|p| p.iter());
    let (s, c) = all().fold((0.0, 0.0), |(s, c), d| {
        let (sd, cd) = d.to_radians().sin_cos();
        (s + sd, c + cd)
    });
    let n: usize = parts.iter().map(|p| p.len()).sum();
    if n == 0 || s.hypot(c) == 0.0 {
        return None;
    }
    let offset = s.atan2(c).to_degrees();
    let ms = all().map(|d| wrap_180(d - offset).powi(2)).sum::<f64>() / n as f64;
    Some(HeadingConsistency {
        rms_deg: ms.sqrt(),
        offset_deg: wrap_180(offset),
        n,
        turning: 0,
        disturbed: 0,
    })
}

/// Index of the nearest of the 26 cube directions; `None` for a zero vector.
fn direction_bin(v: [f64; 3]) -> Option<usize> {
    let n = Vector3::from(v).norm();
    if !(n > 0.0 && n.is_finite()) {
        return None;
    }
    let mut best = (0, f64::NEG_INFINITY);
    let mut k = 0;
    for i in -1i32..=1 {
        for j in -1i32..=1 {
            for l in -1i32..=1 {
                if (i, j, l) == (0, 0, 0) {
                    continue;
                }
                let d = [f64::from(i), f64::from(j), f64::from(l)];
                let cos = (d[0] * v[0] + d[1] * v[1] + d[2] * v[2]) / Vector3::from(d).norm();
                if cos > best.1 {
                    best = (k, cos);
                }
                k += 1;
            }
        }
    }
    Some(best.0)
}

/// Pass/fail limits of the [`verdict`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// Magnitude RMSE at most this share of the mean reference (default 2%).
    pub max_rmse_fraction: f64,
    /// `cond(W)` at most this (default 3: a healthy sensor is near 1; fits that
    /// absorb disturbances or an unconstrained axis go far above).
    pub max_condition_number: f64,
    /// Heading against course: circular RMS at most this, degrees (default 5).
    pub max_heading_rms_deg: f64,
    /// Dip spread at most this, degrees (default 3).
    pub max_dip_std_deg: f64,
    /// Coverage at least this share of the bins (default 0.3, about a full
    /// turn plus some tilt). Set `None` for methods that use the field vector,
    /// the dip or the GPS course: they do not need the sensor tumbled.
    pub min_coverage: Option<f64>,
    /// At most this share of the samples may be flagged as disturbed (default
    /// 25%); the magnitude check is over the others.
    pub max_disturbed_fraction: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            max_rmse_fraction: 0.02,
            max_condition_number: 3.0,
            max_heading_rms_deg: 5.0,
            max_dip_std_deg: 3.0,
            min_coverage: Some(0.3),
            max_disturbed_fraction: 0.25,
        }
    }
}

/// Pass or fail, and every reason for a failure (empty when it passes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// True when no threshold is broken.
    pub pass: bool,
    /// One sentence per broken threshold, naming the figure and the limit.
    pub reasons: Vec<String>,
    /// The limits judged by, for the summary.
    pub thresholds: Thresholds,
}

/// Checks `q` against `t`. Figures that are absent (no GPS course, no
/// accelerometer, no single parameter set) are not checked.
///
/// ```
/// use calib::quality::{verdict, QualityAccumulator, QualitySample, Thresholds};
/// let mut acc = QualityAccumulator::default();
/// acc.push(&QualitySample { m_cal: [0.5, 0.0, 0.0], f_ref: 0.5, ..Default::default() });
/// let v = verdict(&acc.finish(Some(&calib::Calibration::IDENTITY)), &Thresholds::default());
/// assert!(!v.pass); // one direction seen: coverage fails
/// assert!(v.reasons[0].contains("coverage"));
/// ```
pub fn verdict(q: &Quality, t: &Thresholds) -> Verdict {
    let mut reasons = Vec::new();
    let scored = q.magnitude_undisturbed.or(q.magnitude);
    let outside = if q.magnitude_undisturbed.is_some() {
        format!(" (outside the {} disturbed samples)", q.disturbed_samples)
    } else {
        String::new()
    };
    if let Some(m) = q.magnitude {
        let share = q.disturbed_samples as f64 / (m.n + m.skipped).max(1) as f64;
        if share > t.max_disturbed_fraction {
            reasons.push(format!(
                "{:.0}% of the samples are disturbed (limit {:.0}%): the environment or the fit is bad",
                share * 100.0,
                t.max_disturbed_fraction * 100.0
            ));
        }
    }
    match (scored, q.mean_f_ref) {
        (Some(m), Some(f)) if m.rmse > t.max_rmse_fraction * f => reasons.push(format!(
            "magnitude rmse {:.4}{outside} is above {}% of the reference field {:.4}",
            m.rmse,
            t.max_rmse_fraction * 100.0,
            f
        )),
        (Some(m), _) if m.skipped > 0 => reasons.push(format!(
            "{} samples have a non-finite calibrated field",
            m.skipped
        )),
        (None, _) | (_, None) => reasons.push("no sample could be scored".to_owned()),
        _ => {}
    }
    if let Some(c) = q.condition_number {
        if c.is_nan() || c > t.max_condition_number {
            reasons.push(format!(
                "cond(W) = {c:.2} is above {}: the fit stretches an axis",
                t.max_condition_number
            ));
        }
    }
    if let Some(h) = q.heading {
        if h.rms_deg > t.max_heading_rms_deg {
            reasons.push(format!(
                "heading differs from gps course by {:.1} deg rms (limit {}; {} rows above {MIN_COURSE_SPEED_MPS} m/s, turning below {MAX_COURSE_RATE_DPS} deg/s, not disturbed)",
                h.rms_deg, t.max_heading_rms_deg, h.n
            ));
        }
    }
    if let Some(d) = q.dip {
        if d.std_deg > t.max_dip_std_deg {
            reasons.push(format!(
                "dip angle spread {:.1} deg is above {} deg",
                d.std_deg, t.max_dip_std_deg
            ));
        }
    }
    if let Some(min) = t.min_coverage {
        if q.coverage.fraction < min {
            reasons.push(format!(
                "orientation coverage {}/{} bins is below {:.0}%: rotate the sensor through more directions",
                q.coverage.bins_visited,
                q.coverage.bins,
                min * 100.0
            ));
        }
    }
    Verdict {
        pass: reasons.is_empty(),
        reasons,
        thresholds: *t,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::heading::Attitude;

    const TOL: f64 = 1e-9;

    #[test]
    fn all_26_bins_are_reachable_and_distinct() {
        let mut seen = [false; COVERAGE_BINS];
        for i in -1i32..=1 {
            for j in -1i32..=1 {
                for l in -1i32..=1 {
                    if let Some(k) = direction_bin([f64::from(i), f64::from(j), f64::from(l)]) {
                        assert!(!seen[k]);
                        seen[k] = true;
                    }
                }
            }
        }
        assert!(seen.iter().all(|&s| s));
    }

    #[test]
    fn level_turn_covers_few_bins_full_rotation_covers_all() {
        let field: [f64; 3] = [0.1755, -0.0436, 0.5110];
        let mut level = QualityAccumulator::default();
        let mut tumble = QualityAccumulator::default();
        for k in 0..3600 {
            let a = Attitude {
                yaw_deg: k as f64 * 0.1,
                ..Attitude::default()
            };
            level.push(&QualitySample {
                m_cal: a.ned_to_body(field),
                f_ref: 0.5418,
                ..Default::default()
            });
            let b = Attitude {
                yaw_deg: k as f64 * 0.1,
                pitch_deg: (k as f64 * 0.37) % 180.0 - 90.0,
                roll_deg: k as f64 * 1.3,
            };
            tumble.push(&QualitySample {
                m_cal: b.ned_to_body(field),
                f_ref: 0.5418,
                ..Default::default()
            });
        }
        let (l, t) = (level.finish(None).coverage, tumble.finish(None).coverage);
        assert!(l.fraction < 0.3, "{l:?}");
        assert_eq!(t.bins_visited, COVERAGE_BINS, "{t:?}");
    }

    #[test]
    fn dip_of_a_tilted_sensor_is_the_inclination() {
        let field: [f64; 3] = [0.1755, -0.0436, 0.5110];
        let incl = field[2].atan2(field[0].hypot(field[1])).to_degrees();
        let a = Attitude {
            roll_deg: 12.0,
            pitch_deg: -7.0,
            yaw_deg: 123.0,
        };
        let dip = measured_dip_deg(a.ned_to_body(field), a.specific_force_at_rest()).unwrap();
        assert!((dip - incl).abs() < TOL);
        assert!(
            measured_dip_deg(field, [0.0, 0.0, -12.0]).is_none(),
            "not quasi-static"
        );
    }

    #[test]
    fn heading_consistency_removes_offset_and_uses_only_moving_samples() {
        let mut acc = QualityAccumulator::default();
        for (k, d) in [-2.0, 2.0, -2.0, 2.0].iter().enumerate() {
            let course = 90.0 * k as f64;
            acc.push(&QualitySample {
                heading_deg: Some(course + 10.0 + d),
                course_deg: Some(course),
                speed_mps: Some(12.0),
                ..Default::default()
            });
        }
        acc.push(&QualitySample {
            heading_deg: Some(0.0),
            course_deg: Some(180.0),
            speed_mps: Some(1.0),
            ..Default::default()
        });
        let h = acc.finish(None).heading.unwrap();
        assert_eq!(h.n, 4);
        assert!(
            (h.offset_deg - 10.0).abs() < TOL && (h.rms_deg - 2.0).abs() < 1e-6,
            "{h:?}"
        );
    }

    #[test]
    fn heading_leaves_out_hard_turns_and_disturbed_rows() {
        // 10 Hz: straight north 20 s, a 90 deg turn at 18 deg/s (the heading
        // 12 deg ahead of the lagging course), straight east 20 s; a
        // disturbance of 40 deg on 2 s of the straight part.
        let mut acc = QualityAccumulator::default();
        for k in 0..450 {
            let t = k as f64 * 0.1;
            let course = (18.0 * (t - 20.0)).clamp(0.0, 90.0);
            let turning = t > 20.0 && t < 25.0;
            let disturbed = (35.0..37.0).contains(&t);
            let err = if turning {
                12.0
            } else if disturbed {
                40.0
            } else if k % 2 == 0 {
                0.5
            } else {
                -0.5
            };
            acc.push(&QualitySample {
                t_s: t,
                heading_deg: Some(course + 3.0 + err),
                course_deg: Some(course),
                speed_mps: Some(12.0),
                disturbed,
                ..Default::default()
            });
        }
        let h = acc.finish(None).heading.unwrap();
        assert!(
            (h.offset_deg - 3.0).abs() < 0.01 && (h.rms_deg - 0.5).abs() < 0.01,
            "{h:?}"
        );
        assert_eq!(h.disturbed, 20);
        // The turn's rows and those within the rate window's half width of it.
        assert!((49..=70).contains(&h.turning), "{h:?}");
        assert_eq!(h.n + h.turning + h.disturbed, 450);
    }

    #[test]
    fn verdict_names_each_broken_threshold() {
        let q = Quality {
            magnitude: Some(ErrorStats {
                rmse: 0.05,
                std: 0.05,
                mean: 0.0,
                n: 10,
                skipped: 0,
            }),
            mean_f_ref: Some(0.5),
            heading: Some(HeadingConsistency {
                rms_deg: 30.0,
                offset_deg: 0.0,
                n: 10,
                turning: 0,
                disturbed: 0,
            }),
            dip: Some(DipSpread {
                std_deg: 0.5,
                mean_deg: 0.0,
                n: 10,
            }),
            condition_number: Some(10.0),
            bias_norm: Some(0.1),
            coverage: Coverage {
                fraction: 1.0,
                bins_visited: 26,
                bins: 26,
            },
            magnitude_undisturbed: None,
            disturbed_samples: 0,
        };
        let v = verdict(&q, &Thresholds::default());
        assert!(!v.pass);
        assert_eq!(v.reasons.len(), 3, "{:?}", v.reasons);
        let ok = Quality {
            magnitude: Some(ErrorStats {
                rmse: 0.001,
                ..q.magnitude.unwrap()
            }),
            heading: None,
            condition_number: Some(1.1),
            ..q
        };
        assert!(verdict(&ok, &Thresholds::default()).pass);
    }

    #[test]
    fn disturbed_samples_are_scored_apart_and_bounded() {
        let mut acc = QualityAccumulator::default();
        let clean = |k: usize| QualitySample {
            m_cal: [0.5 + 1e-4 * ((k % 7) as f64 - 3.0), 0.0, 0.0],
            f_ref: 0.5,
            ..Default::default()
        };
        for k in 0..900 {
            acc.push(&clean(k));
        }
        for _ in 0..100 {
            acc.push(&QualitySample {
                m_cal: [0.7, 0.0, 0.0],
                f_ref: 0.5,
                disturbed: true,
                ..Default::default()
            });
        }
        let q = acc.finish(None);
        assert_eq!(q.disturbed_samples, 100);
        assert!(q.magnitude.unwrap().rmse > 0.05);
        assert!(q.magnitude_undisturbed.unwrap().rmse < 1e-3);
        let t = Thresholds {
            min_coverage: None,
            ..Thresholds::default()
        };
        assert!(verdict(&q, &t).pass, "{:?}", verdict(&q, &t).reasons);
        let strict = Thresholds {
            max_disturbed_fraction: 0.05,
            ..t
        };
        let v = verdict(&q, &strict);
        assert!(
            !v.pass && v.reasons[0].contains("disturbed"),
            "{:?}",
            v.reasons
        );
    }
}
