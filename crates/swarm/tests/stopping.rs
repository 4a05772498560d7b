//! Stop rules: target fitness, stall over a patience window, the paper's
//! literal "fitness unchanged" rule (an option, not the default), the observer.

use swarm::{Bounds, Objective, Settings, Stall, Swarm, Termination};

/// The paper's per-sample objective `| ||(m - b) / s|| - F |`, x = (b, s).
fn per_sample(x: &[f64; 6]) -> f64 {
    const M: [f64; 3] = [0.3, -0.1, 0.45];
    const F: f64 = 0.54;
    let e: [f64; 3] = std::array::from_fn(|j| (M[j] - x[j]) / x[j + 3]);
    ((e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt() - F).abs()
}

fn paper_box() -> Bounds<6> {
    Bounds::new([-2.0; 6], [2.0; 6]).unwrap()
}

const SEEDS: u64 = 200;

/// Measured over [`SEEDS`] runs: the literal rule stops after about 3
/// iterations (mean), because the global best often does not move in one
/// step, and its median fitness is far worse than the full 45 iterations'.
#[test]
fn literal_fitness_unchanged_rule_stops_early_and_badly() {
    /// Largest acceptable mean stop iteration for the literal rule.
    const MAX_MEAN_ITERATIONS: f64 = 5.0;
    /// Smallest acceptable ratio of median fitness, literal rule over full run.
    const MIN_FITNESS_RATIO: f64 = 100.0;
    let literal = Settings {
        stall: Some(Stall::fitness_unchanged(1e-12)),
        ..Settings::default()
    };
    let (mut iters, mut lit, mut full) = (0usize, Vec::new(), Vec::new());
    for seed in 0..SEEDS {
        let out = Swarm::new(literal.clone(), paper_box(), seed)
            .unwrap()
            .minimize(&per_sample);
        assert_eq!(out.termination, Termination::Stalled);
        iters += out.iterations;
        lit.push(out.best_fitness);
        full.push(
            Swarm::new(Settings::default(), paper_box(), seed)
                .unwrap()
                .minimize(&per_sample)
                .best_fitness,
        );
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let mean_iters = iters as f64 / SEEDS as f64;
    let ratio = median(&mut lit) / median(&mut full);
    eprintln!("literal rule: mean {mean_iters:.2} iterations, median fitness {ratio:.0}x worse");
    assert!(
        mean_iters <= MAX_MEAN_ITERATIONS,
        "mean {mean_iters} iterations"
    );
    assert!(ratio >= MIN_FITNESS_RATIO, "only {ratio}x worse");
}

#[test]
fn stall_window_stops_when_progress_ends() {
    let settings = Settings {
        max_iterations: 10_000,
        stall: Some(Stall {
            tol: 1e-12,
            patience: 20,
        }),
        ..Settings::default()
    };
    let mut trace = Vec::new();
    let out = Swarm::new(settings, paper_box(), 5)
        .unwrap()
        .minimize_observed(&per_sample, &mut |_: usize, f: f64, _: &[f64; 6]| {
            trace.push(f)
        });
    assert_eq!(out.termination, Termination::Stalled);
    assert!(out.iterations >= 20 && out.iterations < 10_000);
    // The last 20 iterations improved by less than tol in total.
    let n = trace.len();
    assert!(trace[n - 21] - trace[n - 1] < 1e-12);
}

#[test]
fn target_fitness_stops_at_the_target() {
    const TARGET: f64 = 1e-6;
    let settings = Settings {
        max_iterations: 10_000,
        target_fitness: Some(TARGET),
        ..Settings::default()
    };
    let out = Swarm::new(settings, paper_box(), 5)
        .unwrap()
        .minimize(&per_sample);
    assert_eq!(out.termination, Termination::TargetReached);
    assert!(out.best_fitness <= TARGET && out.iterations < 10_000);
}

#[test]
fn observer_sees_every_iteration_and_a_monotone_best() {
    let mut trace = Vec::new();
    let mut swarm = Swarm::new(Settings::default(), paper_box(), 1).unwrap();
    let out = swarm.minimize_observed(&per_sample, &mut |k: usize, f: f64, x: &[f64; 6]| {
        assert_eq!(f.to_bits(), per_sample(x).to_bits());
        trace.push((k, f));
    });
    assert_eq!(out.termination, Termination::MaxIterations);
    assert_eq!(
        trace.iter().map(|t| t.0).collect::<Vec<_>>(),
        (1..=45).collect::<Vec<_>>()
    );
    assert!(trace.windows(2).all(|w| w[1].1 <= w[0].1));
    assert_eq!(trace.last().unwrap().1, out.best_fitness);
}

#[test]
fn zero_iterations_evaluates_the_initial_swarm() {
    let settings = Settings {
        max_iterations: 0,
        ..Settings::default()
    };
    let out = Swarm::new(settings, paper_box(), 1)
        .unwrap()
        .minimize(&per_sample);
    assert_eq!(
        (out.iterations, out.termination),
        (0, Termination::MaxIterations)
    );
    assert_eq!(out.best_fitness, per_sample(&out.best_position));
}

/// A warm start re-evaluates the personal bests on the new objective, so the
/// result is consistent with it. A converged swarm has collapsed (zero
/// velocity) and cannot move; with its velocities redrawn it follows a slowly
/// moving optimum better than a cold start with the same small budget.
#[test]
fn warm_start_tracks_a_moving_objective() {
    /// Velocity scale for the warm start, a fraction of the box width.
    const KICK: f64 = 0.005;
    let settings = Settings {
        max_iterations: 10,
        ..Settings::default()
    };
    let target = |c: f64| move |x: &[f64; 2]| (x[0] - c).powi(2) + (x[1] + c).powi(2);
    let bounds = Bounds::new([-2.0; 2], [2.0; 2]).unwrap();
    let mut stuck = Swarm::new(
        Settings {
            max_iterations: 200,
            ..settings.clone()
        },
        bounds,
        3,
    )
    .unwrap();
    stuck.minimize(&target(0.5));
    stuck.set_settings(settings.clone()).unwrap();
    let mut warm = stuck.clone();
    let (mut s_sum, mut w_sum, mut c_sum) = (0.0, 0.0, 0.0);
    for step in 1..=20 {
        let f = target(0.5 + 0.002 * step as f64);
        let s = stuck.minimize(&f);
        warm.redraw_velocities(KICK).unwrap();
        let w = warm.minimize(&f);
        assert_eq!(w.best_fitness.to_bits(), f.eval(&w.best_position).to_bits());
        s_sum += s.best_fitness;
        w_sum += w.best_fitness;
        c_sum += Swarm::new(settings.clone(), bounds, step)
            .unwrap()
            .minimize(&f)
            .best_fitness;
    }
    eprintln!(
        "moving optimum, summed fitness: warm {w_sum:e}, collapsed {s_sum:e}, cold {c_sum:e}"
    );
    assert!(w_sum * 10.0 < c_sum && w_sum * 10.0 < s_sum);
}
