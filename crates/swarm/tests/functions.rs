//! The improved rule on the classic test functions, 2 to 10 dimensions: what it
//! reaches within a stated budget, over a fixed set of seeds (the runs are
//! bit-reproducible, so each case either always passes or always fails).
//!
//! The tolerances are honest: a global-best PSO with 18 to 40 particles finds
//! the optimum of the unimodal functions to high precision, and often stops in
//! a local minimum of 10-D Rastrigin, Griewank and Rosenbrock's valley; those
//! cases state a looser bound or a fraction of seeds.

use std::f64::consts::{E, PI};
use swarm::{Bounds, Rule, Settings, Swarm};

/// Seeds per case.
const SEEDS: u64 = 20;

fn sphere<const D: usize>(x: &[f64; D]) -> f64 {
    x.iter().map(|v| v * v).sum()
}
fn rosenbrock<const D: usize>(x: &[f64; D]) -> f64 {
    (0..D - 1)
        .map(|i| 100.0 * (x[i + 1] - x[i] * x[i]).powi(2) + (1.0 - x[i]).powi(2))
        .sum()
}
fn rastrigin<const D: usize>(x: &[f64; D]) -> f64 {
    10.0 * D as f64
        + x.iter()
            .map(|v| v * v - 10.0 * (2.0 * PI * v).cos())
            .sum::<f64>()
}
fn ackley<const D: usize>(x: &[f64; D]) -> f64 {
    let n = D as f64;
    let s1 = x.iter().map(|v| v * v).sum::<f64>() / n;
    let s2 = x.iter().map(|v| (2.0 * PI * v).cos()).sum::<f64>() / n;
    -20.0 * (-0.2 * s1.sqrt()).exp() - s2.exp() + 20.0 + E
}
fn griewank<const D: usize>(x: &[f64; D]) -> f64 {
    let s = x.iter().map(|v| v * v).sum::<f64>() / 4000.0;
    let p: f64 = x
        .iter()
        .enumerate()
        .map(|(i, v)| (v / ((i + 1) as f64).sqrt()).cos())
        .product();
    s - p + 1.0
}

/// One case: the function on `[-half_width, half_width]^D` (the usual
/// domains), `particles` x `iterations`, and at least `min_successes` of
/// [`SEEDS`] seeds must end with a fitness at or below `tol` (the optimum is 0).
struct Case<const D: usize> {
    f: fn(&[f64; D]) -> f64,
    half_width: f64,
    particles: usize,
    iterations: usize,
    tol: f64,
    min_successes: usize,
}

impl<const D: usize> Case<D> {
    /// Successes of the improved (paper) rule and of the paper's standard rule.
    fn run(&self, rule: Rule) -> (usize, Vec<f64>) {
        let bounds = Bounds::new([-self.half_width; D], [self.half_width; D]).unwrap();
        let settings = Settings {
            particles: self.particles,
            max_iterations: self.iterations,
            rule,
            ..Settings::default()
        };
        let fits: Vec<f64> = (0..SEEDS)
            .map(|seed| {
                Swarm::new(settings.clone(), bounds, seed)
                    .unwrap()
                    .minimize(&self.f)
                    .best_fitness
            })
            .collect();
        (fits.iter().filter(|&&f| f <= self.tol).count(), fits)
    }
    fn check(&self) {
        let (ok, fits) = self.run(Settings::default().rule);
        assert!(
            ok >= self.min_successes,
            "improved: {ok} of {SEEDS} within {}: {fits:?}",
            self.tol
        );
        // The paper's standard rule (w = 0.9, c1 = c2 = 2) does worse on every case.
        let (ok_std, _) = self.run(Rule::Standard);
        assert!(
            ok_std < ok,
            "standard rule as good as improved: {ok_std} vs {ok}"
        );
    }
}

#[test]
fn sphere_2d_paper_budget() {
    Case::<2> {
        f: sphere,
        half_width: 5.12,
        particles: 18,
        iterations: 45,
        tol: 1e-9,
        min_successes: 20,
    }
    .check();
}

#[test]
fn sphere_10d() {
    Case::<10> {
        f: sphere,
        half_width: 5.12,
        particles: 30,
        iterations: 500,
        tol: 1e-12,
        min_successes: 20,
    }
    .check();
}

#[test]
fn rosenbrock_2d() {
    Case::<2> {
        f: rosenbrock,
        half_width: 5.0,
        particles: 30,
        iterations: 500,
        tol: 1e-8,
        min_successes: 20,
    }
    .check();
}

/// Rosenbrock's curved valley stalls a global-best swarm: most runs reach the
/// valley floor (f < 10 from f ~ 1e5 at the start), few the optimum.
#[test]
fn rosenbrock_10d_reaches_the_valley() {
    Case::<10> {
        f: rosenbrock,
        half_width: 5.0,
        particles: 40,
        iterations: 2000,
        tol: 10.0,
        min_successes: 15,
    }
    .check();
}

#[test]
fn rastrigin_2d() {
    Case::<2> {
        f: rastrigin,
        half_width: 5.12,
        particles: 30,
        iterations: 500,
        tol: 1e-8,
        min_successes: 18,
    }
    .check();
}

/// Rastrigin's local minima are about 1 apart in fitness: the swarm lands in
/// one of them (typically 5 to 25), not in the global optimum.
#[test]
fn rastrigin_10d_local_minimum_bound() {
    Case::<10> {
        f: rastrigin,
        half_width: 5.12,
        particles: 30,
        iterations: 1000,
        tol: 30.0,
        min_successes: 20,
    }
    .check();
}

#[test]
fn ackley_2d() {
    Case::<2> {
        f: ackley,
        half_width: 32.768,
        particles: 18,
        iterations: 200,
        tol: 1e-10,
        min_successes: 20,
    }
    .check();
}

#[test]
fn ackley_5d() {
    Case::<5> {
        f: ackley,
        half_width: 32.768,
        particles: 40,
        iterations: 2000,
        tol: 1e-10,
        min_successes: 19,
    }
    .check();
}

#[test]
fn ackley_10d() {
    Case::<10> {
        f: ackley,
        half_width: 32.768,
        particles: 40,
        iterations: 2000,
        tol: 1e-10,
        min_successes: 12,
    }
    .check();
}

/// Griewank's minima near the optimum differ by about 0.0074 in 2-D.
#[test]
fn griewank_2d() {
    Case::<2> {
        f: griewank,
        half_width: 600.0,
        particles: 30,
        iterations: 500,
        tol: 1e-2,
        min_successes: 20,
    }
    .check();
}

#[test]
fn griewank_10d() {
    Case::<10> {
        f: griewank,
        half_width: 600.0,
        particles: 40,
        iterations: 2000,
        tol: 0.3,
        min_successes: 20,
    }
    .check();
}
