//! The random-number fills of the SIMD paths, in intrinsics. Written as plain
//! lane loops, whether they vectorised depended on inlining, and a second
//! objective type in the same binary left the step as out-of-line SSE2 code
//! (4x slower). Each takes its path's token: only a CPU with the features
//! can call it.

use std::arch::x86_64::*;

use super::{Avx2, Avx512};
use crate::rng::{LaneRng, LANES};

/// [`LaneRng::fill_portable`] in AVX-512 intrinsics: the same operations,
/// one register per state word, and the integer-to-float conversion that
/// AVX-512DQ has (exact, the same value as `rng::to_unit_f64`).
#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn avx512(_: Avx512, rng: &mut LaneRng, out: &mut [f64]) {
    // SAFETY: an unaligned load of 8 u64, all of `w`.
    let load = |w: &[u64; LANES]| unsafe { _mm512_loadu_si512(w.as_ptr().cast()) };
    let (mut s0, mut s1, mut s2, mut s3) =
        (load(&rng.s0), load(&rng.s1), load(&rng.s2), load(&rng.s3));
    let scale = _mm512_set1_pd(1.0 / (1u64 << 53) as f64);
    // One step of the eight streams; returns their uniforms.
    macro_rules! step {
        () => {{
            let x = _mm512_add_epi64(_mm512_rol_epi64::<23>(_mm512_add_epi64(s0, s3)), s0);
            let u = _mm512_mul_pd(_mm512_cvtepu64_pd(_mm512_srli_epi64::<11>(x)), scale);
            let t = _mm512_slli_epi64::<17>(s1);
            s2 = _mm512_xor_si512(s2, s0);
            s3 = _mm512_xor_si512(s3, s1);
            s1 = _mm512_xor_si512(s1, s2);
            s0 = _mm512_xor_si512(s0, s3);
            s2 = _mm512_xor_si512(s2, t);
            s3 = _mm512_rol_epi64::<45>(s3);
            u
        }};
    }
    let mut chunks = out.chunks_exact_mut(LANES);
    let mut last = [0.0; LANES];
    for chunk in &mut chunks {
        let dst = chunk.as_mut_ptr();
        let u = step!();
        // SAFETY: `dst` points at a chunk of LANES f64.
        unsafe { _mm512_storeu_pd(dst, u) };
    }
    let rest = chunks.into_remainder();
    if !rest.is_empty() {
        let u = step!();
        // SAFETY: `last` holds LANES f64.
        unsafe { _mm512_storeu_pd(last.as_mut_ptr(), u) };
        let k = rest.len();
        rest.copy_from_slice(&last[..k]);
    }
    // SAFETY: an unaligned store of 8 u64, all of `w`.
    let store = |w: &mut [u64; LANES], v| unsafe { _mm512_storeu_si512(w.as_mut_ptr().cast(), v) };
    store(&mut rng.s0, s0);
    store(&mut rng.s1, s1);
    store(&mut rng.s2, s2);
    store(&mut rng.s3, s3);
}

/// [`LaneRng::fill_portable`] in AVX2 intrinsics: the same operations, two
/// registers (lanes 0-3, 4-7) per state word.
#[target_feature(enable = "avx2")]
pub(super) fn avx2(_: Avx2, rng: &mut LaneRng, out: &mut [f64]) {
    const H: usize = LANES / 2;
    // SAFETY: an unaligned load of 4 u64 from `h * H` of 8 (h is 0 or 1).
    let load =
        |w: &[u64; LANES], h: usize| unsafe { _mm256_loadu_si256(w[h * H..].as_ptr().cast()) };
    let mut st: [[__m256i; 2]; 4] = [
        [load(&rng.s0, 0), load(&rng.s0, 1)],
        [load(&rng.s1, 0), load(&rng.s1, 1)],
        [load(&rng.s2, 0), load(&rng.s2, 1)],
        [load(&rng.s3, 0), load(&rng.s3, 1)],
    ];
    let one = _mm256_set1_epi64x(0x3FF0_0000_0000_0000);
    let half_ulp = _mm256_set1_epi64x(0x3CA0_0000_0000_0000);
    let bit = _mm256_set1_epi64x(1);
    let minus_one = _mm256_set1_pd(-1.0);
    let zero = _mm256_setzero_si256();
    macro_rules! rotl {
        ($x:expr, $k:literal) => {
            _mm256_or_si256(
                _mm256_slli_epi64::<$k>($x),
                _mm256_srli_epi64::<{ 64 - $k }>($x),
            )
        };
    }
    // One step of four streams; returns their uniforms (`to_unit_f64`).
    macro_rules! step {
        ($h:expr) => {{
            let [s0, s1, s2, s3] = [st[0][$h], st[1][$h], st[2][$h], st[3][$h]];
            let x = _mm256_add_epi64(rotl!(_mm256_add_epi64(s0, s3), 23), s0);
            let hi = _mm256_add_pd(
                _mm256_castsi256_pd(_mm256_or_si256(_mm256_srli_epi64::<12>(x), one)),
                minus_one,
            );
            let lo = _mm256_and_si256(
                _mm256_sub_epi64(zero, _mm256_and_si256(_mm256_srli_epi64::<11>(x), bit)),
                half_ulp,
            );
            let u = _mm256_add_pd(hi, _mm256_castsi256_pd(lo));
            let t = _mm256_slli_epi64::<17>(s1);
            let s2 = _mm256_xor_si256(s2, s0);
            let s3 = _mm256_xor_si256(s3, s1);
            let s1 = _mm256_xor_si256(s1, s2);
            let s0 = _mm256_xor_si256(s0, s3);
            let s2 = _mm256_xor_si256(s2, t);
            let s3 = rotl!(s3, 45);
            (st[0][$h], st[1][$h], st[2][$h], st[3][$h]) = (s0, s1, s2, s3);
            u
        }};
    }
    let mut chunks = out.chunks_exact_mut(LANES);
    let mut last = [0.0; LANES];
    for chunk in &mut chunks {
        let dst = chunk.as_mut_ptr();
        let (a, b) = (step!(0), step!(1));
        // SAFETY: `dst` points at a chunk of LANES f64.
        unsafe {
            _mm256_storeu_pd(dst, a);
            _mm256_storeu_pd(dst.add(H), b);
        }
    }
    let rest = chunks.into_remainder();
    if !rest.is_empty() {
        let (a, b) = (step!(0), step!(1));
        // SAFETY: `last` holds LANES f64.
        unsafe {
            _mm256_storeu_pd(last.as_mut_ptr(), a);
            _mm256_storeu_pd(last.as_mut_ptr().add(H), b);
        }
        let k = rest.len();
        rest.copy_from_slice(&last[..k]);
    }
    let words = [&mut rng.s0, &mut rng.s1, &mut rng.s2, &mut rng.s3];
    for (w, v) in words.into_iter().zip(st) {
        for (h, v) in v.into_iter().enumerate() {
            // SAFETY: an unaligned store of 4 u64 from `h * H` of 8 (h is 0 or 1).
            unsafe { _mm256_storeu_si256(w[h * H..].as_mut_ptr().cast(), v) };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dispatch::Path;
    use crate::rng::SplitMix64;

    /// A path's fill gives the same numbers and the same next state as the
    /// portable one, partial last chunk included.
    fn matches_portable(path: impl Path) {
        let mut a = LaneRng::from_splitmix(&mut SplitMix64::new(9));
        let mut b = a.clone();
        for len in [3 * LANES, 2 * LANES + 5, 1] {
            let (mut x, mut y) = (vec![0.0; len], vec![0.0; len]);
            a.fill_portable(&mut x);
            path.fill_unit(&mut b, &mut y);
            assert_eq!(
                x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                y.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                "len {len}"
            );
            assert_eq!((a.s0, a.s1, a.s2, a.s3), (b.s0, b.s1, b.s2, b.s3));
        }
    }

    #[test]
    fn avx2_fill_matches_portable_fill() {
        if let Some(path) = Avx2::detect() {
            matches_portable(path);
        }
    }

    #[test]
    fn avx512_fill_matches_portable_fill() {
        if let Some(path) = Avx512::detect() {
            matches_portable(path);
        }
    }
}
