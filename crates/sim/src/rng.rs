//! A small self-contained generator (xoshiro256** seeded by SplitMix64) so a
//! seed gives the same numbers on every platform, in every build, forever.

/// Independent streams, one per source of randomness, so that adding draws
/// to one (say the GPS noise) leaves the others (the sensor) unchanged.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Stream {
    Sensor = 1,
    MagNoise = 2,
    AccelNoise = 3,
    Gps = 4,
    Sections = 5,
    Motion = 6,
    Mount = 7,
}

/// xoshiro256** with a Box-Muller normal cache.
#[derive(Debug, Clone)]
pub(crate) struct Rng {
    s: [u64; 4],
    spare_normal: Option<f64>,
}

fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// The generator for `stream` of `seed`.
    pub(crate) fn new(seed: u64, stream: Stream) -> Rng {
        let mut state = seed ^ (stream as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
        let s = [
            splitmix64(&mut state),
            splitmix64(&mut state),
            splitmix64(&mut state),
            splitmix64(&mut state),
        ];
        Rng {
            s,
            spare_normal: None,
        }
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1), 53 random bits.
    pub(crate) fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal (Box-Muller, both values used).
    pub(crate) fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare_normal.take() {
            return z;
        }
        let u1 = 1.0 - self.uniform(); // (0, 1]: ln is finite
        let u2 = self.uniform();
        let r = libm::sqrt(-2.0 * libm::log(u1));
        let (s, c) = libm::sincos(2.0 * core::f64::consts::PI * u2);
        self.spare_normal = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sample moments of 200,000 draws: the standard error of the mean is
    /// 1/sqrt(n) = 0.0022, so 0.01 is over four sigma.
    const MOMENT_TOL: f64 = 0.01;

    #[test]
    fn same_seed_same_stream_same_numbers() {
        let mut a = Rng::new(42, Stream::Sensor);
        let mut b = Rng::new(42, Stream::Sensor);
        for _ in 0..100 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
    }

    #[test]
    fn streams_and_seeds_differ() {
        let a = Rng::new(42, Stream::Sensor).next_u64();
        let b = Rng::new(42, Stream::MagNoise).next_u64();
        let c = Rng::new(43, Stream::Sensor).next_u64();
        assert_ne!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn xoshiro_core_matches_the_reference_sequence() {
        // Reference implementation (Vigna) from state [1, 2, 3, 4]; the same
        // values are in rand_xoshiro's tests.
        let mut r = Rng {
            s: [1, 2, 3, 4],
            spare_normal: None,
        };
        let expect = [11520, 0, 1509978240, 1215971899390074240];
        for e in expect {
            assert_eq!(r.next_u64(), e);
        }
    }

    #[test]
    fn splitmix_matches_the_reference_sequence() {
        // Reference values for seed 1234567.
        let mut state = 1_234_567u64;
        let expect = [
            6457827717110365317,
            3203168211198807973,
            9817491932198370423,
        ];
        for e in expect {
            assert_eq!(splitmix64(&mut state), e);
        }
    }

    #[test]
    fn uniform_and_normal_moments() {
        let mut r = Rng::new(7, Stream::MagNoise);
        let n = 200_000;
        let (mut su, mut sn, mut sn2) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
            su += u;
            let z = r.normal();
            assert!(z.is_finite());
            sn += z;
            sn2 += z * z;
        }
        let nf = n as f64;
        assert!((su / nf - 0.5).abs() < MOMENT_TOL);
        assert!((sn / nf).abs() < MOMENT_TOL);
        assert!((sn2 / nf - 1.0).abs() < 2.0 * MOMENT_TOL);
    }
}
