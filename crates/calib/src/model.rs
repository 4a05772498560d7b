//! The sensor error model `m = S me + b` (paper eq. 2), kept in the inverse
//! form the tools use: `m_cal = W (m - b)`, with `W = S^-1`. The type lives
//! in `magtypes`, which every crate shares.

pub use magtypes::Calibration;
