//! What the swarm minimises: the [`Objective`] trait, and the [`Batch`] view
//! of the particles' positions that a vectorised objective reads.

use crate::MAX_PARTICLES;

/// What the swarm minimises. Implemented for closures `Fn(&[f64; D]) -> f64`.
///
/// Fitness values are compared with `<`: NaN never counts as an improvement
/// (a NaN personal best is treated as +inf).
///
/// ```
/// use swarm::Objective;
///
/// let rosenbrock = |x: &[f64; 2]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
/// assert_eq!(rosenbrock.eval(&[1.0, 1.0]), 0.0);
/// ```
pub trait Objective<const D: usize> {
    /// The fitness of one position; lower is better. Must be finite or +inf.
    fn eval(&self, x: &[f64; D]) -> f64;

    /// The fitness of every particle in `batch`, written to `out`
    /// (`out.len() == batch.len()`). The default calls [`Objective::eval`] per
    /// particle; override it with a loop over [`Batch::coords`] to let the
    /// compiler vectorise the objective across particles. It must give the
    /// same values as `eval` would, particle by particle.
    ///
    /// ```
    /// use swarm::{Batch, Objective};
    ///
    /// struct Sphere;
    /// impl Objective<2> for Sphere {
    ///     fn eval(&self, x: &[f64; 2]) -> f64 {
    ///         x[0] * x[0] + x[1] * x[1]
    ///     }
    ///     #[inline]
    ///     fn eval_batch(&self, batch: Batch<'_, 2>, out: &mut [f64]) {
    ///         let [x0, x1] = batch.coords();
    ///         for ((o, a), b) in out.iter_mut().zip(x0).zip(x1) {
    ///             *o = a * a + b * b;
    ///         }
    ///     }
    /// }
    /// ```
    #[inline]
    fn eval_batch(&self, batch: Batch<'_, D>, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.eval(&batch.position(i));
        }
    }
}

impl<const D: usize, F: Fn(&[f64; D]) -> f64> Objective<D> for F {
    #[inline]
    fn eval(&self, x: &[f64; D]) -> f64 {
        self(x)
    }
}

/// A read-only view of the positions of a swarm's particles, one slice per
/// dimension (structure of arrays), for [`Objective::eval_batch`]. Only the
/// swarm makes one.
///
/// ```
/// use swarm::{Batch, Bounds, Objective, Settings, Swarm};
///
/// /// Checks that the batch and the per-particle view agree, then scores |x|.
/// struct Checked;
/// impl Objective<2> for Checked {
///     fn eval(&self, x: &[f64; 2]) -> f64 {
///         x[0].abs() + x[1].abs()
///     }
///     fn eval_batch(&self, batch: Batch<'_, 2>, out: &mut [f64]) {
///         assert_eq!((batch.len(), out.len()), (18, 18));
///         for (i, o) in out.iter_mut().enumerate() {
///             assert_eq!(batch.position(i), [batch.coord(0)[i], batch.coord(1)[i]]);
///             *o = self.eval(&batch.position(i));
///         }
///     }
/// }
/// let mut s = Swarm::new(Settings::default(), Bounds::new([-1.0; 2], [1.0; 2])?, 3)?;
/// assert!(s.minimize(&Checked).best_fitness < 1e-2);
/// # Ok::<(), swarm::SwarmError>(())
/// ```
#[derive(Debug, Clone, Copy)]
pub struct Batch<'a, const D: usize> {
    coords: &'a [[f64; MAX_PARTICLES]; D],
    len: usize,
}

impl<'a, const D: usize> Batch<'a, D> {
    /// The first `len` particles of `coords`.
    #[inline(always)]
    pub(crate) fn new(coords: &'a [[f64; MAX_PARTICLES]; D], len: usize) -> Self {
        Self { coords, len }
    }
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether there are no particles (never, for a valid swarm).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Coordinate `d` of every particle (length [`Batch::len`]).
    pub fn coord(&self, d: usize) -> &'a [f64] {
        &self.coords[d][..self.len]
    }
    /// All coordinates: `coords()[d][i]` is coordinate `d` of particle `i`.
    pub fn coords(&self) -> [&'a [f64]; D] {
        std::array::from_fn(|d| self.coord(d))
    }
    /// The position of particle `i` (panics if `i >= len`).
    pub fn position(&self, i: usize) -> [f64; D] {
        assert!(i < self.len, "particle {i} out of {}", self.len);
        std::array::from_fn(|d| self.coords[d][i])
    }
}
