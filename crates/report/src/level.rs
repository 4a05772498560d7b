//! What the drive figures measure, as plain functions of a run, so that a
//! test can check the very numbers a figure shows: the calibrated field's
//! horizontal components in a level frame, the circle through them, and
//! heading against GPS course on the rows the verdict scored.

use crate::data::RunData;

/// The calibrated field's horizontal components in a local level frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Levelled {
    /// Which level frame, in words (for the caption).
    pub frame: String,
    /// `(x, y)` per sample in the field unit; NaN where the sample has no gravity.
    pub xy: Vec<[f64; 2]>,
    /// The model's horizontal intensity H per sample; empty without a model field.
    pub h: Vec<f64>,
}

/// A circle fitted to points (algebraic least squares, Kåsa).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircleFit {
    /// Centre, field unit.
    pub centre: [f64; 2],
    /// Radius, field unit.
    pub radius: f64,
    /// Points used.
    pub n: usize,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn unit(v: [f64; 3]) -> Option<[f64; 3]> {
    let n = dot(v, v).sqrt();
    (n > 0.0 && n.is_finite()).then(|| v.map(|x| x / n))
}

/// Levels the calibrated field with the run's gravity: down is minus the
/// specific force; x is the vehicle's forward axis (through the mount) or,
/// without a mount, the sensor axis furthest from vertical, each projected
/// on the horizontal plane; y = down × x. The horizontal intensity does not
/// depend on that choice, so a good calibration puts the points on the
/// circle of radius H whatever the sensor's attitude. None without gravity
/// or a calibrated field.
///
/// ```
/// use report::{levelled, RunData};
/// // A sensor pitched 60 degrees nose-up, turning: the level field goes round.
/// let (s, c) = 60f64.to_radians().sin_cos();
/// let mut run = RunData { name: "tilted".into(), ..RunData::default() };
/// for k in 0..8 {
///     let yaw = k as f64 * 0.785;
///     let (n, e, d) = (0.2 * yaw.cos(), -0.2 * yaw.sin(), 0.45);
///     run.t_s.push(k as f64);
///     run.raw.push([0.0; 3]);
///     run.calibrated.push([c * n - s * d, e, s * n + c * d]);
///     run.gravity.push([9.8 * s, 0.0, -9.8 * c]);
///     run.model_ned.push([0.2, 0.0, 0.45]);
/// }
/// let l = levelled(&run).unwrap();
/// assert!(l.xy.iter().all(|p| (p[0].hypot(p[1]) - 0.2).abs() < 1e-9));
/// ```
pub fn levelled(run: &RunData) -> Option<Levelled> {
    if run.gravity.is_empty() || run.calibrated.is_empty() {
        return None;
    }
    let downs: Vec<Option<[f64; 3]>> = run.gravity.iter().map(|g| unit(g.map(|x| -x))).collect();
    let (forward, frame) = match &run.mount {
        Some(m) => (
            m.sensor_to_vehicle[0],
            format!(
                "vehicle level frame: x the vehicle's forward axis (through the mount: roll {:.1}°, pitch {:.1}°, yaw {:.1}°) levelled by gravity, y to its right",
                m.roll_pitch_yaw_deg[0], m.roll_pitch_yaw_deg[1], m.roll_pitch_yaw_deg[2]
            ),
        ),
        None => {
            let mean_down = downs.iter().flatten().fold([0.0; 3], |a, d| {
                [a[0] + d[0], a[1] + d[1], a[2] + d[2]]
            });
            let mean_down = unit(mean_down)?;
            let k = (0..3)
                .min_by(|&a, &b| mean_down[a].abs().total_cmp(&mean_down[b].abs()))
                .unwrap_or(0);
            let mut axis = [0.0; 3];
            axis[k] = 1.0;
            (
                axis,
                format!(
                    "level frame: x the sensor's {} axis levelled by gravity (no mount estimated), y to its right",
                    ["X", "Y", "Z"][k]
                ),
            )
        }
    };
    let xy = downs
        .iter()
        .zip(&run.calibrated)
        .map(|(d, m)| {
            let Some(d) = d else {
                return [f64::NAN; 2];
            };
            let along = dot(forward, *d);
            let x = [
                forward[0] - along * d[0],
                forward[1] - along * d[1],
                forward[2] - along * d[2],
            ];
            // Forward within ~6 degrees of vertical: no horizontal direction.
            if dot(x, x) < 0.01 {
                return [f64::NAN; 2];
            }
            let Some(x) = unit(x) else {
                return [f64::NAN; 2];
            };
            let y = [
                d[1] * x[2] - d[2] * x[1],
                d[2] * x[0] - d[0] * x[2],
                d[0] * x[1] - d[1] * x[0],
            ];
            [dot(*m, x), dot(*m, y)]
        })
        .collect();
    let h = run.model_ned.iter().map(|v| v[0].hypot(v[1])).collect();
    Some(Levelled { frame, xy, h })
}

/// The circle through `points` in the least-squares sense of Kåsa (1976):
/// `x² + y² + D x + E y + F = 0`, centred on the points' mean for
/// conditioning. Non-finite points are skipped; None with fewer than 3 or
/// when they are collinear.
///
/// ```
/// let pts = (0..12).map(|k| { let a = k as f64 * 0.5; [1.0 + 2.0 * a.cos(), -0.5 + 2.0 * a.sin()] });
/// let c = report::fit_circle(pts).unwrap();
/// assert!((c.centre[0] - 1.0).abs() < 1e-9 && (c.centre[1] + 0.5).abs() < 1e-9 && (c.radius - 2.0).abs() < 1e-9);
/// ```
pub fn fit_circle(points: impl Iterator<Item = [f64; 2]>) -> Option<CircleFit> {
    let pts: Vec<[f64; 2]> = points
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    let n = pts.len();
    if n < 3 {
        return None;
    }
    let mx = pts.iter().map(|p| p[0]).sum::<f64>() / n as f64;
    let my = pts.iter().map(|p| p[1]).sum::<f64>() / n as f64;
    // Normal equations of [x y 1] [D E F]^T = -(x² + y²).
    let mut a = [[0.0f64; 4]; 3];
    for p in &pts {
        let (x, y) = (p[0] - mx, p[1] - my);
        let row = [x, y, 1.0];
        let rhs = -(x * x + y * y);
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += row[i] * row[j];
            }
            a[i][3] += row[i] * rhs;
        }
    }
    let [d, e, f] = solve3(a)?;
    let r2 = (d * d + e * e) / 4.0 - f;
    (r2 > 0.0).then(|| CircleFit {
        centre: [mx - d / 2.0, my - e / 2.0],
        radius: r2.sqrt(),
        n,
    })
}

/// Gaussian elimination with partial pivoting of a 3x3 augmented system.
fn solve3(mut a: [[f64; 4]; 3]) -> Option<[f64; 3]> {
    let scale = a
        .iter()
        .flat_map(|r| r[..3].iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    for col in 0..3 {
        let pivot = (col..3).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() <= 1e-12 * scale || a[pivot][col].is_nan() {
            return None;
        }
        a.swap(col, pivot);
        let top = a[col];
        for row in a.iter_mut().skip(col + 1) {
            let k = row[col] / top[col];
            for (v, t) in row.iter_mut().zip(top).skip(col) {
                *v -= k * t;
            }
        }
    }
    let mut x = [0.0; 3];
    for i in (0..3).rev() {
        let s: f64 = (i + 1..3).map(|j| a[i][j] * x[j]).sum();
        x[i] = (a[i][3] - s) / a[i][i];
    }
    Some(x)
}

/// Heading against GPS course over the rows the verdict scored.
#[derive(Debug, Clone, PartialEq)]
pub struct CourseDifference {
    /// The scored rows (indices into the run's samples).
    pub rows: Vec<usize>,
    /// `heading − course` of each scored row, wrapped to [-180, 180), degrees.
    pub diff_deg: Vec<f64>,
    /// The removed offset: the verdict's when the run carries its
    /// [`HeadingCheck`](crate::HeadingCheck), else the rows' circular mean.
    pub offset_deg: f64,
    /// RMS of `diff - offset` (wrapped), degrees.
    pub rms_deg: f64,
    /// True when the offset is the verdict's own.
    pub verdict_offset: bool,
}

/// Heading minus GPS course on the scored rows: those of
/// [`RunData::heading_scored`], or else those with a course and (with a
/// heading check and speeds) moving above its speed. None without heading,
/// course or a single scored row.
///
/// ```
/// use report::{heading_against_course, RunData};
/// let run = RunData {
///     name: "drive".into(),
///     t_s: vec![0.0, 1.0, 2.0],
///     raw: vec![[0.0; 3]; 3],
///     heading_deg: vec![10.0, 12.0, 350.0],
///     gps_course_deg: vec![Some(0.0), Some(0.0), None],
///     ..RunData::default()
/// };
/// let d = heading_against_course(&run).unwrap();
/// assert_eq!(d.rows, [0, 1]);
/// assert!((d.offset_deg - 11.0).abs() < 1e-9 && (d.rms_deg - 1.0).abs() < 1e-9);
/// ```
pub fn heading_against_course(run: &RunData) -> Option<CourseDifference> {
    if run.heading_deg.is_empty() || run.gps_course_deg.is_empty() {
        return None;
    }
    let scored = |i: usize| -> bool {
        if !run.heading_scored.is_empty() {
            return run.heading_scored[i];
        }
        match (&run.heading_check, run.speed_mps.is_empty()) {
            (Some(c), false) => run.speed_mps[i] > c.min_speed_mps,
            _ => true,
        }
    };
    let (rows, diff_deg): (Vec<usize>, Vec<f64>) = (0..run.len())
        .filter(|&i| scored(i))
        .filter_map(|i| {
            let c = run.gps_course_deg[i]?;
            let d = wrap180(run.heading_deg[i] - c);
            d.is_finite().then_some((i, d))
        })
        .unzip();
    if rows.is_empty() {
        return None;
    }
    let (offset_deg, verdict_offset) = match &run.heading_check {
        Some(c) => (c.offset_deg, true),
        None => {
            let (s, c) = diff_deg.iter().fold((0.0, 0.0), |(s, c), d| {
                let (sd, cd) = d.to_radians().sin_cos();
                (s + sd, c + cd)
            });
            (s.atan2(c).to_degrees(), false)
        }
    };
    let ms = diff_deg
        .iter()
        .map(|d| wrap180(d - offset_deg).powi(2))
        .sum::<f64>()
        / diff_deg.len() as f64;
    Some(CourseDifference {
        rows,
        diff_deg,
        offset_deg,
        rms_deg: ms.sqrt(),
        verdict_offset,
    })
}

/// Wraps an angle difference to [-180, 180) degrees.
pub(crate) fn wrap180(d: f64) -> f64 {
    (d + 180.0).rem_euclid(360.0) - 180.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_fit_needs_three_non_collinear_points() {
        assert!(fit_circle([[0.0, 0.0], [1.0, 1.0]].into_iter()).is_none());
        assert!(fit_circle([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]].into_iter()).is_none());
        let c =
            fit_circle([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [f64::NAN, 0.0]].into_iter()).unwrap();
        assert_eq!(c.n, 3);
        assert!(c.centre[0].abs() < 1e-12 && c.centre[1].abs() < 1e-12);
        assert!((c.radius - 1.0).abs() < 1e-12);
    }

    #[test]
    fn levelling_follows_the_mount() {
        // Sensor turned 90 degrees about the vehicle's z: the vehicle's
        // forward axis is the sensor's -y... as the mount's first row says.
        let mut run = RunData {
            name: "m".into(),
            t_s: vec![0.0],
            raw: vec![[0.0; 3]],
            calibrated: vec![[0.0, -0.2, 0.5]],
            gravity: vec![[0.0, 0.0, -9.8]],
            mount: Some(crate::Mount {
                sensor_to_vehicle: [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
                roll_pitch_yaw_deg: [0.0, 0.0, -90.0],
            }),
            ..RunData::default()
        };
        let l = levelled(&run).unwrap();
        assert!((l.xy[0][0] - 0.2).abs() < 1e-12 && l.xy[0][1].abs() < 1e-12);
        assert!(l.frame.contains("vehicle level frame"));
        run.mount = None;
        let l = levelled(&run).unwrap();
        assert!(l.frame.contains("sensor's X axis"), "{}", l.frame);
        assert!(l.xy[0][0].abs() < 1e-12 && (l.xy[0][1] + 0.2).abs() < 1e-12);
    }
}
