//! Run-time CPU feature selection, and the only `unsafe` code of the crate.
//!
//! A run is compiled once per code path: for AVX-512 (F and DQ), for AVX2,
//! and portable. [`run`] takes the best path the CPU has. The arithmetic is
//! the same IEEE operations in the same order on every path (no fused
//! multiply-add, no reassociation), so the bits do not depend on the path.
//!
//! A SIMD path is a token type that only its feature detection can make
//! ([`Avx2::detect`], [`Avx512::detect`]: a private field, no other
//! constructor), and every `#[target_feature]` function takes the token as an
//! argument. Holding a token proves the CPU has its features, so each
//! `unsafe` call of such a function is sound by construction: nothing outside
//! this module can name a path the CPU lacks.
#![allow(unsafe_code)]
#![deny(clippy::undocumented_unsafe_blocks)]

#[cfg(target_arch = "x86_64")]
mod fill;

use crate::observer::{Observer, Outcome};
use crate::problem::Objective;
use crate::rng::LaneRng;
use crate::state::Swarm;

/// A code path the run is compiled for. A value of the type is the proof
/// that the CPU can run it.
pub(crate) trait Path: Copy {
    /// Fills `out` with uniforms in [0, 1), the same values as
    /// [`LaneRng::fill_portable`] on every path.
    fn fill_unit(self, rng: &mut LaneRng, out: &mut [f64]);

    /// The run of `swarm` on `objective`, compiled for this path.
    fn run<const D: usize, O: Objective<D>, B: Observer<D>>(
        self,
        swarm: &mut Swarm<D>,
        objective: &O,
        observer: &mut B,
    ) -> Outcome<D>;
}

/// Runs `swarm` on the best path this CPU has (detected at run time; std
/// caches the detection).
pub(crate) fn run<const D: usize, O: Objective<D>, B: Observer<D>>(
    swarm: &mut Swarm<D>,
    objective: &O,
    observer: &mut B,
) -> Outcome<D> {
    #[cfg(target_arch = "x86_64")]
    {
        if let Some(path) = Avx512::detect() {
            return path.run(swarm, objective, observer);
        }
        if let Some(path) = Avx2::detect() {
            return path.run(swarm, objective, observer);
        }
    }
    Portable.run(swarm, objective, observer)
}

/// The portable path: no CPU feature needed, anyone may make it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Portable;

impl Path for Portable {
    #[inline(always)]
    fn fill_unit(self, rng: &mut LaneRng, out: &mut [f64]) {
        rng.fill_lanes(out)
    }

    #[inline(always)]
    fn run<const D: usize, O: Objective<D>, B: Observer<D>>(
        self,
        swarm: &mut Swarm<D>,
        objective: &O,
        observer: &mut B,
    ) -> Outcome<D> {
        swarm.run_generic(self, objective, observer)
    }
}

/// A SIMD path: its token type, which only `detect` makes (a private field),
/// how it fills random numbers, and the whole run compiled for its
/// `features` (`run_generic` is always inlined into `$run`).
macro_rules! simd_path {
    ($(#[$doc:meta])* $name:ident, $run:ident, $fill:path, [$($feature:tt),+]) => {
        $(#[$doc])*
        #[cfg(target_arch = "x86_64")]
        #[derive(Debug, Clone, Copy)]
        pub(crate) struct $name(());

        #[cfg(target_arch = "x86_64")]
        impl $name {
            /// The path, if this CPU has its features.
            #[inline]
            pub(crate) fn detect() -> Option<Self> {
                ($(std::arch::is_x86_feature_detected!($feature))&&+).then_some(Self(()))
            }
        }

        #[cfg(target_arch = "x86_64")]
        impl Path for $name {
            #[inline(always)]
            fn fill_unit(self, rng: &mut LaneRng, out: &mut [f64]) {
                // SAFETY: `self` exists, so `detect` found the features.
                unsafe { $fill(self, rng, out) }
            }

            #[inline(always)]
            fn run<const D: usize, O: Objective<D>, B: Observer<D>>(
                self,
                swarm: &mut Swarm<D>,
                objective: &O,
                observer: &mut B,
            ) -> Outcome<D> {
                // SAFETY: `self` exists, so `detect` found the features.
                unsafe { $run(self, swarm, objective, observer) }
            }
        }

        #[cfg(target_arch = "x86_64")]
        $(#[target_feature(enable = $feature)])+
        fn $run<const D: usize, O: Objective<D>, B: Observer<D>>(
            path: $name,
            swarm: &mut Swarm<D>,
            objective: &O,
            observer: &mut B,
        ) -> Outcome<D> {
            swarm.run_generic(path, objective, observer)
        }
    };
}

simd_path!(
    /// The AVX2 path.
    Avx2,
    run_avx2,
    fill::avx2,
    ["avx2"]
);

simd_path!(
    /// The AVX-512 path: F, and DQ for its 64-bit integer conversion.
    Avx512,
    run_avx512,
    fill::avx512,
    ["avx512f", "avx512dq"]
);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observer::NoObserver;
    use crate::{Boundary, Bounds, Settings};

    /// Every SIMD path this CPU has gives the same bits as the portable one.
    #[test]
    fn simd_paths_match_portable_path() {
        let f = |x: &[f64; 5]| {
            x.iter().map(|v| (v - 0.2).abs().sqrt()).sum::<f64>() / (1.0 + x[0] * x[0])
        };
        type Run = Box<dyn Fn(&mut Swarm<5>, &dyn Fn(&[f64; 5]) -> f64) -> Outcome<5>>;
        let mut paths: Vec<(&str, Run)> = vec![("dispatched", Box::new(|s, f| s.minimize(&f)))];
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(p) = Avx2::detect() {
                paths.push(("avx2", Box::new(move |s, f| p.run(s, &f, &mut NoObserver))));
            }
            if let Some(p) = Avx512::detect() {
                paths.push((
                    "avx512",
                    Box::new(move |s, f| p.run(s, &f, &mut NoObserver)),
                ));
            }
        }
        for settings in [
            Settings::paper_improved(),
            Settings::paper_standard(),
            Settings::linear_decreasing_inertia(),
        ] {
            for boundary in [
                Boundary::ClampZeroVelocity,
                Boundary::Reflect,
                Boundary::Redraw,
            ] {
                let settings = Settings {
                    boundary,
                    particles: 37,
                    max_iterations: 80,
                    ..settings.clone()
                };
                let start =
                    Swarm::new(settings, Bounds::new([-1.0; 5], [1.5; 5]).unwrap(), 11).unwrap();
                let mut b = start.clone();
                let ob = Portable.run(&mut b, &f, &mut NoObserver);
                for (name, path) in &paths {
                    let mut a = start.clone();
                    let oa = path(&mut a, &f);
                    assert_eq!(
                        oa.best_fitness.to_bits(),
                        ob.best_fitness.to_bits(),
                        "{name}"
                    );
                    assert_eq!(
                        oa.best_position.map(f64::to_bits),
                        ob.best_position.map(f64::to_bits),
                        "{name}"
                    );
                    for i in 0..a.particles() {
                        assert_eq!(
                            a.position(i).map(f64::to_bits),
                            b.position(i).map(f64::to_bits),
                            "{name}"
                        );
                        assert_eq!(
                            a.velocity(i).map(f64::to_bits),
                            b.velocity(i).map(f64::to_bits),
                            "{name}"
                        );
                    }
                }
            }
        }
    }
}
