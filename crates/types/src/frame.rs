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
/// to [`Frame::Body`] (what the vector method finds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mounting {
    /// Row-major rotation taking sensor-frame vectors to the vehicle frame
    /// (x forward, y right, z down).
    pub sensor_to_vehicle: [[f64; 3]; 3],
    /// The same as ZYX Euler angles (roll, pitch, yaw), degrees.
    pub roll_pitch_yaw_deg: [f64; 3],
}
