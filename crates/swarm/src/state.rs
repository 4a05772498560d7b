//! The swarm itself: particles, velocities, personal and global bests and the
//! random-number state, in structure-of-arrays form on the stack; made and
//! re-seeded by eq. 3-4, inspected and placed, and the iteration loop that
//! [`crate::dispatch`] compiles once per CPU path.

use crate::dispatch::{self, Path};
use crate::kernel::{self, Coefficients};
use crate::observer::{NoObserver, Observer, Outcome, Termination};
use crate::problem::{Batch, Objective};
use crate::rng::{self, LaneRng, SplitMix64, Xoshiro256pp};
use crate::settings::{Boundary, Bounds, Settings, SwarmError};

/// The largest swarm a [`Swarm`] holds (fixed-size storage, no heap).
pub const MAX_PARTICLES: usize = 64;

/// Vector loops over particles run in whole chunks of this many (padding
/// lanes compute but never feed back); 8 f64 fill one AVX-512 register.
const PAD: usize = 8;

/// Per-dimension, per-particle storage.
type Soa<const D: usize> = [[f64; MAX_PARTICLES]; D];

/// A swarm: its particles, their bests and its random-number state. Keep it to
/// warm-start the next run on a changed objective.
///
/// ```
/// use swarm::{Bounds, Settings, Swarm};
///
/// let mut s = Swarm::new(Settings::default(), Bounds::new([-1.0; 2], [1.0; 2])?, 8)?;
/// let out = s.minimize(&|x: &[f64; 2]| (x[0] - 0.3).powi(2) + x[1] * x[1]);
/// assert_eq!(s.best(), (out.best_position, out.best_fitness));
/// // The particles stay in the box, gathered near the best.
/// for i in 0..s.particles() {
///     assert!(s.bounds().contains(&s.position(i)));
/// }
/// assert!(s.velocity_rms() < 0.1);
/// # Ok::<(), swarm::SwarmError>(())
/// ```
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
            let (lo, hi) = (self.bounds.lo()[d], self.bounds.hi()[d]);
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
        dispatch::run(self, objective, &mut NoObserver)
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
        dispatch::run(self, objective, observer)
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
            let half = scale * (self.bounds.hi()[d] - self.bounds.lo()[d]);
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
            let (lo, hi) = (self.bounds.lo()[d], self.bounds.hi()[d]);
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

    /// The run, on the CPU path `path` (which fills the random numbers: the
    /// same values on every path). Always inlined, so that a path's
    /// `#[target_feature]` function compiles the whole loop for its features.
    #[inline(always)]
    pub(crate) fn run_generic<P: Path, O: Objective<D>, B: Observer<D>>(
        &mut self,
        path: P,
        objective: &O,
        observer: &mut B,
    ) -> Outcome<D> {
        let n = self.n;
        // Personal bests on the (possibly new) objective.
        objective.eval_batch(Batch::new(&self.pbest, n), &mut self.pbest_fit[..n]);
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
            self.step(path, self.settings.inertia(k));
            objective.eval_batch(Batch::new(&self.x, n), &mut self.fit[..n]);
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

    /// One iteration's move: the random numbers on `path`, then the update
    /// (eq. 5-6 or 7-8) and the boundary rule, one dimension at a time.
    #[inline(always)]
    fn step<P: Path>(&mut self, path: P, w: f64) {
        let n = self.n;
        let k = Coefficients::new(&self.settings, w);
        let draws = k.draws();
        let rand = self.rand.as_flattened_mut().as_flattened_mut();
        let len = (draws * n * D).next_multiple_of(rng::LANES);
        path.fill_unit(&mut self.rng, &mut rand[..len]);
        let rand = &*rand;
        // Vector loops run over whole chunks of PAD particles; the padding
        // particles (n..np) compute on leftovers and never feed back: they are
        // not evaluated, not in the global best, and draw no random numbers.
        let np = n.next_multiple_of(PAD);
        for d in 0..D {
            let r1 = &rand[d * n..d * n + np];
            let r2 = &rand[(D + d) * n..(D + d) * n + np];
            let rv = if draws == 3 {
                &rand[(2 * D + d) * n..(2 * D + d) * n + np]
            } else {
                r1
            };
            let x = &mut self.x[d][..np];
            let v = &mut self.v[d][..np];
            let pb = &self.pbest[d][..np];
            let bounds = (self.bounds.lo()[d], self.bounds.hi()[d]);
            k.update(x, v, pb, self.gbest[d], [r1, r2, rv], bounds);
            if self.settings.boundary == Boundary::Redraw {
                kernel::redraw(x, v, n, bounds, &mut self.redraw_rng);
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
