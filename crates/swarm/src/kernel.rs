//! The velocity and position update of one iteration: the paper's standard
//! rule (eq. 5-6) and improved rule (eq. 7-8), fused with the clamp or
//! reflect boundary rule. Each call updates one dimension of every particle
//! (a slice of the structure of arrays), so the loop vectorises; the rule and
//! the boundary are constants inside it.

use crate::rng::Xoshiro256pp;
use crate::settings::{Boundary, Rule, Settings};

/// The scalars of one iteration's update, the same for every dimension.
#[derive(Clone, Copy)]
pub(crate) struct Coefficients {
    improved: bool,
    boundary: Boundary,
    w: f64,
    c1: f64,
    c2: f64,
    step: f64,
}

impl Coefficients {
    /// The update of `settings` at inertia weight `w`.
    #[inline(always)]
    pub(crate) fn new(settings: &Settings, w: f64) -> Self {
        let dt = settings.dt;
        // Folding 1/dt into the coefficients is exact for the paper's dt = 1.
        let (c1, c2) = (settings.c1 / dt, settings.c2 / dt);
        let (improved, step) = match settings.rule {
            Rule::Standard => (false, dt),
            Rule::Improved { m } => (true, m * dt),
        };
        Self {
            improved,
            boundary: settings.boundary,
            w,
            c1,
            c2,
            step,
        }
    }

    /// Uniforms drawn per particle and dimension: r1 and r2, and r_v for the
    /// improved rule.
    #[inline(always)]
    pub(crate) fn draws(&self) -> usize {
        if self.improved {
            3
        } else {
            2
        }
    }

    /// Updates position `x` and velocity `v` of one dimension of every
    /// particle from its personal best `pb`, the global best `g` of that
    /// dimension and the uniforms `[r1, r2, r_v]` (the standard rule ignores
    /// r_v), then applies the clamp or reflect rule of the box `[lo, hi]`.
    /// The redraw rule is not fused: [`redraw`] runs after this.
    #[inline(always)]
    pub(crate) fn update(
        &self,
        x: &mut [f64],
        v: &mut [f64],
        pb: &[f64],
        g: f64,
        [r1, r2, rv]: [&[f64]; 3],
        (lo, hi): (f64, f64),
    ) {
        let k = *self;
        match (self.improved, self.boundary) {
            (true, Boundary::ClampZeroVelocity) => {
                update::<true, CLAMP>(x, v, pb, r1, r2, rv, k, g, lo, hi)
            }
            (false, Boundary::ClampZeroVelocity) => {
                update::<false, CLAMP>(x, v, pb, r1, r2, rv, k, g, lo, hi)
            }
            (true, Boundary::Reflect) => {
                update::<true, REFLECT>(x, v, pb, r1, r2, rv, k, g, lo, hi)
            }
            (false, Boundary::Reflect) => {
                update::<false, REFLECT>(x, v, pb, r1, r2, rv, k, g, lo, hi)
            }
            (true, Boundary::Redraw) => update::<true, NONE>(x, v, pb, r1, r2, rv, k, g, lo, hi),
            (false, Boundary::Redraw) => update::<false, NONE>(x, v, pb, r1, r2, rv, k, g, lo, hi),
        }
    }
}

/// The redraw rule, after [`Coefficients::update`]: each of the first `n`
/// coordinates outside `[lo, hi]` is drawn anew, uniformly inside, and its
/// velocity zeroed. The draws come from a generator of their own, since how
/// many there are depends on the positions. The padding lanes from `n` to
/// `x.len()` are clamped instead: they draw nothing.
#[inline(always)]
pub(crate) fn redraw(
    x: &mut [f64],
    v: &mut [f64],
    n: usize,
    (lo, hi): (f64, f64),
    rng: &mut Xoshiro256pp,
) {
    let np = x.len();
    let v = &mut v[..np];
    for p in 0..n {
        let xp = x[p];
        if !(xp >= lo && xp <= hi) {
            x[p] = (lo + rng.next_f64() * (hi - lo)).min(hi);
            v[p] = 0.0;
        }
    }
    for p in n..np {
        (x[p], v[p]) = clamp(x[p], v[p], lo, hi);
    }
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
    g: f64,
    lo: f64,
    hi: f64,
) {
    let n = x.len();
    let (v, pb, r1, r2, rv) = (&mut v[..n], &pb[..n], &r1[..n], &r2[..n], &rv[..n]);
    for p in 0..n {
        let inertia = if IMPROVED { rv[p] * k.w } else { k.w };
        let vn = inertia * v[p] + k.c1 * r1[p] * (pb[p] - x[p]) + k.c2 * r2[p] * (g - x[p]);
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
