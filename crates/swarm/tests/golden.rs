//! Bit-exact results for fixed seeds, recorded once: any machine, any SIMD
//! width chosen at run time, any thread count must reproduce them. A change
//! here means every seeded result users have recorded changes too.

use swarm::{Bounds, Settings, Swarm};

fn per_sample(x: &[f64; 6]) -> f64 {
    const M: [f64; 3] = [0.3, -0.1, 0.45];
    const F: f64 = 0.54;
    let e: [f64; 3] = std::array::from_fn(|j| (M[j] - x[j]) / x[j + 3]);
    ((e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt() - F).abs()
}

fn bits(settings: Settings, seed: u64) -> (u64, [u64; 6]) {
    let bounds = Bounds::new([-2.0; 6], [2.0; 6]).unwrap();
    let mut swarm = Swarm::new(settings, bounds, seed).unwrap();
    swarm.minimize(&per_sample);
    let out = swarm.minimize(&|x: &[f64; 6]| per_sample(x) + 1e-3 * x[0].abs()); // warm start
    (
        out.best_fitness.to_bits(),
        out.best_position.map(f64::to_bits),
    )
}

#[test]
fn golden_improved() {
    let got = bits(Settings::paper_improved(), 2026);
    assert_eq!(got, GOLDEN_IMPROVED);
}

#[test]
fn golden_standard() {
    let got = bits(Settings::paper_standard(), 2026);
    assert_eq!(got, GOLDEN_STANDARD);
}

const GOLDEN_IMPROVED: (u64, [u64; 6]) = (
    0x3f2e5c5ca45fb22c,
    [
        0xbfcda61d84b901bf,
        0x3fb5abeecd55e704,
        0x3fe180db707eee55,
        0xc000000000000000,
        0xbfd9ca3c256fac1f,
        0xbfeda42a202ff22e,
    ],
);
const GOLDEN_STANDARD: (u64, [u64; 6]) = (
    0x3f4ee2948cf6627c,
    [
        0xbfdb39e6d4d589b9,
        0xbfdccacc1953a3c0,
        0x3ff28be2bb3d1bda,
        0xbffffd91b59df19e,
        0x3ffe8052d58d9d06,
        0xc000000000000000,
    ],
);
