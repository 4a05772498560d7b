//! Magnetometer calibration: the sensor error model, the paper's per-sample
//! PSO, the well-posed fits, metrics and heading.

pub mod model;
pub use model::Calibration;
