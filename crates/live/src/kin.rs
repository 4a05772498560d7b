//! Causal motion and gravity, and the attitude arithmetic the estimator
//! needs: everything from rows already seen, nothing from later ones.
//!
//! Frames as in `calib::heading`: body (vehicle) x forward, y right, z down;
//! NED; the accelerometer reads specific force (`az = -9.81` level at rest).

use crate::G_MPS2;
use magtypes::mat3::mul_mtv as mul_t;

pub(crate) type V3 = [f64; 3];
pub(crate) type M3 = [[f64; 3]; 3];

pub(crate) fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn norm(a: V3) -> f64 {
    libm::sqrt(dot(a, a))
}
pub(crate) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn scale(a: V3, k: f64) -> V3 {
    [a[0] * k, a[1] * k, a[2] * k]
}
pub(crate) fn finite(v: V3) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// `x` wrapped to `[-180, 180)` degrees.
pub(crate) fn wrap_180(x: f64) -> f64 {
    let w = libm::fmod(x + 180.0, 360.0);
    if w < 0.0 {
        w + 180.0
    } else {
        w - 180.0
    }
}

/// `x` wrapped to `[0, 360)` degrees.
pub(crate) fn wrap_360(x: f64) -> f64 {
    let w = wrap_180(x - 180.0) + 180.0;
    if w >= 360.0 {
        0.0
    } else {
        w
    }
}

/// Roll and pitch (radians) from gravity as the accelerometer sees it
/// (specific force, body frame); the same formula as `calib::heading`.
pub(crate) fn roll_pitch(f: V3) -> (f64, f64) {
    let roll = libm::atan2(-f[1], -f[2]);
    let pitch = libm::atan2(f[0], libm::sqrt(f[1] * f[1] + f[2] * f[2]));
    (roll, pitch)
}

/// A NED vector as a body at (roll, pitch, yaw) radians sees it.
pub(crate) fn ned_to_body(roll: f64, pitch: f64, yaw: f64, v: V3) -> V3 {
    let (sp, cp) = libm::sincos(yaw);
    let (st, ct) = libm::sincos(pitch);
    let (sr, cr) = libm::sincos(roll);
    let a = [cp * v[0] + sp * v[1], -sp * v[0] + cp * v[1], v[2]];
    let b = [ct * a[0] - st * a[2], a[1], st * a[0] + ct * a[2]];
    [b[0], cr * b[1] + sr * b[2], -sr * b[1] + cr * b[2]]
}

/// Tilt-compensated magnetic heading (degrees, `[0, 360)`) of a body-frame
/// field with body-frame gravity (level without it); NaN when undefined.
pub(crate) fn heading_deg(m: V3, gravity: Option<V3>) -> f64 {
    let (xh, yh) = match gravity {
        Some(g) => {
            let (roll, pitch) = roll_pitch(g);
            let (sr, cr) = libm::sincos(roll);
            let (st, ct) = libm::sincos(pitch);
            (
                m[0] * ct + m[1] * sr * st + m[2] * cr * st,
                m[1] * cr - m[2] * sr,
            )
        }
        None => (m[0], m[1]),
    };
    if !(xh.is_finite() && yh.is_finite()) || (xh == 0.0 && yh == 0.0) {
        return f64::NAN;
    }
    wrap_360(libm::atan2(-yh, xh).to_degrees())
}

/// GPS samples kept for the derivatives (at most one per [`MIN_FIX_DT_S`]).
const RING: usize = 16;
/// Derivatives span at least this, seconds (as `calib::motion::DIFF_SPAN_S`,
/// but backwards: the value is that of half a span ago).
pub const DIFF_SPAN_S: f64 = 1.0;
/// GPS samples closer than this are skipped, seconds.
const MIN_FIX_DT_S: f64 = 0.1;
/// The motion is unknown this long after the last GPS speed, seconds.
pub const MOTION_STALE_S: f64 = 2.0;
/// Below this speed the course is noise.
const MIN_TURN_SPEED_MPS: f64 = 2.0;

/// The vehicle's motion from GPS speed and course, backward differences
/// over the last [`DIFF_SPAN_S`] of samples held in a fixed ring.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Motion {
    t: [f64; RING],
    v: [f64; RING],
    c: [f64; RING],
    len: usize,
    head: usize,
    /// Forward and rightward acceleration, m/s^2, at `mid_t_s`: the
    /// middle of the span of the last difference.
    pub accel: [f64; 2],
    /// The time the acceleration is of, seconds (NaN before the first).
    pub mid_t_s: f64,
    /// The previous estimate, for interpolation: time and acceleration.
    prev: (f64, [f64; 2]),
    /// Course rate, deg/s (positive right).
    pub course_rate_dps: f64,
}

impl Motion {
    pub(crate) const fn new() -> Motion {
        Motion {
            t: [0.0; RING],
            v: [0.0; RING],
            c: [0.0; RING],
            len: 0,
            head: 0,
            accel: [0.0; 2],
            mid_t_s: f64::NAN,
            prev: (f64::NAN, [0.0; 2]),
            course_rate_dps: 0.0,
        }
    }

    fn at(&self, k: usize) -> usize {
        (self.head + RING - 1 - k) % RING
    }

    /// A row's GPS speed (m/s) and course (degrees), NaN where absent.
    pub(crate) fn push(&mut self, t_s: f64, speed_mps: f64, course_deg: f64) {
        if !speed_mps.is_finite() {
            return;
        }
        if self.len > 0 && t_s - self.t[self.at(0)] < MIN_FIX_DT_S {
            return;
        }
        self.t[self.head] = t_s;
        self.v[self.head] = speed_mps;
        self.c[self.head] = course_deg;
        self.head = (self.head + 1) % RING;
        self.len = (self.len + 1).min(RING);
        // The newest sample at least a span older, else the oldest.
        let mut j = self.len - 1;
        for k in 1..self.len {
            if t_s - self.t[self.at(k)] >= DIFF_SPAN_S {
                j = k;
                break;
            }
        }
        let (now, old) = (self.at(0), self.at(j));
        let dt = self.t[now] - self.t[old];
        self.prev = (self.mid_t_s, self.accel);
        if !(dt > 0.0 && dt <= DIFF_SPAN_S + MOTION_STALE_S) {
            self.accel = [0.0; 2];
            self.mid_t_s = f64::NAN;
            self.course_rate_dps = 0.0;
            return;
        }
        self.mid_t_s = 0.5 * (self.t[now] + self.t[old]);
        let (ca, cb) = (self.c[old], self.c[now]);
        let turning = speed_mps > MIN_TURN_SPEED_MPS && ca.is_finite() && cb.is_finite();
        self.course_rate_dps = if turning { wrap_180(cb - ca) / dt } else { 0.0 };
        let v_mid = 0.5 * (self.v[now] + self.v[old]);
        self.accel = [
            (self.v[now] - self.v[old]) / dt,
            v_mid * self.course_rate_dps.to_radians(),
        ];
    }

    /// The vehicle-frame acceleration at `t_s` if known: interpolated
    /// between the last two mid-span estimates (`t_s` not after the last).
    fn accel_between(&self, t_s: f64) -> Option<V3> {
        let (t1, a1) = (self.mid_t_s, self.accel);
        if !(t1.is_finite() && t_s <= t1) {
            return None;
        }
        let (t0, a0) = self.prev;
        if !(t0.is_finite() && t0 < t1) || t_s <= t0 {
            return (t1 - t_s <= MOTION_STALE_S).then_some([a1[0], a1[1], 0.0]);
        }
        let u = (t_s - t0) / (t1 - t0);
        Some([
            a0[0] + u * (a1[0] - a0[0]),
            a0[1] + u * (a1[1] - a0[1]),
            0.0,
        ])
    }

    /// The last GPS sample: time, speed, course (None before the first).
    pub(crate) fn last(&self) -> Option<(f64, f64, f64)> {
        (self.len > 0).then(|| {
            let k = self.at(0);
            (self.t[k], self.v[k], self.c[k])
        })
    }

    /// The vehicle-frame acceleration at `t_s` (zero once stale) and
    /// whether it is known.
    pub(crate) fn accel_at(&self, t_s: f64) -> (V3, bool) {
        match self.last() {
            Some((t, _, _)) if t_s - t <= MOTION_STALE_S => {
                ([self.accel[0], self.accel[1], 0.0], true)
            }
            _ => ([0.0; 3], false),
        }
    }
}

/// Accelerometer bins waiting for the vehicle's acceleration at their time.
const BINS: usize = 64;
/// Width of a bin, seconds.
const BIN_S: f64 = 0.1;

/// Gravity with the vehicle's acceleration taken out at the right time: the
/// GPS differences give the acceleration half a span late, so the
/// accelerometer waits for it in 0.1 s bins (about a second), and gravity
/// is the low-pass of the matched differences. The attitude is then late by
/// that second, but it changes slowly; the acceleration does not.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DelayedGravity {
    t: [f64; BINS],
    f: [V3; BINS],
    len: usize,
    head: usize,
    /// The bin being filled: start time, sum of times, sum of readings, count.
    open: (f64, f64, V3, u32),
    pub gravity: Gravity,
    last: Option<V3>,
}

impl DelayedGravity {
    pub(crate) const fn new(tau_s: f64) -> DelayedGravity {
        DelayedGravity {
            t: [0.0; BINS],
            f: [[0.0; 3]; BINS],
            len: 0,
            head: 0,
            open: (f64::NAN, 0.0, [0.0; 3], 0),
            gravity: Gravity::new(tau_s),
            last: None,
        }
    }

    /// A reading (sensor frame) at `t_s`; `motion` and the mounting give the
    /// vehicle's acceleration. Returns the latest gravity estimate.
    pub(crate) fn push(&mut self, t_s: f64, f: V3, motion: &Motion, r0: &M3) -> Option<V3> {
        let (t0, ts, sum, n) = &mut self.open;
        if !t0.is_finite() {
            *t0 = t_s;
        }
        *ts += t_s;
        *n += 1;
        for k in 0..3 {
            sum[k] += f[k];
        }
        if t_s - *t0 >= BIN_S {
            let k = f64::from(*n);
            let bin = (*ts / k, scale(*sum, 1.0 / k));
            self.open = (f64::NAN, 0.0, [0.0; 3], 0);
            if self.len == BINS {
                self.consume(motion, r0, true);
            }
            let at = (self.head + self.len) % BINS;
            self.t[at] = bin.0;
            self.f[at] = bin.1;
            self.len += 1;
        }
        let (_, fresh) = motion.accel_at(t_s);
        while self.len > 0 {
            let t_bin = self.t[self.head];
            let ready = !fresh || motion.accel_between(t_bin).is_some();
            if !ready {
                break;
            }
            self.consume(motion, r0, false);
        }
        if self.last.is_none() && self.len > 0 {
            // Nothing matched yet: the raw reading, so that the first rows have a tilt.
            return Some(self.f[self.head]);
        }
        self.last
    }

    fn consume(&mut self, motion: &Motion, r0: &M3, forced: bool) {
        let (t_bin, f) = (self.t[self.head], self.f[self.head]);
        self.head = (self.head + 1) % BINS;
        self.len -= 1;
        let a = match motion.accel_between(t_bin) {
            Some(a) => a,
            None if forced => motion.accel_at(t_bin).0,
            None => [0.0; 3],
        };
        self.last = Some(self.gravity.push(t_bin, sub(f, mul_t(r0, a))));
    }
}

/// Gravity from the accelerometer by a first-order low-pass of the reading
/// minus the vehicle's own acceleration (sensor frame), and the vibration
/// left around it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Gravity {
    tau_s: f64,
    g: Option<V3>,
    t_s: f64,
    /// Mean square of the reading's deviation from the filtered gravity, (m/s^2)^2.
    pub vibration: f64,
}

impl Gravity {
    pub(crate) const fn new(tau_s: f64) -> Gravity {
        Gravity {
            tau_s,
            g: None,
            t_s: 0.0,
            vibration: 0.0,
        }
    }

    /// The next reading (sensor frame, motion already taken out); the
    /// filtered gravity after it.
    pub(crate) fn push(&mut self, t_s: f64, f: V3) -> V3 {
        let g = match self.g {
            Some(g) if t_s > self.t_s && t_s - self.t_s <= MOTION_STALE_S => {
                let a = 1.0 - libm::exp(-(t_s - self.t_s) / self.tau_s);
                let d = sub(f, g);
                self.vibration += a * (dot(d, d) - self.vibration);
                [g[0] + a * d[0], g[1] + a * d[1], g[2] + a * d[2]]
            }
            _ => {
                self.vibration = 0.0;
                f
            }
        };
        self.g = Some(g);
        self.t_s = t_s;
        g
    }

    /// True when the filtered gravity is about 1 g: what a tilt needs.
    pub(crate) fn plausible(g: V3) -> bool {
        (norm(g) - G_MPS2).abs() <= 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps() {
        assert_eq!(wrap_180(190.0), -170.0);
        assert_eq!(wrap_180(-180.0), -180.0);
        assert_eq!(wrap_360(-90.0), 270.0);
        assert_eq!(wrap_360(360.0), 0.0);
    }

    #[test]
    fn heading_of_a_tilted_body_is_its_yaw() {
        let (r, p, y) = (0.1, -0.05, 200f64.to_radians());
        let m = ned_to_body(r, p, y, [0.18, 0.0, 0.5]);
        let g = ned_to_body(r, p, y, [0.0, 0.0, -G_MPS2]);
        assert!((heading_deg(m, Some(g)) - 200.0).abs() < 1e-9);
    }

    #[test]
    fn a_steady_turn_and_acceleration_are_differenced_backwards() {
        let mut m = Motion::new();
        for k in 0..50 {
            let t = k as f64 * 0.2;
            m.push(t, 10.0 + 0.5 * t, wrap_360(6.0 * t));
        }
        assert!((m.accel[0] - 0.5).abs() < 1e-9 && (m.course_rate_dps - 6.0).abs() < 1e-9);
        assert!(m.accel_at(9.8 + 1.0).1 && !m.accel_at(9.8 + 2.5).1);
    }
}
