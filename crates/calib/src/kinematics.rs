//! The vehicle's motion from its GPS fixes alone: speed, course and the
//! along-track and turning accelerations at any time, also for a log that
//! has no speed and course columns (a phone export with positions only) or
//! fixes only once a second.
//!
//! Each local axis (east, north, up, metres from the first fix) is smoothed
//! by a Rauch-Tung-Striebel smoother with a constant-acceleration model
//! (white jerk), timed at each fix's own time. Between fixes the smoothed
//! position, velocity and acceleration at the two neighbouring fixes are
//! joined by the quintic Hermite polynomial that matches all three, so the
//! motion is continuous at every magnetometer row whatever the fix rate.
//! Derivatives therefore never come from a window narrower than the fix
//! interval (`batch::gps_rates` at 1 Hz had no second fix within +-0.5 s).

use magtypes::mat3;

use crate::heading::wrap_360;

/// White-jerk spectral density of the motion model, m^2/s^5: a car's
/// acceleration changes by about 1 m/s^2 within a second in a turn.
pub const JERK_PSD_M2_PER_S5: f64 = 1.0;
/// Position noise assumed on each fix, metres (a phone's fix wanders by a
/// few metres, but slowly; this is its fix-to-fix part). On `simulate
/// phone` 0.5 m gives 2.3 deg of heading RMS with a 2 s gravity window,
/// 1.5 m 2.6 deg.
pub const FIX_NOISE_M: f64 = 0.5;
/// No motion is given across a gap between fixes longer than this, seconds.
pub const MAX_FIX_GAP_S: f64 = 5.0;
/// Below this speed the course is undefined.
pub const MIN_COURSE_SPEED_MPS: f64 = 1.0;

/// The motion at one time, from the smoothed fixes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    /// Horizontal ground speed, m/s.
    pub speed_mps: f64,
    /// Course over ground, degrees from true north, `[0, 360)`; NaN below
    /// [`MIN_COURSE_SPEED_MPS`].
    pub course_deg: f64,
    /// Rate of the course, deg/s (positive turning right); 0 when slow.
    pub course_rate_dps: f64,
    /// Acceleration along the track, m/s^2 (horizontal).
    pub along_mps2: f64,
    /// Turning (centripetal) acceleration, m/s^2, positive to the right.
    pub lateral_mps2: f64,
    /// Vertical acceleration, m/s^2, positive down.
    pub down_mps2: f64,
}

/// Smoothed position, velocity and acceleration per axis (east, north, up)
/// at each fix.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FixTrack {
    t_s: Vec<f64>,
    state: Vec<[[f64; 3]; 3]>,
}

/// One axis of a constant-acceleration Kalman filter: state (p, v, a).
type State3 = [f64; 3];
type Cov3 = [[f64; 3]; 3];

fn transition(dt: f64) -> Cov3 {
    [[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]]
}

fn process_noise(dt: f64, q: f64) -> Cov3 {
    let (d2, d3) = (dt * dt, dt * dt * dt);
    let (d4, d5) = (d3 * dt, d3 * d2);
    [
        [q * d5 / 20.0, q * d4 / 8.0, q * d3 / 6.0],
        [q * d4 / 8.0, q * d3 / 3.0, q * d2 / 2.0],
        [q * d3 / 6.0, q * d2 / 2.0, q * dt],
    ]
}

/// Inverse of a symmetric positive-definite 3x3 matrix (`None` unless its
/// determinant is positive).
fn inverse(m: &Cov3) -> Option<Cov3> {
    (mat3::det(m) > 0.0).then(|| mat3::inverse(m)).flatten()
}

/// RTS smoothing of one axis's positions `z` at times `t` (one segment
/// without long gaps).
fn smooth_axis(t: &[f64], z: &[f64], q: f64, r: f64) -> Vec<State3> {
    let n = t.len();
    let mut xf = Vec::with_capacity(n);
    let mut pf = Vec::with_capacity(n);
    let mut xp_all = Vec::with_capacity(n);
    let mut pp_all = Vec::with_capacity(n);
    let big = 1e6;
    let mut x: State3 = [z[0], 0.0, 0.0];
    let mut p: Cov3 = [[r, 0.0, 0.0], [0.0, big, 0.0], [0.0, 0.0, big]];
    for k in 0..n {
        let (xp, pp) = if k == 0 {
            (x, p)
        } else {
            let f = transition(t[k] - t[k - 1]);
            (
                mat3::mul_mv(&f, x),
                mat3::add(
                    &mat3::mul_mm(&mat3::mul_mm(&f, &p), &mat3::transpose(&f)),
                    &process_noise(t[k] - t[k - 1], q),
                ),
            )
        };
        // Update with the position measurement.
        let s = pp[0][0] + r;
        let gain = [pp[0][0] / s, pp[1][0] / s, pp[2][0] / s];
        let innov = z[k] - xp[0];
        x = std::array::from_fn(|i| xp[i] + gain[i] * innov);
        p = std::array::from_fn(|i| std::array::from_fn(|j| pp[i][j] - gain[i] * pp[0][j]));
        xp_all.push(xp);
        pp_all.push(pp);
        xf.push(x);
        pf.push(p);
    }
    let mut xs = xf.clone();
    for k in (0..n.saturating_sub(1)).rev() {
        let f = transition(t[k + 1] - t[k]);
        let Some(ppi) = inverse(&pp_all[k + 1]) else {
            continue;
        };
        let c = mat3::mul_mm(&mat3::mul_mm(&pf[k], &mat3::transpose(&f)), &ppi);
        let d: State3 = std::array::from_fn(|i| xs[k + 1][i] - xp_all[k + 1][i]);
        let corr = mat3::mul_mv(&c, d);
        xs[k] = std::array::from_fn(|i| xf[k][i] + corr[i]);
    }
    xs
}

/// WGS84 radii of curvature (meridian, prime vertical) at latitude `lat`, metres.
fn radii_m(lat_rad: f64) -> (f64, f64) {
    const A: f64 = 6_378_137.0;
    const E2: f64 = 6.694_379_990_14e-3;
    let s = lat_rad.sin();
    let w2 = 1.0 - E2 * s * s;
    (A * (1.0 - E2) / (w2 * w2.sqrt()), A / w2.sqrt())
}

impl FixTrack {
    /// Smooths fixes given as time (s, increasing), latitude and longitude
    /// (degrees) and height (m). Non-finite fixes and (0, 0) positions (a
    /// receiver without a fix) are skipped; a gap longer than
    /// [`MAX_FIX_GAP_S`] starts a new segment.
    ///
    /// ```
    /// // Driving east at 10 m/s along the equator, a fix a second.
    /// let t: Vec<f64> = (0..60).map(|k| k as f64).collect();
    /// let lon: Vec<f64> = t.iter().map(|t| 1.0 + 10.0 * t / 111_319.5).collect();
    /// let track = calib::kinematics::FixTrack::from_fixes(&t, &vec![0.0; 60], &lon, &vec![0.0; 60]);
    /// let k = track.at(30.5).unwrap();
    /// assert!((k.speed_mps - 10.0).abs() < 0.01 && (k.course_deg - 90.0).abs() < 0.1);
    /// ```
    pub fn from_fixes(t_s: &[f64], lat_deg: &[f64], lon_deg: &[f64], height_m: &[f64]) -> FixTrack {
        let good: Vec<usize> = (0..t_s.len())
            .filter(|&i| {
                let (la, lo) = (lat_deg[i], lon_deg[i]);
                t_s[i].is_finite()
                    && la.is_finite()
                    && lo.is_finite()
                    && !(la == 0.0 && lo == 0.0)
                    && la.abs() <= 90.0
            })
            .collect();
        let Some(&first) = good.first() else {
            return FixTrack::default();
        };
        let lat0 = lat_deg[first].to_radians();
        let (rm, rn) = radii_m(lat0);
        let enu = |i: usize| {
            let h = if height_m[i].is_finite() {
                height_m[i]
            } else {
                0.0
            };
            [
                (lon_deg[i] - lon_deg[first]).to_radians() * rn * lat0.cos(),
                (lat_deg[i] - lat_deg[first]).to_radians() * rm,
                h,
            ]
        };
        let mut track = FixTrack::default();
        let mut start = 0;
        while start < good.len() {
            let mut end = start + 1;
            while end < good.len() && t_s[good[end]] - t_s[good[end - 1]] <= MAX_FIX_GAP_S {
                if t_s[good[end]] <= t_s[good[end - 1]] {
                    break;
                }
                end += 1;
            }
            let seg = &good[start..end];
            let t: Vec<f64> = seg.iter().map(|&i| t_s[i]).collect();
            let pos: Vec<[f64; 3]> = seg.iter().map(|&i| enu(i)).collect();
            let axes: Vec<Vec<State3>> = (0..3)
                .map(|a| {
                    let z: Vec<f64> = pos.iter().map(|p| p[a]).collect();
                    smooth_axis(&t, &z, JERK_PSD_M2_PER_S5, FIX_NOISE_M * FIX_NOISE_M)
                })
                .collect();
            for k in 0..t.len() {
                track.t_s.push(t[k]);
                track.state.push([axes[0][k], axes[1][k], axes[2][k]]);
            }
            start = end;
        }
        track
    }

    /// True when no fix was usable.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The motion at `t_s`: between two fixes of one segment, or within half
    /// a second of a segment's end; `None` elsewhere.
    pub fn at(&self, t_s: f64) -> Option<Kinematics> {
        let t = &self.t_s;
        if t.is_empty() || !t_s.is_finite() {
            return None;
        }
        let k = t.partition_point(|&x| x <= t_s);
        let pva: [[f64; 3]; 3] = if k > 0 && k < t.len() && t[k] - t[k - 1] <= MAX_FIX_GAP_S {
            let h = t[k] - t[k - 1];
            let u = (t_s - t[k - 1]) / h;
            let (a, b) = (&self.state[k - 1], &self.state[k]);
            std::array::from_fn(|ax| hermite5(&a[ax], &b[ax], h, u))
        } else {
            let j = k.saturating_sub(1);
            let dt = t_s - t[j];
            if dt.abs() > 0.5 {
                return None;
            }
            self.state[j].map(|[p, v, a]| [p + v * dt + 0.5 * a * dt * dt, v + a * dt, a])
        };
        let [e, n, u] = pva;
        let (ve, vn, ae, an) = (e[1], n[1], e[2], n[2]);
        let speed = ve.hypot(vn);
        let mut out = Kinematics {
            speed_mps: speed,
            course_deg: f64::NAN,
            course_rate_dps: 0.0,
            along_mps2: 0.0,
            lateral_mps2: 0.0,
            down_mps2: -u[2],
        };
        if speed >= MIN_COURSE_SPEED_MPS {
            let (se, ce) = (ve / speed, vn / speed);
            out.course_deg = wrap_360(ve.atan2(vn).to_degrees());
            out.along_mps2 = ae * se + an * ce;
            // Right of the track is (cos c, -sin c) in (east, north).
            out.lateral_mps2 = ae * ce - an * se;
            out.course_rate_dps = (out.lateral_mps2 / speed).to_degrees();
        }
        Some(out)
    }
}

/// The quintic that matches position, velocity and acceleration at both
/// ends of an interval of `h` seconds, at `u` in [0, 1]: (p, v, a).
fn hermite5(a: &[f64; 3], b: &[f64; 3], h: f64, u: f64) -> [f64; 3] {
    let (p0, v0, a0) = (a[0], a[1] * h, a[2] * h * h);
    let (p1, v1, a1) = (b[0], b[1] * h, b[2] * h * h);
    // p(u) = c0 + c1 u + ... + c5 u^5 on the unit interval.
    let c0 = p0;
    let c1 = v0;
    let c2 = 0.5 * a0;
    let c3 = 10.0 * (p1 - p0) - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1;
    let c4 = -15.0 * (p1 - p0) + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1;
    let c5 = 6.0 * (p1 - p0) - 3.0 * (v0 + v1) - 0.5 * (a0 - a1);
    let p = c0 + u * (c1 + u * (c2 + u * (c3 + u * (c4 + u * c5))));
    let dp = c1 + u * (2.0 * c2 + u * (3.0 * c3 + u * (4.0 * c4 + u * 5.0 * c5)));
    let ddp = 2.0 * c2 + u * (6.0 * c3 + u * (12.0 * c4 + u * 20.0 * c5));
    [p, dp / h, ddp / (h * h)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_matches_both_ends() {
        let (a, b) = ([1.0, 2.0, 0.5], [4.0, 3.0, -0.2]);
        let h = 1.3;
        let s = hermite5(&a, &b, h, 0.0);
        let e = hermite5(&a, &b, h, 1.0);
        for j in 0..3 {
            assert!((s[j] - a[j]).abs() < 1e-9, "{s:?}");
            assert!((e[j] - b[j]).abs() < 1e-9, "{e:?}");
        }
    }

    /// A steady right turn at 15 m/s on a 100 m radius, a fix a second:
    /// centripetal 2.25 m/s^2, course rate 8.6 deg/s.
    #[test]
    fn a_circle_at_one_hertz_gives_the_turning_acceleration_between_fixes() {
        let (v, r) = (15.0, 100.0);
        let w = v / r;
        let t: Vec<f64> = (0..120).map(|k| k as f64).collect();
        let (rm, rn) = radii_m(45f64.to_radians());
        let mut lat = vec![];
        let mut lon = vec![];
        for &tk in &t {
            // clockwise from north: east = r sin(wt), north = r cos(wt)
            let (e, n) = (r * (w * tk).sin(), r * (w * tk).cos());
            lat.push(45.0 + (n / rm).to_degrees());
            lon.push(10.0 + (e / (rn * 45f64.to_radians().cos())).to_degrees());
        }
        let track = FixTrack::from_fixes(&t, &lat, &lon, &vec![50.0; 120]);
        for tq in [40.25, 60.5, 80.75] {
            let k = track.at(tq).unwrap();
            let course = wrap_360((w * tq).to_degrees() + 90.0);
            assert!((k.speed_mps - v).abs() < 0.05, "{k:?}");
            assert!(
                crate::heading::wrap_180(k.course_deg - course).abs() < 0.3,
                "{k:?}"
            );
            assert!((k.lateral_mps2 - v * w).abs() < 0.05, "{k:?}");
            assert!(k.along_mps2.abs() < 0.05, "{k:?}");
            assert!((k.course_rate_dps - w.to_degrees()).abs() < 0.05, "{k:?}");
        }
    }

    #[test]
    fn no_fix_no_motion_and_zero_fixes_are_skipped() {
        let t = [0.0, 1.0, 2.0];
        let track = FixTrack::from_fixes(&t, &[0.0; 3], &[0.0; 3], &[0.0; 3]);
        assert!(track.is_empty() && track.at(1.0).is_none());
    }
}
