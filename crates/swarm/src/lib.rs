//! Particle swarm optimization: the paper's standard (eq. 5-6) and improved
//! (eq. 7-8) update rules, generic over the dimension, seeded and
//! allocation-free.
//!
//! The swarm keeps its particles in structure-of-arrays form (one array per
//! dimension, particles side by side) so that the update, the random numbers
//! and a batch objective ([`Objective::eval_batch`]) vectorise. Nothing is
//! allocated on the heap: a [`Swarm`] is a plain value holding up to
//! [`MAX_PARTICLES`] particles (the only allocation is std's one-time CPU
//! feature detection at the first run in a process).
//!
//! ```
//! use swarm::{Bounds, Settings, Swarm};
//!
//! let bounds = Bounds::new([-5.0; 2], [5.0; 2])?;
//! let mut swarm = Swarm::new(Settings::default(), bounds, 42)?;
//! let out = swarm.minimize(&|x: &[f64; 2]| (x[0] - 1.0).powi(2) + (x[1] + 2.0).powi(2));
//! assert!(out.best_fitness < 1e-3);
//! assert!((out.best_position[0] - 1.0).abs() < 0.05);
//! # Ok::<(), swarm::SwarmError>(())
//! ```

mod rng;

use rng::{LaneRng, SplitMix64, Xoshiro256pp};

/// The largest swarm a [`Swarm`] holds (fixed-size storage, no heap).
pub const MAX_PARTICLES: usize = 64;

/// Vector loops over particles run in whole chunks of this many (padding
/// lanes compute but never feed back); 8 f64 fill one AVX-512 register.
const PAD: usize = 8;

/// What the swarm minimises. Implemented for closures `Fn(&[f64; D]) -> f64`.
///
/// Fitness values are compared with `<`: NaN never counts as an improvement
/// (a NaN personal best is treated as +inf).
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
/// dimension (structure of arrays), for [`Objective::eval_batch`].
#[derive(Debug, Clone, Copy)]
pub struct Batch<'a, const D: usize> {
    coords: &'a [[f64; MAX_PARTICLES]; D],
    len: usize,
}

impl<'a, const D: usize> Batch<'a, D> {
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
    /// A particle index not below the swarm size.
    #[error("particle {index} does not exist: the swarm has {particles} particles")]
    BadParticle {
        /// Index given.
        index: usize,
        /// Swarm size.
        particles: usize,
    },
}

/// A box `[lo, hi]` per dimension.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds<const D: usize> {
    lo: [f64; D],
    hi: [f64; D],
}

impl<const D: usize> Bounds<D> {
    /// Validates that every `lo < hi`, both finite and the width `hi - lo` finite.
    ///
    /// ```
    /// let b = swarm::Bounds::new([-2.0; 6], [2.0; 6])?;
    /// assert_eq!(b.hi()[5], 2.0);
    /// assert!(swarm::Bounds::new([1.0], [1.0]).is_err());
    /// # Ok::<(), swarm::SwarmError>(())
    /// ```
    pub fn new(lo: [f64; D], hi: [f64; D]) -> Result<Self, SwarmError> {
        for index in 0..D {
            let (l, h) = (lo[index], hi[index]);
            if !(l.is_finite() && h.is_finite() && l < h && (h - l).is_finite()) {
                return Err(SwarmError::BadBounds {
                    index,
                    lo: l,
                    hi: h,
                });
            }
        }
        Ok(Self { lo, hi })
    }
    /// Lower corner.
    pub fn lo(&self) -> &[f64; D] {
        &self.lo
    }
    /// Upper corner.
    pub fn hi(&self) -> &[f64; D] {
        &self.hi
    }
    /// Whether `x` lies in the closed box.
    pub fn contains(&self, x: &[f64; D]) -> bool {
        (0..D).all(|d| x[d] >= self.lo[d] && x[d] <= self.hi[d])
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
    /// Number of particles (paper: 18), at most [`MAX_PARTICLES`].
    pub particles: usize,
    /// Maximum iterations (paper: 45).
    pub max_iterations: usize,
    /// Inertia weight at the first iteration (paper: 0.9).
    pub w_start: f64,
    /// Inertia weight at the last iteration (equal to `w_start` for constant
    /// inertia); linear in between.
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

/// The paper's improved PSO: w = 0.9 (constant), c1 = c2 = 2, m = 0.74,
/// 18 particles, 45 iterations, dt = 1, clamp at the box, no target, no stall.
impl Default for Settings {
    fn default() -> Self {
        Self::paper_improved()
    }
}

impl Settings {
    /// The paper's improved PSO (eq. 7-8), the same as `Settings::default()`.
    ///
    /// ```
    /// let s = swarm::Settings::paper_improved();
    /// assert_eq!(s.rule, swarm::Rule::Improved { m: 0.74 });
    /// assert_eq!((s.particles, s.max_iterations), (18, 45));
    /// ```
    pub fn paper_improved() -> Self {
        Self {
            particles: 18,
            max_iterations: 45,
            w_start: 0.9,
            w_end: 0.9,
            c1: 2.0,
            c2: 2.0,
            dt: 1.0,
            rule: Rule::Improved { m: 0.74 },
            boundary: Boundary::ClampZeroVelocity,
            target_fitness: None,
            stall: None,
        }
    }

    /// The paper's standard PSO (eq. 5-6) with its settings (w = 0.9,
    /// c1 = c2 = 2): outside the stability region, kept to reproduce the
    /// paper's comparison.
    ///
    /// ```
    /// assert_eq!(swarm::Settings::paper_standard().rule, swarm::Rule::Standard);
    /// ```
    pub fn paper_standard() -> Self {
        Self {
            rule: Rule::Standard,
            ..Self::paper_improved()
        }
    }

    /// Standard rule with the inertia decreasing linearly from 0.9 to 0.4 over
    /// the run, c1 = c2 = 2 (Shi & Eberhart, "A modified particle swarm
    /// optimizer", IEEE ICEC 1998; "Empirical study of particle swarm
    /// optimization", CEC 1999). Paper budget: 18 particles, 45 iterations.
    ///
    /// ```
    /// let s = swarm::Settings::linear_decreasing_inertia();
    /// assert_eq!((s.w_start, s.w_end), (0.9, 0.4));
    /// ```
    pub fn linear_decreasing_inertia() -> Self {
        Self {
            w_start: 0.9,
            w_end: 0.4,
            ..Self::paper_standard()
        }
    }

    /// Standard rule with Clerc-Kennedy constriction: w = 0.7298,
    /// c1 = c2 = 1.49618 (Clerc & Kennedy, "The particle swarm - explosion,
    /// stability, and convergence in a multidimensional complex space", IEEE
    /// Trans. Evol. Comput. 6(1), 2002; chi = 0.7298 for phi = 4.1).
    /// Paper budget: 18 particles, 45 iterations.
    ///
    /// ```
    /// assert_eq!(swarm::Settings::clerc_kennedy().c1, 1.49618);
    /// ```
    pub fn clerc_kennedy() -> Self {
        Self {
            w_start: 0.7298,
            w_end: 0.7298,
            c1: 1.49618,
            c2: 1.49618,
            ..Self::paper_standard()
        }
    }

    /// The SPSO-2011 coefficients: w = 1 / (2 ln 2) ~ 0.721, c1 = c2 =
    /// 0.5 + ln 2 ~ 1.193 (Zambrano-Bigiarini, Clerc & Rojas, "Standard
    /// Particle Swarm Optimisation 2011 at CEC-2013", IEEE CEC 2013).
    ///
    /// Simplified: only the coefficients are taken. This swarm keeps the
    /// global-best topology (SPSO-2011 uses an adaptive random topology with
    /// 3 informants), draws the random factors per dimension (SPSO-2011 samples
    /// a hypersphere around the centre of gravity, which makes it rotation
    /// invariant), and keeps the paper budget of 18 particles and 45
    /// iterations (SPSO-2011 suggests 40 particles).
    ///
    /// ```
    /// let s = swarm::Settings::spso2011();
    /// assert!((s.w_start - 0.7213).abs() < 1e-4 && (s.c1 - 1.1931).abs() < 1e-4);
    /// ```
    pub fn spso2011() -> Self {
        let ln2 = std::f64::consts::LN_2;
        let w = 1.0 / (2.0 * ln2);
        let c = 0.5 + ln2;
        Self {
            w_start: w,
            w_end: w,
            c1: c,
            c2: c,
            ..Self::paper_standard()
        }
    }

    /// Checks every setting, naming the first one out of range.
    ///
    /// ```
    /// let mut s = swarm::Settings::default();
    /// assert!(s.validate().is_ok());
    /// s.particles = 0;
    /// assert!(s.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), SwarmError> {
        fn bad(name: &'static str, value: f64, why: &'static str) -> Result<(), SwarmError> {
            Err(SwarmError::BadSetting { name, value, why })
        }
        if self.particles == 0 || self.particles > MAX_PARTICLES {
            return bad(
                "particles",
                self.particles as f64,
                "must be 1 to 64 (MAX_PARTICLES)",
            );
        }
        for (name, w) in [("w_start", self.w_start), ("w_end", self.w_end)] {
            if !(0.0..=1.0).contains(&w) {
                return bad(name, w, "must be in [0, 1]");
            }
        }
        for (name, c) in [("c1", self.c1), ("c2", self.c2)] {
            if !(c.is_finite() && c >= 0.0) {
                return bad(name, c, "must be finite and >= 0");
            }
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return bad("dt", self.dt, "must be finite and > 0");
        }
        if let Rule::Improved { m } = self.rule {
            if !(m.is_finite() && m > 0.0) {
                return bad("m", m, "must be finite and > 0");
            }
        }
        if let Some(t) = self.target_fitness {
            if t.is_nan() {
                return bad("target_fitness", t, "must not be NaN");
            }
        }
        if let Some(s) = self.stall {
            if !(s.tol.is_finite() && s.tol >= 0.0) {
                return bad("stall.tol", s.tol, "must be finite and >= 0");
            }
            if s.patience == 0 {
                return bad("stall.patience", 0.0, "must be at least 1");
            }
        }
        Ok(())
    }

    /// Spectral radius of the mean-square (second-moment) dynamics of one
    /// coordinate in stagnation (personal and global best fixed and equal,
    /// Poli 2009): below 1 the particles converge in mean square, above 1
    /// their spread grows without bound (only the box stops them). With
    /// inertia varying over the run, the larger of the two ends.
    ///
    /// At w = 0.9, c1 = c2 = 2 the standard rule gives about 1.29 (unstable:
    /// Poli's bound c1 + c2 < 24 (1 - w^2) / (7 - 5 w) is 1.82 there) and the
    /// improved rule about 0.78; neither the random inertia nor `m` alone is
    /// enough (1.15 and 1.11).
    ///
    /// ```
    /// let r = swarm::Settings::paper_improved().mean_square_radius();
    /// assert!((r - 0.7816).abs() < 1e-4);
    /// assert!(swarm::Settings::paper_standard().mean_square_radius() > 1.0);
    /// ```
    pub fn mean_square_radius(&self) -> f64 {
        self.mean_square_radius_at(self.w_start)
            .max(self.mean_square_radius_at(self.w_end))
    }

    fn mean_square_radius_at(&self, w: f64) -> f64 {
        // Per step: v' = a v - phi y, y' = y + m v', with y = x - p, a = r_v w
        // (improved) or w, phi = c1 r1 + c2 r2. Moments (E y^2, E y v, E v^2).
        let (m, ea, ea2) = match self.rule {
            Rule::Standard => (1.0, w, w * w),
            Rule::Improved { m } => (m, w / 2.0, w * w / 3.0),
        };
        let ep = (self.c1 + self.c2) / 2.0;
        let ep2 = (self.c1 * self.c1 + self.c2 * self.c2) / 12.0 + ep * ep;
        let mut p = [
            [
                1.0 - 2.0 * m * ep + m * m * ep2,
                2.0 * m * ea * (1.0 - m * ep),
                m * m * ea2,
            ],
            [-(ep - m * ep2), ea * (1.0 - m * ep) - m * ea * ep, m * ea2],
            [ep2, -2.0 * ea * ep, ea2],
        ];
        // rho = lim |M^k|^(1/k): square 50 times, renormalising, in logs.
        let mut log = 0.0;
        let mut k = 1.0;
        for _ in 0..50 {
            let norm = p.iter().flatten().fold(0.0f64, |a, &b| a.max(b.abs()));
            if norm == 0.0 || !norm.is_finite() {
                return if norm == 0.0 { 0.0 } else { f64::INFINITY };
            }
            log += norm.ln() / k;
            let q = p.map(|row| row.map(|x| x / norm));
            p = std::array::from_fn(|i| {
                std::array::from_fn(|j| (0..3).map(|l| q[i][l] * q[l][j]).sum())
            });
            k *= 2.0;
        }
        log.exp()
    }

    /// Inertia weight at iteration `k` (1-based) of `max_iterations`.
    #[inline(always)]
    fn inertia(&self, k: usize) -> f64 {
        if self.max_iterations <= 1 || self.w_start == self.w_end {
            return self.w_start;
        }
        let t = (k - 1) as f64 / (self.max_iterations - 1) as f64;
        self.w_start + (self.w_end - self.w_start) * t
    }
}

/// Stall detection over a patience window.
///
/// The run stops when, for `patience` consecutive iterations, the best fitness
/// has not dropped by at least `tol` below its value at the last iteration
/// that did (or at the start of the run).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stall {
    /// Minimum improvement that counts.
    pub tol: f64,
    /// Window length in iterations; 1 is the paper's literal rule (not recommended).
    pub patience: usize,
}

impl Stall {
    /// The paper's literal stop rule: stop as soon as the best fitness changed
    /// by less than `tol` since the previous iteration (`patience = 1`).
    ///
    /// Not recommended: the global best often does not move for one
    /// iteration, so this stops after about 3 iterations with a fitness far
    /// worse than the full budget reaches (measured on the paper's per-sample
    /// objective over 200 seeds: 2.98 iterations, median fitness 7,900x worse).
    ///
    /// ```
    /// assert_eq!(swarm::Stall::fitness_unchanged(1e-12).patience, 1);
    /// ```
    pub fn fitness_unchanged(tol: f64) -> Self {
        Self { tol, patience: 1 }
    }
}

/// Boundary handling, applied per coordinate after each position update.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Boundary {
    /// Clamp the position to the box and zero that velocity component (default).
    #[default]
    ClampZeroVelocity,
    /// Mirror the position back into the box and reverse that velocity
    /// component (a position still outside after one mirror is clamped).
    Reflect,
    /// Draw that coordinate anew, uniformly inside the box, and zero that
    /// velocity component.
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
    /// Its fitness (+inf if the objective never returned a number).
    pub best_fitness: f64,
    /// Iterations run (0 when the initial swarm already met the target).
    pub iterations: usize,
    /// Why it stopped.
    pub termination: Termination,
}

/// Called once per iteration, e.g. for convergence plots or progress.
/// Implemented for closures `FnMut(usize, f64, &[f64; D])`.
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

struct NoObserver;

impl<const D: usize> Observer<D> for NoObserver {
    #[inline(always)]
    fn observe(&mut self, _: usize, _: f64, _: &[f64; D]) {}
}

/// Per-dimension, per-particle storage.
type Soa<const D: usize> = [[f64; MAX_PARTICLES]; D];

/// A swarm: its particles, their bests and its random-number state. Keep it to
/// warm-start the next run on a changed objective.
#[derive(Clone)]
pub struct Swarm<const D: usize> {
    settings: Settings,
    bounds: Bounds<D>,
    n: usize,
    x: Soa<D>,
    v: Soa<D>,
    pbest: Soa<D>,
    pbest_fit: [f64; MAX_PARTICLES],
    fit: [f64; MAX_PARTICLES],
    gbest: [f64; D],
    gbest_fit: f64,
    rng: LaneRng,
    redraw_rng: Xoshiro256pp,
    /// Scratch for random numbers: r1, r2, r_v for every particle and dimension.
    rand: [[[f64; MAX_PARTICLES]; 3]; D],
}

impl<const D: usize> std::fmt::Debug for Swarm<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Swarm")
            .field("settings", &self.settings)
            .field("bounds", &self.bounds)
            .field("best_position", &self.gbest)
            .field("best_fitness", &self.gbest_fit)
            .finish_non_exhaustive()
    }
}

impl<const D: usize> Swarm<D> {
    /// A new swarm initialised by eq. 3-4 from `seed`.
    ///
    /// ```
    /// let b = swarm::Bounds::new([-1.0; 3], [1.0; 3])?;
    /// let s = swarm::Swarm::new(swarm::Settings::default(), b, 7)?;
    /// assert_eq!(s.particles(), 18);
    /// # Ok::<(), swarm::SwarmError>(())
    /// ```
    pub fn new(settings: Settings, bounds: Bounds<D>, seed: u64) -> Result<Self, SwarmError> {
        settings.validate()?;
        let mut sm = SplitMix64::new(seed);
        let mut swarm = Self {
            n: settings.particles,
            settings,
            bounds,
            x: [[0.0; MAX_PARTICLES]; D],
            v: [[0.0; MAX_PARTICLES]; D],
            pbest: [[0.0; MAX_PARTICLES]; D],
            pbest_fit: [f64::INFINITY; MAX_PARTICLES],
            fit: [f64::INFINITY; MAX_PARTICLES],
            gbest: [0.0; D],
            gbest_fit: f64::INFINITY,
            rng: LaneRng::from_splitmix(&mut sm),
            redraw_rng: Xoshiro256pp::from_splitmix(&mut sm),
            rand: [[[0.0; MAX_PARTICLES]; 3]; D],
        };
        swarm.reinitialize(seed);
        Ok(swarm)
    }

    /// Re-initialise positions and velocities (eq. 3-4) from a new seed.
    /// Personal and global bests are reset to the initial positions.
    ///
    /// ```
    /// let b = swarm::Bounds::new([-1.0; 2], [1.0; 2])?;
    /// let mut s = swarm::Swarm::new(swarm::Settings::default(), b, 7)?;
    /// let f = |x: &[f64; 2]| x[0] * x[0] + x[1] * x[1];
    /// let first = s.minimize(&f);
    /// s.reinitialize(7);
    /// assert_eq!(s.minimize(&f), first);
    /// # Ok::<(), swarm::SwarmError>(())
    /// ```
    pub fn reinitialize(&mut self, seed: u64) {
        let mut sm = SplitMix64::new(seed);
        self.rng = LaneRng::from_splitmix(&mut sm);
        self.redraw_rng = Xoshiro256pp::from_splitmix(&mut sm);
        let n = self.n;
        let dt = self.settings.dt;
        // eq. 3 and 4: positions then velocities, each a uniform point of the box.
        let rand = self.rand.as_flattened_mut().as_flattened_mut();
        let len = (2 * n * D).next_multiple_of(rng::LANES);
        self.rng.fill_portable(&mut rand[..len]);
        for d in 0..D {
            let (lo, hi) = (self.bounds.lo[d], self.bounds.hi[d]);
            let width = hi - lo;
            let ux = &rand[d * n..(d + 1) * n];
            let uv = &rand[(D + d) * n..(D + d + 1) * n];
            for p in 0..n {
                self.x[d][p] = (lo + ux[p] * width).min(hi);
                let v = lo + uv[p] * width;
                self.v[d][p] = v / dt;
                self.pbest[d][p] = self.x[d][p];
            }
        }
        self.pbest_fit = [f64::INFINITY; MAX_PARTICLES];
        self.gbest_fit = f64::INFINITY;
        self.gbest = std::array::from_fn(|d| self.x[d][0]);
    }

    /// Run on `objective`, continuing from the current state (a warm start when
    /// the swarm ran before: personal bests are re-evaluated on the new objective).
    ///
    /// ```
    /// let b = swarm::Bounds::new([-2.0; 2], [2.0; 2])?;
    /// let mut s = swarm::Swarm::new(swarm::Settings::default(), b, 1)?;
    /// let a = s.minimize(&|x: &[f64; 2]| (x[0] - 0.5).powi(2) + x[1] * x[1]);
    /// // The objective moves a little: continue from where the swarm is.
    /// let b = s.minimize(&|x: &[f64; 2]| (x[0] - 0.6).powi(2) + x[1] * x[1]);
    /// assert!(a.best_fitness < 1e-4 && b.best_fitness < 1e-4);
    /// # Ok::<(), swarm::SwarmError>(())
    /// ```
    pub fn minimize<O: Objective<D>>(&mut self, objective: &O) -> Outcome<D> {
        self.run(objective, &mut NoObserver)
    }

    /// As `minimize`, calling `observer` after every iteration.
    ///
    /// ```
    /// let b = swarm::Bounds::new([-2.0; 1], [2.0; 1])?;
    /// let mut s = swarm::Swarm::new(swarm::Settings::default(), b, 1)?;
    /// let mut trace = Vec::new();
    /// s.minimize_observed(&|x: &[f64; 1]| x[0].abs(), &mut |k, f, _: &[f64; 1]| trace.push((k, f)));
    /// assert_eq!(trace.len(), 45);
    /// assert!(trace.windows(2).all(|w| w[1].1 <= w[0].1));
    /// # Ok::<(), swarm::SwarmError>(())
    /// ```
    pub fn minimize_observed<O: Objective<D>, B: Observer<D>>(
        &mut self,
        objective: &O,
        observer: &mut B,
    ) -> Outcome<D> {
        self.run(objective, observer)
    }

    /// Change the settings of an existing swarm, keeping its particles (e.g. a
    /// long first run, then short per-sample warm starts). The particle count
    /// cannot change.
    ///
    /// ```
    /// let b = swarm::Bounds::new([-2.0; 2], [2.0; 2])?;
    /// let mut s = swarm::Swarm::new(swarm::Settings::default(), b, 1)?;
    /// s.set_settings(swarm::Settings { max_iterations: 5, ..swarm::Settings::default() })?;
    /// assert!(s.set_settings(swarm::Settings { particles: 10, ..swarm::Settings::default() }).is_err());
    /// # Ok::<(), swarm::SwarmError>(())
    /// ```
    pub fn set_settings(&mut self, settings: Settings) -> Result<(), SwarmError> {
        settings.validate()?;
        if settings.particles != self.n {
            return Err(SwarmError::BadSetting {
                name: "particles",
                value: settings.particles as f64,
                why: "cannot change on an existing swarm: build a new one",
            });
        }
        self.settings = settings;
        Ok(())
    }

    /// Draw every velocity component anew, uniformly in `±scale * (hi - lo)`
    /// of its dimension, keeping positions and bests. A converged swarm has
    /// collapsed to a point with zero velocity and cannot follow a changed
    /// objective; this gives a warm start room to move again.
    ///
    /// ```
    /// let b = swarm::Bounds::new([-2.0; 2], [2.0; 2])?;
    /// let mut s = swarm::Swarm::new(swarm::Settings::default(), b, 1)?;
    /// s.minimize(&|x: &[f64; 2]| x[0] * x[0] + x[1] * x[1]);
    /// s.redraw_velocities(0.01)?;
    /// assert!(s.velocity_rms() > 1e-3 && s.velocity_rms() < 0.04);
    /// # Ok::<(), swarm::SwarmError>(())
    /// ```
    pub fn redraw_velocities(&mut self, scale: f64) -> Result<(), SwarmError> {
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(SwarmError::BadSetting {
                name: "scale",
                value: scale,
                why: "must be finite and >= 0",
            });
        }
        let n = self.n;
        let rand = self.rand.as_flattened_mut().as_flattened_mut();
        self.rng
            .fill_portable(&mut rand[..(n * D).next_multiple_of(rng::LANES)]);
        for d in 0..D {
            let half = scale * (self.bounds.hi[d] - self.bounds.lo[d]);
            for p in 0..n {
                self.v[d][p] = half * (2.0 * rand[d * n + p] - 1.0);
            }
        }
        Ok(())
    }

    /// Number of particles.
    pub fn particles(&self) -> usize {
        self.n
    }
    /// The settings in force.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }
    /// The search box.
    pub fn bounds(&self) -> &Bounds<D> {
        &self.bounds
    }
    /// Current position of particle `i` (panics if `i >= particles()`).
    pub fn position(&self, i: usize) -> [f64; D] {
        assert!(i < self.n, "particle {i} out of {}", self.n);
        std::array::from_fn(|d| self.x[d][i])
    }
    /// Current velocity of particle `i` (panics if `i >= particles()`).
    pub fn velocity(&self, i: usize) -> [f64; D] {
        assert!(i < self.n, "particle {i} out of {}", self.n);
        std::array::from_fn(|d| self.v[d][i])
    }
    /// Root mean square of all velocity components (a diagnostic of stability).
    pub fn velocity_rms(&self) -> f64 {
        let sum: f64 = (0..D)
            .map(|d| self.v[d][..self.n].iter().map(|v| v * v).sum::<f64>())
            .sum();
        (sum / (self.n * D) as f64).sqrt()
    }
    /// Best position and fitness found so far (+inf before the first run).
    pub fn best(&self) -> ([f64; D], f64) {
        (self.gbest, self.gbest_fit)
    }

    /// Put particle `index` at `position` with `velocity`, e.g. to seed the
    /// swarm with a known good guess (it becomes that particle's personal best
    /// too, evaluated at the next run). The position must lie in the box.
    ///
    /// ```
    /// let b = swarm::Bounds::new([-2.0; 2], [2.0; 2])?;
    /// let mut s = swarm::Swarm::new(swarm::Settings::default(), b, 1)?;
    /// s.place(0, [0.5, 0.5], [0.0, 0.0])?;
    /// assert!(s.place(0, [3.0, 0.5], [0.0, 0.0]).is_err());
    /// # Ok::<(), swarm::SwarmError>(())
    /// ```
    pub fn place(
        &mut self,
        index: usize,
        position: [f64; D],
        velocity: [f64; D],
    ) -> Result<(), SwarmError> {
        if index >= self.n {
            return Err(SwarmError::BadParticle {
                index,
                particles: self.n,
            });
        }
        for d in 0..D {
            let (lo, hi) = (self.bounds.lo[d], self.bounds.hi[d]);
            if !(position[d] >= lo && position[d] <= hi) {
                return Err(SwarmError::BadSetting {
                    name: "position",
                    value: position[d],
                    why: "must lie inside the bounds",
                });
            }
            if !velocity[d].is_finite() {
                return Err(SwarmError::BadSetting {
                    name: "velocity",
                    value: velocity[d],
                    why: "must be finite",
                });
            }
        }
        for d in 0..D {
            self.x[d][index] = position[d];
            self.pbest[d][index] = position[d];
            self.v[d][index] = velocity[d];
        }
        Ok(())
    }

    /// Runs the same code compiled for the best SIMD extension the CPU has
    /// (detected at run time). The arithmetic is the same IEEE operations in
    /// the same order on every path (no fused multiply-add, no reassociation),
    /// so the bits do not depend on the path taken.
    #[allow(unsafe_code)]
    fn run<O: Objective<D>, B: Observer<D>>(
        &mut self,
        objective: &O,
        observer: &mut B,
    ) -> Outcome<D> {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512dq")
            {
                // SAFETY: the CPU supports AVX-512F and DQ, checked just above.
                return unsafe { self.run_avx512(objective, observer) };
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                return unsafe { self.run_avx2(objective, observer) };
            }
        }
        self.run_portable(objective, observer)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq")]
    fn run_avx512<O: Objective<D>, B: Observer<D>>(
        &mut self,
        objective: &O,
        observer: &mut B,
    ) -> Outcome<D> {
        self.run_generic::<O, B, { rng::path::AVX512DQ }>(objective, observer)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn run_avx2<O: Objective<D>, B: Observer<D>>(
        &mut self,
        objective: &O,
        observer: &mut B,
    ) -> Outcome<D> {
        self.run_generic::<O, B, { rng::path::AVX2 }>(objective, observer)
    }

    #[inline(always)]
    fn run_portable<O: Objective<D>, B: Observer<D>>(
        &mut self,
        objective: &O,
        observer: &mut B,
    ) -> Outcome<D> {
        self.run_generic::<O, B, { rng::path::PORTABLE }>(objective, observer)
    }

    /// The run; `PATH` names the caller for `LaneRng::fill_unit` (same values
    /// on every path).
    #[inline(always)]
    fn run_generic<O: Objective<D>, B: Observer<D>, const PATH: u8>(
        &mut self,
        objective: &O,
        observer: &mut B,
    ) -> Outcome<D> {
        let n = self.n;
        // Personal bests on the (possibly new) objective.
        objective.eval_batch(
            Batch {
                coords: &self.pbest,
                len: n,
            },
            &mut self.pbest_fit[..n],
        );
        for f in &mut self.pbest_fit[..n] {
            if f.is_nan() {
                *f = f64::INFINITY;
            }
        }
        self.update_global();
        let target = self.settings.target_fitness;
        let stall = self.settings.stall;
        let reached = |f: f64| target.is_some_and(|t| f <= t);
        let done = |swarm: &Self, iterations, termination| Outcome {
            best_position: swarm.gbest,
            best_fitness: swarm.gbest_fit,
            iterations,
            termination,
        };
        if reached(self.gbest_fit) {
            return done(self, 0, Termination::TargetReached);
        }
        let mut reference = self.gbest_fit;
        let mut since = 0;
        for k in 1..=self.settings.max_iterations {
            self.step::<PATH>(self.settings.inertia(k));
            objective.eval_batch(
                Batch {
                    coords: &self.x,
                    len: n,
                },
                &mut self.fit[..n],
            );
            self.update_personal();
            self.update_global();
            observer.observe(k, self.gbest_fit, &self.gbest);
            if reached(self.gbest_fit) {
                return done(self, k, Termination::TargetReached);
            }
            if let Some(s) = stall {
                // An improvement must be real (`<`) and at least `tol`; infinite
                // values never count (inf - inf is NaN).
                if reference - self.gbest_fit >= s.tol && self.gbest_fit < reference {
                    reference = self.gbest_fit;
                    since = 0;
                } else {
                    since += 1;
                    if since >= s.patience {
                        return done(self, k, Termination::Stalled);
                    }
                }
            }
        }
        done(
            self,
            self.settings.max_iterations,
            Termination::MaxIterations,
        )
    }

    /// Velocity and position update (eq. 5-6 or 7-8) and the boundary rule.
    #[inline(always)]
    fn step<const PATH: u8>(&mut self, w: f64) {
        let n = self.n;
        let s = &self.settings;
        // Folding 1/dt into the coefficients is exact for the paper's dt = 1.
        let (c1, c2) = (s.c1 / s.dt, s.c2 / s.dt);
        let (improved, step) = match s.rule {
            Rule::Standard => (false, s.dt),
            Rule::Improved { m } => (true, m * s.dt),
        };
        let draws = if improved { 3 } else { 2 };
        let rand = self.rand.as_flattened_mut().as_flattened_mut();
        let len = (draws * n * D).next_multiple_of(rng::LANES);
        // SAFETY: `PATH` names a SIMD path only inside `run_avx2` and
        // `run_avx512`, which `run` enters after detecting their features.
        #[allow(unsafe_code)]
        unsafe {
            self.rng.fill_unit::<PATH>(&mut rand[..len])
        };
        let rand = &*rand;
        // Vector loops run over whole chunks of PAD particles; the padding
        // particles (n..np) compute on leftovers and never feed back: they are
        // not evaluated, not in the global best, and draw no random numbers.
        let np = n.next_multiple_of(PAD);
        for d in 0..D {
            let r1 = &rand[d * n..d * n + np];
            let r2 = &rand[(D + d) * n..(D + d) * n + np];
            let rv = if improved {
                &rand[(2 * D + d) * n..(2 * D + d) * n + np]
            } else {
                r1
            };
            let x = &mut self.x[d][..np];
            let v = &mut self.v[d][..np];
            let pb = &self.pbest[d][..np];
            let k = Coefficients {
                w,
                c1,
                c2,
                step,
                g: self.gbest[d],
            };
            let (lo, hi) = (self.bounds.lo[d], self.bounds.hi[d]);
            match (improved, s.boundary) {
                (true, Boundary::ClampZeroVelocity) => {
                    update::<true, CLAMP>(x, v, pb, r1, r2, rv, k, lo, hi)
                }
                (false, Boundary::ClampZeroVelocity) => {
                    update::<false, CLAMP>(x, v, pb, r1, r2, rv, k, lo, hi)
                }
                (true, Boundary::Reflect) => {
                    update::<true, REFLECT>(x, v, pb, r1, r2, rv, k, lo, hi)
                }
                (false, Boundary::Reflect) => {
                    update::<false, REFLECT>(x, v, pb, r1, r2, rv, k, lo, hi)
                }
                (true, Boundary::Redraw) => update::<true, NONE>(x, v, pb, r1, r2, rv, k, lo, hi),
                (false, Boundary::Redraw) => update::<false, NONE>(x, v, pb, r1, r2, rv, k, lo, hi),
            }
            if s.boundary == Boundary::Redraw {
                for p in 0..n {
                    let xp = x[p];
                    if !(xp >= lo && xp <= hi) {
                        x[p] = (lo + self.redraw_rng.next_f64() * (hi - lo)).min(hi);
                        v[p] = 0.0;
                    }
                }
                for p in n..np {
                    (x[p], v[p]) = clamp(x[p], v[p], lo, hi);
                }
            }
        }
    }

    /// A particle whose new fitness is below its personal best (`<`: NaN never
    /// improves) takes its position as the new personal best. Whole chunks of
    /// [`PAD`] lanes with the comparison redone per dimension, so every loop is
    /// a vector compare and blend (padding lanes keep +inf fitness: never better).
    #[inline(always)]
    fn update_personal(&mut self) {
        const L: usize = PAD;
        let np = self.n.next_multiple_of(L);
        let fit = &self.fit[..np];
        let pf = &mut self.pbest_fit[..np];
        for d in 0..D {
            let chunks = self.pbest[d][..np]
                .chunks_exact_mut(L)
                .zip(self.x[d][..np].chunks_exact(L))
                .zip(fit.chunks_exact(L).zip(pf.chunks_exact(L)));
            for ((pb, x), (f, old)) in chunks {
                for l in 0..L {
                    // A bit-mask blend: written as `if` LLVM turns it into a
                    // select of addresses and a scalar load per lane.
                    let take = u64::from(f[l] < old[l]).wrapping_neg();
                    pb[l] = f64::from_bits((x[l].to_bits() & take) | (pb[l].to_bits() & !take));
                }
            }
        }
        for (old, f) in pf.chunks_exact_mut(L).zip(fit.chunks_exact(L)) {
            for l in 0..L {
                old[l] = if f[l] < old[l] { f[l] } else { old[l] };
            }
        }
    }

    /// The first particle with the lowest personal best becomes the global best.
    #[inline(always)]
    fn update_global(&mut self) {
        let mut best = 0;
        for p in 1..self.n {
            if self.pbest_fit[p] < self.pbest_fit[best] {
                best = p;
            }
        }
        self.gbest_fit = self.pbest_fit[best];
        self.gbest = std::array::from_fn(|d| self.pbest[d][best]);
    }
}

/// Scalars of one dimension's update.
#[derive(Clone, Copy)]
struct Coefficients {
    w: f64,
    c1: f64,
    c2: f64,
    step: f64,
    g: f64,
}

const NONE: u8 = 0;
const CLAMP: u8 = 1;
const REFLECT: u8 = 2;

/// Eq. 5-6 (`IMPROVED = false`) or 7-8 on one dimension of every particle,
/// fused with the clamp or reflect boundary rule.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn update<const IMPROVED: bool, const BOUNDARY: u8>(
    x: &mut [f64],
    v: &mut [f64],
    pb: &[f64],
    r1: &[f64],
    r2: &[f64],
    rv: &[f64],
    k: Coefficients,
    lo: f64,
    hi: f64,
) {
    let n = x.len();
    let (v, pb, r1, r2, rv) = (&mut v[..n], &pb[..n], &r1[..n], &r2[..n], &rv[..n]);
    for p in 0..n {
        let inertia = if IMPROVED { rv[p] * k.w } else { k.w };
        let vn = inertia * v[p] + k.c1 * r1[p] * (pb[p] - x[p]) + k.c2 * r2[p] * (k.g - x[p]);
        let xn = x[p] + k.step * vn;
        (x[p], v[p]) = match BOUNDARY {
            CLAMP => clamp(xn, vn, lo, hi),
            REFLECT => reflect(xn, vn, lo, hi),
            _ => (xn, vn),
        };
    }
}

/// Clamp to the box and zero the velocity component if outside (NaN goes to `lo`).
#[inline(always)]
fn clamp(x: f64, v: f64, lo: f64, hi: f64) -> (f64, f64) {
    let inside = x >= lo && x <= hi;
    let c = if x >= lo {
        if x <= hi {
            x
        } else {
            hi
        }
    } else {
        lo
    };
    (c, if inside { v } else { 0.0 })
}

/// Mirror once at the wall crossed and reverse the velocity component; clamp
/// what is still outside.
#[inline(always)]
fn reflect(x: f64, v: f64, lo: f64, hi: f64) -> (f64, f64) {
    let below = x < lo || x.is_nan();
    let above = x > hi;
    let r = if below {
        lo + (lo - x)
    } else if above {
        hi - (x - hi)
    } else {
        x
    };
    let c = if r >= lo {
        if r <= hi {
            r
        } else {
            hi
        }
    } else {
        lo
    };
    (c, if below || above { -v } else { v })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every SIMD path this CPU has gives the same bits as the portable one.
    #[test]
    #[allow(unsafe_code)]
    fn simd_paths_match_portable_path() {
        let f = |x: &[f64; 5]| {
            x.iter().map(|v| (v - 0.2).abs().sqrt()).sum::<f64>() / (1.0 + x[0] * x[0])
        };
        type Path = fn(&mut Swarm<5>, &dyn Fn(&[f64; 5]) -> f64) -> Outcome<5>;
        let mut paths: Vec<(&str, Path)> = vec![("dispatched", |s, f| s.minimize(&f))];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 checked just above.
                paths.push(("avx2", |s, f| unsafe { s.run_avx2(&f, &mut NoObserver) }));
            }
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512dq")
            {
                // SAFETY: AVX-512F and DQ checked just above.
                paths.push(("avx512", |s, f| unsafe {
                    s.run_avx512(&f, &mut NoObserver)
                }));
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
                let ob = b.run_portable(&f, &mut NoObserver);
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
