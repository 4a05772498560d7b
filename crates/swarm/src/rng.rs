//! Random numbers: Xoshiro256++ (Blackman & Vigna 2019) seeded by SplitMix64,
//! run as [`LANES`] independent streams side by side so that filling a buffer
//! of uniforms vectorises (SSE2, AVX2 or AVX-512 alike). The streams and the
//! order in which their outputs land in the buffer are fixed, so the numbers
//! never depend on the CPU, the SIMD width or the thread count.

/// Number of interleaved generator streams (a fixed part of the result, not a
/// tuning knob: changing it changes every seeded result).
pub(crate) const LANES: usize = 8;

/// SplitMix64 (Steele, Lea & Flood 2014): expands a seed into the
/// generators' state words; public so that callers that derive seeds (calib's
/// per-sample seeds) mix them the same way instead of keeping a copy.
///
/// ```
/// use swarm::SplitMix64;
/// let mut sm = SplitMix64::new(1_234_567);
/// assert_eq!(sm.next_u64(), 6_457_827_717_110_365_317);
/// assert_eq!(SplitMix64::new(1_234_567).skip(1).next_u64(), sm.next_u64());
/// ```
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

/// The counter's step, 2^64 / the golden ratio.
const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

impl SplitMix64 {
    /// Started at `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// Past the next `n` outputs at once (the state is a counter).
    pub fn skip(self, n: u64) -> Self {
        Self(self.0.wrapping_add(n.wrapping_mul(GAMMA)))
    }

    /// The next output.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(GAMMA);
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

/// [`LANES`] Xoshiro256++ streams in structure-of-arrays form.
#[derive(Debug, Clone)]
pub(crate) struct LaneRng {
    // Open to the intrinsics fills (`dispatch::fill`).
    pub(crate) s0: [u64; LANES],
    pub(crate) s1: [u64; LANES],
    pub(crate) s2: [u64; LANES],
    pub(crate) s3: [u64; LANES],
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
    /// Portable code that vectorises for SSE2; the SIMD paths fill in
    /// intrinsics (`dispatch::fill`), the same values.
    pub(crate) fn fill_portable(&mut self, out: &mut [f64]) {
        self.fill_lanes(out)
    }

    /// [`LaneRng::fill_portable`], always inlined: the portable run's fill.
    #[inline(always)]
    pub(crate) fn fill_lanes(&mut self, out: &mut [f64]) {
        let (mut s0, mut s1, mut s2, mut s3) = (self.s0, self.s1, self.s2, self.s3);
        // One operation over all lanes at a time: written per lane, LLVM
        // reorders the lanes and shuffles them back every step.
        let mut next = || {
            let r: [f64; LANES] = std::array::from_fn(|l| {
                let x = s0[l]
                    .wrapping_add(s3[l])
                    .rotate_left(23)
                    .wrapping_add(s0[l]);
                to_unit_f64(x)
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
        lanes.fill_portable(&mut buf[..2 * LANES]);
        lanes.fill_portable(&mut buf[2 * LANES..]);
        for (i, u) in buf.iter().enumerate() {
            assert_eq!(
                u.to_bits(),
                single[i % LANES].next_f64().to_bits(),
                "element {i}"
            );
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
