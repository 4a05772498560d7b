//! What a run reports: the best so far after every iteration, to an
//! [`Observer`], and at the end an [`Outcome`] that says why it stopped
//! ([`Termination`]).

/// Why a run stopped.
///
/// ```
/// use swarm::{Bounds, Settings, Swarm, Termination};
///
/// let settings = Settings { target_fitness: Some(1e-3), ..Settings::default() };
/// let mut s = Swarm::new(settings, Bounds::new([-1.0; 2], [1.0; 2])?, 9)?;
/// let out = s.minimize(&|x: &[f64; 2]| x[0] * x[0] + x[1] * x[1]);
/// assert_eq!(out.termination, Termination::TargetReached);
/// assert!(out.best_fitness <= 1e-3 && out.iterations < 45);
/// # Ok::<(), swarm::SwarmError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// Reached `max_iterations`.
    MaxIterations,
    /// Best fitness at or below `target_fitness`.
    TargetReached,
    /// Improvement below `stall.tol` over `stall.patience` iterations.
    Stalled,
}

/// The result of a run ([`Termination`] shows one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome<const D: usize> {
    /// Best position found.
    pub best_position: [f64; D],
    /// Its fitness (+inf if the objective never returned a number).
    pub best_fitness: f64,
    /// Iterations run (0 when the initial swarm already met the target).
    pub iterations: usize,
    /// Why it stopped.
    pub termination: Termination,
}

/// Called once per iteration, e.g. for convergence plots or progress.
/// Implemented for closures `FnMut(usize, f64, &[f64; D])`, or on a type of
/// one's own:
///
/// ```
/// use swarm::{Bounds, Observer, Settings, Swarm};
///
/// /// Counts the iterations that found a better point.
/// struct Improvements { last: f64, count: usize }
/// impl<const D: usize> Observer<D> for Improvements {
///     fn observe(&mut self, _iteration: usize, best_fitness: f64, _best: &[f64; D]) {
///         if best_fitness < self.last {
///             (self.last, self.count) = (best_fitness, self.count + 1);
///         }
///     }
/// }
/// let mut s = Swarm::new(Settings::default(), Bounds::new([-1.0; 2], [1.0; 2])?, 1)?;
/// let mut seen = Improvements { last: f64::INFINITY, count: 0 };
/// s.minimize_observed(&|x: &[f64; 2]| x[0].abs() + x[1].abs(), &mut seen);
/// assert!(seen.count > 1 && seen.count <= 45);
/// # Ok::<(), swarm::SwarmError>(())
/// ```
pub trait Observer<const D: usize> {
    /// `iteration` counts from 1; `best` is the swarm's best so far.
    fn observe(&mut self, iteration: usize, best_fitness: f64, best: &[f64; D]);
}

impl<const D: usize, F: FnMut(usize, f64, &[f64; D])> Observer<D> for F {
    #[inline]
    fn observe(&mut self, iteration: usize, best_fitness: f64, best: &[f64; D]) {
        self(iteration, best_fitness, best)
    }
}

/// The observer of [`crate::Swarm::minimize`]: does nothing, compiles away.
pub(crate) struct NoObserver;

impl<const D: usize> Observer<D> for NoObserver {
    #[inline(always)]
    fn observe(&mut self, _: usize, _: f64, _: &[f64; D]) {}
}
