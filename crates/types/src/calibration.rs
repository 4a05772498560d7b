//! The calibration: the sensor error model `m = S me + b` (paper eq. 2),
//! kept in the inverse form the tools use: `m_cal = W (m - b)`, `W = S^-1`.

use nalgebra::{Matrix3, Vector3};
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
    /// let c = magtypes::Calibration::from_bias_scale([0.1, 0.0, 0.0], [2.0, 1.0, 1.0]);
    /// assert_eq!(c.apply([0.5, 1.0, 1.0]), [0.2, 1.0, 1.0]);
    /// ```
    pub fn from_bias_scale(bias: [f64; 3], scale: [f64; 3]) -> Calibration {
        let mut soft_iron = [[0.0; 3]; 3];
        for j in 0..3 {
            soft_iron[j][j] = 1.0 / scale[j];
        }
        Calibration { bias, soft_iron }
    }

    /// The general form from the forward model `m = S me + b` with a full 3x3
    /// `S` (row-major): `W = S^-1`. `None` when `S` is singular or not finite.
    ///
    /// ```
    /// let s = [[1.1, 0.05, 0.0], [0.05, 0.9, 0.0], [0.0, 0.0, 1.0]];
    /// let c = magtypes::Calibration::from_forward(s, [0.1, -0.2, 0.05]).unwrap();
    /// let me = [0.2, -0.1, 0.5];
    /// let back = c.apply(c.simulate(me).unwrap());
    /// for j in 0..3 { assert!((back[j] - me[j]).abs() < 1e-12); }
    /// ```
    pub fn from_forward(scale: [[f64; 3]; 3], bias: [f64; 3]) -> Option<Calibration> {
        let w = invert(&scale)?;
        Some(Calibration { bias, soft_iron: w })
    }

    /// Applies the calibration to one raw sample.
    pub fn apply(&self, m: [f64; 3]) -> [f64; 3] {
        let d = Vector3::from(m) - Vector3::from(self.bias);
        (matrix(&self.soft_iron) * d).into()
    }

    /// The forward (sensor) model: the raw reading `m = W^-1 me + b` that a
    /// true field `me` (sensor frame) produces. `None` when `W` is singular.
    /// For many samples, take [`Calibration::forward_matrix`] once instead.
    pub fn simulate(&self, me: [f64; 3]) -> Option<[f64; 3]> {
        let s = matrix(&self.forward_matrix()?);
        Some((s * Vector3::from(me) + Vector3::from(self.bias)).into())
    }

    /// `S = W^-1` (row-major), the paper's "scale factor" matrix. `None` when
    /// `W` is singular or not finite.
    pub fn forward_matrix(&self) -> Option<[[f64; 3]; 3]> {
        invert(&self.soft_iron)
    }

    /// Condition number of `W`: largest over smallest singular value
    /// (1 for a pure rotation or scaling; +inf when singular or not finite).
    /// A large value means the fit stretched one axis to absorb something else.
    ///
    /// ```
    /// let c = magtypes::Calibration::from_bias_scale([0.0; 3], [1.0, 2.0, 0.5]);
    /// assert!((c.condition_number() - 4.0).abs() < 1e-12);
    /// ```
    pub fn condition_number(&self) -> f64 {
        let w = matrix(&self.soft_iron);
        if !w.iter().all(|v| v.is_finite()) {
            return f64::INFINITY;
        }
        let sv = w.singular_values();
        let (lo, hi) = (sv.min(), sv.max());
        if lo > 0.0 {
            hi / lo
        } else {
            f64::INFINITY
        }
    }

    /// `|b|`, same unit as the data.
    pub fn bias_norm(&self) -> f64 {
        Vector3::from(self.bias).norm()
    }

    /// True when every number of the calibration is finite.
    pub fn is_finite(&self) -> bool {
        self.bias
            .iter()
            .chain(self.soft_iron.iter().flatten())
            .all(|v| v.is_finite())
    }
}

/// `W` (row-major) as a matrix.
fn matrix(w: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|r, c| w[r][c])
}

/// The inverse, row-major; `None` when singular or not finite.
fn invert(a: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let m = matrix(a);
    if !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    let inv = m.try_inverse()?;
    // nalgebra's arrays are columns: transpose for rows.
    inv.iter()
        .all(|v| v.is_finite())
        .then(|| inv.transpose().into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Round trip through a well-conditioned 3x3 inverse.
    const ROUND_TRIP_TOL: f64 = 1e-12;

    proptest! {
        #[test]
        fn apply_undoes_simulate(
            d in proptest::array::uniform3(0.5f64..2.0),
            off in proptest::array::uniform6(-0.1f64..0.1),
            bias in proptest::array::uniform3(-1.0f64..1.0),
            me in proptest::array::uniform3(-1.0f64..1.0),
        ) {
            let s = [[d[0], off[0], off[1]], [off[2], d[1], off[3]], [off[4], off[5], d[2]]];
            let c = Calibration::from_forward(s, bias).unwrap();
            let back = c.apply(c.simulate(me).unwrap());
            for j in 0..3 {
                prop_assert!((back[j] - me[j]).abs() < ROUND_TRIP_TOL);
            }
            prop_assert!(c.condition_number() >= 1.0);
        }
    }

    #[test]
    fn singular_and_non_finite_are_reported() {
        let c = Calibration {
            bias: [0.0; 3],
            soft_iron: [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        };
        assert!(c.simulate([1.0, 0.0, 0.0]).is_none());
        assert_eq!(c.condition_number(), f64::INFINITY);
        let n = Calibration {
            bias: [f64::NAN, 0.0, 0.0],
            ..Calibration::IDENTITY
        };
        assert!(!n.is_finite() && Calibration::IDENTITY.is_finite());
    }
}
