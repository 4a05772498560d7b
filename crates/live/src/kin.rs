//! Causal motion and gravity, and the attitude arithmetic the estimator
//! needs: everything from rows already seen, nothing from later ones.
//!
//! Frames as in `calib::heading`: body (vehicle) x forward, y right, z down;
//! NED; the accelerometer reads specific force (`az = -9.81` level at rest).

use crate::real::symmetrize;
use crate::{FixStep, Real, G_MPS2};
use magtypes::mat3::{mul_mtv as mul_t, mul_mv as mul};

pub(crate) type V3<F> = [F; 3];
pub(crate) type M3<F> = [[F; 3]; 3];

pub(crate) fn dot<F: Real>(a: V3<F>, b: V3<F>) -> F {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn norm<F: Real>(a: V3<F>) -> F {
    dot(a, a).sqrt()
}
pub(crate) fn sub<F: Real>(a: V3<F>, b: V3<F>) -> V3<F> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn scale<F: Real>(a: V3<F>, k: F) -> V3<F> {
    [a[0] * k, a[1] * k, a[2] * k]
}
pub(crate) fn finite<F: Real>(v: V3<F>) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// `x` wrapped to `[-180, 180)` degrees.
pub(crate) fn wrap_180<F: Real>(x: F) -> F {
    let half = F::of(180.0);
    let w = (x + half).fmod(F::of(360.0));
    if w < F::ZERO {
        w + half
    } else {
        w - half
    }
}

/// `x` wrapped to `[0, 360)` degrees.
pub(crate) fn wrap_360<F: Real>(x: F) -> F {
    let half = F::of(180.0);
    let w = wrap_180(x - half) + half;
    if w >= F::of(360.0) {
        F::ZERO
    } else {
        w
    }
}

/// Roll and pitch (radians) from gravity as the accelerometer sees it
/// (specific force, body frame); the same formula as `calib::heading`.
pub(crate) fn roll_pitch<F: Real>(f: V3<F>) -> (F, F) {
    let roll = (-f[1]).atan2(-f[2]);
    let pitch = f[0].atan2((f[1] * f[1] + f[2] * f[2]).sqrt());
    (roll, pitch)
}

/// A NED vector as a body at (roll, pitch, yaw) radians sees it.
pub(crate) fn ned_to_body<F: Real>(roll: F, pitch: F, yaw: F, v: V3<F>) -> V3<F> {
    let (sp, cp) = yaw.sin_cos();
    let (st, ct) = pitch.sin_cos();
    let (sr, cr) = roll.sin_cos();
    let a = [cp * v[0] + sp * v[1], -sp * v[0] + cp * v[1], v[2]];
    let b = [ct * a[0] - st * a[2], a[1], st * a[0] + ct * a[2]];
    [b[0], cr * b[1] + sr * b[2], -sr * b[1] + cr * b[2]]
}

/// Tilt-compensated magnetic heading (degrees, `[0, 360)`) of a body-frame
/// field with body-frame gravity (level without it); NaN when undefined.
pub(crate) fn heading_deg<F: Real>(m: V3<F>, gravity: Option<V3<F>>) -> F {
    let (xh, yh) = match gravity {
        Some(g) => {
            let (roll, pitch) = roll_pitch(g);
            let (sr, cr) = roll.sin_cos();
            let (st, ct) = pitch.sin_cos();
            (
                m[0] * ct + m[1] * sr * st + m[2] * cr * st,
                m[1] * cr - m[2] * sr,
            )
        }
        None => (m[0], m[1]),
    };
    if !(xh.is_finite() && yh.is_finite()) || (xh == F::ZERO && yh == F::ZERO) {
        return F::NAN;
    }
    wrap_360((-yh).atan2(xh).to_degrees())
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
pub(crate) struct Motion<F> {
    t: [F; RING],
    v: [F; RING],
    c: [F; RING],
    len: usize,
    head: usize,
    /// Course rate, deg/s (positive right).
    pub course_rate_dps: F,
}

impl<F: Real> Motion<F> {
    pub(crate) const fn new() -> Motion<F> {
        Motion {
            t: [F::ZERO; RING],
            v: [F::ZERO; RING],
            c: [F::ZERO; RING],
            len: 0,
            head: 0,
            course_rate_dps: F::ZERO,
        }
    }

    fn at(&self, k: usize) -> usize {
        (self.head + RING - 1 - k) % RING
    }

    /// A row's GPS speed (m/s) and course (degrees), NaN where absent.
    pub(crate) fn push(&mut self, t_s: F, speed_mps: F, course_deg: F) {
        if !speed_mps.is_finite() {
            return;
        }
        if self.len > 0 && t_s - self.t[self.at(0)] < F::of(MIN_FIX_DT_S) {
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
            if t_s - self.t[self.at(k)] >= F::of(DIFF_SPAN_S) {
                j = k;
                break;
            }
        }
        let (now, old) = (self.at(0), self.at(j));
        let dt = self.t[now] - self.t[old];
        if !(dt > F::ZERO && dt <= F::of(DIFF_SPAN_S + MOTION_STALE_S)) {
            self.course_rate_dps = F::ZERO;
            return;
        }
        let (ca, cb) = (self.c[old], self.c[now]);
        let turning = speed_mps > F::of(MIN_TURN_SPEED_MPS) && ca.is_finite() && cb.is_finite();
        self.course_rate_dps = if turning {
            wrap_180(cb - ca) / dt
        } else {
            F::ZERO
        };
    }

    /// The last GPS sample: time, speed, course (None before the first).
    pub(crate) fn last(&self) -> Option<(F, F, F)> {
        (self.len > 0).then(|| {
            let k = self.at(0);
            (self.t[k], self.v[k], self.c[k])
        })
    }

    /// The motion is known at `t_s`: a GPS speed within [`MOTION_STALE_S`].
    pub(crate) fn known_at(&self, t_s: F) -> bool {
        matches!(self.last(), Some((t, _, _)) if t_s - t <= F::of(MOTION_STALE_S))
    }
}

/// Jerk of the vehicle's forward and lateral acceleration, PSD, (m/s^3)^2 s.
const Q_ACCEL: f64 = 0.1;
/// Change of the forward specific force of gravity (the pitch), PSD.
const Q_PITCH: f64 = 0.01;
/// Change of the course rate, PSD, (rad/s^2)^2 s.
const Q_TURN: f64 = 0.01;
/// Change of the lateral specific force of gravity (the roll), PSD.
const Q_ROLL: f64 = 0.003;
/// The noises are learnt from the innovations over about this long, seconds.
const NOISE_TAU_S: f64 = 30.0;
/// Floors of the learnt noises: accelerometer m/s^2, speed m/s, course rad.
const ACCEL_NOISE_MIN: f64 = 0.01;
const SPEED_NOISE_MIN: f64 = 0.02;
const COURSE_NOISE_MIN: f64 = 0.002;
/// The grade from the climb between fixes over at least this distance, metres.
const MIN_GRADE_DISTANCE_M: f64 = 5.0;
/// Floor of the learnt noise of a fix's height (its white part), metres.
const CLIMB_NOISE_MIN_M: f64 = 0.1;
/// A fix's height error, white part, before it is learnt, metres: a
/// phone's fix scatters by about half a metre to a metre from one to the next.
const FIX_HEIGHT_NOISE_M: f64 = 1.0;
/// The slow part of a fix's height error drifts (the receiver's own
/// filter smooths it: it does not jump from fix to fix) at about this rate,
/// m/s, and the rate holds for about [`FIX_HEIGHT_DRIFT_TAU_S`]: a phone's
/// GNSS reports a height that wanders by a few metres over half a minute
/// (4 m in 30 s, as `sim`'s phone has it, is 0.13 m/s). The rate is a
/// first-order Gauss-Markov state of the forward channel.
const FIX_HEIGHT_DRIFT_RATE_MPS: f64 = 0.15;
/// The time constant of the receiver's filter, seconds.
const FIX_HEIGHT_DRIFT_TAU_S: f64 = 30.0;
/// The forward specific force of gravity that the climbs do not see (the
/// accelerometer's bias along the vehicle, the learnt mounting's pitch
/// error, the body's pitch on its suspension): at most about this, m/s^2
/// (0.3 is 1.8 degrees).
const GRADE_OFFSET_MPS2: f64 = 0.3;
/// It changes slowly (a mounting learnt online), PSD, (m/s^2)^2 / s.
const Q_GRADE_OFFSET: f64 = 1e-6;
/// On a stream of positions (no GPS speed), the vehicle's own forward
/// acceleration is a first-order Gauss-Markov process with this time
/// constant, seconds: a vehicle speeds up or brakes for seconds, not for
/// minutes. Without fixes (a tunnel) the reading's slow part is then
/// gravity's, not an acceleration that would last the whole tunnel (as a
/// random walk's did: the phone's pitch drifted 1.3-2.7 degrees in the
/// route's 164 s tunnel). With GPS speed the random walk is kept (this
/// made the route's heading worse: 1.67-2.39 deg RMS against 1.69-1.83).
const VEHICLE_ACCEL_TAU_S: f64 = 10.0;
/// Floor of the learnt noise of a distance between fixes, metres.
const FIX_NOISE_MIN_M: f64 = 0.05;

/// `1 / k` for `k` in `1..=5`, and `1 / k!` for `k` in `0..=2`: the
/// constants of [`Kf::predict`] for a chain of at most 3 states.
const INV: [f64; 6] = [f64::NAN, 1.0, 0.5, 1.0 / 3.0, 0.25, 0.2];
const INV_FACT: [f64; 3] = [1.0, 1.0, 0.5];

/// A small Kalman filter `[p, p', .., p^(M-1), b, h_1, .., h_H]` (`M =
/// N - 1 - H`): a chain of integrals driven by white noise on its last
/// derivative, `b` a random walk, and `H` held states that [`Kf::predict`]
/// keeps as they are (their owner moves them), with scalar updates: the
/// forward (`N = 7`, `H = 3`: distance, speed, acceleration, `g_x`; the
/// grade's offset, the fixes' height drift rate and the last fix's white
/// height error, see [`KalmanGravity`]) and the lateral (`N = 3`: course,
/// turn rate, `g_y`) channel of [`KalmanGravity`].
#[derive(Debug, Clone, Copy)]
struct Kf<F, const N: usize, const H: usize = 0> {
    x: [F; N],
    p: [[F; N]; N],
    /// Mean square of each measurement's innovations (accelerometer, GPS
    /// speed or course, distance between fixes).
    noise: [F; 3],
}

impl<F: Real, const N: usize, const H: usize> Kf<F, N, H> {
    const fn new() -> Kf<F, N, H> {
        Kf {
            x: [F::ZERO; N],
            p: [[F::ZERO; N]; N],
            noise: [F::NAN; 3],
        }
    }

    fn init(&mut self, x: [F; N], sigma: [F; N]) {
        self.x = x;
        self.p = [[F::ZERO; N]; N];
        for k in 0..N {
            self.p[k][k] = sigma[k] * sigma[k];
        }
    }

    /// `q_rate`: the PSD of the chain's last derivative; `q_bias`: of `b`.
    /// No division (costly in software on a single-precision FPU): the
    /// constants' reciprocals come from [`INV`]. `F` is the identity but
    /// for the chain's rows (`i < j <= m`), and only those terms are
    /// summed (the dense product's others add zeros).
    fn predict(&mut self, dt: F, q_rate: F, q_bias: F) {
        // x_i += sum_j x_j dt^(j-i) / (j-i)! over the chain (0..=m).
        let m = N - 2 - H;
        let mut f = [[F::ZERO; N]; N];
        for i in 0..N {
            f[i][i] = F::ONE;
            let mut term = F::ONE;
            for j in i + 1..=m.max(i) {
                term = term * (dt * F::of(INV[j - i]));
                f[i][j] = term;
            }
        }
        // The columns row i of F reaches: i..=m on the chain, i alone after it.
        let last = |i: usize| if i <= m { m } else { i };
        let mut fx = [F::ZERO; N];
        let mut fp = [[F::ZERO; N]; N];
        for i in 0..N {
            for k in i..=last(i) {
                fx[i] += f[i][k] * self.x[k];
                for j in 0..N {
                    fp[i][j] += f[i][k] * self.p[k][j];
                }
            }
        }
        self.x = fx;
        // P = F P F^T + Q, Q_ij = q dt^e / ((m-i)! (m-j)! e), e = 2m-i-j+1;
        for i in 0..N {
            for j in 0..N {
                let mut v = F::ZERO;
                for k in j..=last(j) {
                    v += fp[i][k] * f[j][k];
                }
                if i <= m && j <= m {
                    let e = 2 * m - i - j + 1;
                    let dt_e = (0..e).fold(F::ONE, |acc, _| acc * dt);
                    v += q_rate
                        * dt_e
                        * F::of(INV_FACT[m - i])
                        * F::of(INV_FACT[m - j])
                        * F::of(INV[e]);
                }
                self.p[i][j] = v;
            }
        }
        self.p[m + 1][m + 1] += q_bias * dt;
        if F::SYMMETRIZE {
            symmetrize(&mut self.p, N);
        }
    }

    /// State `k` decays as a first-order Gauss-Markov process: by `phi`
    /// over the step, and its variance tends to `sigma^2` (`sigma` zero: no
    /// noise added, the chain's own drives it).
    fn decay(&mut self, k: usize, phi: F, sigma: F) {
        self.x[k] = self.x[k] * phi;
        for j in 0..N {
            self.p[k][j] = self.p[k][j] * phi;
            self.p[j][k] = self.p[j][k] * phi;
        }
        self.p[k][k] += sigma * sigma * (F::ONE - phi * phi);
    }

    /// The scalar measurement `h x` with innovation `y`; measurement `k`'s
    /// noise is learnt from its innovations (at least `floor`).
    fn update(&mut self, k: usize, h: [F; N], y: F, a: F, floor: F) {
        let mut ph = [F::ZERO; N];
        for i in 0..N {
            for j in 0..N {
                ph[i] += self.p[i][j] * h[j];
            }
        }
        let hph: F = (0..N).map(|i| h[i] * ph[i]).sum();
        let n = &mut self.noise[k];
        *n = if n.is_finite() {
            *n + a * (y * y - *n)
        } else {
            y * y
        };
        let r = (*n - hph).max(floor * floor);
        let inv_s = F::ONE / (hph + r);
        for i in 0..N {
            let gain = ph[i] * inv_s;
            self.x[i] += gain * y;
            for j in 0..N {
                self.p[i][j] -= gain * ph[j];
            }
        }
        if F::SYMMETRIZE {
            symmetrize(&mut self.p, N);
        }
    }

    /// The last state, `eta`, is the last fix's white error in a
    /// measurement of the difference of two fixes, `y = h x + w` with `h`'s
    /// last entry -1 (`y` carries `w - eta`). After the update with `y`,
    /// `eta` becomes this fix's `w = y - h x` (`h x` holds the `-eta`): a
    /// linear map `J` of the state (its last row `-h`, +1 at `eta`), `P = J
    /// P J^T`.
    fn next_white(&mut self, y: F, h: [F; N]) {
        let e = N - 1;
        let hx: F = (0..N).map(|i| h[i] * self.x[i]).sum();
        self.x[e] = y - hx;
        let mut row = [F::ZERO; N];
        for (j, r) in row.iter_mut().enumerate() {
            for i in 0..N {
                *r -= h[i] * self.p[i][j];
            }
        }
        let pee: F = (0..N).map(|i| -h[i] * row[i]).sum();
        for j in 0..N {
            self.p[e][j] = row[j];
            self.p[j][e] = row[j];
        }
        self.p[e][e] = pee;
    }

    /// Forgets state `k`: zero, variance `sigma^2`, uncorrelated.
    fn forget(&mut self, k: usize, sigma: F) {
        self.x[k] = F::ZERO;
        for j in 0..N {
            self.p[k][j] = F::ZERO;
            self.p[j][k] = F::ZERO;
        }
        self.p[k][k] = sigma * sigma;
    }

    /// Forgets state 0 (the distance of a stream that gives none): zero,
    /// with no uncertainty and no correlation.
    fn clear_first(&mut self, sigma: F) {
        self.x[0] = F::ZERO;
        for k in 0..N {
            self.p[0][k] = F::ZERO;
            self.p[k][0] = F::ZERO;
        }
        self.p[0][0] = sigma * sigma;
    }
}

/// Gravity with the vehicle's own acceleration taken out causally, in the
/// vehicle frame. The accelerometer's forward reading is `a + g_x` and the
/// GPS speed integrates `a`; its lateral reading is `v w + g_y` and the GPS
/// course integrates the turn rate `w`: two small Kalman filters (states
/// speed, acceleration, `g_x`; course, turn rate, `g_y`) split each reading
/// into the vehicle's part and gravity's, at the row's own time, with the
/// noises learnt from the innovations. A difference of GPS speeds over a
/// second is too noisy (0.1 m/s^2 from 0.05 m/s: 0.6 degrees of pitch), and
/// waiting for a centred one delays the tilt (the route's tilt error was
/// roll 0.5, pitch 0.55 deg RMS that way). `g_z` is the low-pass of the
/// vertical reading; without GPS speed the forward and lateral parts keep
/// their last split.
///
/// On a stream of positions (a phone's: [`FixStep`]s, no GPS speed) the
/// forward channel measures the distance and the climb between fixes, and
/// models the fixes' height error as it is: a white part from fix to fix
/// (state `eta`, the last fix's: a climb's white error is this fix's less
/// the last one's, so that over a run of fixes they cancel as the heights'
/// do, where taken as white climbs they added up) and a slow drift whose
/// rate `u` is a first-order Gauss-Markov state; and a slow offset `c`
/// between the accelerometer's `g_x` and the climbs' grade (the
/// accelerometer's bias, the mounting's pitch error: without it the climbs
/// and the distances disagreed, and the learnt noises took the difference).
/// Its acceleration is Gauss-Markov too ([`VEHICLE_ACCEL_TAU_S`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct KalmanGravity<F> {
    /// Distance, speed, acceleration, `g_x`; `c`, `u`, `eta` (held).
    forward: Kf<F, 7, 3>,
    lateral: Kf<F, 3>,
    /// The forward channel's distance counts from the last fix of a stream
    /// of distances between fixes.
    distances: bool,
    started: (bool, bool),
    t_s: F,
    pub gravity: Gravity<F>,
}

impl<F: Real> KalmanGravity<F> {
    pub(crate) const fn new(tau_s: F) -> KalmanGravity<F> {
        KalmanGravity {
            forward: Kf::new(),
            lateral: Kf::new(),
            distances: false,
            started: (false, false),
            t_s: F::NAN,
            gravity: Gravity::new(tau_s),
        }
    }

    /// A reading (sensor frame) at `t_s`, with the row's GPS speed and
    /// course (NaN where absent) and, on the fix rows of a positions-only
    /// stream, the distance from the last fix (`Some(NaN)`: unknown, the
    /// next counts from here); `r0` turns the sensor into the vehicle.
    /// Returns gravity (specific force at rest), sensor frame.
    pub(crate) fn push(
        &mut self,
        t_s: F,
        f: V3<F>,
        speed_mps: F,
        course_deg: F,
        step: Option<FixStep<F>>,
        r0: &M3<F>,
    ) -> V3<F> {
        let fv = mul(r0, f);
        let dt = t_s - self.t_s;
        let fresh = dt > F::ZERO && dt <= F::of(MOTION_STALE_S);
        let a = if fresh {
            F::ONE - (-dt / F::of(NOISE_TAU_S)).exp()
        } else {
            F::ONE
        };
        self.t_s = t_s;
        if !fresh {
            self.started = (false, false);
        }
        // The noise of a measurement made at each fix is learnt over
        // NOISE_TAU_S of fixes, not of rows (50 times longer at 1 Hz: the
        // first fixes' innovations held the climbs' 5-9 m^2 for the drive).
        let a_fix = match step {
            Some(s) if s.dt_s > F::ZERO && s.dt_s.is_finite() => {
                F::ONE - (-s.dt_s / F::of(NOISE_TAU_S)).exp()
            }
            _ => a,
        };
        let (fw, lat) = (&mut self.forward, &mut self.lateral);
        if self.started.0 {
            fw.predict(dt, F::of(Q_ACCEL), F::of(Q_PITCH));
            if self.distances {
                fw.decay(2, (-dt / F::of(VEHICLE_ACCEL_TAU_S)).exp(), F::ZERO);
                fw.p[4][4] += F::of(Q_GRADE_OFFSET) * dt;
                let phi = (-dt / F::of(FIX_HEIGHT_DRIFT_TAU_S)).exp();
                fw.decay(5, phi, F::of(FIX_HEIGHT_DRIFT_RATE_MPS));
            }
        } else if speed_mps.is_finite() {
            let (z, o) = (F::ZERO, F::ONE);
            fw.init(
                [z, speed_mps, z, fv[0], z, z, z],
                [
                    z,
                    F::of(0.1),
                    o,
                    o,
                    F::of(GRADE_OFFSET_MPS2),
                    F::of(FIX_HEIGHT_DRIFT_RATE_MPS),
                    F::of(FIX_HEIGHT_NOISE_M),
                ],
            );
            self.started.0 = true;
            self.distances = false;
        }
        let turning = speed_mps > F::of(MIN_TURN_SPEED_MPS) && course_deg.is_finite();
        let (z, o) = (F::ZERO, F::ONE);
        if self.started.1 {
            lat.predict(dt, F::of(Q_TURN), F::of(Q_ROLL));
        } else if turning {
            lat.init(
                [course_deg.to_radians(), z, fv[1]],
                [F::of(0.01), F::of(0.1), o],
            );
            self.started.1 = true;
        }
        let v = if self.started.0 { fw.x[1].max(z) } else { z };
        if self.started.0 {
            let y = fv[0] - fw.x[2] - fw.x[3];
            fw.update(0, [z, z, o, o, z, z, z], y, a, F::of(ACCEL_NOISE_MIN));
            match step {
                Some(s) if s.distance_m.is_finite() && self.distances => {
                    let d = s.distance_m;
                    let floor = F::of(FIX_NOISE_MIN_M);
                    fw.update(2, [o, z, z, z, z, z, z], d - fw.x[0], a_fix, floor);
                    if s.climb_m.is_finite() {
                        // The climb is the height gained, d sin(grade) = d
                        // (g_x - c) / G, plus the drift of the fixes' height
                        // over the step (u dt), plus this fix's white error
                        // less the last one's (eta, a state: the climbs'
                        // white errors cancel over a run of fixes, as the
                        // heights' do). Slower than MIN_GRADE_DISTANCE_M
                        // the grade is not looked at (the distance is then
                        // mostly the fixes' noise): the climb averages the
                        // fixes' heights.
                        let k = if d >= F::of(MIN_GRADE_DISTANCE_M) {
                            d / F::of(G_MPS2)
                        } else {
                            z
                        };
                        let dt_fix = if s.dt_s.is_finite() { s.dt_s } else { z };
                        let h = [z, z, z, k, -k, dt_fix, -o];
                        let y = s.climb_m - (0..7).map(|i| h[i] * fw.x[i]).sum::<F>();
                        fw.update(1, h, y, a_fix, F::of(CLIMB_NOISE_MIN_M));
                        fw.next_white(s.climb_m, h);
                    } else {
                        fw.forget(6, F::of(FIX_HEIGHT_NOISE_M));
                    }
                    // The next distance counts from this fix: a shift.
                    fw.x[0] -= d;
                }
                Some(_) => {
                    fw.clear_first(F::of(FIX_NOISE_MIN_M));
                    fw.forget(6, F::of(FIX_HEIGHT_NOISE_M));
                    self.distances = true;
                }
                None if self.distances => {}
                None => {
                    if speed_mps.is_finite() {
                        let y = speed_mps - fw.x[1];
                        fw.update(1, [z, o, z, z, z, z, z], y, a, F::of(SPEED_NOISE_MIN));
                    }
                    fw.clear_first(z);
                }
            }
        }
        if self.started.1 {
            let y = fv[1] - v * lat.x[1] - lat.x[2];
            lat.update(0, [z, v, o], y, a, F::of(ACCEL_NOISE_MIN));
            match step {
                // The chord's course held half the step ago: psi - w dt / 2.
                Some(s) if s.course_deg.is_finite() && s.dt_s.is_finite() => {
                    let lag = F::of(0.5) * s.dt_s;
                    let then = lat.x[0] - lag * lat.x[1];
                    let y = wrap_180(s.course_deg - then.to_degrees()).to_radians();
                    lat.update(1, [o, -lag, z], y, a_fix, F::of(COURSE_NOISE_MIN));
                }
                Some(_) => {}
                None if turning => {
                    let y = wrap_180(course_deg - lat.x[0].to_degrees()).to_radians();
                    lat.update(1, [o, z, z], y, a, F::of(COURSE_NOISE_MIN));
                }
                None => {}
            }
        }
        let low = self.gravity.push(t_s, fv);
        let g = [
            if self.started.0 { fw.x[3] } else { low[0] },
            if self.started.1 { lat.x[2] } else { low[1] },
            low[2],
        ];
        mul_t(r0, g)
    }

    /// The course now (degrees) from the lateral channel, on a stream of
    /// fix steps (a phone's): filtered over the chords between fixes.
    pub(crate) fn steps_course_deg(&self) -> Option<F> {
        (self.started.1 && self.distances).then(|| wrap_360(self.lateral.x[0].to_degrees()))
    }

    /// The turn rate (deg/s) from the lateral channel, on a stream of fix steps.
    pub(crate) fn steps_turn_rate_dps(&self) -> Option<F> {
        (self.started.1 && self.distances).then(|| self.lateral.x[1].to_degrees())
    }

    /// The vehicle's own acceleration now (forward, rightward, 0), vehicle
    /// frame, if the GPS speed is followed.
    pub(crate) fn vehicle_accel(&self) -> Option<V3<F>> {
        self.started.0.then(|| {
            let lateral = if self.started.1 {
                self.forward.x[1].max(F::ZERO) * self.lateral.x[1]
            } else {
                F::ZERO
            };
            [self.forward.x[2], lateral, F::ZERO]
        })
    }
}

/// Gravity from the accelerometer by a first-order low-pass of the reading
/// minus the vehicle's own acceleration (sensor frame), and the vibration
/// left around it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Gravity<F> {
    tau_s: F,
    g: Option<V3<F>>,
    t_s: F,
    /// Mean square of the reading's deviation from the filtered gravity, (m/s^2)^2.
    pub vibration: F,
}

impl<F: Real> Gravity<F> {
    pub(crate) const fn new(tau_s: F) -> Gravity<F> {
        Gravity {
            tau_s,
            g: None,
            t_s: F::ZERO,
            vibration: F::ZERO,
        }
    }

    /// The next reading (sensor frame, motion already taken out); the
    /// filtered gravity after it.
    pub(crate) fn push(&mut self, t_s: F, f: V3<F>) -> V3<F> {
        let g = match self.g {
            Some(g) if t_s > self.t_s && t_s - self.t_s <= F::of(MOTION_STALE_S) => {
                let a = F::ONE - (-(t_s - self.t_s) / self.tau_s).exp();
                let d = sub(f, g);
                self.vibration += a * (dot(d, d) - self.vibration);
                [g[0] + a * d[0], g[1] + a * d[1], g[2] + a * d[2]]
            }
            _ => {
                self.vibration = F::ZERO;
                f
            }
        };
        self.g = Some(g);
        self.t_s = t_s;
        g
    }

    /// True when the filtered gravity is about 1 g: what a tilt needs.
    pub(crate) fn plausible(g: V3<F>) -> bool {
        (norm(g) - F::of(G_MPS2)).abs() <= F::of(0.5)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use core::f64::consts::PI;
    use magtypes::mat3::IDENTITY;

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
    fn a_steady_turn_is_differenced_backwards() {
        let mut m = Motion::new();
        for k in 0..50 {
            let t = k as f64 * 0.2;
            m.push(t, 10.0 + 0.5 * t, wrap_360(6.0 * t));
        }
        assert!((m.course_rate_dps - 6.0).abs() < 1e-9);
        assert!(m.known_at(9.8 + 1.0) && !m.known_at(9.8 + 2.5));
    }

    #[test]
    fn positions_alone_split_gravity_from_an_accelerating_climb() {
        // Speeding up at 0.5 m/s^2 up a 2 deg grade, a fix a second and no
        // GPS speed: the distances between fixes give the acceleration, the
        // climbs the grade.
        let grade = 2f64.to_radians();
        let g = ned_to_body(0.0, grade, 0.0, [0.0, 0.0, -G_MPS2]);
        let mut k = KalmanGravity::new(0.5);
        let mut out = [0.0; 3];
        let s_at = |t: f64| 10.0 * t + 0.25 * t * t;
        for i in 0..3000 {
            let t = i as f64 * 0.02;
            let f = [g[0] + 0.5, g[1], g[2]];
            let fix = i % 50 == 0;
            let step = fix.then(|| match i {
                0 => FixStep::UNKNOWN,
                _ => {
                    let d = s_at(t) - s_at(t - 1.0);
                    FixStep {
                        dt_s: 1.0,
                        distance_m: d,
                        climb_m: d * grade.sin(),
                        course_deg: 0.0,
                    }
                }
            });
            // The speed a phone's log gives: the mean over the last second.
            let v = if fix && i > 0 {
                s_at(t) - s_at(t - 1.0)
            } else {
                f64::NAN
            };
            let c = if v.is_finite() { 0.0 } else { f64::NAN };
            out = k.push(t, f, v, c, step, &IDENTITY);
        }
        assert!(norm(sub(out, g)) < 0.01, "{out:?} against {g:?}");
        let a = k.vehicle_accel().unwrap();
        assert!((a[0] - 0.5).abs() < 0.01, "{a:?}");
    }

    #[test]
    fn gravity_is_split_from_an_accelerating_turn() {
        // Speeding up at 0.5 m/s^2 in a 6 deg/s right turn, pitched up 2 deg
        // and rolled right 1 deg: the reading is the vehicle's acceleration
        // plus gravity; the filter gives gravity back from GPS speed and course.
        let (roll, pitch) = (1f64.to_radians(), 2f64.to_radians());
        let g = ned_to_body(roll, pitch, 0.0, [0.0, 0.0, -G_MPS2]);
        let mut k = KalmanGravity::new(0.5);
        let mut out = [0.0; 3];
        for i in 0..3000 {
            let t = i as f64 * 0.02;
            let v = 10.0 + 0.5 * t;
            let a = [0.5, v * 6f64.to_radians(), 0.0];
            let f = [g[0] + a[0], g[1] + a[1], g[2]];
            let gps = i % 10 == 0;
            let (s, c) = if gps {
                (v, wrap_360(6.0 * t))
            } else {
                (f64::NAN, f64::NAN)
            };
            out = k.push(t, f, s, c, None, &IDENTITY);
        }
        assert!(norm(sub(out, g)) < 0.01, "{out:?} against {g:?}");
        let a = k.vehicle_accel().unwrap();
        assert!(
            (a[0] - 0.5).abs() < 0.01 && (a[1] - 40.0 * 6f64.to_radians()).abs() < 0.02,
            "{a:?}"
        );
    }

    /// A fix's scatter, deterministic: the sum of four uniforms, scaled
    /// to a standard deviation of `sigma`.
    fn scatter(state: &mut u64, sigma: f64) -> f64 {
        let mut sum = 0.0;
        for _ in 0..4 {
            *state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            sum += (*state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
        sum * sigma * 3f64.sqrt()
    }

    /// A phone's positions at 15 m/s, 1 Hz, along a road whose grade swings
    /// by 1.5 deg over 20 s: `heights_m` the fixes' white height scatter,
    /// `tunnel` a span of seconds without fixes. The pitch error (deg) of
    /// the filter's gravity, RMS over `score` seconds.
    fn phone_pitch_error(heights_m: f64, tunnel: (f64, f64), score: (f64, f64)) -> f64 {
        let (v, amp, period) = (15.0, 1.5f64.to_radians(), 20.0);
        let grade = |t: f64| amp * (2.0 * PI * t / period).sin();
        // The height: the integral of v sin(grade), by the rows' sums.
        let mut k = KalmanGravity::new(0.5);
        let (mut h, mut last) = (0.0, None::<(f64, f64)>);
        let (mut s, mut n, mut noise) = (0.0, 0usize, 7u64);
        for i in 0..40_000 {
            let t = i as f64 * 0.02;
            h += v * grade(t).sin() * 0.02;
            let g = ned_to_body(0.0, grade(t), 0.0, [0.0, 0.0, -G_MPS2]);
            let in_tunnel = t >= tunnel.0 && t < tunnel.1;
            let fix = i % 50 == 0 && !in_tunnel;
            let step = fix.then(|| {
                let height = h + scatter(&mut noise, heights_m);
                let step = match last {
                    Some((t0, h0)) if t - t0 < 1.5 => FixStep {
                        dt_s: t - t0,
                        distance_m: v * (t - t0),
                        climb_m: height - h0,
                        course_deg: 0.0,
                    },
                    _ => FixStep::UNKNOWN,
                };
                last = Some((t, height));
                step
            });
            let (speed, course) = match step {
                Some(s) if s.distance_m.is_finite() => (v, 0.0),
                _ => (f64::NAN, f64::NAN),
            };
            let out = k.push(t, g, speed, course, step, &IDENTITY);
            if t >= score.0 && t < score.1 {
                let e = (roll_pitch(out).1 - grade(t)).to_degrees();
                s += e * e;
                n += 1;
            }
        }
        (s / n as f64).sqrt()
    }

    #[test]
    fn a_phone_in_a_tunnel_keeps_its_pitch() {
        // 150 s without a fix: the grade's swings still followed, 0.74 deg
        // RMS over the tunnel's last 100 s (1.35 while the acceleration was
        // a random walk, which took them for the vehicle's; with fixes all
        // along 0.59, 0.41 with exact heights: the causal filter's lag).
        let e = phone_pitch_error(0.6, (300.0, 450.0), (350.0, 450.0));
        std::eprintln!("pitch error in the tunnel: {e:.3} deg RMS");
        assert!(e < 0.9, "{e:.3} deg RMS");
    }
}
