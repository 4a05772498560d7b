//! `--method ellipsoid`: the classic Li & Griffiths (2004) least-squares
//! ellipsoid fit, scaled to the reference magnitude: the baseline users know
//! from MATLAB `magcal` and Magneto.
//!
//! The quadric `a x^2 + b y^2 + c z^2 + 2f yz + 2g xz + 2h xy + 2p x + 2q y +
//! 2r z + d = 0` is fitted under the constraint `4J - I^2 = 1` (k = 4), which
//! guarantees an ellipsoid whose short axis is at least half its long one.
//! The generalised eigenproblem `M v = lambda C v` is solved in the symmetric
//! form `L^-1 C L^-T u = (1/lambda) u` (with `M = L L^T`), whose one positive
//! eigenvalue gives the ellipsoid (Sylvester's law of inertia). The data are
//! centred and scaled first, so the fit is the same in gauss or nT.
//!
//! `W` is the symmetric square root of the ellipsoid matrix, so the fit
//! cannot rotate the data; a magnitude-only fit can never see a rotation.

use nalgebra::{Cholesky, Matrix3, SMatrix, SVector, SymmetricEigen, Vector3};

use crate::error::CalibError;
use crate::model::Calibration;
use crate::Inputs;

const METHOD: &str = "ellipsoid";
/// Ten quadric coefficients need at least ten samples.
pub const MIN_SAMPLES: usize = 10;
/// Relative ridge on the reduced scatter matrix (see `fit_quadric`).
const RIDGE: f64 = 1e-12;

/// An ellipsoid `(m - center)^T A (m - center) = 1`, data unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    /// Centre (the hard-iron bias), data unit.
    pub center: [f64; 3],
    /// Symmetric positive-definite shape matrix, row-major, 1/unit^2.
    pub shape: [[f64; 3]; 3],
}

impl Ellipsoid {
    /// Geometric mean of the semi-axes, data unit: `det(A)^(-1/6)`.
    pub fn mean_radius(&self) -> f64 {
        self.shape_matrix().determinant().powf(-1.0 / 6.0)
    }

    /// The calibration mapping this ellipsoid onto the sphere of radius
    /// `radius`: `b = center`, `W = radius * sqrt(A)` (symmetric root).
    pub fn to_calibration(&self, radius: f64) -> Calibration {
        let eig = SymmetricEigen::new(self.shape_matrix());
        let root = eig.eigenvectors
            * Matrix3::from_diagonal(&eig.eigenvalues.map(f64::sqrt))
            * eig.eigenvectors.transpose();
        Calibration {
            bias: self.center,
            // nalgebra's arrays are columns: transpose for rows.
            soft_iron: (root * radius).transpose().into(),
        }
    }

    fn shape_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| self.shape[r][c])
    }
}

/// Fits the ellipsoid to raw samples (Li & Griffiths 2004).
///
/// Fails with [`CalibError::FitFailed`] when the samples do not span an
/// ellipsoid, typically a level sensor turning only about z: rotate it about
/// all three axes, or use a method that uses the field vector.
pub fn fit_quadric(mag: &[[f64; 3]]) -> Result<Ellipsoid, CalibError> {
    if mag.len() < MIN_SAMPLES {
        return Err(CalibError::TooFewSamples {
            what: "samples for an ellipsoid fit",
            needed: MIN_SAMPLES,
            got: mag.len(),
        });
    }
    if let Some(index) = mag.iter().position(|m| !m.iter().all(|v| v.is_finite())) {
        return Err(CalibError::NotFinite {
            what: "magnetometer",
            index,
        });
    }
    let fail = |why: &str| CalibError::FitFailed {
        method: METHOD,
        why: why.to_owned(),
    };
    let n = mag.len() as f64;
    let mu = mag
        .iter()
        .fold(Vector3::zeros(), |s, m| s + Vector3::from(*m))
        / n;
    let sigma = (mag
        .iter()
        .map(|m| (Vector3::from(*m) - mu).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    if sigma.is_nan() || sigma <= 0.0 {
        return Err(fail("all samples are the same point"));
    }

    let mut s = SMatrix::<f64, 10, 10>::zeros();
    for m in mag {
        let u = (Vector3::from(*m) - mu) / sigma;
        let (x, y, z) = (u[0], u[1], u[2]);
        let d = SVector::<f64, 10>::from([
            x * x,
            y * y,
            z * z,
            2.0 * y * z,
            2.0 * x * z,
            2.0 * x * y,
            2.0 * x,
            2.0 * y,
            2.0 * z,
            1.0,
        ]);
        s.ger(1.0, &d, &d, 1.0);
    }
    let s11 = s.fixed_view::<6, 6>(0, 0).into_owned();
    let s12 = s.fixed_view::<6, 4>(0, 6).into_owned();
    let s22 = s.fixed_view::<4, 4>(6, 6).into_owned();
    let s22_inv = s22
        .try_inverse()
        .ok_or_else(|| fail("the samples lie on a plane or a line"))?;
    let m = s11 - s12 * s22_inv * s12.transpose();
    // Noise-free data make M singular (the true quadric has zero residual); a
    // ridge of 1e-12 of its trace keeps the Cholesky factor and moves nothing.
    let ridge = RIDGE * m.trace();
    let m = (m + m.transpose()) * 0.5 + SMatrix::<f64, 6, 6>::identity() * ridge;
    let chol = Cholesky::new(m)
        .ok_or_else(|| fail("the samples do not span an ellipsoid (cover more orientations)"))?;
    let l = chol.l();
    let l_inv = l
        .try_inverse()
        .ok_or_else(|| fail("singular scatter matrix"))?;

    let mut c1 = SMatrix::<f64, 6, 6>::zeros();
    for i in 0..3 {
        for j in 0..3 {
            c1[(i, j)] = if i == j { -1.0 } else { 1.0 };
        }
        c1[(i + 3, i + 3)] = -4.0;
    }
    let g = l_inv * c1 * l_inv.transpose();
    let eig = SymmetricEigen::new((g + g.transpose()) * 0.5);
    let (k, mu_max) =
        eig.eigenvalues
            .iter()
            .copied()
            .enumerate()
            .fold(
                (0, f64::NEG_INFINITY),
                |a, (i, v)| if v > a.1 { (i, v) } else { a },
            );
    if mu_max.is_nan() || mu_max <= 0.0 {
        return Err(fail("no ellipsoid solution (no positive eigenvalue)"));
    }
    let v1 = l_inv.transpose() * eig.eigenvectors.column(k);
    let v2 = -(s22_inv * s12.transpose() * v1);

    let a = Matrix3::new(
        v1[0], v1[5], v1[4], v1[5], v1[1], v1[3], v1[4], v1[3], v1[2],
    );
    let p = Vector3::new(v2[0], v2[1], v2[2]);
    let a_inv = a.try_inverse().ok_or_else(|| fail("degenerate quadric"))?;
    let cu = -(a_inv * p);
    let kappa = (cu.transpose() * a * cu)[0] - v2[3];
    let shape = a / (kappa * sigma * sigma);
    let shape = (shape + shape.transpose()) * 0.5;
    let eigs = SymmetricEigen::new(shape).eigenvalues;
    if !(kappa.is_finite() && eigs.iter().all(|&e| e > 0.0 && e.is_finite())) {
        return Err(fail(
            "the fitted quadric is not an ellipsoid (cover more orientations)",
        ));
    }
    let center = mu + cu * sigma;
    Ok(Ellipsoid {
        center: [center[0], center[1], center[2]],
        shape: shape.transpose().into(),
    })
}

/// `--method ellipsoid`: the Li & Griffiths fit, mapped onto the sphere of
/// radius mean(`f_ref`) (data unit).
///
/// ```
/// use calib::{ellipsoid, Calibration, Inputs};
/// // A full sphere of orientations seen through a known bias.
/// let bias = [0.1, -0.05, 0.2];
/// let mut mag = Vec::new();
/// for i in 0..12 { for j in 0..24 {
///     let (th, ph) = (std::f64::consts::PI * (i as f64 + 0.5) / 12.0, 0.2618 * j as f64);
///     mag.push([0.5 * th.sin() * ph.cos() + bias[0], 0.5 * th.sin() * ph.sin() + bias[1], 0.5 * th.cos() + bias[2]]);
/// }}
/// let f_ref = vec![0.5; mag.len()];
/// let t_s: Vec<f64> = (0..mag.len()).map(|i| i as f64).collect();
/// let inputs = Inputs { mag: &mag, f_ref: &f_ref, field_ned: None, accel: None, course_deg: None, speed_mps: None, t_s: &t_s };
/// let c = ellipsoid::calibrate(&inputs)?;
/// assert!((c.bias[2] - 0.2).abs() < 1e-9);
/// # Ok::<(), calib::CalibError>(())
/// ```
pub fn calibrate(inputs: &Inputs<'_>) -> Result<Calibration, CalibError> {
    if inputs.f_ref.len() != inputs.mag.len() {
        return Err(CalibError::LengthMismatch {
            what: "f_ref",
            expected: inputs.mag.len(),
            got: inputs.f_ref.len(),
        });
    }
    let mut acc = 0.0;
    for (index, &f) in inputs.f_ref.iter().enumerate() {
        if !(f.is_finite() && f > 0.0) {
            return Err(CalibError::NotFinite {
                what: "reference magnitude",
                index,
            });
        }
        acc += f;
    }
    let radius = acc / inputs.f_ref.len().max(1) as f64;
    Ok(fit_quadric(inputs.mag)?.to_calibration(radius))
}
