//! The axes a vector is expressed in, and the mounting between the sensor's
//! and the vehicle's.

use serde::{Deserialize, Serialize};

/// The axes a vector sample is expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame {
    /// The sensor's own axes as its driver reports them, before the mounting
    /// rotation (ULog `sensor_mag`, `sensor_accel`).
    Sensor,
    /// The vehicle's body frame, forward-right-down (ULog after
    /// `CAL_MAGn_ROT`/`SENS_BOARD_ROT`, DataFlash `MAG`).
    Body,
    /// A phone's device axes (x right, y up the screen, z out of the screen).
    Device,
}

impl Frame {
    /// Words for stderr.
    ///
    /// ```
    /// assert!(magtypes::Frame::Body.describe().contains("forward-right-down"));
    /// ```
    pub fn describe(self) -> &'static str {
        match self {
            Frame::Sensor => "the sensor's own (driver) frame",
            Frame::Body => "the vehicle body frame (forward-right-down)",
            Frame::Device => "the phone's device frame",
        }
    }
}

/// How the sensor sits in the vehicle: the rotation from [`Frame::Sensor`]
/// to [`Frame::Body`] (what the vector method finds, what a simulated phone
/// holder sets).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mounting {
    /// Row-major `C_vs` taking sensor-frame vectors to the vehicle frame
    /// (x forward, y right, z down): `v_vehicle = C_vs v_sensor`.
    pub sensor_to_vehicle: [[f64; 3]; 3],
    /// The sensor's attitude in the vehicle frame as Z-Y-X Euler angles
    /// (roll, pitch, yaw), degrees: `C_vs = Rz(yaw) Ry(pitch) Rx(roll)`.
    pub roll_pitch_yaw_deg: [f64; 3],
}

impl Mounting {
    /// The mounting of Z-Y-X Euler angles (roll, pitch, yaw), degrees; with
    /// `libm`'s sine and cosine, so that a simulation gives the same bytes
    /// on every platform.
    ///
    /// ```
    /// // Turned 90 degrees right: the sensor's x axis is the vehicle's y.
    /// let m = magtypes::Mounting::from_roll_pitch_yaw_deg([0.0, 0.0, 90.0]);
    /// assert!((m.sensor_to_vehicle[1][0] - 1.0).abs() < 1e-12);
    /// ```
    pub fn from_roll_pitch_yaw_deg(roll_pitch_yaw_deg: [f64; 3]) -> Mounting {
        let [r, p, y] = roll_pitch_yaw_deg.map(f64::to_radians);
        let (sf, cf) = libm::sincos(r);
        let (st, ct) = libm::sincos(p);
        let (sp, cp) = libm::sincos(y);
        Mounting {
            sensor_to_vehicle: [
                [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
                [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
                [-st, sf * ct, cf * ct],
            ],
            roll_pitch_yaw_deg,
        }
    }

    /// True when `sensor_to_vehicle` is a rotation: finite, orthonormal and
    /// of determinant +1, each to 1e-6.
    ///
    /// ```
    /// let m = magtypes::Mounting::from_roll_pitch_yaw_deg([5.0, -3.0, 40.0]);
    /// assert!(m.is_rotation());
    /// assert!(!magtypes::Mounting { sensor_to_vehicle: [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], ..m }.is_rotation());
    /// ```
    pub fn is_rotation(&self) -> bool {
        let r = nalgebra::Matrix3::from_fn(|i, j| self.sensor_to_vehicle[i][j]);
        r.iter().all(|v| v.is_finite())
            && (r.transpose() * r - nalgebra::Matrix3::identity()).amax() < 1e-6
            && (r.determinant() - 1.0).abs() < 1e-6
    }
}
