//! The 3-vector and 3x3-matrix products, transpose, determinant and inverse
//! that the crates share, on plain row-major arrays (`m[row][column]`), so
//! that no crate keeps its own copy. Each is written out in one fixed order
//! of operations, so that its results are reproducible to the bit.
//!
//! Only `core`: with magtypes' default feature `std` off this module is all
//! there is, so that the `no_std` crate `live` uses it too. Generic over the
//! [`Scalar`] (`f64`, and `f32` for `live`'s single-precision path): an
//! `f64` call is the same arithmetic, to the bit, as before it was generic.
//!
//! ```
//! use magtypes::mat3::{inverse, mul_mm, mul_mv, mul_mtv, IDENTITY};
//! let m = [[2.0, 0.0, 0.0], [0.0, 4.0, 0.0], [1.0, 0.0, 1.0]];
//! assert_eq!(mul_mv(&m, [1.0, 1.0, 1.0]), [2.0, 4.0, 2.0]);
//! assert_eq!(mul_mtv(&m, [1.0, 1.0, 1.0]), [3.0, 4.0, 1.0]);
//! let inv = inverse(&m).unwrap();
//! assert_eq!(mul_mm(&m, &inv), IDENTITY);
//! assert!(inverse(&[[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]]).is_none());
//! ```

use core::ops::{Add, Div, Mul, Sub};

/// What the products and the inverse need of a number: `f64` and `f32`.
pub trait Scalar:
    Copy
    + PartialEq
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// Neither infinite nor NaN.
    fn is_finite(self) -> bool;
}

impl Scalar for f64 {
    const ZERO: f64 = 0.0;
    const ONE: f64 = 1.0;
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
}

impl Scalar for f32 {
    const ZERO: f32 = 0.0;
    const ONE: f32 = 1.0;
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
}

/// A 3-vector.
pub type Vec3<T = f64> = [T; 3];
/// A 3x3 matrix, row-major.
pub type Mat3<T = f64> = [[T; 3]; 3];

/// The identity.
pub const IDENTITY: Mat3 = identity();

/// The identity, of any [`Scalar`].
pub const fn identity<T: Scalar>() -> Mat3<T> {
    let (o, z) = (T::ONE, T::ZERO);
    [[o, z, z], [z, o, z], [z, z, o]]
}

/// `m v`.
pub fn mul_mv<T: Scalar>(m: &Mat3<T>, v: Vec3<T>) -> Vec3<T> {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// `m^T v` (with `m` a body-to-NED rotation: an NED vector in the body).
pub fn mul_mtv<T: Scalar>(m: &Mat3<T>, v: Vec3<T>) -> Vec3<T> {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

/// `a b`.
pub fn mul_mm<T: Scalar>(a: &Mat3<T>, b: &Mat3<T>) -> Mat3<T> {
    core::array::from_fn(|i| {
        core::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j])
    })
}

/// `a + b`.
pub fn add<T: Scalar>(a: &Mat3<T>, b: &Mat3<T>) -> Mat3<T> {
    core::array::from_fn(|i| core::array::from_fn(|j| a[i][j] + b[i][j]))
}

/// `m^T`.
pub fn transpose<T: Copy>(m: &Mat3<T>) -> Mat3<T> {
    core::array::from_fn(|i| core::array::from_fn(|j| m[j][i]))
}

/// The cofactor of `m[i][j]`.
fn cofactor<T: Scalar>(m: &Mat3<T>, i: usize, j: usize) -> T {
    let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
    let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
    m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]
}

/// The determinant, expanded along the first row.
pub fn det<T: Scalar>(m: &Mat3<T>) -> T {
    m[0][0] * cofactor(m, 0, 0) + m[0][1] * cofactor(m, 0, 1) + m[0][2] * cofactor(m, 0, 2)
}

/// The inverse by the adjugate; `None` when the determinant is zero or not
/// finite (a caller with its own idea of "nearly singular" checks [`det`]).
pub fn inverse<T: Scalar>(m: &Mat3<T>) -> Option<Mat3<T>> {
    let d = det(m);
    if d == T::ZERO || !d.is_finite() {
        return None;
    }
    // The transpose of the cofactors.
    Some(core::array::from_fn(|i| {
        core::array::from_fn(|j| cofactor(m, j, i) / d)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_undoes() {
        let a: Mat3 = [[1.1, 0.05, 0.0], [0.05, 0.9, 0.02], [0.0, 0.02, 1.0]];
        let i = inverse(&a).unwrap();
        let v = mul_mv(&a, mul_mv(&i, [0.3, -0.2, 0.5]));
        assert!((v[0] - 0.3).abs() < 1e-12 && (v[2] - 0.5).abs() < 1e-12);
        assert_eq!(
            mul_mtv(&a, [1.0, 0.0, 0.0]),
            mul_mv(&transpose(&a), [1.0, 0.0, 0.0])
        );
        assert!(inverse(&[[0.0; 3]; 3]).is_none());
        assert!(inverse(&[[f64::NAN; 3]; 3]).is_none());
    }

    #[test]
    fn f32_is_the_same_arithmetic() {
        let a = [[1.1f32, 0.05, 0.0], [0.05, 0.9, 0.02], [0.0, 0.02, 1.0]];
        let i = inverse(&a).unwrap();
        let v = mul_mv(&mul_mm(&a, &i), [0.3, -0.2, 0.5]);
        assert!((v[0] - 0.3).abs() < 1e-6 && (v[2] - 0.5).abs() < 1e-6);
        assert_eq!(identity::<f32>(), mul_mm(&identity(), &identity()));
    }
}
