//! The sensor error model `m = S me + b` (paper eq. 2), kept in the inverse
//! form the tools use: `m_cal = W (m - b)`, with `W = S^-1`.

use serde::{Deserialize, Serialize};

/// A calibration: bias `b` and soft-iron matrix `W` (row-major), both in the
/// magnetometer's own unit and sensor frame, so that `m_cal = W (m - b)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Hard-iron bias (plus sensor offset), same unit as the data.
    pub bias: [f64; 3],
    /// Row-major `W = S^-1`; the identity when there is no soft iron.
    pub soft_iron: [[f64; 3]; 3],
}

impl Calibration {
    /// No correction: zero bias, identity W.
    pub const IDENTITY: Calibration = Calibration {
        bias: [0.0; 3],
        soft_iron: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    };

    /// The paper's diagonal model: `m_cal_j = (m_j - b_j) / s_j`.
    ///
    /// ```
    /// let c = calib::Calibration::from_bias_scale([0.1, 0.0, 0.0], [2.0, 1.0, 1.0]);
    /// assert_eq!(c.apply([0.5, 1.0, 1.0]), [0.2, 1.0, 1.0]);
    /// ```
    pub fn from_bias_scale(bias: [f64; 3], scale: [f64; 3]) -> Calibration {
        let mut soft_iron = [[0.0; 3]; 3];
        for j in 0..3 {
            soft_iron[j][j] = 1.0 / scale[j];
        }
        Calibration { bias, soft_iron }
    }

    /// Applies the calibration to one raw sample.
    pub fn apply(&self, m: [f64; 3]) -> [f64; 3] {
        let d = [m[0] - self.bias[0], m[1] - self.bias[1], m[2] - self.bias[2]];
        let w = &self.soft_iron;
        [
            w[0][0] * d[0] + w[0][1] * d[1] + w[0][2] * d[2],
            w[1][0] * d[0] + w[1][1] * d[1] + w[1][2] * d[2],
            w[2][0] * d[0] + w[2][1] * d[1] + w[2][2] * d[2],
        ]
    }
}
