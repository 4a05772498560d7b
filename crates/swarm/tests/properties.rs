//! Invariants: positions never leave the box, the same seed gives the same
//! bits (also on another thread), results are consistent with the objective,
//! invalid input is rejected with a typed error.

use proptest::prelude::*;
use swarm::{Boundary, Bounds, Rule, Settings, Stall, Swarm, SwarmError};

fn settings_strategy() -> impl Strategy<Value = Settings> {
    (
        1usize..=64,
        0.0f64..=1.0,
        0.0f64..=1.0,
        0.0f64..4.0,
        0.0f64..4.0,
        0.05f64..3.0,
        prop_oneof![Just(None), (0.1f64..2.0).prop_map(Some)],
        prop_oneof![
            Just(Boundary::ClampZeroVelocity),
            Just(Boundary::Reflect),
            Just(Boundary::Redraw)
        ],
    )
        .prop_map(
            |(particles, w_start, w_end, c1, c2, dt, m, boundary)| Settings {
                particles,
                max_iterations: 1,
                w_start,
                w_end,
                c1,
                c2,
                dt,
                rule: m.map_or(Rule::Standard, |m| Rule::Improved { m }),
                boundary,
                target_fitness: None,
                stall: None,
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Stepping one iteration at a time (warm starts), every particle stays in
    /// the closed box, for any valid settings, including an optimum outside it.
    #[test]
    fn positions_never_leave_the_box(
        settings in settings_strategy(),
        lo in prop::array::uniform3(-1e3f64..1e3),
        width in prop::array::uniform3(1e-6f64..1e3),
        attractor in prop::array::uniform3(-3e3f64..3e3),
        seed in any::<u64>(),
    ) {
        let hi: [f64; 3] = std::array::from_fn(|d| lo[d] + width[d]);
        let bounds = Bounds::new(lo, hi).unwrap();
        let mut swarm = Swarm::new(settings, bounds, seed).unwrap();
        let f = |x: &[f64; 3]| (0..3).map(|d| (x[d] - attractor[d]).abs()).sum::<f64>();
        for _ in 0..30 {
            let out = swarm.minimize(&f);
            prop_assert!(bounds.contains(&out.best_position));
            for i in 0..swarm.particles() {
                prop_assert!(bounds.contains(&swarm.position(i)), "{:?}", swarm.position(i));
                prop_assert!(swarm.velocity(i).iter().all(|v| v.is_finite()));
            }
        }
    }

    /// Same seed, same bits, on this thread and on another.
    #[test]
    fn same_seed_same_bits(settings in settings_strategy(), seed in any::<u64>(), iters in 0usize..60) {
        let settings = Settings { max_iterations: iters, ..settings };
        let bounds = Bounds::new([-2.0, -1.0, 0.0, 0.5], [2.0, 3.0, 1.0, 0.75]).unwrap();
        let f = |x: &[f64; 4]| (x[0] - 0.1).powi(2) + (x[1] * x[2]).sin().abs() + x[3];
        let run = {
            let settings = settings.clone();
            move || {
                let mut s = Swarm::new(settings.clone(), bounds, seed).unwrap();
                let a = s.minimize(&f);
                let b = s.minimize(&|x: &[f64; 4]| f(x) + x[0].abs());
                (a, b, (0..s.particles()).map(|i| s.position(i).map(f64::to_bits)).collect::<Vec<_>>())
            }
        };
        let here = run();
        let there = std::thread::spawn(run.clone()).join().unwrap();
        let bits = |o: &swarm::Outcome<4>| (o.best_fitness.to_bits(), o.best_position.map(f64::to_bits), o.iterations);
        prop_assert_eq!(bits(&here.0), bits(&there.0));
        prop_assert_eq!(bits(&here.1), bits(&there.1));
        prop_assert_eq!(here.2, there.2);
    }

    /// The reported fitness is the objective at the reported position, and a
    /// NaN-returning objective never yields a NaN result.
    #[test]
    fn outcome_is_consistent_and_never_nan(settings in settings_strategy(), seed in any::<u64>()) {
        let settings = Settings { max_iterations: 20, ..settings };
        let bounds = Bounds::new([-1.0; 2], [1.0; 2]).unwrap();
        let f = |x: &[f64; 2]| if x[0] > 0.0 { f64::NAN } else { x[0] * x[0] + x[1] * x[1] };
        let out = Swarm::new(settings, bounds, seed).unwrap().minimize(&f);
        prop_assert!(!out.best_fitness.is_nan());
        if out.best_fitness.is_finite() {
            prop_assert_eq!(out.best_fitness.to_bits(), f(&out.best_position).to_bits());
        }
    }
}

#[test]
fn invalid_bounds_are_rejected() {
    for (lo, hi) in [
        (1.0, 1.0),
        (2.0, 1.0),
        (f64::NAN, 1.0),
        (0.0, f64::INFINITY),
        (-f64::MAX, f64::MAX),
    ] {
        let err = Bounds::new([0.0, lo], [1.0, hi]).unwrap_err();
        assert!(
            matches!(err, SwarmError::BadBounds { index: 1, .. }),
            "{err}"
        );
    }
}

#[test]
fn invalid_settings_are_rejected_by_name() {
    let base = Settings::default();
    let cases: Vec<(&str, Settings)> = vec![
        (
            "particles",
            Settings {
                particles: 0,
                ..base.clone()
            },
        ),
        (
            "particles",
            Settings {
                particles: swarm::MAX_PARTICLES + 1,
                ..base.clone()
            },
        ),
        (
            "w_start",
            Settings {
                w_start: 1.5,
                ..base.clone()
            },
        ),
        (
            "w_end",
            Settings {
                w_end: f64::NAN,
                ..base.clone()
            },
        ),
        (
            "c1",
            Settings {
                c1: -1.0,
                ..base.clone()
            },
        ),
        (
            "c2",
            Settings {
                c2: f64::INFINITY,
                ..base.clone()
            },
        ),
        (
            "dt",
            Settings {
                dt: 0.0,
                ..base.clone()
            },
        ),
        (
            "m",
            Settings {
                rule: Rule::Improved { m: 0.0 },
                ..base.clone()
            },
        ),
        (
            "target_fitness",
            Settings {
                target_fitness: Some(f64::NAN),
                ..base.clone()
            },
        ),
        (
            "stall.tol",
            Settings {
                stall: Some(Stall {
                    tol: -1.0,
                    patience: 3,
                }),
                ..base.clone()
            },
        ),
        (
            "stall.patience",
            Settings {
                stall: Some(Stall {
                    tol: 0.0,
                    patience: 0,
                }),
                ..base.clone()
            },
        ),
    ];
    let bounds = Bounds::new([0.0], [1.0]).unwrap();
    for (want, settings) in cases {
        let err = settings.validate().unwrap_err();
        assert!(
            matches!(err, SwarmError::BadSetting { name, .. } if name == want),
            "{want}: {err}"
        );
        assert_eq!(
            Swarm::new(settings, bounds, 0).unwrap_err().to_string(),
            err.to_string()
        );
        assert!(err.to_string().contains(want));
    }
    for preset in [
        Settings::paper_improved(),
        Settings::paper_standard(),
        Settings::linear_decreasing_inertia(),
        Settings::clerc_kennedy(),
        Settings::spso2011(),
    ] {
        preset.validate().unwrap();
    }
}

#[test]
fn place_rejects_bad_particles() {
    let bounds = Bounds::new([0.0; 2], [1.0; 2]).unwrap();
    let mut s = Swarm::new(Settings::default(), bounds, 0).unwrap();
    assert!(matches!(
        s.place(18, [0.5; 2], [0.0; 2]),
        Err(SwarmError::BadParticle {
            index: 18,
            particles: 18
        })
    ));
    assert!(s.place(0, [f64::NAN, 0.5], [0.0; 2]).is_err());
    assert!(s.place(0, [0.5; 2], [f64::INFINITY, 0.0]).is_err());
}
