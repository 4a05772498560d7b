//! `--method per-sample`: the paper's method. For every sample, a particle
//! swarm over `x = (bx, by, bz, sx, sy, sz)` minimises (paper eq. 9)
//!
//! `f_i(x) = | ||S^-1 (m_i - b)|| - F_i |`,  `S = diag(sx, sy, sz)`,
//!
//! and the best particle is that sample's calibration.
//!
//! One scalar equation, six unknowns: the fit can always make the magnitude
//! match, whatever the true parameters, so the calibrated *direction* (the
//! heading) is essentially arbitrary. The tests measure it (about 100 degrees
//! of heading RMS error on a level sensor, what a random heading gives) so
//! the claim stays checked. Use a batch or vector-aided method for heading.
//!
//! Re-initialising the swarm for every sample (paper eq. 3-4) is the default:
//! samples are then independent, so they run in parallel, and each sample's
//! result depends only on `(seed, sample index)` (SplitMix64), identical for
//! any thread count or chunking. Carrying the swarm over from the previous
//! sample ("continuous calibration") is an option; it is sequential.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use swarm::{Batch, Bounds, Objective, Settings, Swarm};

use crate::error::CalibError;
use crate::model::Calibration;

/// The paper's search box half-width for the bias, in gauss.
pub const PAPER_BIAS_HALF_WIDTH_GAUSS: f64 = 2.0;
/// The paper's search range for the (dimensionless) scale factors.
pub const PAPER_SCALE_RANGE: (f64, f64) = (-2.0, 2.0);
/// Samples per chunk in [`run`]: bounds memory and sets the progress step.
pub const CHUNK: usize = 4096;

/// How each sample's swarm starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Init {
    /// Eq. 3-4 anew for every sample, seeded by `(seed, index)`; parallel.
    #[default]
    Reinitialize,
    /// Continue from the previous sample's swarm (warm start); sequential.
    CarryOver,
}

/// Options of the per-sample method.
#[derive(Debug, Clone, PartialEq)]
pub struct PerSampleOptions {
    /// PSO settings (`Settings::default()` is the paper's improved PSO).
    pub settings: Settings,
    /// Bias box `[-h, h]` on each axis, in the data's unit (paper: 2 G).
    pub bias_half_width: f64,
    /// Scale-factor box `[lo, hi]` (dimensionless; paper: -2 to 2).
    pub scale_range: (f64, f64),
    /// Swarm start per sample.
    pub init: Init,
    /// Base seed.
    pub seed: u64,
    /// Use rayon's current thread pool (only with [`Init::Reinitialize`]).
    pub parallel: bool,
}

impl PerSampleOptions {
    /// The paper's box for data in a unit with `units_per_gauss` units per
    /// gauss (1 for gauss, 1000 for mG, 100 for uT, 1e5 for nT), with the
    /// given PSO settings, re-initialised per sample, parallel, seed 0.
    pub fn paper(units_per_gauss: f64, settings: Settings) -> PerSampleOptions {
        PerSampleOptions {
            settings,
            bias_half_width: PAPER_BIAS_HALF_WIDTH_GAUSS * units_per_gauss,
            scale_range: PAPER_SCALE_RANGE,
            init: Init::Reinitialize,
            seed: 0,
            parallel: true,
        }
    }

    fn bounds(&self) -> Result<Bounds<6>, CalibError> {
        let h = self.bias_half_width;
        if !(h.is_finite() && h > 0.0) {
            return Err(CalibError::BadOption {
                name: "bias-half-width",
                value: h,
                why: "must be a positive number in the data's unit",
            });
        }
        let (lo, hi) = self.scale_range;
        Ok(Bounds::new(
            [-h, -h, -h, lo, lo, lo],
            [h, h, h, hi, hi, hi],
        )?)
    }
}

/// One sample's result.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PerSampleFit {
    /// Bias `b`, data unit.
    pub bias: [f64; 3],
    /// Diagonal scale `s` (`m = diag(s) me + b`).
    pub scale: [f64; 3],
    /// Final `f_i`, data unit.
    pub fitness: f64,
    /// PSO iterations run.
    pub iterations: usize,
}

impl PerSampleFit {
    /// This sample's parameters as a [`Calibration`].
    pub fn calibration(&self) -> Calibration {
        Calibration::from_bias_scale(self.bias, self.scale)
    }

    /// `m_cal = S^-1 (m - b)` for this sample's own `m`.
    pub fn apply(&self, m: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|j| (m[j] - self.bias[j]) / self.scale[j])
    }
}

/// Paper eq. 9 for one sample: `| ||S^-1 (m - b)|| - f_ref |`; +inf where
/// the expression is undefined (a zero scale with `m = b`).
///
/// ```
/// let e = calib::per_sample::fitness(&[0.3, 0.4, 0.0], 0.4, &[0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
/// assert!((e - 0.1).abs() < 1e-15);
/// ```
#[inline]
pub fn fitness(m: &[f64; 3], f_ref: f64, x: &[f64; 6]) -> f64 {
    eq9(m, f_ref, x[0], x[1], x[2], x[3], x[4], x[5])
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn eq9(m: &[f64; 3], f_ref: f64, bx: f64, by: f64, bz: f64, sx: f64, sy: f64, sz: f64) -> f64 {
    let u = (m[0] - bx) / sx;
    let v = (m[1] - by) / sy;
    let w = (m[2] - bz) / sz;
    let e = ((u * u + v * v + w * w).sqrt() - f_ref).abs();
    if e.is_nan() {
        f64::INFINITY
    } else {
        e
    }
}

/// Eq. 9 as a swarm objective, batched across particles so it vectorises.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleObjective {
    /// The raw sample, data unit.
    pub m: [f64; 3],
    /// Its reference magnitude, data unit.
    pub f_ref: f64,
}

impl Objective<6> for SampleObjective {
    #[inline]
    fn eval(&self, x: &[f64; 6]) -> f64 {
        fitness(&self.m, self.f_ref, x)
    }

    #[inline]
    fn eval_batch(&self, batch: Batch<'_, 6>, out: &mut [f64]) {
        let n = out.len();
        let [bx, by, bz, sx, sy, sz] = batch.coords();
        let (bx, by, bz, sx, sy, sz) = (&bx[..n], &by[..n], &bz[..n], &sx[..n], &sy[..n], &sz[..n]);
        for i in 0..n {
            out[i] = eq9(
                &self.m, self.f_ref, bx[i], by[i], bz[i], sx[i], sy[i], sz[i],
            );
        }
    }
}

/// The seed of sample `index`: the `index + 1`-th output of SplitMix64
/// started at `seed`, so nearby indices get unrelated streams.
///
/// ```
/// use calib::per_sample::sample_seed;
/// assert_ne!(sample_seed(1, 0), sample_seed(1, 1));
/// assert_eq!(sample_seed(7, 42), 7_047_080_995_384_433_728);
/// assert_eq!(sample_seed(u64::MAX, u64::MAX), 13_029_008_266_876_403_067);
/// ```
pub fn sample_seed(seed: u64, index: u64) -> u64 {
    swarm::SplitMix64::new(seed).skip(index).next_u64()
}

/// Runs the method chunk by chunk, keeping what carries from one chunk to the
/// next (the swarm, with [`Init::CarryOver`]).
#[derive(Debug, Clone)]
pub struct PerSampleRunner {
    options: PerSampleOptions,
    template: Swarm<6>,
    carried: Option<Swarm<6>>,
}

impl PerSampleRunner {
    /// Validates the options (box, PSO settings).
    pub fn new(options: PerSampleOptions) -> Result<PerSampleRunner, CalibError> {
        let template = Swarm::new(options.settings.clone(), options.bounds()?, options.seed)?;
        Ok(PerSampleRunner {
            options,
            template,
            carried: None,
        })
    }

    /// The options in use.
    pub fn options(&self) -> &PerSampleOptions {
        &self.options
    }

    /// Calibrates `mag[k]` against `f_ref[k]` (both data unit); `first_index`
    /// is the global index of `mag[0]` in the log (it seeds each sample).
    ///
    /// ```
    /// use calib::per_sample::{PerSampleOptions, PerSampleRunner};
    /// let opts = PerSampleOptions::paper(1.0, swarm::Settings::default()); // gauss
    /// let mut runner = PerSampleRunner::new(opts)?;
    /// let fits = runner.run_chunk(&[[0.3, -0.1, 0.5]], &[0.55], 0)?;
    /// assert!(fits[0].fitness < 1e-3);
    /// # Ok::<(), calib::CalibError>(())
    /// ```
    pub fn run_chunk(
        &mut self,
        mag: &[[f64; 3]],
        f_ref: &[f64],
        first_index: usize,
    ) -> Result<Vec<PerSampleFit>, CalibError> {
        check(mag, f_ref, first_index)?;
        let seed = self.options.seed;
        let fit = |swarm: &mut Swarm<6>, m: &[f64; 3], f: f64| {
            let out = swarm.minimize(&SampleObjective { m: *m, f_ref: f });
            let p = out.best_position;
            PerSampleFit {
                bias: [p[0], p[1], p[2]],
                scale: [p[3], p[4], p[5]],
                fitness: out.best_fitness,
                iterations: out.iterations,
            }
        };
        let fits = match self.options.init {
            Init::Reinitialize if self.options.parallel => mag
                .par_iter()
                .zip(f_ref.par_iter())
                .enumerate()
                .map_init(
                    || self.template.clone(),
                    |swarm, (k, (m, &f))| {
                        swarm.reinitialize(sample_seed(seed, (first_index + k) as u64));
                        fit(swarm, m, f)
                    },
                )
                .collect(),
            Init::Reinitialize => {
                let swarm = &mut self.template;
                mag.iter()
                    .zip(f_ref)
                    .enumerate()
                    .map(|(k, (m, &f))| {
                        swarm.reinitialize(sample_seed(seed, (first_index + k) as u64));
                        fit(swarm, m, f)
                    })
                    .collect()
            }
            Init::CarryOver => {
                let template = &self.template;
                let swarm = self.carried.get_or_insert_with(|| {
                    let mut s = template.clone();
                    s.reinitialize(sample_seed(seed, first_index as u64));
                    s
                });
                mag.iter()
                    .zip(f_ref)
                    .map(|(m, &f)| fit(swarm, m, f))
                    .collect()
            }
        };
        Ok(fits)
    }
}

/// The whole log in chunks of [`CHUNK`], calling `progress(samples_done)`
/// after each chunk (for a progress bar).
///
/// ```
/// use calib::per_sample::{run, PerSampleOptions};
/// let mag = [[0.3, -0.1, 0.5], [0.1, 0.2, 0.45]]; // gauss
/// let opts = PerSampleOptions::paper(1.0, swarm::Settings::paper_improved());
/// let fits = run(&mag, &[0.55, 0.55], opts, |done| eprintln!("{done} samples"))?;
/// let m_cal = fits[1].apply(mag[1]);
/// let magnitude = (m_cal[0].powi(2) + m_cal[1].powi(2) + m_cal[2].powi(2)).sqrt();
/// assert!((magnitude - 0.55).abs() < 1e-3);
/// # Ok::<(), calib::CalibError>(())
/// ```
pub fn run(
    mag: &[[f64; 3]],
    f_ref: &[f64],
    options: PerSampleOptions,
    mut progress: impl FnMut(usize),
) -> Result<Vec<PerSampleFit>, CalibError> {
    if mag.len() != f_ref.len() {
        return Err(CalibError::LengthMismatch {
            what: "f_ref",
            expected: mag.len(),
            got: f_ref.len(),
        });
    }
    let mut runner = PerSampleRunner::new(options)?;
    let mut out = Vec::with_capacity(mag.len());
    for (m, f) in mag.chunks(CHUNK).zip(f_ref.chunks(CHUNK)) {
        out.extend(runner.run_chunk(m, f, out.len())?);
        progress(out.len());
    }
    Ok(out)
}

/// [`run`] on the shared [`Inputs`](crate::Inputs) (only `mag` and `f_ref` are used).
pub fn calibrate(
    inputs: &crate::Inputs<'_>,
    options: PerSampleOptions,
    progress: impl FnMut(usize),
) -> Result<Vec<PerSampleFit>, CalibError> {
    run(inputs.mag, inputs.f_ref, options, progress)
}

fn check(mag: &[[f64; 3]], f_ref: &[f64], first_index: usize) -> Result<(), CalibError> {
    if mag.len() != f_ref.len() {
        return Err(CalibError::LengthMismatch {
            what: "f_ref",
            expected: mag.len(),
            got: f_ref.len(),
        });
    }
    if let Some(k) = mag.iter().position(|m| !m.iter().all(|v| v.is_finite())) {
        return Err(CalibError::NotFinite {
            what: "magnetometer",
            index: first_index + k,
        });
    }
    if let Some(k) = f_ref.iter().position(|f| !(f.is_finite() && *f > 0.0)) {
        return Err(CalibError::NotFinite {
            what: "reference magnitude",
            index: first_index + k,
        });
    }
    Ok(())
}
