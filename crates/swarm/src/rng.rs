//! Random numbers: Xoshiro256++ (Blackman & Vigna 2019) seeded by SplitMix64,
//! run as [`LANES`] independent streams side by side so that filling a buffer
//! of uniforms vectorises (SSE2, AVX2 or AVX-512 alike). The streams and the
//! order in which their outputs land in the buffer are fixed, so the numbers
//! never depend on the CPU, the SIMD width or the thread count.

/// Number of interleaved generator streams (a fixed part of the result, not a
/// tuning knob: changing it changes every seeded result).
pub(crate) const LANES: usize = 8;

/// SplitMix64 (Steele, Lea & Flood 2014), used only to expand a seed.
#[derive(Debug, Clone)]
pub(crate) struct SplitMix64(u64);

impl SplitMix64 {
    pub(crate) fn new(seed: u64) -> Self {
        Self(seed)
    }
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

/// One Xoshiro256++ generator.
#[derive(Debug, Clone)]
pub(crate) struct Xoshiro256pp {
    s: [u64; 4],
}

impl Xoshiro256pp {
    /// The four state words from SplitMix64 (never all zero in practice: SplitMix64
    /// is a bijection of its counter, four consecutive outputs cannot all be 0).
    pub(crate) fn from_splitmix(sm: &mut SplitMix64) -> Self {
        Self {
            s: [sm.next_u64(), sm.next_u64(), sm.next_u64(), sm.next_u64()],
        }
    }
    #[cfg(test)]
    pub(crate) fn from_state(s: [u64; 4]) -> Self {
        Self { s }
    }
    #[inline]
    pub(crate) fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }
    /// Uniform in [0, 1) from the top 53 bits.
    #[inline]
    pub(crate) fn next_f64(&mut self) -> f64 {
        to_unit_f64(self.next_u64())
    }
}

/// `(x >> 11) * 2^-53`, computed without an integer-to-float conversion so it
/// vectorises on plain SSE2/AVX2 (which have no 64-bit integer conversion):
/// the top 52 bits become the mantissa of a number in [1, 2), minus 1 (exact),
/// and the 53rd bit adds 2^-53 (exact: the sum is a multiple of 2^-53 below 1).
#[inline(always)]
pub(crate) fn to_unit_f64(x: u64) -> f64 {
    let hi = f64::from_bits((x >> 12) | 0x3FF0_0000_0000_0000) - 1.0;
    let lo = f64::from_bits(((x >> 11) & 1).wrapping_neg() & 0x3CA0_0000_0000_0000);
    hi + lo
}

/// The same value as [`to_unit_f64`] by a conversion, both steps exact
/// (`x >> 11 < 2^53`): one instruction per lane where AVX-512DQ has a 64-bit
/// integer conversion, a slow scalar loop elsewhere.
#[inline(always)]
fn to_unit_f64_convert(x: u64) -> f64 {
    (x >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The code paths that fill random numbers, for [`LaneRng::fill_unit`].
pub(crate) mod path {
    /// Scalar callers and the portable run.
    pub(crate) const PORTABLE: u8 = 0;
    /// The run compiled for AVX2.
    pub(crate) const AVX2: u8 = 1;
    /// The run compiled for AVX-512F and DQ.
    pub(crate) const AVX512DQ: u8 = 2;
}

/// [`LANES`] Xoshiro256++ streams in structure-of-arrays form.
#[derive(Debug, Clone)]
pub(crate) struct LaneRng {
    s0: [u64; LANES],
    s1: [u64; LANES],
    s2: [u64; LANES],
    s3: [u64; LANES],
}

impl LaneRng {
    /// Stream `l` takes SplitMix64 outputs `4l .. 4l+4`.
    pub(crate) fn from_splitmix(sm: &mut SplitMix64) -> Self {
        let mut r = Self {
            s0: [0; LANES],
            s1: [0; LANES],
            s2: [0; LANES],
            s3: [0; LANES],
        };
        for l in 0..LANES {
            r.s0[l] = sm.next_u64();
            r.s1[l] = sm.next_u64();
            r.s2[l] = sm.next_u64();
            r.s3[l] = sm.next_u64();
        }
        r
    }

    /// Fills `out` with uniforms in [0, 1): element `i` comes from stream
    /// `i % LANES`. A partial last chunk still advances every stream once.
    ///
    /// `PATH` (one of [`path`]) is the code path calling. The SIMD paths are
    /// written in intrinsics: written as plain lane loops, whether they
    /// vectorised depended on inlining, and a second objective type in the
    /// same binary left the step as out-of-line SSE2 code (4x slower).
    ///
    /// # Safety
    /// `PATH` must be `PORTABLE`, or a path whose CPU features are present
    /// (callers: the dispatched runs, entered only after detection).
    #[allow(unsafe_code)]
    #[inline(always)]
    pub(crate) unsafe fn fill_unit<const PATH: u8>(&mut self, out: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        {
            if PATH == path::AVX512DQ {
                // SAFETY: the caller guarantees AVX-512F and DQ.
                return unsafe { self.fill_avx512(out) };
            }
            if PATH == path::AVX2 {
                // SAFETY: the caller guarantees AVX2.
                return unsafe { self.fill_avx2(out) };
            }
        }
        self.fill_lanes::<{ path::PORTABLE }>(out)
    }

    /// [`LaneRng::fill_unit`] on the portable path (no CPU feature needed).
    pub(crate) fn fill_portable(&mut self, out: &mut [f64]) {
        self.fill_lanes::<{ path::PORTABLE }>(out)
    }

    /// [`LaneRng::fill_unit`] in AVX-512 intrinsics: the same operations as
    /// [`LaneRng::fill_lanes`], one register per state word.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq")]
    #[allow(unsafe_code)]
    fn fill_avx512(&mut self, out: &mut [f64]) {
        use std::arch::x86_64::*;
        // SAFETY (loads and stores): each pointer covers 8 u64 or f64, in bounds.
        let load = |w: &[u64; LANES]| unsafe { _mm512_loadu_si512(w.as_ptr().cast()) };
        let (mut s0, mut s1, mut s2, mut s3) = (
            load(&self.s0),
            load(&self.s1),
            load(&self.s2),
            load(&self.s3),
        );
        let scale = _mm512_set1_pd(1.0 / (1u64 << 53) as f64);
        let mut chunks = out.chunks_exact_mut(LANES);
        let mut last = [0.0; LANES];
        for chunk in &mut chunks {
            let dst = chunk.as_mut_ptr();
            let x = _mm512_add_epi64(_mm512_rol_epi64::<23>(_mm512_add_epi64(s0, s3)), s0);
            let u = _mm512_mul_pd(_mm512_cvtepu64_pd(_mm512_srli_epi64::<11>(x)), scale);
            let t = _mm512_slli_epi64::<17>(s1);
            s2 = _mm512_xor_si512(s2, s0);
            s3 = _mm512_xor_si512(s3, s1);
            s1 = _mm512_xor_si512(s1, s2);
            s0 = _mm512_xor_si512(s0, s3);
            s2 = _mm512_xor_si512(s2, t);
            s3 = _mm512_rol_epi64::<45>(s3);
            // SAFETY: `dst` points at a chunk of LANES f64.
            unsafe { _mm512_storeu_pd(dst, u) };
        }
        let rest = chunks.into_remainder();
        if !rest.is_empty() {
            let x = _mm512_add_epi64(_mm512_rol_epi64::<23>(_mm512_add_epi64(s0, s3)), s0);
            let u = _mm512_mul_pd(_mm512_cvtepu64_pd(_mm512_srli_epi64::<11>(x)), scale);
            let t = _mm512_slli_epi64::<17>(s1);
            s2 = _mm512_xor_si512(s2, s0);
            s3 = _mm512_xor_si512(s3, s1);
            s1 = _mm512_xor_si512(s1, s2);
            s0 = _mm512_xor_si512(s0, s3);
            s2 = _mm512_xor_si512(s2, t);
            s3 = _mm512_rol_epi64::<45>(s3);
            // SAFETY: `last` holds LANES f64.
            unsafe { _mm512_storeu_pd(last.as_mut_ptr(), u) };
            let k = rest.len();
            rest.copy_from_slice(&last[..k]);
        }
        let store =
            |w: &mut [u64; LANES], v| unsafe { _mm512_storeu_si512(w.as_mut_ptr().cast(), v) };
        store(&mut self.s0, s0);
        store(&mut self.s1, s1);
        store(&mut self.s2, s2);
        store(&mut self.s3, s3);
    }

    /// [`LaneRng::fill_unit`] in AVX2 intrinsics: the same operations as
    /// [`LaneRng::fill_lanes`], two registers (lanes 0-3, 4-7) per state word.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(unsafe_code)]
    fn fill_avx2(&mut self, out: &mut [f64]) {
        use std::arch::x86_64::*;
        const H: usize = LANES / 2;
        // SAFETY (loads and stores): each pointer covers 4 u64 or f64, in bounds.
        let load =
            |w: &[u64; LANES], h: usize| unsafe { _mm256_loadu_si256(w[h * H..].as_ptr().cast()) };
        let mut st: [[__m256i; 2]; 4] = [
            [load(&self.s0, 0), load(&self.s0, 1)],
            [load(&self.s1, 0), load(&self.s1, 1)],
            [load(&self.s2, 0), load(&self.s2, 1)],
            [load(&self.s3, 0), load(&self.s3, 1)],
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
        let words = [&mut self.s0, &mut self.s1, &mut self.s2, &mut self.s3];
        for (w, v) in words.into_iter().zip(st) {
            for (h, v) in v.into_iter().enumerate() {
                // SAFETY: 4 u64 from `h * H`, in bounds.
                unsafe { _mm256_storeu_si256(w[h * H..].as_mut_ptr().cast(), v) };
            }
        }
    }

    #[inline(always)]
    fn fill_lanes<const PATH: u8>(&mut self, out: &mut [f64]) {
        let (mut s0, mut s1, mut s2, mut s3) = (self.s0, self.s1, self.s2, self.s3);
        // One operation over all lanes at a time: written per lane, LLVM
        // reorders the lanes and shuffles them back every step.
        let mut next = || {
            let r: [f64; LANES] = std::array::from_fn(|l| {
                let x = s0[l]
                    .wrapping_add(s3[l])
                    .rotate_left(23)
                    .wrapping_add(s0[l]);
                if PATH == path::AVX512DQ {
                    to_unit_f64_convert(x)
                } else {
                    to_unit_f64(x)
                }
            });
            let t: [u64; LANES] = std::array::from_fn(|l| s1[l] << 17);
            s2 = std::array::from_fn(|l| s2[l] ^ s0[l]);
            s3 = std::array::from_fn(|l| s3[l] ^ s1[l]);
            s1 = std::array::from_fn(|l| s1[l] ^ s2[l]);
            s0 = std::array::from_fn(|l| s0[l] ^ s3[l]);
            s2 = std::array::from_fn(|l| s2[l] ^ t[l]);
            s3 = std::array::from_fn(|l| s3[l].rotate_left(45));
            r
        };
        let mut chunks = out.chunks_exact_mut(LANES);
        for chunk in &mut chunks {
            chunk.copy_from_slice(&next());
        }
        let rest = chunks.into_remainder();
        if !rest.is_empty() {
            let k = rest.len();
            rest.copy_from_slice(&next()[..k]);
        }
        (self.s0, self.s1, self.s2, self.s3) = (s0, s1, s2, s3);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_conversion_equals_top_53_bits_times_2_pow_minus_53() {
        let mut sm = SplitMix64::new(7);
        for x in [
            0u64,
            1,
            1 << 11,
            u64::MAX,
            u64::MAX - (1 << 11),
            0x8000_0000_0000_0000,
        ]
        .into_iter()
        .chain((0..10_000).map(|_| sm.next_u64()))
        {
            let want = (x >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
            assert_eq!(to_unit_f64(x).to_bits(), want.to_bits(), "x = {x:#x}");
            assert_eq!(
                to_unit_f64_convert(x).to_bits(),
                want.to_bits(),
                "x = {x:#x}"
            );
            assert!((0.0..1.0).contains(&to_unit_f64(x)));
        }
    }

    #[test]
    fn lanes_are_independent_xoshiro_streams() {
        let mut sm = SplitMix64::new(42);
        let mut lanes = LaneRng::from_splitmix(&mut sm);
        let mut sm = SplitMix64::new(42);
        let mut single: Vec<Xoshiro256pp> = (0..LANES)
            .map(|_| Xoshiro256pp::from_splitmix(&mut sm))
            .collect();
        let mut buf = vec![0.0; 5 * LANES + 3];
        lanes.fill_lanes::<{ path::PORTABLE }>(&mut buf[..2 * LANES]);
        lanes.fill_lanes::<{ path::AVX512DQ }>(&mut buf[2 * LANES..]);
        for (i, u) in buf.iter().enumerate() {
            assert_eq!(
                u.to_bits(),
                single[i % LANES].next_f64().to_bits(),
                "element {i}"
            );
        }
    }

    /// The intrinsics paths give the same numbers and the same next state as
    /// the portable one, partial last chunk included.
    #[test]
    #[allow(unsafe_code)]
    fn simd_fills_match_portable_fill() {
        let mut paths = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                paths.push(path::AVX2);
            }
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512dq")
            {
                paths.push(path::AVX512DQ);
            }
        }
        for p in paths {
            let mut a = LaneRng::from_splitmix(&mut SplitMix64::new(9));
            let mut b = a.clone();
            for len in [3 * LANES, 2 * LANES + 5, 1] {
                let (mut x, mut y) = (vec![0.0; len], vec![0.0; len]);
                a.fill_portable(&mut x);
                // SAFETY: the features of `p` were detected above.
                unsafe {
                    match p {
                        path::AVX2 => b.fill_unit::<{ path::AVX2 }>(&mut y),
                        _ => b.fill_unit::<{ path::AVX512DQ }>(&mut y),
                    }
                }
                assert_eq!(
                    x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    y.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    "path {p}, len {len}"
                );
                assert_eq!((a.s0, a.s1, a.s2, a.s3), (b.s0, b.s1, b.s2, b.s3));
            }
        }
    }

    /// Reference outputs of xoshiro256++ from state (0, 0, 0, 1), as printed by
    /// the authors' C code.
    #[test]
    fn xoshiro256pp_known_answers() {
        const WANT: [u64; 10] = [
            0x0000_0000_0080_0000,
            0x0000_0000_0080_0011,
            0x0002_2000_0080_0011,
            0x0002_2000_4400_0020,
            0x0002_2000_4480_08A1,
            0x0110_2100_8022_08A0,
            0x0114_0022_8420_0880,
            0x0402_8966_44A6_4095,
            0x8A14_A0A2_44AC_C891,
            0x8C88_BA46_80B2_0495,
        ];
        let mut g = Xoshiro256pp::from_state([0, 0, 0, 1]);
        for w in WANT {
            assert_eq!(g.next_u64(), w);
        }
    }

    /// SplitMix64 from state 0 (Vigna's splitmix64.c).
    #[test]
    fn splitmix64_known_answers() {
        let mut sm = SplitMix64::new(0);
        assert_eq!(sm.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(sm.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(sm.next_u64(), 0x06C4_5D18_8009_454F);
    }
}
