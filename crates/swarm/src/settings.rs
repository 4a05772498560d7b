//! What a run is set up with: the search box ([`Bounds`]), the update rule
//! and its coefficients ([`Settings`], with the paper's presets and those it
//! is compared with), the boundary rule and the stopping rules. Bounds are
//! checked when made, settings when a swarm takes them ([`Settings::validate`]),
//! so a running swarm never sees an invalid value.

use crate::MAX_PARTICLES;

/// Errors from invalid settings or bounds. Each names what to fix and the
/// allowed range.
///
/// ```
/// let s = swarm::Settings { c1: -1.0, ..swarm::Settings::default() };
/// let err = s.validate().unwrap_err();
/// assert_eq!(err.to_string(), "setting c1 = -1 is invalid: must be finite and >= 0");
/// ```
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
///
/// ```
/// use swarm::{Rule, Settings};
///
/// // The improved rule with a weaker inertial control than the paper's 0.74.
/// let s = Settings { rule: Rule::Improved { m: 0.5 }, ..Settings::default() };
/// assert!(s.validate().is_ok());
/// ```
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

/// PSO settings; `Settings::default()` is the paper's improved PSO. The
/// fields are open: start from a preset and change what differs; the swarm
/// validates them when it takes them.
///
/// ```
/// use swarm::{Bounds, Settings, Swarm};
///
/// let settings = Settings { particles: 30, max_iterations: 100, ..Settings::paper_improved() };
/// let bounds = Bounds::new([-1.0; 3], [1.0; 3])?;
/// assert_eq!(Swarm::new(settings, bounds, 5)?.particles(), 30);
/// let too_many = Settings { particles: 65, ..Settings::default() };
/// assert!(Swarm::new(too_many, bounds, 5).is_err());
/// # Ok::<(), swarm::SwarmError>(())
/// ```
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
    pub(crate) fn inertia(&self, k: usize) -> f64 {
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
///
/// ```
/// use swarm::{Bounds, Settings, Stall, Swarm, Termination};
///
/// let stall = Some(Stall { tol: 1e-9, patience: 10 });
/// let settings = Settings { max_iterations: 10_000, stall, ..Settings::default() };
/// let mut s = Swarm::new(settings, Bounds::new([-1.0; 2], [1.0; 2])?, 2)?;
/// let out = s.minimize(&|x: &[f64; 2]| x[0] * x[0] + x[1] * x[1]);
/// assert_eq!(out.termination, Termination::Stalled);
/// assert!(out.iterations < 10_000);
/// # Ok::<(), swarm::SwarmError>(())
/// ```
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
///
/// ```
/// use swarm::{Boundary, Bounds, Settings, Swarm};
///
/// let settings = Settings { boundary: Boundary::Reflect, ..Settings::paper_standard() };
/// let mut s = Swarm::new(settings, Bounds::new([0.0; 2], [1.0; 2])?, 4)?;
/// s.minimize(&|x: &[f64; 2]| -x[0] - x[1]);
/// assert!((0..s.particles()).all(|i| s.bounds().contains(&s.position(i))));
/// # Ok::<(), swarm::SwarmError>(())
/// ```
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
