//! The estimator's number type: [`f64`], or [`f32`] for a single-precision
//! FPU (the Cortex-M4F's), where f64 runs in software. One filter, generic
//! over [`Real`]; each method is the `f64` (or `f32`) operation the code
//! called before it was generic (`libm`'s functions, `core`'s methods), so
//! that the `f64` path is the same arithmetic to the bit.

use core::fmt::Debug;
use core::iter::Sum;
use core::ops::{AddAssign, Neg, SubAssign};

use magtypes::mat3::{mul_mm, transpose, Scalar};

/// `f64` or `f32`: what the estimator computes in.
pub trait Real:
    Scalar + Neg<Output = Self> + AddAssign + SubAssign + Sum + Debug + 'static
{
    /// Not a number.
    const NAN: Self;
    /// Positive infinity.
    const INFINITY: Self;
    /// A constant or a setting in this type (`f64`: itself; `f32`: rounded
    /// to nearest). On a constant, the compiler folds it.
    fn of(x: f64) -> Self;
    /// This value as an `f64` (exact).
    fn to_f64(self) -> f64;
    /// A count in this type.
    fn from_u32(n: u32) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// `e^self`.
    fn exp(self) -> Self;
    /// The angle of `(x, self)`, radians.
    fn atan2(self, x: Self) -> Self;
    /// Sine and cosine, of radians.
    fn sin_cos(self) -> (Self, Self);
    /// The remainder of `self / m`, with the sign of `self` (C's `fmod`).
    fn fmod(self, m: Self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// The larger (the other if one is NaN).
    fn max(self, other: Self) -> Self;
    /// The smaller (the other if one is NaN).
    fn min(self, other: Self) -> Self;
    /// Degrees to radians.
    fn to_radians(self) -> Self;
    /// Radians to degrees.
    fn to_degrees(self) -> Self;
    /// Is NaN.
    fn is_nan(self) -> bool;
    /// A product of many small rotations (the learnt mounting) brought back
    /// to a rotation: `f32` takes one step of the polar decomposition,
    /// `R (3 I - R^T R) / 2` (its rounding had put `R R^T - I` at 1.1e-4
    /// after the phone's 60,000 rows, and it grows with the rows); `f64`
    /// leaves it as it is (its rounding is 2^29 times smaller), so that its
    /// path is the arithmetic it was.
    fn tidy_rotation(r: [[Self; 3]; 3]) -> [[Self; 3]; 3];
    /// Covariances are made symmetric after each prediction and update
    /// (each pair of mirrored entries set to their mean): `f32` (its
    /// rounding of `P - k (P h)^T` and `F P F^T` differs between `P_ij` and
    /// `P_ji`, and on the phone's seed 2 the gravity filter's covariance
    /// went indefinite: 8,500 negative variances, gravity off by hundreds
    /// of m/s^2, the heading 25 deg RMS); not `f64`, whose path stays the
    /// arithmetic it was.
    const SYMMETRIZE: bool;
}

/// `P` symmetric: each pair of mirrored entries set to their mean
/// ([`Real::SYMMETRIZE`]).
pub(crate) fn symmetrize<F: Real, const N: usize>(p: &mut [[F; N]; N], n: usize) {
    let half = F::of(0.5);
    for i in 0..n {
        for j in i + 1..n {
            let v = half * (p[i][j] + p[j][i]);
            p[i][j] = v;
            p[j][i] = v;
        }
    }
}

impl Real for f64 {
    const SYMMETRIZE: bool = false;
    const NAN: f64 = f64::NAN;
    const INFINITY: f64 = f64::INFINITY;
    fn of(x: f64) -> f64 {
        x
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn from_u32(n: u32) -> f64 {
        f64::from(n)
    }
    fn sqrt(self) -> f64 {
        libm::sqrt(self)
    }
    fn exp(self) -> f64 {
        libm::exp(self)
    }
    fn atan2(self, x: f64) -> f64 {
        libm::atan2(self, x)
    }
    fn sin_cos(self) -> (f64, f64) {
        libm::sincos(self)
    }
    fn fmod(self, m: f64) -> f64 {
        libm::fmod(self, m)
    }
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    fn max(self, other: f64) -> f64 {
        f64::max(self, other)
    }
    fn min(self, other: f64) -> f64 {
        f64::min(self, other)
    }
    fn to_radians(self) -> f64 {
        f64::to_radians(self)
    }
    fn to_degrees(self) -> f64 {
        f64::to_degrees(self)
    }
    fn is_nan(self) -> bool {
        f64::is_nan(self)
    }
    fn tidy_rotation(r: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
        r
    }
}

impl Real for f32 {
    const SYMMETRIZE: bool = true;
    const NAN: f32 = f32::NAN;
    const INFINITY: f32 = f32::INFINITY;
    fn of(x: f64) -> f32 {
        x as f32
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    fn from_u32(n: u32) -> f32 {
        n as f32
    }
    fn sqrt(self) -> f32 {
        libm::sqrtf(self)
    }
    fn exp(self) -> f32 {
        libm::expf(self)
    }
    fn atan2(self, x: f32) -> f32 {
        libm::atan2f(self, x)
    }
    fn sin_cos(self) -> (f32, f32) {
        libm::sincosf(self)
    }
    fn fmod(self, m: f32) -> f32 {
        libm::fmodf(self, m)
    }
    fn abs(self) -> f32 {
        f32::abs(self)
    }
    fn max(self, other: f32) -> f32 {
        f32::max(self, other)
    }
    fn min(self, other: f32) -> f32 {
        f32::min(self, other)
    }
    fn to_radians(self) -> f32 {
        f32::to_radians(self)
    }
    fn to_degrees(self) -> f32 {
        f32::to_degrees(self)
    }
    fn is_nan(self) -> bool {
        f32::is_nan(self)
    }
    fn tidy_rotation(r: [[f32; 3]; 3]) -> [[f32; 3]; 3] {
        let rtr = mul_mm(&transpose(&r), &r);
        let c: [[f32; 3]; 3] = core::array::from_fn(|i| {
            core::array::from_fn(|j| 0.5 * (f32::from(i == j) * 3.0 - rtr[i][j]))
        });
        mul_mm(&r, &c)
    }
}

/// A vector of one [`Real`] as another.
pub(crate) fn cast3<F: Real, G: Real>(v: [F; 3]) -> [G; 3] {
    v.map(|x| G::of(x.to_f64()))
}

/// A matrix of one [`Real`] as another.
pub(crate) fn cast33<F: Real, G: Real>(m: [[F; 3]; 3]) -> [[G; 3]; 3] {
    m.map(cast3)
}
