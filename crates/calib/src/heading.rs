//! Magnetic and true heading from a calibrated field.
//!
//! # Conventions (shared with the simulator; keep them in step)
//! - Body (sensor) frame: x forward, y right, z down.
//! - Navigation frame: NED (x north, y east, z down), as the field model's X, Y, Z.
//! - Attitude: yaw (heading) `psi`, pitch `theta`, roll `phi` in the aerospace
//!   Z-Y-X order: `v_body = Rx(phi)^T Ry(theta)^T Rz(psi)^T v_ned`
//!   ([`Attitude::ned_to_body`]). Pitch positive nose up, roll positive right
//!   wing down, yaw positive clockwise seen from above (north 0, east 90).
//! - The accelerometer measures *specific force* `f = a - g` in the body
//!   frame, m/s^2. At rest and level, with z down, it reads
//!   `(0, 0, -9.81)`: `az = -9.81` ([`Attitude::specific_force_at_rest`]).
//!   A phone or IMU whose z axis points up reads `+9.81` there: negate y and z
//!   of both sensors (a 180 degree turn about x) to bring it to this frame.
//!
//! Level heading: `psi = atan2(-my, mx)`. Tilt-compensated: roll and pitch from
//! the accelerometer, the field rotated back to the horizontal plane, then the
//! same formula. All headings in degrees, in `[0, 360)`.

use serde::{Deserialize, Serialize};

pub use magtypes::STANDARD_GRAVITY_MPS2;

/// Attitude of the body frame in NED, degrees (Z-Y-X Euler angles).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Attitude {
    /// Roll, positive right side down.
    pub roll_deg: f64,
    /// Pitch, positive nose up.
    pub pitch_deg: f64,
    /// Yaw (true heading of the x axis), clockwise from north.
    pub yaw_deg: f64,
}

impl Attitude {
    /// A vector given in NED (e.g. the model's field) as the body frame sees it.
    ///
    /// ```
    /// use calib::heading::Attitude;
    /// // Facing east, level: north appears on the body's left (-y).
    /// let a = Attitude { roll_deg: 0.0, pitch_deg: 0.0, yaw_deg: 90.0 };
    /// let v = a.ned_to_body([1.0, 0.0, 0.0]);
    /// assert!(v[0].abs() < 1e-12 && (v[1] + 1.0).abs() < 1e-12);
    /// ```
    pub fn ned_to_body(&self, v: [f64; 3]) -> [f64; 3] {
        let (sp, cp) = self.yaw_deg.to_radians().sin_cos();
        let (st, ct) = self.pitch_deg.to_radians().sin_cos();
        let (sr, cr) = self.roll_deg.to_radians().sin_cos();
        // Rz(psi)^T
        let a = [cp * v[0] + sp * v[1], -sp * v[0] + cp * v[1], v[2]];
        // Ry(theta)^T
        let b = [ct * a[0] - st * a[2], a[1], st * a[0] + ct * a[2]];
        // Rx(phi)^T
        [b[0], cr * b[1] + sr * b[2], -sr * b[1] + cr * b[2]]
    }

    /// What an accelerometer at rest in this attitude reads (specific force,
    /// body frame, m/s^2): `ned_to_body((0, 0, -g))`.
    ///
    /// ```
    /// let f = calib::heading::Attitude::default().specific_force_at_rest();
    /// assert!((f[2] + 9.80665).abs() < 1e-12);
    /// ```
    pub fn specific_force_at_rest(&self) -> [f64; 3] {
        self.ned_to_body([0.0, 0.0, -STANDARD_GRAVITY_MPS2])
    }
}

/// Roll and pitch in degrees from a specific-force reading (body frame,
/// `az < 0` when level; see the module conventions). Valid when the vehicle
/// does not accelerate much; `None` for a zero or non-finite reading.
///
/// ```
/// let (roll, pitch) = calib::heading::roll_pitch_deg([0.0, 0.0, -9.81]).unwrap();
/// assert!(roll.abs() < 1e-12 && pitch.abs() < 1e-12);
/// ```
pub fn roll_pitch_deg(accel: [f64; 3]) -> Option<(f64, f64)> {
    let [fx, fy, fz] = accel;
    let norm = (fx * fx + fy * fy + fz * fz).sqrt();
    if !(norm.is_finite() && norm > 0.0) {
        return None;
    }
    // f = g (sin theta, -sin phi cos theta, -cos phi cos theta).
    let roll = (-fy).atan2(-fz);
    let pitch = fx.atan2((fy * fy + fz * fz).sqrt());
    Some((roll.to_degrees(), pitch.to_degrees()))
}

/// Magnetic heading of a level sensor, degrees in `[0, 360)`: `atan2(-my, mx)`.
/// `None` when the horizontal field is zero or not finite.
///
/// ```
/// // Facing east, the horizontal field points to the body's left: my < 0.
/// let h = calib::heading::level_heading_deg([0.0, -0.2, 0.5]).unwrap();
/// assert!((h - 90.0).abs() < 1e-12);
/// ```
pub fn level_heading_deg(m_cal: [f64; 3]) -> Option<f64> {
    horizontal_heading(m_cal[0], m_cal[1])
}

/// Tilt-compensated magnetic heading, degrees in `[0, 360)`: roll and pitch
/// from `accel` (specific force, body frame), the field levelled, then
/// `atan2(-Yh, Xh)`. `None` on a zero or non-finite input.
///
/// ```
/// use calib::heading::{tilt_compensated_heading_deg, Attitude};
/// let att = Attitude { roll_deg: 10.0, pitch_deg: -5.0, yaw_deg: 200.0 };
/// let m = att.ned_to_body([0.18, -0.04, 0.5]); // field in NED, gauss
/// let h = tilt_compensated_heading_deg(m, att.specific_force_at_rest()).unwrap();
/// let magnetic = 200.0 - (-0.04f64).atan2(0.18).to_degrees();
/// assert!((h - magnetic).abs() < 1e-9);
/// ```
pub fn tilt_compensated_heading_deg(m_cal: [f64; 3], accel: [f64; 3]) -> Option<f64> {
    let [fx, fy, fz] = accel;
    let norm = (fx * fx + fy * fy + fz * fz).sqrt();
    if !(norm.is_finite() && norm > 0.0) {
        return None;
    }
    // The sines and cosines of `roll_pitch_deg`'s roll = atan2(-fy, -fz) and
    // pitch = atan2(fx, r), taken from the reading by division: the same
    // angles without three library calls a row (two arctangents, two
    // sine-cosine pairs).
    let r = (fy * fy + fz * fz).sqrt();
    let (sr, cr) = if r > 0.0 {
        (-fy / r, -fz / r)
    } else {
        // atan2(0, -fz): 0 or 180 degrees.
        (0.0, if fz.is_sign_positive() { -1.0 } else { 1.0 })
    };
    let (st, ct) = (fx / norm, r / norm);
    let [mx, my, mz] = m_cal;
    let xh = mx * ct + my * sr * st + mz * cr * st;
    let yh = my * cr - mz * sr;
    horizontal_heading(xh, yh)
}

/// Tilt-compensated when an accelerometer reading is given, level otherwise.
///
/// ```
/// let level = calib::heading::magnetic_heading_deg([0.2, 0.0, 0.5], None).unwrap();
/// let tilted = calib::heading::magnetic_heading_deg([0.2, 0.0, 0.5], Some([0.0, 0.0, -9.81])).unwrap();
/// assert!(level.abs() < 1e-12 && tilted.abs() < 1e-12);
/// ```
pub fn magnetic_heading_deg(m_cal: [f64; 3], accel: Option<[f64; 3]>) -> Option<f64> {
    match accel {
        Some(a) => tilt_compensated_heading_deg(m_cal, a),
        None => level_heading_deg(m_cal),
    }
}

/// True heading = magnetic heading + declination (east positive), in `[0, 360)`.
///
/// ```
/// assert!((calib::heading::true_heading_deg(5.0, -14.0) - 351.0).abs() < 1e-12);
/// ```
pub fn true_heading_deg(magnetic_deg: f64, declination_deg: f64) -> f64 {
    wrap_360(magnetic_deg + declination_deg)
}

/// An angle in degrees brought to `[0, 360)`.
pub fn wrap_360(deg: f64) -> f64 {
    let w = deg.rem_euclid(360.0);
    // rem_euclid can round up to exactly 360 for tiny negative inputs.
    if w >= 360.0 {
        0.0
    } else {
        w
    }
}

/// An angle difference in degrees brought to `[-180, 180)`.
///
/// ```
/// assert_eq!(calib::heading::wrap_180(350.0), -10.0);
/// ```
pub fn wrap_180(deg: f64) -> f64 {
    wrap_360(deg + 180.0) - 180.0
}

fn horizontal_heading(xh: f64, yh: f64) -> Option<f64> {
    let h = xh.hypot(yh);
    (h.is_finite() && h > 0.0).then(|| wrap_360((-yh).atan2(xh).to_degrees()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Exact geometry: only rounding error remains.
    const TOL_DEG: f64 = 1e-8;
    /// Montreal 2015, gauss, NED: D about -14 deg, I about 70 deg.
    const FIELD_NED: [f64; 3] = [0.1755, -0.0436, 0.5110];

    fn magnetic_of(yaw_deg: f64) -> f64 {
        wrap_360(yaw_deg - FIELD_NED[1].atan2(FIELD_NED[0]).to_degrees())
    }

    #[test]
    fn cardinal_directions_level() {
        for (yaw, expect) in [(0.0, 0.0), (90.0, 90.0), (180.0, 180.0), (270.0, 270.0)] {
            let att = Attitude {
                yaw_deg: yaw,
                ..Attitude::default()
            };
            let m = att.ned_to_body([0.2, 0.0, 0.45]);
            let h = level_heading_deg(m).unwrap();
            assert!(wrap_180(h - expect).abs() < TOL_DEG, "yaw {yaw}: {h}");
        }
    }

    #[test]
    fn level_formula_is_wrong_when_tilted_and_compensation_fixes_it() {
        let att = Attitude {
            roll_deg: 0.0,
            pitch_deg: 20.0,
            yaw_deg: 90.0,
        };
        let m = att.ned_to_body(FIELD_NED);
        let tilted = tilt_compensated_heading_deg(m, att.specific_force_at_rest()).unwrap();
        assert!(wrap_180(tilted - magnetic_of(90.0)).abs() < TOL_DEG);
        // With a 70 degree dip, 20 degrees of pitch moves the level formula a lot.
        let level = level_heading_deg(m).unwrap();
        assert!(wrap_180(level - magnetic_of(90.0)).abs() > 10.0);
    }

    #[test]
    fn zero_inputs_give_none() {
        assert!(level_heading_deg([0.0, 0.0, 0.5]).is_none());
        assert!(tilt_compensated_heading_deg(FIELD_NED, [0.0; 3]).is_none());
        assert!(level_heading_deg([f64::NAN, 0.0, 0.0]).is_none());
    }

    proptest! {
        #[test]
        fn tilt_compensation_recovers_yaw(
            yaw in 0.0f64..360.0, pitch in -80.0f64..80.0, roll in -80.0f64..80.0,
        ) {
            let att = Attitude { roll_deg: roll, pitch_deg: pitch, yaw_deg: yaw };
            let m = att.ned_to_body(FIELD_NED);
            let (r, p) = roll_pitch_deg(att.specific_force_at_rest()).unwrap();
            prop_assert!((r - roll).abs() < TOL_DEG && (p - pitch).abs() < TOL_DEG);
            let h = tilt_compensated_heading_deg(m, att.specific_force_at_rest()).unwrap();
            prop_assert!(wrap_180(h - magnetic_of(yaw)).abs() < TOL_DEG);
            prop_assert!((0.0..360.0).contains(&h));
        }

        /// The division form gives the heading that `roll_pitch_deg`'s angles
        /// through sine and cosine give, on any reading and field, the axes
        /// and both signs of zero included.
        #[test]
        fn the_division_form_gives_the_angles_heading(
            a in proptest::array::uniform3(prop_oneof![-20.0f64..20.0, Just(0.0), Just(-0.0)]),
            m in proptest::array::uniform3(-1.0f64..1.0),
        ) {
            let by_angles = roll_pitch_deg(a).and_then(|(roll, pitch)| {
                let (sr, cr) = roll.to_radians().sin_cos();
                let (st, ct) = pitch.to_radians().sin_cos();
                let xh = m[0] * ct + m[1] * sr * st + m[2] * cr * st;
                horizontal_heading(xh, m[1] * cr - m[2] * sr)
            });
            match (tilt_compensated_heading_deg(m, a), by_angles) {
                (Some(h), Some(want)) => prop_assert!(wrap_180(h - want).abs() < 1e-7, "{} {}", h, want),
                (got, want) => prop_assert_eq!(got.is_some(), want.is_some()),
            }
        }
    }
}
