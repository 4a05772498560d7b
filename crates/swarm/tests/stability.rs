//! The stability story behind the paper's finding that the standard PSO does
//! much worse: at w = 0.9, c1 = c2 = 2 the standard rule (eq. 5-6) is outside
//! the mean-square stability region (Poli 2009: c1 + c2 < 24 (1 - w^2) /
//! (7 - 5 w) = 1.82 at w = 0.9), the improved rule (eq. 7-8) inside it.

use swarm::{Bounds, Rule, Settings, Swarm};

/// A box so large that no particle reaches its wall in the run: the dynamics
/// are those of the unbounded update.
const HUGE: f64 = 1e250;
const ITERATIONS: usize = 500;

/// Velocity RMS after [`ITERATIONS`] iterations on the sphere, all particles
/// started inside [-1, 1]^2 at rest: the ratio to the start-up spread.
fn velocity_growth(rule: Rule) -> f64 {
    let settings = Settings {
        rule,
        max_iterations: ITERATIONS,
        ..Settings::default()
    };
    let small = Swarm::new(
        settings.clone(),
        Bounds::new([-1.0; 2], [1.0; 2]).unwrap(),
        3,
    )
    .unwrap();
    let mut swarm = Swarm::new(settings, Bounds::new([-HUGE; 2], [HUGE; 2]).unwrap(), 3).unwrap();
    for i in 0..swarm.particles() {
        swarm.place(i, small.position(i), [0.0; 2]).unwrap();
    }
    let start = (0..swarm.particles())
        .map(|i| small.position(i)[0].abs())
        .fold(0.0, f64::max);
    let out = swarm.minimize(&|x: &[f64; 2]| x[0] * x[0] + x[1] * x[1]);
    for i in 0..swarm.particles() {
        let x = swarm.position(i);
        assert!(
            x[0].abs() < HUGE && x[1].abs() < HUGE,
            "a particle reached the wall: {x:?}"
        );
    }
    assert!(out.best_fitness.is_finite());
    swarm.velocity_rms() / start
}

#[test]
fn standard_rule_velocity_grows_without_bound() {
    // The second moment grows 1.29x per iteration on average; a typical run
    // grows more slowly (about 1.05x per iteration in RMS here, the almost-sure
    // rate of a product of random matrices is below the mean-square one).
    let growth = velocity_growth(Rule::Standard);
    assert!(growth > 1e6, "velocity RMS grew only {growth:e}x");
}

#[test]
fn improved_rule_converges() {
    let growth = velocity_growth(Settings::default().rule);
    assert!(growth < 1e-10, "velocity RMS shrank only to {growth:e}x");
}

/// Second-moment spectral radius, checked against Poli's closed-form boundary
/// and the values quoted in the docs.
#[test]
fn mean_square_radius_matches_poli_boundary() {
    const TOL: f64 = 1e-3;
    let w: f64 = 0.9;
    let bound = 24.0 * (1.0 - w * w) / (7.0 - 5.0 * w);
    assert!((bound - 1.824).abs() < TOL);
    let std = |c: f64| {
        Settings {
            c1: c / 2.0,
            c2: c / 2.0,
            ..Settings::paper_standard()
        }
        .mean_square_radius()
    };
    assert!(
        (std(bound) - 1.0).abs() < TOL,
        "radius on the boundary {}",
        std(bound)
    );
    assert!(std(bound - 0.05) < 1.0 && std(bound + 0.05) > 1.0);
    assert!((Settings::paper_standard().mean_square_radius() - 1.2943).abs() < TOL);
    assert!((Settings::paper_improved().mean_square_radius() - 0.7816).abs() < TOL);
    assert!(Settings::clerc_kennedy().mean_square_radius() < 1.0);
    assert!(Settings::spso2011().mean_square_radius() < 1.0);
    assert!(Settings::linear_decreasing_inertia().mean_square_radius() > 1.0);
}
