//! Run-time choice of the SIMD width for [`crate::Model::field_many`], and
//! the crate's only `unsafe` code.
//!
//! The batch code ([`crate::batch`]) is one generic source, compiled here a
//! second and third time with AVX2 or AVX-512F enabled and entered only
//! after the CPU is found to have them. The lanes do IEEE adds, multiplies,
//! divisions and square roots in the scalar order, and no path enables FMA
//! (the scalar path has none either), so every path gives the scalar bits.
//! Without `std` (no feature detection) or off x86_64 the portable path runs.
#![allow(unsafe_code)]

use crate::{batch, DecimalYear, Geodetic, MagneticField, Model};

/// A compiled variant of the batch code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(not(feature = "std"), allow(dead_code))]
pub(crate) enum Path {
    /// 2 lanes, baseline instructions only.
    Portable,
    /// 4 lanes, AVX2.
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// 8 lanes, AVX-512F.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

/// The paths this CPU can run, widest last.
pub(crate) fn available() -> impl Iterator<Item = Path> {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    let wide = [
        std::arch::is_x86_feature_detected!("avx2").then_some(Path::Avx2),
        std::arch::is_x86_feature_detected!("avx512f").then_some(Path::Avx512),
    ];
    #[cfg(not(all(feature = "std", target_arch = "x86_64")))]
    let wide = [None, None];
    [Some(Path::Portable)].into_iter().chain(wide).flatten()
}

/// [`batch::field_many`] on the widest path this CPU has.
pub(crate) fn field_many(
    model: &Model,
    positions: &[Geodetic],
    times: &[DecimalYear],
    out: &mut [MagneticField],
) {
    let best = available().last().unwrap_or(Path::Portable);
    field_many_on(best, model, positions, times, out);
}

/// [`batch::field_many`] on `path`, which must be one of [`available`].
pub(crate) fn field_many_on(
    path: Path,
    model: &Model,
    positions: &[Geodetic],
    times: &[DecimalYear],
    out: &mut [MagneticField],
) {
    match path {
        Path::Portable => batch::field_many::<2>(model, positions, times, out),
        #[cfg(target_arch = "x86_64")]
        Path::Avx2 => {
            assert!(available().any(|p| p == path), "no AVX2 on this CPU");
            // SAFETY: the CPU has AVX2, checked just above.
            unsafe { avx2(model, positions, times, out) }
        }
        #[cfg(target_arch = "x86_64")]
        Path::Avx512 => {
            assert!(available().any(|p| p == path), "no AVX-512F on this CPU");
            // SAFETY: the CPU has AVX-512F, checked just above.
            unsafe { avx512(model, positions, times, out) }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn avx2(model: &Model, positions: &[Geodetic], times: &[DecimalYear], out: &mut [MagneticField]) {
    batch::field_many::<4>(model, positions, times, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn avx512(model: &Model, positions: &[Geodetic], times: &[DecimalYear], out: &mut [MagneticField]) {
    batch::field_many::<8>(model, positions, times, out)
}
