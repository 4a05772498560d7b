//! Online magnetometer calibration, one sample at a time, for a vehicle or
//! a device: `push(sample) -> calibrated row`. No allocation, constant
//! memory (the whole state is [`Live`], a few kilobytes), `no_std` without an
//! allocator (only `core`, `libm` and `magtypes::mat3`), causal: a row's output uses that row
//! and earlier ones only.
//!
//! # The estimator
//! An extended Kalman filter on the parameters of `m_cal = W (m - b)` (the
//! hard iron `b`; `W` diagonal or symmetric, [`Model`]; optionally a small
//! correction of the sensor-to-vehicle mounting), each a random walk, so that
//! old rows are forgotten at a known rate ([`Config::bias_walk`]). Each row
//! is one to three scalar updates in O(n^2) (n <= [`MAX_PARAMS`]); a
//! parameter that is held is a *consider* parameter (Schmidt-Kalman): it is
//! not changed, but its covariance with the others is kept right.
//!
//! # References, and which parameters learn when
//! - **Vector** (3 equations): moving straight (speed above
//!   [`Config::min_speed_mps`], course rate below
//!   [`Config::max_course_rate_dps`]) with gravity and the model's field
//!   vector, the heading is the GPS course, so the model's NED vector turned
//!   into the vehicle frame must equal `R W (m - b)`. The hard iron is
//!   observable from this alone, even on a straight road.
//! - **Magnitude** `|W (m - b)| = F`, and **dip** (the angle between the
//!   field and gravity equals the model's inclination) on quasi-static rows:
//!   where there is no vector (stopped, turning, in a tunnel). They inform
//!   only the hard iron along the field, which the filter's covariance
//!   accounts for.
//! - The hard iron learns from every accepted row. The soft iron (and the
//!   mounting, with the vector only) learns only while the field has been
//!   seen from enough directions lately ([`Config::min_excitation`]: the
//!   spread of the horizontal field direction over [`Config::excitation_tau_s`]);
//!   on a long straight road it is held ([`FLAG_SOFT_IRON`] says which rows
//!   taught it).
//!
//! # Transient against persistent
//! A row whose innovation exceeds [`Config::gate_k`] predicted sigmas (the
//! vector's three together: [`Config::gate_vector_k`]) is
//! *disturbed*: flagged, not learned from, and so are the rows within
//! [`Config::disturbed_hold_s`] of it ([`FLAG_HELD`]). A run of disturbed rows that
//! ends within [`Config::jump_confirm_s`] (a passing truck, a tunnel's
//! cables) is a transient. A run that lasts [`Config::jump_confirm_s`] with
//! the vector reference and whose sensor-frame residual is the same vector
//! throughout (within [`Config::jump_consistency`] of its size: a world-
//! fixed disturbance turns with the vehicle, a hard-iron change does not)
//! is a **jump**: the hard iron is moved by the residual, its uncertainty is
//! widened ([`Config::jump_sigma`]) and it re-converges. Without the vector
//! (magnitude and dip only), a jump is declared only after
//! [`Config::jump_magnitude_only_s`] of disturbed rows, longer than a
//! tunnel, and then with the hard iron widened to a cold start.
//!
//! # `f64` or `f32`
//! One filter, generic over its number type [`Real`]: [`Live`] is
//! `Live<f64>`, and `Live<f32>` is the single-precision path for a
//! Cortex-M4F, whose FPU does f32 only (f64 runs there in software). Build
//! it from the same settings, `Live::<f32>::new(Config::new(model).cast())`,
//! and cast `f64` rows (the field model's vector) with [`Input::cast`]. The
//! `f64` path is the arithmetic it was before the filter was generic, to the
//! bit. Two things the `f32` path does that `f64` does not
//! ([`Real::SYMMETRIZE`], [`Real::tidy_rotation`]): it keeps each covariance
//! symmetric (without, its rounding made the phone's gravity filter
//! indefinite on seed 2: the heading 25 deg RMS), and it brings the learnt
//! mounting back to a rotation after each update (its `R R^T - I` had
//! reached 1.1e-4 over 60,000 rows). Its error against the `f64` path,
//! streamed through the same engine (`cargo test --release -p engine --test
//! live -- --nocapture the_f32`, seeds 1-5, heading after 120 s outside the
//! distorted sections):
//!
//! | | route (vehicle) | phone (mount learnt) |
//! |---|---|---|
//! | heading, the two paths apart, deg RMS | 0.006-0.024 (0.99 at most on a row) | 0.003-0.11 (0.71 at most) |
//! | heading against the truth, f32 (f64) | 1.69-1.83 (1.69-1.83) | 2.71-2.93 (2.71-2.92) |
//! | final hard iron apart, fraction of F | 1.2e-5 to 4.3e-5 | 1.7e-5 to 2.1e-3 |
//! | final `W` apart, largest entry | 1.2e-5 to 5.1e-5 | 7e-6 to 6.2e-4 |
//! | final mounting apart, deg | 0.002-0.004 | 0.003-0.06 |
//! | 0.1 G jumps along x, y, (1,1,1)/sqrt 3 (seed 1) | declared after 2.00 s, as f64; heading after 1.61, as f64 | 2.00 s, as f64; heading after 3.09, as f64 |
//!
//! The phone's seed 1 is the widest in RMS (its final hard iron too), seed
//! 3 on a row; each path as far from the truth. Times are `f32`
//! too: give seconds since the start (at 2^14 s, 4.6 hours, a 50 Hz row's
//! `dt` is rounded to 2 %; restart the estimator from [`Live::bias`] and
//! its siblings before that).
//!
//! # Cost on a device
//! - **RAM**: the whole state is one [`Live`], 2,944 bytes in `f64` and
//!   1,488 in `f32` on `thumbv7em-none-eabihf` (2,952 and 1,504 on
//!   x86-64, which a test keeps): the 12 x 12 covariance is 1,152 (576) of
//!   them. No heap, no allocator. On a linked firmware (`firmware/`, its
//!   README: the estimator and the field model at each fix, LTO,
//!   `opt-level = "s"`), `.data` and `.bss` are empty and the deepest
//!   stack from the entry is 7.6 kB in `f64`, 4.0 kB in `f32`, the state
//!   included (the estimator alone: 7.1 and 3.5 kB; `python3
//!   firmware/stack.py` reads it off the ELF's prologues and calls).
//! - **Flash**, the same firmware (`llvm-size -A`): 48.4 kB in `f64`
//!   (`.text` 41.9, `.rodata` 6.5: WMM2025's coefficients and the Legendre
//!   table), 41.5 kB in `f32`; the estimator alone 38.5 and 26.0 kB; with
//!   IGRF-14 (1900-2030) in place of WMM2025, 132.7 and 125.8 kB. The rows
//!   and the configuration come through `black_box`, so that every model
//!   and path stays in: an upper bound for one configuration. At
//!   `opt-level = 3`, 85.8 and 57.2 kB.
//! - **Operations per row**, counted from the code, [`Model::Sym`] (9
//!   parameters) on a vector-reference row, everything learning: about
//!   2,800 additions and multiplications (the gate's and the three
//!   updates' `P h` and `P` downdates are 1,700 of them: O(n^2) each; the
//!   gravity filter's two channels, 7 and 3 states (3 of the 7 held: a
//!   stream of positions' grade offset, height drift and last white height
//!   error) with `F P F^T` predictions that sum the chain's terms only,
//!   about 500, 40 more on a stream of positions),
//!   12 divisions, 5 square roots, 5 sine-cosine pairs, 5 `atan2`, 4
//!   `exp` (6 on a stream of positions), 2 `fmod`; `f32` adds about 300
//!   for the symmetric covariances (66 pairs of the 12 x 12, 24 of the
//!   gravity filter's at each of its predictions and updates) and 100 for
//!   the mounting's return to a
//!   rotation. A magnitude-and-dip row does two updates instead of three
//!   (about 1,800); [`Model::Bias`] (3 parameters) about 700. In `f64` on
//!   the Cortex-M4F these run in software: at some 50-100 cycles an
//!   operation, 125,000-250,000 cycles a row, about 1-1.5 ms at 168 MHz
//!   or 5-8 % of the core at 50 Hz (an estimate, not measured on a
//!   device). In `f32` the FPU does them (1 cycle an addition or
//!   multiplication, 14 a division or square root, plus the loads and
//!   stores), but `libm`'s `sincosf` evaluates its polynomials in f64
//!   (musl's design) and its `sqrtf` is a software routine (the FPU's
//!   `vsqrt.f32` is not reachable from stable `core`): the firmware's `f32`
//!   estimator still links the software f64 addition and multiplication
//!   for them, and the conversion from f64 for [`Config::cast`] once.
//! - **On the host** (`cargo bench -p live --bench push -- --warm-up-time 1
//!   --measurement-time 3`, one core, median of 5,000 vector rows, the
//!   shared machine at load 5.8 on 2 cores): `Model::Sym` 0.81 us a row in
//!   `f64` and 0.90 us in `f32` (the host's FPU does both; `f32` does the
//!   symmetrizing too), `Model::Bias` 0.43 us, against 0.003 us for the
//!   fixed `W (m - b)` in the same run (290 times: the filter, not the
//!   arithmetic of applying it).
//!
//! ```
//! use live::{Config, Input, Live, Model, Reference};
//! let mut cal = Live::new(Config::new(Model::Bias));
//! // A sensor turned by hand in a 0.5 G field, 0.1 G of hard iron on x.
//! let mut out = None;
//! for k in 0..3000 {
//!     let (a, e) = (k as f64 * 0.05, (k as f64 * 0.013).sin());
//!     let me = [0.5 * e.cos() * a.cos(), 0.5 * e.cos() * a.sin(), 0.5 * e.sin()];
//!     let input = Input::new(k as f64 * 0.02, [me[0] + 0.1, me[1], me[2]], Reference::Magnitude(0.5));
//!     out = Some(cal.push(&input));
//! }
//! let out = out.unwrap();
//! assert!((cal.bias()[0] - 0.1).abs() < 2e-3, "{:?}", cal.bias());
//! assert!(out.err.abs() < 2e-3);
//! ```

#![no_std]
#![allow(clippy::needless_range_loop)]

mod kin;
mod real;

use kin::{
    dot, finite, heading_deg, ned_to_body, norm, roll_pitch, scale, sub, Gravity, KalmanGravity,
    Motion, M3, V3,
};
use magtypes::mat3::{identity, inverse, mul_mm, mul_mtv as mul_t, mul_mv as mul};
pub use real::Real;
use real::{cast3, cast33, symmetrize};

/// Standard gravity, m/s^2.
pub const G_MPS2: f64 = magtypes::STANDARD_GRAVITY_MPS2;
/// The most parameters: hard iron 3, symmetric soft iron 6, mounting 3.
pub const MAX_PARAMS: usize = 12;

/// Row flag: the magnitude reference was used.
pub const FLAG_MAGNITUDE: u8 = 1;
/// Row flag: the dip reference was used.
pub const FLAG_DIP: u8 = 2;
/// Row flag: the vector (course-aided) reference was used.
pub const FLAG_VECTOR: u8 = 4;
/// Row flag: the soft iron learnt from this row.
pub const FLAG_SOFT_IRON: u8 = 8;
/// Row flag: the mounting learnt from this row.
pub const FLAG_MOUNT: u8 = 16;
/// Row flag: disturbed (an innovation beyond the gate); not learnt from.
pub const FLAG_DISTURBED: u8 = 32;
/// Row flag: a hard-iron jump was declared at this row.
pub const FLAG_JUMP: u8 = 64;
/// Row flag: under the gate but not learnt from: within
/// [`Config::disturbed_hold_s`] of a disturbed row (the edge of a
/// disturbance), or a reference older than [`Config::max_reference_age_s`].
pub const FLAG_HELD: u8 = 128;

/// The soft-iron model: which entries of `W` are estimated (the others
/// keep the seed's values).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// The hard iron only.
    Bias,
    /// The hard iron and the diagonal of `W`.
    Diag,
    /// The hard iron and the symmetric part of `W`.
    Sym,
}

impl Model {
    /// The soft-iron entries `(row, column)` estimated, in the order of the
    /// parameter vector (after `bx, by, bz`); an off-diagonal entry stands
    /// for both `(i, j)` and `(j, i)`.
    const fn entries(self) -> &'static [(usize, usize)] {
        match self {
            Model::Bias => &[],
            Model::Diag => &[(0, 0), (1, 1), (2, 2)],
            Model::Sym => &[(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)],
        }
    }
}

/// Tuning, dimensionless where it can be: field-like values are fractions
/// of the reference magnitude F, so that one configuration serves gauss,
/// microtesla or raw counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config<F = f64> {
    /// The soft-iron model.
    pub model: Model,
    /// Learn a small correction of the mounting (vector reference only).
    pub learn_mount: bool,
    /// With [`Config::learn_mount`], learn its yaw only: roll and pitch
    /// trade with the causal gravity's tilt error (learning them moved the
    /// route's mounting away from the batch fit's); they are then the
    /// seed's exactly, with no uncertainty (as without `learn_mount`).
    pub mount_yaw_only: bool,
    /// The mounting learns while the course turns at most this fast, deg/s:
    /// on curves the causal gravity's roll error (the lateral acceleration
    /// from a course rate that lags) turns the vector reference, and
    /// learning there drifted the route's mounting yaw by 0.2-0.5 deg.
    pub mount_max_course_rate_dps: F,
    /// Magnitude noise, fraction of F (sensor noise and model error).
    pub sigma_magnitude: F,
    /// Dip noise, degrees (tilt from a causal gravity estimate).
    pub sigma_dip_deg: F,
    /// Vector noise per axis, fraction of F (tilt and course errors).
    pub sigma_vector: F,
    /// An innovation beyond this many predicted sigmas is a disturbance.
    pub gate_k: F,
    /// The vector reference's three innovations are gated together: the
    /// root of `sum y_a^2 / s_a` beyond this is a disturbance. 6 has about
    /// the false-alarm rate of one scalar at 5 sigma (chi-square with 3
    /// degrees of freedom, 34); gating each axis at 5 instead let half the
    /// rows of a 0.1 G jump along (1,1,1)/sqrt 3 (0.058 G an axis, at the
    /// gate) through and its declaration took 7.2 s.
    pub gate_vector_k: F,
    /// The references' errors (tilt from the causal gravity, the course)
    /// last about this long, seconds: rows closer than this are not
    /// independent, so each row's noise is inflated by `correlation / dt`
    /// in the update (not in the gate). Without it the filter believes 50
    /// rows a second of the same tilt error and drifts along it. The
    /// causal tilt's error is slower than a second (the phone's pitch error
    /// is mostly in 5-30 s means): 2 s, against 1, brought the route's final
    /// parameters from 0.37-0.55 to 0.26-0.48 deg of heading from the batch
    /// fit's (seeds 1-5) and its streamed heading from 1.72-1.86 to
    /// 1.69-1.83; 3 s and more moved them away again (0.50-0.57 on seed 3).
    pub noise_correlation_s: F,
    /// Random walk of the hard iron, fraction of F per sqrt(second).
    pub bias_walk: F,
    /// Random walk of each estimated `W` entry, per sqrt(second).
    pub soft_iron_walk: F,
    /// Random walk of the mounting correction, degrees per sqrt(second).
    pub mount_walk_deg: F,
    /// Time constant of the low-pass of the accelerometer's vertical
    /// reading (and of the others before the first GPS speed), seconds.
    pub gravity_tau_s: F,
    /// The vector reference needs at least this GPS speed, m/s.
    pub min_speed_mps: F,
    /// The vector reference needs at most this course rate, deg/s.
    pub max_course_rate_dps: F,
    /// Memory of the excitation measure, seconds.
    pub excitation_tau_s: F,
    /// A soft-iron entry `(i, j)` learns while the direction of the field
    /// has varied along both axes `i` and `j` lately: the variance of each
    /// component of the unit field over [`Config::excitation_tau_s`] at
    /// least this (a full turn at 70 degrees of dip gives 0.058 on x and y;
    /// a car's z stays below 0.001, so its row of `W` is held).
    pub min_excitation: F,
    /// A disturbed run this long with a constant sensor-frame residual is a jump, seconds.
    pub jump_confirm_s: F,
    /// A disturbed run ends after this long without a disturbed row, seconds.
    pub jump_quiet_s: F,
    /// Rows this close to a disturbed row are not learnt from, seconds: a
    /// disturbance (a tunnel's cables, the start of a jump) that pushes some
    /// rows beyond the gate leaves its neighbours under it, and learning
    /// from those bent the soft iron in the route's tunnels (seed 2: the
    /// heading from 1.2 to 5 deg RMS after the second section).
    pub disturbed_hold_s: F,
    /// Nothing is learnt from a reference whose place was fixed longer ago
    /// than this, seconds: without a fix (a tunnel, a car park) the place
    /// is unknown and the field is often disturbed under the gate; the
    /// route's tunnels moved the hard iron's z by 0.02 G and the soft
    /// iron's w12 by 0.015 that way (seed 5).
    pub max_reference_age_s: F,
    /// The residual's spread over the run must be at most this fraction of its mean.
    pub jump_consistency: F,
    /// Without the vector reference, a disturbed run this long is a jump, seconds.
    pub jump_magnitude_only_s: F,
    /// After a jump, each hard-iron sigma is this fraction of the jump (at
    /// least [`Config::converged_sigma`] times 3).
    pub jump_sigma: F,
    /// The hard iron is converged when each of its sigmas is below this, fraction of F.
    pub converged_sigma: F,
    /// Cold-start hard-iron sigma, fraction of F.
    pub cold_bias_sigma: F,
    /// Cold-start soft-iron sigma per entry.
    pub cold_soft_iron_sigma: F,
    /// Cold-start mounting sigma, degrees.
    pub cold_mount_sigma_deg: F,
}

impl Config {
    /// The defaults for `model` (measured on `simulate route`; see the crate
    /// tests), in `f64`; [`Config::cast`] gives them in `f32`.
    pub const fn new(model: Model) -> Config {
        Config {
            model,
            learn_mount: false,
            mount_yaw_only: false,
            mount_max_course_rate_dps: 0.2,
            sigma_magnitude: 0.01,
            sigma_dip_deg: 1.5,
            sigma_vector: 0.02,
            gate_k: 5.0,
            gate_vector_k: 6.0,
            noise_correlation_s: 2.0,
            bias_walk: 2e-4,
            soft_iron_walk: 2e-5,
            mount_walk_deg: 0.002,
            gravity_tau_s: 0.5,
            min_speed_mps: 5.0,
            max_course_rate_dps: 3.0,
            excitation_tau_s: 120.0,
            min_excitation: 0.01,
            jump_confirm_s: 2.0,
            jump_quiet_s: 1.0,
            disturbed_hold_s: 3.0,
            max_reference_age_s: 5.0,
            jump_consistency: 0.35,
            jump_magnitude_only_s: 120.0,
            jump_sigma: 0.2,
            converged_sigma: 0.02,
            cold_bias_sigma: 0.5,
            cold_soft_iron_sigma: 0.2,
            cold_mount_sigma_deg: 3.0,
        }
    }
}

impl<F: Real> Config<F> {
    /// The same settings in another [`Real`]: `Config::new(model).cast::<f32>()`
    /// for the single-precision path.
    pub fn cast<G: Real>(&self) -> Config<G> {
        let c = |x: F| G::of(x.to_f64());
        Config {
            model: self.model,
            learn_mount: self.learn_mount,
            mount_yaw_only: self.mount_yaw_only,
            mount_max_course_rate_dps: c(self.mount_max_course_rate_dps),
            sigma_magnitude: c(self.sigma_magnitude),
            sigma_dip_deg: c(self.sigma_dip_deg),
            sigma_vector: c(self.sigma_vector),
            gate_k: c(self.gate_k),
            gate_vector_k: c(self.gate_vector_k),
            noise_correlation_s: c(self.noise_correlation_s),
            bias_walk: c(self.bias_walk),
            soft_iron_walk: c(self.soft_iron_walk),
            mount_walk_deg: c(self.mount_walk_deg),
            gravity_tau_s: c(self.gravity_tau_s),
            min_speed_mps: c(self.min_speed_mps),
            max_course_rate_dps: c(self.max_course_rate_dps),
            excitation_tau_s: c(self.excitation_tau_s),
            min_excitation: c(self.min_excitation),
            jump_confirm_s: c(self.jump_confirm_s),
            jump_quiet_s: c(self.jump_quiet_s),
            disturbed_hold_s: c(self.disturbed_hold_s),
            max_reference_age_s: c(self.max_reference_age_s),
            jump_consistency: c(self.jump_consistency),
            jump_magnitude_only_s: c(self.jump_magnitude_only_s),
            jump_sigma: c(self.jump_sigma),
            converged_sigma: c(self.converged_sigma),
            cold_bias_sigma: c(self.cold_bias_sigma),
            cold_soft_iron_sigma: c(self.cold_soft_iron_sigma),
            cold_mount_sigma_deg: c(self.cold_mount_sigma_deg),
        }
    }
}

/// Where the row's reference comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reference<F = f64> {
    /// None (no fix yet): the row is calibrated, nothing is learnt.
    None,
    /// A magnitude only (a fitted sphere), data unit.
    Magnitude(F),
    /// The model's field vector here, NED, data unit.
    Vector(V3<F>),
}

/// One row in. Units: the magnetometer's own, m/s^2, m/s, degrees, seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Input<F = f64> {
    /// Time, seconds, increasing.
    pub t_s: F,
    /// Raw magnetometer, sensor frame.
    pub mag: V3<F>,
    /// Accelerometer (specific force), sensor frame; None where absent.
    pub accel: Option<V3<F>>,
    /// GPS ground speed on rows that carry one, else NaN.
    pub speed_mps: F,
    /// GPS course over ground on rows that carry one, else NaN.
    pub course_deg: F,
    /// On the fix rows of a stream of positions without GPS speed (a
    /// phone's): the step from the previous fix; None on other rows.
    pub fix_step: Option<FixStep<F>>,
    /// The reference at this row.
    pub reference: Reference<F>,
    /// Seconds since the reference's place was fixed (0 for a fixed place
    /// or a sphere); beyond [`Config::max_reference_age_s`] nothing is learnt.
    pub reference_age_s: F,
}

/// The step between two fixes of a stream of positions (a phone's, without
/// GPS speed): the gravity filter measures the distance, whose error is the
/// fixes' own white noise, rather than a speed differenced from it (whose
/// error is the difference of two, correlated from fix to fix); the climb,
/// which gives the road's grade and so the pitch that the accelerometer
/// alone cannot tell from the vehicle's acceleration; and the chord's
/// course, which held half the step before the fix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixStep<F = f64> {
    /// Seconds since the previous fix.
    pub dt_s: F,
    /// Distance along the track, metres; NaN where unknown (the first fix,
    /// after a gap: the next step counts from this fix).
    pub distance_m: F,
    /// Height gained, metres (NaN where unknown).
    pub climb_m: F,
    /// Direction from the previous fix, degrees (NaN when too slow to tell).
    pub course_deg: F,
}

impl<F: Real> FixStep<F> {
    /// The first fix of a stream, or the first after a gap: nothing known
    /// but that the next step counts from here.
    pub const UNKNOWN: FixStep<F> = FixStep {
        dt_s: F::NAN,
        distance_m: F::NAN,
        climb_m: F::NAN,
        course_deg: F::NAN,
    };
}

impl<F: Real> Input<F> {
    /// A row with a time, a field and a reference only.
    pub const fn new(t_s: F, mag: V3<F>, reference: Reference<F>) -> Input<F> {
        Input {
            t_s,
            mag,
            accel: None,
            speed_mps: F::NAN,
            course_deg: F::NAN,
            fix_step: None,
            reference,
            reference_age_s: F::ZERO,
        }
    }
}

/// What the estimator is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// Learning from a cold or loose start: the hard iron's sigma is above
    /// [`Config::converged_sigma`].
    Converging = 0,
    /// Converged and following.
    Tracking = 1,
    /// This row is disturbed (not learnt from); no persistent change yet.
    Disturbed = 2,
    /// Disturbed for longer than a blip: checking for a jump.
    Suspect = 3,
    /// A hard-iron jump was declared at this row.
    Jump = 4,
    /// Re-converging after a jump.
    Reconverging = 5,
}

impl State {
    /// The state's name, for logs.
    pub const fn name(self) -> &'static str {
        match self {
            State::Converging => "converging",
            State::Tracking => "tracking",
            State::Disturbed => "disturbed",
            State::Suspect => "suspect",
            State::Jump => "jump",
            State::Reconverging => "reconverging",
        }
    }
}

/// A declared hard-iron jump.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jump<F = f64> {
    /// When the persistent change began (the first disturbed row), seconds.
    pub start_t_s: F,
    /// When it was declared, seconds.
    pub declared_t_s: F,
    /// The change of the hard iron, sensor frame, data unit (zero when only
    /// the magnitude saw it: its direction is then learnt afresh).
    pub delta_bias: V3<F>,
}

/// One row out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output<F = f64> {
    /// Calibrated field `W (m - b)`, sensor frame, data unit.
    pub m_cal: V3<F>,
    /// `|m_cal| - F`, data unit; NaN without a reference.
    pub err: F,
    /// Magnetic heading of the vehicle, degrees `[0, 360)`, tilt-compensated
    /// with the causal gravity; NaN where undefined.
    pub heading_deg: F,
    /// The estimator's state after this row.
    pub state: State,
    /// `FLAG_*` bits.
    pub flags: u8,
    /// The jump declared at this row, if any.
    pub jump: Option<Jump<F>>,
    /// The causal gravity the heading was levelled with (specific force at
    /// rest, sensor frame, m/s^2), if any.
    pub gravity: Option<V3<F>>,
}

/// A starting point: saved parameters and how sure they are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seed<F = f64> {
    /// Hard iron, data unit.
    pub bias: V3<F>,
    /// Row-major `W`.
    pub soft_iron: M3<F>,
    /// Row-major sensor-to-vehicle rotation (the identity when the sensor
    /// frame is the vehicle's).
    pub sensor_to_vehicle: M3<F>,
    /// Sigma of each hard-iron component, data unit; NaN: the cold start's.
    pub bias_sigma: V3<F>,
    /// Sigma of each estimated `W` entry; NaN: the cold start's.
    pub soft_iron_sigma: F,
}

impl<F: Real> Seed<F> {
    /// No correction, with the cold start's uncertainty.
    pub const COLD: Seed<F> = Seed {
        bias: [F::ZERO; 3],
        soft_iron: identity(),
        sensor_to_vehicle: identity(),
        bias_sigma: [F::NAN; 3],
        soft_iron_sigma: F::NAN,
    };
}

impl<F: Real> Reference<F> {
    /// The same reference in another [`Real`].
    pub fn cast<G: Real>(&self) -> Reference<G> {
        match *self {
            Reference::None => Reference::None,
            Reference::Magnitude(f) => Reference::Magnitude(G::of(f.to_f64())),
            Reference::Vector(v) => Reference::Vector(cast3(v)),
        }
    }
}

impl<F: Real> FixStep<F> {
    /// The same step in another [`Real`].
    pub fn cast<G: Real>(&self) -> FixStep<G> {
        let [dt_s, distance_m, climb_m, course_deg] =
            [self.dt_s, self.distance_m, self.climb_m, self.course_deg].map(|x| G::of(x.to_f64()));
        FixStep {
            dt_s,
            distance_m,
            climb_m,
            course_deg,
        }
    }
}

impl<F: Real> Input<F> {
    /// The same row in another [`Real`]: an `f64` row (the field model's
    /// vector, a GPS time) for the single-precision path.
    pub fn cast<G: Real>(&self) -> Input<G> {
        let c = |x: F| G::of(x.to_f64());
        Input {
            t_s: c(self.t_s),
            mag: cast3(self.mag),
            accel: self.accel.map(cast3),
            speed_mps: c(self.speed_mps),
            course_deg: c(self.course_deg),
            fix_step: self.fix_step.map(|s| s.cast()),
            reference: self.reference.cast(),
            reference_age_s: c(self.reference_age_s),
        }
    }
}

impl<F: Real> Jump<F> {
    /// The same jump in another [`Real`].
    pub fn cast<G: Real>(&self) -> Jump<G> {
        Jump {
            start_t_s: G::of(self.start_t_s.to_f64()),
            declared_t_s: G::of(self.declared_t_s.to_f64()),
            delta_bias: cast3(self.delta_bias),
        }
    }
}

impl<F: Real> Output<F> {
    /// The same row in another [`Real`] (an `f32` row out as `f64`).
    pub fn cast<G: Real>(&self) -> Output<G> {
        Output {
            m_cal: cast3(self.m_cal),
            err: G::of(self.err.to_f64()),
            heading_deg: G::of(self.heading_deg.to_f64()),
            state: self.state,
            flags: self.flags,
            jump: self.jump.map(|j| j.cast()),
            gravity: self.gravity.map(cast3),
        }
    }
}

impl<F: Real> Seed<F> {
    /// The same seed in another [`Real`] (saved `f64` parameters for the
    /// single-precision path).
    pub fn cast<G: Real>(&self) -> Seed<G> {
        Seed {
            bias: cast3(self.bias),
            soft_iron: cast33(self.soft_iron),
            sensor_to_vehicle: cast33(self.sensor_to_vehicle),
            bias_sigma: cast3(self.bias_sigma),
            soft_iron_sigma: G::of(self.soft_iron_sigma.to_f64()),
        }
    }
}

/// A run of disturbed rows under watch.
#[derive(Debug, Clone, Copy)]
struct Run<F> {
    start_t_s: F,
    last_disturbed_t_s: F,
    rows: u32,
    disturbed: u32,
    vector_rows: u32,
    sum: V3<F>,
    sum_sq: F,
}

/// The online calibrator (see the crate docs).
#[derive(Debug, Clone)]
pub struct Live<F = f64> {
    config: Config<F>,
    n: usize,
    x: [F; MAX_PARAMS],
    p: [[F; MAX_PARAMS]; MAX_PARAMS],
    /// `W` with the estimated entries taken out (the seed's others).
    w_fixed: M3<F>,
    r0: M3<F>,
    seed_sigma: Option<(V3<F>, F)>,
    started: bool,
    t_prev: F,
    dt_row: F,
    f_last: F,
    motion: Motion<F>,
    gravity: KalmanGravity<F>,
    excitation_mean: V3<F>,
    excitation_sq: V3<F>,
    excitation_t: F,
    run: Option<Run<F>>,
    jumps: u32,
    last_jump: Option<Jump<F>>,
    jumped: bool,
    /// The last disturbed row since the last jump, seconds (NaN: none).
    last_disturbed_t_s: F,
    rows: u64,
}

/// Jacobian rows of one update: up to three equations.
struct Rows<F> {
    h: [[F; MAX_PARAMS]; 3],
    y: [F; 3],
    r: [F; 3],
    k: usize,
}

impl<F: Real> Live<F> {
    /// A cold start: no hard iron, `W = I`, the sensor frame the vehicle's.
    pub fn new(config: Config<F>) -> Live<F> {
        Live::seeded(config, &Seed::COLD)
    }

    /// From saved parameters.
    ///
    /// ```
    /// use live::{Config, Live, Model, Seed};
    /// let seed = Seed { bias: [0.1, 0.0, 0.0], bias_sigma: [0.01; 3], ..Seed::COLD };
    /// let cal = Live::seeded(Config::new(Model::Diag), &seed);
    /// assert_eq!(cal.bias(), [0.1, 0.0, 0.0]);
    /// ```
    pub fn seeded(config: Config<F>, seed: &Seed<F>) -> Live<F> {
        let entries = config.model.entries();
        let n = 3 + entries.len() + if config.learn_mount { 3 } else { 0 };
        let mut x = [F::ZERO; MAX_PARAMS];
        x[..3].copy_from_slice(&seed.bias);
        let mut w_fixed = seed.soft_iron;
        for (k, &(i, j)) in entries.iter().enumerate() {
            x[3 + k] = if i == j {
                seed.soft_iron[i][i]
            } else {
                F::of(0.5) * (seed.soft_iron[i][j] + seed.soft_iron[j][i])
            };
            // Keep the antisymmetric part (a misalignment) fixed.
            let anti = F::of(0.5) * (seed.soft_iron[i][j] - seed.soft_iron[j][i]);
            w_fixed[i][j] = if i == j { F::ZERO } else { anti };
            w_fixed[j][i] = if i == j { F::ZERO } else { -anti };
        }
        let given = seed.bias_sigma.iter().all(|s| s.is_finite());
        Live {
            config,
            n,
            x,
            p: [[F::ZERO; MAX_PARAMS]; MAX_PARAMS],
            w_fixed,
            r0: seed.sensor_to_vehicle,
            seed_sigma: given.then_some((seed.bias_sigma, seed.soft_iron_sigma)),
            started: false,
            t_prev: F::ZERO,
            dt_row: F::NAN,
            f_last: F::NAN,
            motion: Motion::new(),
            gravity: KalmanGravity::new(config.gravity_tau_s),
            excitation_mean: [F::ZERO; 3],
            excitation_sq: [F::ZERO; 3],
            excitation_t: F::NAN,
            run: None,
            jumps: 0,
            last_jump: None,
            jumped: false,
            last_disturbed_t_s: F::NAN,
            rows: 0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &Config<F> {
        &self.config
    }

    /// Number of estimated parameters.
    pub fn param_count(&self) -> usize {
        self.n
    }

    /// The name of parameter `k` (`bx`, `w11`, `w12`, `rot_x`, ...).
    pub fn param_name(&self, k: usize) -> &'static str {
        const W: [&str; 6] = ["w11", "w22", "w33", "w12", "w13", "w23"];
        const B: [&str; 3] = ["bx", "by", "bz"];
        const R: [&str; 3] = ["rot_x", "rot_y", "rot_z"];
        let nw = self.config.model.entries().len();
        match k {
            0..=2 => B[k],
            k if k < 3 + nw => W[k - 3],
            k => R[(k - 3 - nw).min(2)],
        }
    }

    /// Sigma of parameter `k` (data unit for the hard iron, radians for the
    /// mounting); NaN before the first reference.
    pub fn sigma(&self, k: usize) -> F {
        if self.started {
            self.p[k][k].max(F::ZERO).sqrt()
        } else {
            F::NAN
        }
    }

    /// The hard iron, data unit.
    pub fn bias(&self) -> V3<F> {
        [self.x[0], self.x[1], self.x[2]]
    }

    /// `W`, row-major.
    pub fn soft_iron(&self) -> M3<F> {
        let mut w = self.w_fixed;
        for (k, &(i, j)) in self.config.model.entries().iter().enumerate() {
            w[i][j] += self.x[3 + k];
            if i != j {
                w[j][i] += self.x[3 + k];
            }
        }
        w
    }

    /// The sensor-to-vehicle rotation in use, row-major.
    pub fn sensor_to_vehicle(&self) -> M3<F> {
        self.r0
    }

    /// Jumps declared so far.
    pub fn jumps(&self) -> u32 {
        self.jumps
    }

    /// The last jump declared.
    pub fn last_jump(&self) -> Option<Jump<F>> {
        self.last_jump
    }

    /// Rows pushed.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// The hard iron is converged: each of its sigmas below
    /// [`Config::converged_sigma`] of the last F.
    pub fn converged(&self) -> bool {
        let limit = self.config.converged_sigma * self.f_last;
        self.started && (0..3).all(|k| self.sigma(k) <= limit)
    }

    fn start(&mut self, f: F) {
        let c = &self.config;
        let (bias_sigma, w_sigma) = self
            .seed_sigma
            .unwrap_or(([c.cold_bias_sigma * f; 3], c.cold_soft_iron_sigma));
        let w_sigma = if w_sigma.is_finite() {
            w_sigma
        } else {
            c.cold_soft_iron_sigma
        };
        let nw = c.model.entries().len();
        for k in 0..self.n {
            let s = match k {
                0..=2 => bias_sigma[k],
                k if k < 3 + nw => w_sigma,
                k if self.mount_held(k) => F::ZERO,
                _ => c.cold_mount_sigma_deg.to_radians(),
            };
            self.p[k][k] = s * s;
        }
        self.started = true;
    }

    /// Mounting parameter `k` is never learnt ([`Config::mount_yaw_only`]:
    /// roll and pitch), so it is the seed's exactly, as without
    /// [`Config::learn_mount`]: carried as uncertain (3 deg), it widened the
    /// vector's gate until a 0.1 G hard-iron jump along x on the route
    /// passed under it and was never declared.
    fn mount_held(&self, k: usize) -> bool {
        let m = 3 + self.config.model.entries().len();
        self.config.mount_yaw_only && (k == m || k == m + 1)
    }

    fn predict(&mut self, dt: F) {
        let c = &self.config;
        let f = self.f_last;
        let nw = c.model.entries().len();
        for k in 0..self.n {
            let q = match k {
                0..=2 => (c.bias_walk * f) * (c.bias_walk * f),
                k if k < 3 + nw => c.soft_iron_walk * c.soft_iron_walk,
                k if self.mount_held(k) => F::ZERO,
                _ => {
                    let r = c.mount_walk_deg.to_radians();
                    r * r
                }
            };
            self.p[k][k] += q * dt;
        }
    }

    /// `u = W d` and its Jacobian (3 x n; mounting columns zero).
    fn jacobian_u(&self, d: V3<F>, w: &M3<F>) -> [[F; MAX_PARAMS]; 3] {
        let mut j = [[F::ZERO; MAX_PARAMS]; 3];
        for r in 0..3 {
            for c in 0..3 {
                j[r][c] = -w[r][c];
            }
        }
        for (k, &(a, b)) in self.config.model.entries().iter().enumerate() {
            j[a][3 + k] += d[b];
            if a != b {
                j[b][3 + k] += d[a];
            }
        }
        j
    }

    /// The next row (see the crate docs).
    pub fn push(&mut self, input: &Input<F>) -> Output<F> {
        self.rows += 1;
        let t = input.t_s;
        let f_ref = match input.reference {
            Reference::None => F::NAN,
            Reference::Magnitude(f) => f,
            Reference::Vector(v) => norm(v),
        };
        let has_ref = f_ref.is_finite() && f_ref > F::ZERO;
        if has_ref {
            self.f_last = f_ref;
            if !self.started {
                self.start(f_ref);
                self.t_prev = t;
            }
        }
        if self.started {
            let dt = t - self.t_prev;
            if dt > F::ZERO && dt.is_finite() {
                self.predict(dt.min(F::of(60.0)));
                self.dt_row = dt;
            }
            self.t_prev = t;
        }

        // Motion and gravity, causal.
        self.motion.push(t, input.speed_mps, input.course_deg);
        let motion_known = self.motion.known_at(t);
        let gravity = input.accel.filter(|a| finite(*a)).map(|f| {
            self.gravity.push(
                t,
                f,
                input.speed_mps,
                input.course_deg,
                input.fix_step,
                &self.r0,
            )
        });
        let a_vehicle = self.gravity.vehicle_accel();
        let tilt = gravity.filter(|g| Gravity::plausible(*g));

        let mut flags = 0;
        let mut jump = None;
        let mag_ok = finite(input.mag);
        let mut disturbed = false;
        if has_ref && mag_ok {
            let w = self.soft_iron();
            let d = sub(input.mag, self.bias());
            let u = mul(&w, d);
            let ju = self.jacobian_u(d, &w);
            let mut rows = Rows {
                h: [[F::ZERO; MAX_PARAMS]; 3],
                y: [F::ZERO; 3],
                r: [F::ZERO; 3],
                k: 0,
            };
            let mut residual_sensor = None;
            let excited = self.excitation(t, u);
            match (input.reference, tilt, self.course_now(t, motion_known)) {
                (Reference::Vector(ned), Some(g), Some(course)) => {
                    flags |= FLAG_VECTOR;
                    let gv = mul(&self.r0, g);
                    let (roll, pitch) = roll_pitch(gv);
                    let pred = ned_to_body(roll, pitch, course.to_radians(), ned);
                    let v = mul(&self.r0, u);
                    let sv = self.config.sigma_vector * f_ref;
                    for a in 0..3 {
                        for k in 0..self.n {
                            rows.h[a][k] = (0..3).map(|b| self.r0[a][b] * ju[b][k]).sum();
                        }
                        rows.y[a] = pred[a] - v[a];
                        rows.r[a] = sv * sv;
                    }
                    if self.config.learn_mount {
                        // d(exp([e]x) v)/de = -[v]x
                        let m = 3 + self.config.model.entries().len();
                        let z = F::ZERO;
                        let skew = [[z, -v[2], v[1]], [v[2], z, -v[0]], [-v[1], v[0], z]];
                        for a in 0..3 {
                            for b in 0..3 {
                                rows.h[a][m + b] = -skew[a][b];
                            }
                        }
                    }
                    rows.k = 3;
                    residual_sensor = Some(sub(u, mul_t(&self.r0, pred)));
                }
                (reference, _, _) => {
                    let un = norm(u);
                    if un > F::ZERO {
                        flags |= FLAG_MAGNITUDE;
                        let uh = scale(u, F::ONE / un);
                        let sm = self.config.sigma_magnitude * f_ref;
                        self.scalar_row(&mut rows, &ju, uh, f_ref - un, sm * sm);
                        let dip = match (reference, gravity) {
                            (Reference::Vector(ned), Some(g))
                                if self.quasi_static(g, a_vehicle, motion_known) =>
                            {
                                Some((ned, g))
                            }
                            _ => None,
                        };
                        if let Some((ned, g)) = dip {
                            flags |= FLAG_DIP;
                            let down = scale(g, -F::ONE / norm(g));
                            let sin_i = ned[2] / f_ref;
                            let c = dot(uh, down);
                            let grad = scale(sub(down, scale(uh, c)), F::ONE / un);
                            let cos_i = (F::ONE - sin_i * sin_i).max(F::ZERO).sqrt();
                            let sd = self.config.sigma_dip_deg.to_radians() * cos_i.max(F::of(0.1));
                            self.scalar_row(&mut rows, &ju, grad, sin_i - c, sd * sd);
                        }
                    }
                }
            }
            // The gate, on the prior.
            let vector = flags & FLAG_VECTOR != 0;
            let mut chi2 = F::ZERO;
            for a in 0..rows.k {
                let ph = self.p_times(&rows.h[a]);
                let s = dot_n(&rows.h[a], &ph, self.n) + rows.r[a];
                let d2 = rows.y[a] * rows.y[a] / s;
                chi2 += d2;
                if !vector && d2 > self.config.gate_k * self.config.gate_k {
                    disturbed = true;
                }
            }
            if vector && chi2 > self.config.gate_vector_k * self.config.gate_vector_k {
                disturbed = true;
            }
            // A NaN age is an unknown one: stale.
            let fresh = input.reference_age_s <= self.config.max_reference_age_s;
            let held = !disturbed
                && (t - self.last_disturbed_t_s < self.config.disturbed_hold_s || !fresh);
            if disturbed {
                flags |= FLAG_DISTURBED;
                self.last_disturbed_t_s = t;
            } else if held {
                flags |= FLAG_HELD;
            } else if rows.k > 0 {
                let mut learns = [false; MAX_PARAMS];
                learns[..3].fill(true);
                let entries = self.config.model.entries();
                for (k, &(i, j)) in entries.iter().enumerate() {
                    learns[3 + k] = excited[i] && excited[j];
                    if learns[3 + k] {
                        flags |= FLAG_SOFT_IRON;
                    }
                }
                let straight =
                    self.course_rate_dps().abs() <= self.config.mount_max_course_rate_dps;
                if self.config.learn_mount && vector && straight && (excited[0] || excited[1]) {
                    let m = 3 + entries.len();
                    let from = if self.config.mount_yaw_only { m + 2 } else { m };
                    learns[from..self.n].fill(true);
                    flags |= FLAG_MOUNT;
                }
                self.update(&rows, &learns);
            }
            jump = self.watch(t, disturbed, residual_sensor);
            if jump.is_some() {
                flags |= FLAG_JUMP;
            }
        }

        let w = self.soft_iron();
        let m_cal = mul(&w, sub(input.mag, self.bias()));
        let err = if has_ref { norm(m_cal) - f_ref } else { F::NAN };
        let heading = heading_deg(mul(&self.r0, m_cal), gravity.map(|g| mul(&self.r0, g)));
        let state = if jump.is_some() {
            State::Jump
        } else if disturbed {
            match self.run {
                Some(r) if t - r.start_t_s >= self.config.jump_quiet_s => State::Suspect,
                _ => State::Disturbed,
            }
        } else if !self.converged() {
            if self.jumped {
                State::Reconverging
            } else {
                State::Converging
            }
        } else {
            State::Tracking
        };
        Output {
            m_cal,
            err,
            heading_deg: heading,
            state,
            flags,
            jump,
            gravity,
        }
    }

    /// The course now (degrees) if the vector reference holds: moving
    /// straight with a recent course. On a stream of fix steps, the lateral
    /// filter's course and rate (from the chords between 1 Hz fixes and the
    /// lateral acceleration): the last chord carried forward was noisier,
    /// and the phone's heading 0.05-0.2 deg RMS worse.
    fn course_now(&self, t: F, motion_known: bool) -> Option<F> {
        let (t_fix, v, c) = self.motion.last()?;
        let rate = self.course_rate_dps();
        let ok = motion_known
            && t - t_fix <= F::ONE
            && v >= self.config.min_speed_mps
            && c.is_finite()
            && rate.abs() <= self.config.max_course_rate_dps;
        let filtered = self.gravity.steps_course_deg();
        ok.then(|| filtered.unwrap_or(c + rate * (t - t_fix)))
    }

    /// The course rate, deg/s: on a stream of fix steps the lateral
    /// filter's, else the GPS course's backward difference.
    fn course_rate_dps(&self) -> F {
        self.gravity
            .steps_turn_rate_dps()
            .unwrap_or(self.motion.course_rate_dps)
    }

    /// Quasi-static: gravity is 1 g, the vehicle's own acceleration (when
    /// known) and the vibration are small.
    fn quasi_static(&self, g: V3<F>, a_vehicle: Option<V3<F>>, known: bool) -> bool {
        let limit = F::of(0.3);
        Gravity::plausible(g)
            && (norm(g) - F::of(G_MPS2)).abs() <= limit
            && (!known || a_vehicle.is_none_or(|a| norm(a) <= limit))
            && self.gravity.gravity.vibration <= F::ONE
    }

    /// Which axes are excited: the variance of each component of the unit
    /// calibrated field over the last [`Config::excitation_tau_s`] at least
    /// [`Config::min_excitation`].
    fn excitation(&mut self, t: F, u: V3<F>) -> [bool; 3] {
        let un = norm(u);
        if un > F::ZERO {
            let uh = scale(u, F::ONE / un);
            let a = if self.excitation_t.is_finite() && t > self.excitation_t {
                F::ONE - (-(t - self.excitation_t) / self.config.excitation_tau_s).exp()
            } else if self.excitation_t.is_finite() {
                F::ZERO
            } else {
                F::ONE
            };
            for k in 0..3 {
                self.excitation_mean[k] += a * (uh[k] - self.excitation_mean[k]);
                self.excitation_sq[k] += a * (uh[k] * uh[k] - self.excitation_sq[k]);
            }
            self.excitation_t = t;
        }
        let m = self.excitation_mean;
        let q = self.excitation_sq;
        [0, 1, 2].map(|k| q[k] - m[k] * m[k] >= self.config.min_excitation)
    }

    fn scalar_row(&self, rows: &mut Rows<F>, ju: &[[F; MAX_PARAMS]; 3], grad: V3<F>, y: F, r: F) {
        let a = rows.k;
        for k in 0..self.n {
            rows.h[a][k] = (0..3).map(|b| grad[b] * ju[b][k]).sum();
        }
        rows.y[a] = y;
        rows.r[a] = r;
        rows.k += 1;
    }

    fn p_times(&self, h: &[F; MAX_PARAMS]) -> [F; MAX_PARAMS] {
        let mut out = [F::ZERO; MAX_PARAMS];
        for i in 0..self.n {
            out[i] = dot_n(&self.p[i], h, self.n);
        }
        out
    }

    /// Sequential scalar updates linearised at the prior; held parameters
    /// are considered (Schmidt), not changed.
    fn update(&mut self, rows: &Rows<F>, learns: &[bool; MAX_PARAMS]) {
        let nw = self.config.model.entries().len();
        let learns = |k: usize| learns[k];
        let x0 = self.x;
        let inflate = match self.dt_row {
            dt if dt > F::ZERO => (self.config.noise_correlation_s / dt).max(F::ONE),
            _ => F::ONE,
        };
        for a in 0..rows.k {
            let h = &rows.h[a];
            let ph = self.p_times(h);
            let s = dot_n(h, &ph, self.n) + rows.r[a] * inflate;
            if !(s > F::ZERO && s.is_finite()) {
                continue;
            }
            let mut y = rows.y[a];
            for k in 0..self.n {
                y -= h[k] * (self.x[k] - x0[k]);
            }
            // One division a update: f64 division is costly in software.
            let inv_s = F::ONE / s;
            for i in 0..self.n {
                let gain = ph[i] * inv_s;
                if learns(i) {
                    self.x[i] += gain * y;
                }
                for j in 0..self.n {
                    if learns(i) || learns(j) {
                        self.p[i][j] -= gain * ph[j];
                    }
                }
            }
        }
        if self.config.learn_mount {
            let m = 3 + nw;
            let e = [self.x[m], self.x[m + 1], self.x[m + 2]];
            self.r0 = F::tidy_rotation(mul_mm(&rotation(e), &self.r0));
            self.x[m..m + 3].fill(F::ZERO);
        }
        if F::SYMMETRIZE {
            symmetrize(&mut self.p, self.n);
        }
        for i in 0..self.n {
            self.p[i][i] = self.p[i][i].max(F::ZERO);
        }
    }

    /// Watches runs of disturbed rows for a jump; declares it.
    fn watch(&mut self, t: F, disturbed: bool, residual: Option<V3<F>>) -> Option<Jump<F>> {
        let c = self.config;
        if !disturbed {
            if let Some(r) = &mut self.run {
                r.rows += 1;
                if t - r.last_disturbed_t_s > c.jump_quiet_s {
                    self.run = None;
                }
            }
            return None;
        }
        let run = self.run.get_or_insert(Run {
            start_t_s: t,
            last_disturbed_t_s: t,
            rows: 0,
            disturbed: 0,
            vector_rows: 0,
            sum: [F::ZERO; 3],
            sum_sq: F::ZERO,
        });
        run.rows += 1;
        run.disturbed += 1;
        run.last_disturbed_t_s = t;
        if let Some(r) = residual {
            run.vector_rows += 1;
            for k in 0..3 {
                run.sum[k] += r[k];
            }
            run.sum_sq += dot(r, r);
        }
        let run = *run;
        let duration = t - run.start_t_s;
        let mostly = |k: u32| 2 * k >= run.rows;
        let mut delta_u = None;
        if duration >= c.jump_confirm_s && mostly(run.disturbed) && mostly(run.vector_rows) {
            let n = F::from_u32(run.vector_rows);
            let mean = scale(run.sum, F::ONE / n);
            let spread = (run.sum_sq / n - dot(mean, mean)).max(F::ZERO).sqrt();
            if spread <= c.jump_consistency * norm(mean) {
                delta_u = Some(mean);
            }
        } else if duration >= c.jump_magnitude_only_s && mostly(run.disturbed) {
            delta_u = Some([F::ZERO; 3]);
        }
        let delta_u = delta_u?;
        let w = self.soft_iron();
        let delta_b = inverse(&w).map_or([F::ZERO; 3], |wi| mul(&wi, delta_u));
        let size = norm(delta_b);
        let sigma = if size > F::ZERO {
            (c.jump_sigma * size).max(F::of(3.0) * c.converged_sigma * self.f_last)
        } else {
            c.cold_bias_sigma * self.f_last
        };
        for k in 0..3 {
            self.x[k] += delta_b[k];
            for j in 0..self.n {
                self.p[k][j] = F::ZERO;
                self.p[j][k] = F::ZERO;
            }
            self.p[k][k] = sigma * sigma;
        }
        let jump = Jump {
            start_t_s: run.start_t_s,
            declared_t_s: t,
            delta_bias: delta_b,
        };
        self.run = None;
        self.jumps += 1;
        self.jumped = true;
        self.last_disturbed_t_s = F::NAN;
        self.last_jump = Some(jump);
        Some(jump)
    }
}

fn dot_n<F: Real>(a: &[F; MAX_PARAMS], b: &[F; MAX_PARAMS], n: usize) -> F {
    let mut s = F::ZERO;
    for k in 0..n {
        s += a[k] * b[k];
    }
    s
}

/// The rotation `exp([e]x)` of a rotation vector (Rodrigues).
fn rotation<F: Real>(e: V3<F>) -> M3<F> {
    let th = norm(e);
    if th < F::of(1e-12) {
        return identity();
    }
    let k = scale(e, F::ONE / th);
    let (s, c) = th.sin_cos();
    let v = F::ONE - c;
    [
        [
            c + k[0] * k[0] * v,
            k[0] * k[1] * v - k[2] * s,
            k[0] * k[2] * v + k[1] * s,
        ],
        [
            k[1] * k[0] * v + k[2] * s,
            c + k[1] * k[1] * v,
            k[1] * k[2] * v - k[0] * s,
        ],
        [
            k[2] * k[0] * v - k[1] * s,
            k[2] * k[1] * v + k[0] * s,
            c + k[2] * k[2] * v,
        ],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The whole state is [`Live`]: its size is the RAM the estimator
    /// needs (2,952 bytes on x86-64 in `f64`, 1,504 in `f32`; the crate
    /// docs quote them; 2,664 and 1,360 before the gravity filter's
    /// forward channel had 7 states).
    #[test]
    fn the_state_is_about_three_kilobytes() {
        let n = core::mem::size_of::<Live>();
        assert!(n <= 3000, "{n} bytes");
        assert!(n >= 1152, "the 12 x 12 covariance alone is 1152 bytes; {n}");
        let n32 = core::mem::size_of::<Live<f32>>();
        assert!(n32 <= 1550, "{n32} bytes in f32");
        assert!(
            n32 >= 576,
            "the 12 x 12 covariance alone is 576 bytes; {n32}"
        );
    }

    /// The same row through both paths: the f32 path is the filter of the
    /// f64 one, in single precision.
    #[test]
    fn f32_follows_f64_on_a_turning_sensor() {
        let mut a: Live<f64> = Live::new(Config::new(Model::Diag));
        let mut b: Live<f32> = Live::new(Config::new(Model::Diag).cast());
        for k in 0..3000 {
            let (t, e) = (k as f64 * 0.05, libm::sin(k as f64 * 0.013));
            let me = [
                0.5 * libm::cos(e) * libm::cos(t),
                0.5 * libm::cos(e) * libm::sin(t),
                0.5 * libm::sin(e),
            ];
            let mag = [1.1 * me[0] + 0.1, 0.9 * me[1] - 0.05, me[2] + 0.02];
            let input = Input::new(k as f64 * 0.02, mag, Reference::Magnitude(0.5));
            let (oa, ob) = (a.push(&input), b.push(&input.cast()).cast::<f64>());
            if k > 1000 {
                assert!(
                    norm(sub(oa.m_cal, ob.m_cal)) < 1e-4,
                    "row {k}: {oa:?} {ob:?}"
                );
            }
        }
        assert!(
            (f64::from(b.bias()[0]) - 0.1).abs() < 2e-3,
            "{:?}",
            b.bias()
        );
    }
}
