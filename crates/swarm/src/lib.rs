//! Particle swarm optimization: the paper's standard (eq. 5-6) and improved
//! (eq. 7-8) update rules, generic over the dimension, seeded and
//! allocation-free inside the iteration loop.
//!
//! SKELETON: the public API below is the contract other crates code against;
//! the bodies are being written (issue 3).

/// What the swarm minimises. Implemented for closures `Fn(&[f64; D]) -> f64`.
pub trait Objective<const D: usize> {
    /// The fitness of one position; lower is better. Must be finite or +inf.
    fn eval(&self, x: &[f64; D]) -> f64;
}

impl<const D: usize, F: Fn(&[f64; D]) -> f64> Objective<D> for F {
    fn eval(&self, x: &[f64; D]) -> f64 {
        self(x)
    }
}

/// Errors from invalid settings or bounds.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SwarmError {
    /// A lower bound not below its upper bound, or a non-finite bound.
    #[error("bound {index}: lower {lo} must be finite and below upper {hi}")]
    BadBounds {
        /// Dimension index.
        index: usize,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// A setting outside its allowed range.
    #[error("setting {name} = {value} is invalid: {why}")]
    BadSetting {
        /// Setting name.
        name: &'static str,
        /// Value given.
        value: f64,
        /// The allowed range.
        why: &'static str,
    },
}

/// A box `[lo, hi]` per dimension.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds<const D: usize> {
    lo: [f64; D],
    hi: [f64; D],
}

impl<const D: usize> Bounds<D> {
    /// Validates that every `lo < hi` and both are finite.
    pub fn new(lo: [f64; D], hi: [f64; D]) -> Result<Self, SwarmError> {
        let _ = (lo, hi);
        todo!("issue 3")
    }
    /// Lower corner.
    pub fn lo(&self) -> &[f64; D] {
        &self.lo
    }
    /// Upper corner.
    pub fn hi(&self) -> &[f64; D] {
        &self.hi
    }
}

/// The velocity/position update rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// Paper eq. 5-6.
    Standard,
    /// Paper eq. 7-8: random inertia `r_v * w` and inertial control `m` on the step.
    Improved {
        /// Inertial control `m` (paper: 0.74).
        m: f64,
    },
}

/// PSO settings; `Settings::default()` is the paper's improved PSO.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Number of particles (paper: 18).
    pub particles: usize,
    /// Maximum iterations (paper: 45).
    pub max_iterations: usize,
    /// Inertia weight at the first iteration (paper: 0.9).
    pub w_start: f64,
    /// Inertia weight at the last iteration (equal to `w_start` for constant inertia).
    pub w_end: f64,
    /// Cognitive coefficient c1 (paper: 2).
    pub c1: f64,
    /// Social coefficient c2 (paper: 2).
    pub c2: f64,
    /// Time step dt (paper: 1).
    pub dt: f64,
    /// Update rule.
    pub rule: Rule,
    /// What happens at the box boundary.
    pub boundary: Boundary,
    /// Stop as soon as the best fitness is at or below this.
    pub target_fitness: Option<f64>,
    /// Stop when the best fitness improved by less than `tol` over `patience` iterations.
    pub stall: Option<Stall>,
}

/// Stall detection over a patience window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stall {
    /// Minimum improvement that counts.
    pub tol: f64,
    /// Window length in iterations; 1 is the paper's literal rule (not recommended).
    pub patience: usize,
}

/// Boundary handling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Boundary {
    /// Clamp the position to the box and zero that velocity component (default).
    #[default]
    ClampZeroVelocity,
    /// Mirror the position back into the box and reverse that velocity component.
    Reflect,
    /// Draw that coordinate anew, uniformly inside the box.
    Redraw,
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// Reached `max_iterations`.
    MaxIterations,
    /// Best fitness at or below `target_fitness`.
    TargetReached,
    /// Improvement below `stall.tol` over `stall.patience` iterations.
    Stalled,
}

/// The result of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome<const D: usize> {
    /// Best position found.
    pub best_position: [f64; D],
    /// Its fitness.
    pub best_fitness: f64,
    /// Iterations run.
    pub iterations: usize,
    /// Why it stopped.
    pub termination: Termination,
}

/// Called once per iteration, e.g. for convergence plots or progress.
pub trait Observer<const D: usize> {
    /// `iteration` counts from 1; `best` is the swarm's best so far.
    fn observe(&mut self, iteration: usize, best_fitness: f64, best: &[f64; D]);
}

/// A swarm: its particles, their bests and its random-number state. Keep it to
/// warm-start the next run on a changed objective.
#[derive(Debug, Clone)]
pub struct Swarm<const D: usize> {
    _private: (),
}

impl<const D: usize> Swarm<D> {
    /// A new swarm initialised by eq. 3-4 from `seed`.
    pub fn new(settings: Settings, bounds: Bounds<D>, seed: u64) -> Result<Self, SwarmError> {
        let _ = (settings, bounds, seed);
        todo!("issue 3")
    }
    /// Re-initialise positions and velocities (eq. 3-4) from a new seed.
    pub fn reinitialize(&mut self, seed: u64) {
        let _ = seed;
        todo!("issue 3")
    }
    /// Run on `objective`, continuing from the current state (a warm start when
    /// the swarm ran before: personal bests are re-evaluated on the new objective).
    pub fn minimize<O: Objective<D>>(&mut self, objective: &O) -> Outcome<D> {
        let _ = objective;
        todo!("issue 3")
    }
    /// As `minimize`, calling `observer` after every iteration.
    pub fn minimize_observed<O: Objective<D>, B: Observer<D>>(&mut self, objective: &O, observer: &mut B) -> Outcome<D> {
        let _ = (objective, observer);
        todo!("issue 3")
    }
}
