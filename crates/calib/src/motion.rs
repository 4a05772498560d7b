//! The vehicle's own acceleration from GPS, so that the accelerometer gives
//! gravity on a car that speeds up, brakes and turns.
//!
//! An accelerometer measures specific force `f = a - g`. Tilt from `f` alone
//! is off by `atan(a / g)`: 3 m/s^2 of braking tilts the estimate by 17
//! degrees, and at a dip of 70 degrees that turns into tens of degrees of
//! heading error. GPS gives the acceleration in the vehicle frame (x forward,
//! y right, z down): `dv/dt` forward and `v * d(course)/dt` to the right
//! (centripetal, positive in a right turn). Subtracting it leaves gravity.

use magtypes::mat3;

use crate::heading::wrap_180;

/// Derivatives are taken over at least this span of GPS samples, seconds:
/// long enough to average the receiver's speed noise, short enough to follow
/// braking.
pub const DIFF_SPAN_S: f64 = 1.0;
/// No acceleration is assumed across GPS gaps longer than this, seconds.
pub const MAX_GAP_S: f64 = 2.0;
/// GPS samples closer in time than this are thinned out, seconds (receivers
/// give at most 10 fixes a second).
pub const MIN_SAMPLE_DT_S: f64 = 0.1;
/// Below this speed the course is noise: no centripetal term.
pub const MIN_TURN_SPEED_MPS: f64 = 2.0;

/// The vehicle-frame acceleration at the GPS samples of a log.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MotionTrack {
    t_s: Vec<f64>,
    accel: Vec<[f64; 2]>,
    moving: bool,
    fix_interval_s: f64,
}

impl MotionTrack {
    /// From per-row time, speed (m/s) and course (degrees); rows without GPS
    /// hold NaN and are skipped.
    ///
    /// ```
    /// // 2 m/s^2 forward, straight north, GPS at 5 Hz.
    /// let t: Vec<f64> = (0..50).map(|k| k as f64 * 0.2).collect();
    /// let v: Vec<f32> = t.iter().map(|t| (2.0 * t) as f32).collect();
    /// let c = vec![0.0f32; 50];
    /// let track = calib::motion::MotionTrack::from_gps(&t, &v, &c);
    /// let a = track.cursor().at(5.0);
    /// assert!((a[0] - 2.0).abs() < 1e-3 && a[1].abs() < 1e-9);
    /// ```
    pub fn from_gps(t_s: &[f64], speed_mps: &[f32], course_deg: &[f32]) -> MotionTrack {
        let mut builder = MotionBuilder::default();
        for r in 0..t_s.len().min(speed_mps.len()).min(course_deg.len()) {
            builder.push(t_s[r], speed_mps[r], course_deg[r]);
        }
        builder.finish()
    }

    /// A forward cursor (O(1) per row in time order).
    pub fn cursor(&self) -> MotionCursor<'_> {
        MotionCursor { track: self, k: 0 }
    }

    /// True if the log gave no usable GPS speed.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// True if the GPS shows a vehicle moving (some speed above
    /// [`MIN_TURN_SPEED_MPS`]), not a sensor at a fixed place.
    pub fn is_vehicle(&self) -> bool {
        self.moving
    }

    /// The same track, its speed and course derived from fixes `interval_s`
    /// apart: the gravity window then spans at least
    /// [`GRAVITY_WINDOW_FIXES`] of them, since an acceleration taken from
    /// positions is only as sharp as their spacing.
    ///
    /// ```
    /// let t = calib::motion::MotionTrack::default().with_fix_interval(1.0);
    /// assert_eq!(t.gravity_window_s(), 4.0);
    /// ```
    pub fn with_fix_interval(self, interval_s: f64) -> MotionTrack {
        MotionTrack {
            fix_interval_s: interval_s,
            ..self
        }
    }

    /// The width of the gravity average, seconds: [`GRAVITY_WINDOW_S`], or
    /// [`GRAVITY_WINDOW_FIXES`] fix intervals when that is longer.
    pub fn gravity_window_s(&self) -> f64 {
        let w = GRAVITY_WINDOW_FIXES * self.fix_interval_s;
        if w.is_finite() {
            GRAVITY_WINDOW_S.max(w)
        } else {
            GRAVITY_WINDOW_S
        }
    }
}

/// Builds a [`MotionTrack`] from GPS samples pushed in time order, keeping at
/// most one per [`MIN_SAMPLE_DT_S`]: a log that repeats the GPS speed on every
/// 50 Hz row holds no more motion than its fixes, so the track stays a
/// fraction of the log's size (and a streaming reader need not keep the rows).
#[derive(Debug, Clone, Default)]
pub struct MotionBuilder {
    t_s: Vec<f64>,
    speed: Vec<f32>,
    course: Vec<f32>,
    moving: bool,
}

impl MotionBuilder {
    /// One row's time (s), speed (m/s; NaN where the row has none) and course (degrees).
    pub fn push(&mut self, t_s: f64, speed_mps: f32, course_deg: f32) {
        if !speed_mps.is_finite() {
            return;
        }
        self.moving |= f64::from(speed_mps) > MIN_TURN_SPEED_MPS;
        if self
            .t_s
            .last()
            .is_none_or(|&last| t_s - last >= MIN_SAMPLE_DT_S)
        {
            self.t_s.push(t_s);
            self.speed.push(speed_mps);
            self.course.push(course_deg);
        }
    }

    /// The track: the vehicle-frame acceleration at each kept sample.
    pub fn finish(self) -> MotionTrack {
        let t = &self.t_s;
        let mut track = MotionTrack {
            moving: self.moving,
            ..MotionTrack::default()
        };
        for k in 0..t.len() {
            let lo = t.partition_point(|&x| x <= t[k] - 0.5 * DIFF_SPAN_S).min(k);
            let hi = (t.partition_point(|&x| x < t[k] + 0.5 * DIFF_SPAN_S)).clamp(k, t.len() - 1);
            let dt = t[hi] - t[lo];
            if !(dt > 0.0 && dt <= DIFF_SPAN_S + MAX_GAP_S) {
                continue;
            }
            let v = f64::from(self.speed[k]);
            let forward = (f64::from(self.speed[hi]) - f64::from(self.speed[lo])) / dt;
            let (ca, cb) = (f64::from(self.course[lo]), f64::from(self.course[hi]));
            let right = if v > MIN_TURN_SPEED_MPS && ca.is_finite() && cb.is_finite() {
                v * wrap_180(cb - ca).to_radians() / dt
            } else {
                0.0
            };
            track.t_s.push(t[k]);
            track.accel.push([forward, right]);
        }
        track
    }
}

/// Interpolates a [`MotionTrack`] in time.
#[derive(Debug, Clone)]
pub struct MotionCursor<'a> {
    track: &'a MotionTrack,
    k: usize,
}

impl MotionCursor<'_> {
    /// The vehicle-frame acceleration at `t_s` (m/s^2, z = 0): linear between
    /// GPS samples, zero across gaps longer than [`MAX_GAP_S`] and outside the track.
    pub fn at(&mut self, t_s: f64) -> [f64; 3] {
        let t = &self.track.t_s;
        if t.is_empty() {
            return [0.0; 3];
        }
        if t_s < t[self.k] {
            self.k = t.partition_point(|&x| x <= t_s).saturating_sub(1);
        }
        while self.k + 1 < t.len() && t[self.k + 1] <= t_s {
            self.k += 1;
        }
        let k = self.k;
        let a = self.track.accel[k];
        if k + 1 == t.len() || t_s < t[k] {
            let near = (t_s - t[k]).abs() <= MAX_GAP_S;
            return if near { [a[0], a[1], 0.0] } else { [0.0; 3] };
        }
        let gap = t[k + 1] - t[k];
        if gap > MAX_GAP_S {
            return [0.0; 3];
        }
        let u = (t_s - t[k]) / gap;
        let b = self.track.accel[k + 1];
        [a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]), 0.0]
    }
}

/// The gravity part of a specific-force reading: `f - a_vehicle`, both in
/// the vehicle frame.
pub fn gravity_only(specific_force: [f64; 3], vehicle_accel: [f64; 3]) -> [f64; 3] {
    [
        specific_force[0] - vehicle_accel[0],
        specific_force[1] - vehicle_accel[1],
        specific_force[2] - vehicle_accel[2],
    ]
}

/// Gravity on a car changes slowly; accelerometer noise and vibration do
/// not. Each row gets the mean over this window, centred, seconds.
pub const GRAVITY_WINDOW_S: f64 = 2.0;
/// The gravity window spans at least this many fix intervals when the
/// vehicle's acceleration comes from positions (measured on `simulate
/// phone`, 1 Hz fixes: heading 2.3 deg RMS with a 2 s window, 1.6 with 4 s).
pub const GRAVITY_WINDOW_FIXES: f64 = 4.0;

/// Gravity per row, in the sensor frame: the accelerometer minus the
/// vehicle's own acceleration (taken into the sensor frame through the
/// mounting), averaged over a centred window ([`MotionTrack::gravity_window_s`]) when the
/// motion is known from GPS (a vehicle, whose attitude changes slowly); a
/// sensor turned by hand changes attitude within a second, so without GPS
/// motion each row keeps its own reading.
///
/// Rows go in one at a time with an item of the caller's (a row index, a
/// record to write) and come out in the same order with their gravity, once
/// a row more than half a window later has arrived or the input ended: the
/// window holds about a second of rows, whatever the length of the log. The
/// running sum is added to and taken from in row order, so the same rows
/// give the same bits however they are fed.
///
/// ```
/// use calib::motion::{GravityWindow, MotionTrack};
/// let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.02).collect();
/// // A vehicle cruising north at 10 m/s, vibrating +-1 m/s^2 on x.
/// let track = MotionTrack::from_gps(&t, &vec![10.0; 200], &vec![0.0; 200]);
/// let mut window = GravityWindow::new(true, &track, None);
/// let mut g = Vec::new();
/// for (k, &t_s) in t.iter().enumerate() {
///     let a = [if k % 2 == 0 { 1.0 } else { -1.0 }, 0.0, -9.8];
///     window.push(t_s, Some(a), k, |_, gravity| Ok::<_, ()>(g.push(gravity))).unwrap();
/// }
/// window.finish(|_, gravity| Ok::<_, ()>(g.push(gravity))).unwrap();
/// let mid = g[100].unwrap();
/// assert!(mid[0].abs() < 0.05 && (mid[2] + 9.8).abs() < 1e-9);
/// ```
pub struct GravityWindow<'m, T> {
    has_accel: bool,
    /// Half the window, seconds: 0 unless GPS shows a moving vehicle.
    h: f64,
    motion: MotionCursor<'m>,
    sensor_to_vehicle: Option<[[f64; 3]; 3]>,
    /// Rows waiting for their window to close: time, reading, item.
    pending: std::collections::VecDeque<(f64, Option<[f64; 3]>, T)>,
    /// Leading entries of `pending` already in the window.
    pushed: usize,
    window: std::collections::VecDeque<(f64, [f64; 3])>,
    sum: [f64; 3],
    max_pending: usize,
}

impl<'m, T> GravityWindow<'m, T> {
    /// For rows with an accelerometer (`has_accel`; without one every row
    /// leaves at once, with no gravity), the vehicle's `motion` from GPS, and
    /// the mounting rotation (row-major, sensor to vehicle) if known.
    pub fn new(
        has_accel: bool,
        motion: &'m MotionTrack,
        sensor_to_vehicle: Option<[[f64; 3]; 3]>,
    ) -> GravityWindow<'m, T> {
        GravityWindow {
            has_accel,
            h: if motion.is_vehicle() {
                0.5 * motion.gravity_window_s()
            } else {
                0.0
            },
            motion: motion.cursor(),
            sensor_to_vehicle,
            pending: std::collections::VecDeque::new(),
            pushed: 0,
            window: std::collections::VecDeque::new(),
            sum: [0.0; 3],
            max_pending: 0,
        }
    }

    /// The next row: its time (s), its accelerometer reading (sensor frame,
    /// m/s^2; None where absent) and the caller's item; `emit` gets every
    /// earlier row whose window this row closes (its error stops the push).
    pub fn push<E>(
        &mut self,
        t_s: f64,
        accel: Option<[f64; 3]>,
        item: T,
        mut emit: impl FnMut(T, Option<[f64; 3]>) -> Result<(), E>,
    ) -> Result<(), E> {
        while let Some(front) = self.pending.front() {
            if self.has_accel && t_s <= front.0 + self.h {
                break;
            }
            self.emit_front(&mut emit)?;
        }
        self.pending.push_back((t_s, accel, item));
        self.max_pending = self.max_pending.max(self.pending.len());
        if !self.has_accel {
            self.emit_front(&mut emit)?;
        }
        Ok(())
    }

    /// The rows still waiting at the end of the input.
    pub fn finish<E>(
        &mut self,
        mut emit: impl FnMut(T, Option<[f64; 3]>) -> Result<(), E>,
    ) -> Result<(), E> {
        while !self.pending.is_empty() {
            self.emit_front(&mut emit)?;
        }
        Ok(())
    }

    /// The most rows that ever waited (the buffer's bound).
    pub fn max_pending(&self) -> usize {
        self.max_pending
    }

    fn emit_front<E>(
        &mut self,
        emit: &mut impl FnMut(T, Option<[f64; 3]>) -> Result<(), E>,
    ) -> Result<(), E> {
        let h = self.h;
        let t_r = self.pending[0].0;
        let mut gravity = None;
        if self.has_accel {
            while self.pushed < self.pending.len() && self.pending[self.pushed].0 <= t_r + h {
                let (t, accel, _) = &self.pending[self.pushed];
                if let Some(a) = *accel {
                    let m = self.motion.at(*t);
                    let m = match &self.sensor_to_vehicle {
                        Some(r) => mat3::mul_mtv(r, m),
                        None => m,
                    };
                    let g = gravity_only(a, m);
                    self.window.push_back((*t, g));
                    (0..3).for_each(|k| self.sum[k] += g[k]);
                }
                self.pushed += 1;
            }
            while let Some(&(t, g)) = self.window.front() {
                if t >= t_r - h {
                    break;
                }
                (0..3).for_each(|k| self.sum[k] -= g[k]);
                self.window.pop_front();
            }
            if self.pending[0].1.is_some() && !self.window.is_empty() {
                let k = self.window.len() as f64;
                gravity = Some(self.sum.map(|s| s / k));
            }
        }
        let (_, _, item) = self.pending.pop_front().expect("a pending row");
        self.pushed = self.pushed.saturating_sub(1);
        emit(item, gravity)
    }
}

/// [`GravityWindow`] over rows held in memory, as an iterator
/// ([`GravityWindow::smooth`]): each row's gravity (None where it has no
/// reading), in row order.
///
/// ```
/// use calib::motion::{GravityWindow, MotionTrack};
/// let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.02).collect();
/// // Alternating vibration of +-1 m/s^2 on x around gravity.
/// let accel = |k: usize| Some([if k % 2 == 0 { 1.0 } else { -1.0 }, 0.0, -9.8]);
/// // A vehicle cruising north at 10 m/s.
/// let track = MotionTrack::from_gps(&t, &vec![10.0; 200], &vec![0.0; 200]);
/// let g: Vec<_> = GravityWindow::new(true, &track, None).smooth(&t, accel).collect();
/// let mid = g[100].unwrap();
/// assert!(mid[0].abs() < 0.05 && (mid[2] + 9.8).abs() < 1e-9);
/// ```
pub struct GravitySmoother<'a, A> {
    t_s: &'a [f64],
    accel: A,
    window: GravityWindow<'a, ()>,
    ready: std::collections::VecDeque<Option<[f64; 3]>>,
    next_in: usize,
}

impl<'a> GravityWindow<'a, ()> {
    /// This window over rows held in memory: times `t_s` and the
    /// accelerometer reading of a row (None where absent).
    pub fn smooth<A: Fn(usize) -> Option<[f64; 3]>>(
        self,
        t_s: &'a [f64],
        accel: A,
    ) -> GravitySmoother<'a, A> {
        GravitySmoother {
            t_s,
            accel,
            window: self,
            ready: std::collections::VecDeque::new(),
            next_in: 0,
        }
    }
}

impl<A: Fn(usize) -> Option<[f64; 3]>> Iterator for GravitySmoother<'_, A> {
    type Item = Option<[f64; 3]>;

    fn next(&mut self) -> Option<Option<[f64; 3]>> {
        use std::convert::Infallible;
        fn kept(r: Result<(), Infallible>) {
            match r {
                Ok(()) => {}
                Err(never) => match never {},
            }
        }
        while self.ready.is_empty() && self.next_in < self.t_s.len() {
            let (r, ready) = (self.next_in, &mut self.ready);
            kept(self.window.push(self.t_s[r], (self.accel)(r), (), |(), g| {
                ready.push_back(g);
                Ok(())
            }));
            self.next_in += 1;
        }
        if self.ready.is_empty() {
            let ready = &mut self.ready;
            kept(self.window.finish(|(), g| {
                ready.push_back(g);
                Ok(())
            }));
        }
        self.ready.pop_front()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOL: f64 = 1e-6;

    #[test]
    fn a_steady_right_turn_gives_centripetal_acceleration_to_the_right() {
        // 10 m/s, turning right at 10 deg/s: a = v * omega = 10 * 0.1745 m/s^2.
        let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.2).collect();
        let v = vec![10.0f32; 100];
        let c: Vec<f32> = t.iter().map(|t| ((10.0 * t) % 360.0) as f32).collect();
        let track = MotionTrack::from_gps(&t, &v, &c);
        let a = track.cursor().at(10.0);
        assert!(a[0].abs() < TOL);
        assert!((a[1] - 10.0 * 10f64.to_radians()).abs() < 1e-4, "{a:?}");
    }

    #[test]
    fn rows_without_gps_are_interpolated_and_gaps_give_zero() {
        let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.02).collect();
        let v: Vec<f32> = t
            .iter()
            .enumerate()
            .map(|(k, t)| {
                if k % 10 == 0 {
                    (3.0 * t) as f32
                } else {
                    f32::NAN
                }
            })
            .collect();
        let c = vec![0.0f32; 200];
        let track = MotionTrack::from_gps(&t, &v, &c);
        let mut cur = track.cursor();
        assert!((cur.at(1.13)[0] - 3.0).abs() < 1e-3);
        assert_eq!(cur.at(100.0), [0.0; 3]);
    }

    /// A 50 Hz log with vibration and gaps in the accelerometer, GPS speed
    /// and course at 10 Hz with a 5 s outage, at `speed_mps` (0: a sensor at
    /// a fixed place): time, accelerometer, track.
    fn synthetic(rows: usize, speed_mps: f32) -> (Vec<f64>, Vec<Option<[f64; 3]>>, MotionTrack) {
        let t: Vec<f64> = (0..rows).map(|k| k as f64 * 0.02).collect();
        let accel = (0..rows)
            .map(|k| {
                let x = (k as f64 * 0.37).sin();
                (k % 97 != 5).then_some([x, 0.5 * x, -9.8 + 0.1 * x])
            })
            .collect();
        let gps = |k: usize| k.is_multiple_of(5) && !(1000..1250).contains(&k);
        let speed: Vec<f32> = (0..rows)
            .map(|k| match gps(k) {
                true => speed_mps * (1.0 + 0.1 * (k as f32 * 0.01).sin()),
                false => f32::NAN,
            })
            .collect();
        let course: Vec<f32> = (0..rows).map(|k| (k as f32 * 0.05) % 360.0).collect();
        let track = MotionTrack::from_gps(&t, &speed, &course);
        (t, accel, track)
    }

    #[test]
    fn each_row_gets_the_mean_of_its_centred_window_and_the_buffer_stays_bounded() {
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let turned = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]];
        for (speed, rotation) in [(10.0, None), (10.0, Some(turned)), (0.0, None)] {
            let (t, accel, track) = synthetic(5000, speed);
            let window = GravityWindow::new(true, &track, rotation);
            let got: Vec<_> = window.smooth(&t, |r| accel[r]).collect();
            let h = if speed > 0.0 {
                0.5 * GRAVITY_WINDOW_S
            } else {
                0.0
            };
            let mut cursor = track.cursor();
            let g: Vec<Option<[f64; 3]>> = (0..t.len())
                .map(|r| {
                    let m = cursor.at(t[r]);
                    let m = rotation.map_or(m, |q| mat3::mul_mtv(&q, m));
                    accel[r].map(|a| gravity_only(a, m))
                })
                .collect();
            for r in 0..t.len() {
                let window: Vec<[f64; 3]> = (0..t.len())
                    .filter(|&i| t[i] <= t[r] + h && t[i] >= t[r] - h)
                    .filter_map(|i| g[i])
                    .collect();
                let want: Option<[f64; 3]> = accel[r].map(|_| {
                    let n = window.len() as f64;
                    std::array::from_fn(|k| window.iter().map(|v| v[k]).sum::<f64>() / n)
                });
                match (got[r], want) {
                    (Some(a), Some(b)) => {
                        assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-9), "row {r}")
                    }
                    (a, b) => assert_eq!(a.is_some(), b.is_some(), "row {r}"),
                }
            }
            assert!(got.iter().any(Option::is_none) && got.iter().any(Option::is_some));
        }
        // Rows within half a window after the oldest waiting row, plus the one that closes it.
        let bound = (0.5 * GRAVITY_WINDOW_S / 0.02).round() as usize + 2;
        for rows in [2_000, 20_000] {
            let (t, accel, track) = synthetic(rows, 10.0);
            let mut window = GravityWindow::new(true, &track, None);
            for (k, &t_s) in t.iter().enumerate() {
                window
                    .push(t_s, accel[k], k, |_, _| Ok::<_, ()>(()))
                    .unwrap();
            }
            assert!(
                window.max_pending() <= bound,
                "{} rows buffered, bound {bound}",
                window.max_pending()
            );
        }
    }

    #[test]
    fn gravity_only_removes_the_vehicle_acceleration() {
        let g = gravity_only([2.0, -1.0, -9.8], [2.0, -1.0, 0.0]);
        assert_eq!(g, [0.0, 0.0, -9.8]);
    }
}
