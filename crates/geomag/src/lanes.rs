//! Lane-wise f64 arithmetic, so that one synthesis source serves one point
//! (`f64`) and several points at once ([`Pack`]).
//!
//! A `Pack` operation is the same IEEE operation applied lane by lane: no
//! fused multiply-add, no reassociation, no approximate reciprocal. Each lane
//! therefore gets exactly the bits the scalar code gets for its point,
//! whatever vector width the compiler picks for the loop.

use core::ops::{Add, Div, Mul, Neg, Sub};

/// What the synthesis needs of a number: `f64` itself or a pack of lanes.
pub(crate) trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The same value in every lane.
    fn splat(v: f64) -> Self;
    /// The correctly rounded square root of each lane.
    fn sqrt(self) -> Self;
}

impl Lanes for f64 {
    #[inline(always)]
    fn splat(v: f64) -> f64 {
        v
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        crate::math::sqrt(self)
    }
}

/// `L` values, one per point, operated on together.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pack<const L: usize>(pub(crate) [f64; L]);

impl<const L: usize> Lanes for Pack<L> {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Pack([v; L])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Pack(self.0.map(crate::math::sqrt))
    }
}

macro_rules! lane_op {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<const L: usize> $trait for Pack<L> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                Pack(core::array::from_fn(|i| self.0[i] $op rhs.0[i]))
            }
        }
    };
}

lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<const L: usize> Neg for Pack<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Pack(self.0.map(|v| -v))
    }
}
