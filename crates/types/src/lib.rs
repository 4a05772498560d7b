//! The vocabulary every magswarm crate shares, so that the crates that read
//! logs (`logio`), simulate them (`sim`) and calibrate them (`calib`) need
//! not depend on each other for it: the calibration `m_cal = W (m - b)`, the
//! soft-iron model, the mounting, the magnetometer unit, positions, frames and standard gravity;
//! and the 3x3 matrix helpers ([`mat3`]). Without its default feature `std`
//! only [`mat3`] and the gravity constant remain, `no_std` and without
//! dependencies, for the embedded crate `live`.
//!
//! ```
//! use magtypes::{Calibration, MagUnit};
//! let c = Calibration::from_bias_scale([0.1, 0.0, 0.0], [2.0, 1.0, 1.0]);
//! assert_eq!(c.apply([0.5, 1.0, 1.0]), [0.2, 1.0, 1.0]);
//! assert_eq!("uT".parse::<MagUnit>()?.nt_per_unit(), 1e3);
//! # Ok::<(), magtypes::UnknownUnit>(())
//! ```

#![cfg_attr(not(feature = "std"), no_std)]

#[cfg(feature = "std")]
mod calibration;
#[cfg(feature = "std")]
mod frame;
pub mod mat3;
#[cfg(feature = "std")]
mod model;
#[cfg(feature = "std")]
mod position;
#[cfg(feature = "std")]
mod unit;

#[cfg(feature = "std")]
pub use calibration::Calibration;
#[cfg(feature = "std")]
pub use frame::{Frame, Mounting};
#[cfg(feature = "std")]
pub use model::{Model, UnknownModel};
#[cfg(feature = "std")]
pub use position::Position;
#[cfg(feature = "std")]
pub use unit::{MagUnit, UnknownUnit};

/// Standard gravity, m/s^2 (CGPM 1901): what a level accelerometer at rest
/// reads, up to the local variation of about 0.5%.
pub const STANDARD_GRAVITY_MPS2: f64 = 9.80665;
