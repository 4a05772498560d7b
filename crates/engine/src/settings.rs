//! The settings of `magswarm calibrate`, one flat type for every front end:
//! the binary parses it from its flags (clap, with the `clap` feature), the
//! Python package from its keyword arguments; [`CalibrateSettings::options`]
//! validates it into the engine's [`Options`]. Its [`Default`] is the one
//! list of defaults (the paper's PSO settings, from swarm and calib).

use calib::per_sample::{Init, PerSampleOptions, PAPER_BIAS_HALF_WIDTH_GAUSS, PAPER_SCALE_RANGE};
use logio::MagUnit;

use crate::fit::{from_spelling, units_per_gauss, Method, Options};
use crate::EngineError;

/// The PSO update rule of the per-sample method (`--pso`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum PsoRule {
    /// Paper eq. 7-8: random inertia and the inertial control m.
    Improved,
    /// Paper eq. 5-6.
    Standard,
}

impl PsoRule {
    /// Both rules, in the order of `--pso`'s help.
    pub const ALL: [PsoRule; 2] = [PsoRule::Improved, PsoRule::Standard];

    /// The CLI spelling.
    pub fn name(self) -> &'static str {
        match self {
            PsoRule::Improved => "improved",
            PsoRule::Standard => "standard",
        }
    }
}

impl std::str::FromStr for PsoRule {
    type Err = String;

    /// The CLI spelling back to the rule.
    ///
    /// ```
    /// assert_eq!("standard".parse::<engine::PsoRule>(), Ok(engine::PsoRule::Standard));
    /// assert!("fast".parse::<engine::PsoRule>().unwrap_err().contains("improved, standard"));
    /// ```
    fn from_str(s: &str) -> Result<PsoRule, String> {
        from_spelling("pso", &PsoRule::ALL, PsoRule::name, s)
    }
}

/// `--limits`: the plausibility limits of a fitted calibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Limits {
    /// Judged by the sensor: no limit on |b| (raw phones carry 40-2600 uT of
    /// hard iron), the centre among the samples, W by its principal scales and cond(W).
    Sensor,
    /// A drone autopilot's: |b| at most 4 F, W's entries one by one.
    Autopilot,
}

impl Limits {
    /// Both, in the order of `--limits`'s help.
    pub const ALL: [Limits; 2] = [Limits::Sensor, Limits::Autopilot];

    /// The CLI spelling.
    pub fn name(self) -> &'static str {
        match self {
            Limits::Sensor => "sensor",
            Limits::Autopilot => "autopilot",
        }
    }

    /// The plausibility bounds these limits stand for.
    pub fn plausibility(self) -> calib::batch::Plausibility {
        match self {
            Limits::Sensor => calib::batch::Plausibility::default(),
            Limits::Autopilot => calib::batch::Plausibility::autopilot(),
        }
    }
}

impl std::str::FromStr for Limits {
    type Err = String;

    /// The CLI spelling back to the limits.
    ///
    /// ```
    /// assert_eq!("autopilot".parse::<engine::Limits>(), Ok(engine::Limits::Autopilot));
    /// assert!("loose".parse::<engine::Limits>().unwrap_err().contains("sensor, autopilot"));
    /// ```
    fn from_str(s: &str) -> Result<Limits, String> {
        from_spelling("limits", &Limits::ALL, Limits::name, s)
    }
}

/// Everything `magswarm calibrate` sets besides its input, output and
/// reference, as its flags spell it.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct CalibrateSettings {
    /// Calibration method.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value_t = CalibrateSettings::default().method))]
    pub method: Method,
    /// PSO update rule of the per-sample method.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value_t = CalibrateSettings::default().pso))]
    pub pso: PsoRule,
    /// Soft-iron model of the one-set methods [default: diag for batch and window
    /// (the paper's), sym for vector].
    #[cfg_attr(feature = "clap", arg(long, value_enum))]
    pub model: Option<calib::batch::Model>,
    /// Seed of every random choice (same seed, same output).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CalibrateSettings::default().seed))]
    pub seed: u64,
    /// Particles of the per-sample PSO (paper: 18).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CalibrateSettings::default().particles))]
    pub particles: usize,
    /// Iterations of the per-sample PSO (paper: 45).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CalibrateSettings::default().iterations))]
    pub iterations: usize,
    /// Inertia weight w (paper: 0.9).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CalibrateSettings::default().w))]
    pub w: f64,
    /// Cognitive coefficient c1 (paper: 2).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CalibrateSettings::default().c1))]
    pub c1: f64,
    /// Social coefficient c2 (paper: 2).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CalibrateSettings::default().c2))]
    pub c2: f64,
    /// Inertial control m of the improved rule (paper: 0.74).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CalibrateSettings::default().inertial_control))]
    pub inertial_control: f64,
    /// PSO time step dt (paper: 1).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CalibrateSettings::default().dt))]
    pub dt: f64,
    /// Half-width of the per-sample bias box, gauss (paper: 2).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CalibrateSettings::default().bias_box_gauss))]
    pub bias_box_gauss: f64,
    /// Carry each sample's swarm over to the next instead of re-initialising it
    /// (sequential; the default re-initialises, as the paper's eq. 3-4, and runs in parallel).
    #[cfg_attr(feature = "clap", arg(long))]
    pub carry_over: bool,
    /// Window length of --method window, seconds.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CalibrateSettings::default().window_s))]
    pub window_s: f64,
    /// Disturbance threshold of --method window, robust sigmas.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CalibrateSettings::default().disturbance_k))]
    pub disturbance_k: f64,
    /// Plausibility limits of the fit: the sensor's, or an autopilot's (trimmed sensors).
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value_t = CalibrateSettings::default().limits))]
    pub limits: Limits,
}

impl Default for CalibrateSettings {
    /// `auto`, seed 1, the paper's per-sample PSO (swarm's
    /// [`swarm::Settings::paper_improved`], calib's 2 G bias box), 60 s
    /// windows, 4 sigmas.
    fn default() -> CalibrateSettings {
        let paper = swarm::Settings::paper_improved();
        let (pso, inertial_control) = match paper.rule {
            swarm::Rule::Improved { m } => (PsoRule::Improved, m),
            swarm::Rule::Standard => (PsoRule::Standard, f64::NAN),
        };
        CalibrateSettings {
            method: Method::Auto,
            pso,
            model: None,
            seed: 1,
            particles: paper.particles,
            iterations: paper.max_iterations,
            w: paper.w_start,
            c1: paper.c1,
            c2: paper.c2,
            inertial_control,
            dt: paper.dt,
            bias_box_gauss: PAPER_BIAS_HALF_WIDTH_GAUSS,
            carry_over: false,
            window_s: 60.0,
            disturbance_k: 4.0,
            limits: Limits::Sensor,
        }
    }
}

impl CalibrateSettings {
    /// The engine's options for data in `unit`, or the first setting that is
    /// out of range, named by its flag.
    ///
    /// ```
    /// use engine::{CalibrateSettings, Method};
    /// let settings = CalibrateSettings { method: Method::PerSample, particles: 10, ..Default::default() };
    /// let options = settings.options(logio::MagUnit::MicroTesla)?;
    /// assert_eq!(options.per_sample.settings.particles, 10);
    /// assert_eq!(options.per_sample.bias_half_width, 200.0); // 2 G in uT
    /// let bad = CalibrateSettings { window_s: 0.0, ..Default::default() };
    /// assert!(bad.options(logio::MagUnit::MicroTesla).unwrap_err().to_string().contains("--window-s 0"));
    /// # Ok::<(), engine::EngineError>(())
    /// ```
    pub fn options(&self, unit: MagUnit) -> Result<Options, EngineError> {
        let options = self.build(unit);
        options
            .per_sample
            .settings
            .validate()
            .map_err(|source| EngineError::PsoSettings { source })?;
        if !(self.window_s.is_finite() && self.window_s > 0.0) {
            return Err(EngineError::Setting(format!(
                "--window-s {} must be a positive number of seconds",
                self.window_s
            )));
        }
        Ok(options)
    }

    /// The options, unchecked ([`Options::new`] builds the defaults, which
    /// are valid).
    pub(crate) fn build(&self, unit: MagUnit) -> Options {
        let rule = match self.pso {
            PsoRule::Improved => swarm::Rule::Improved {
                m: self.inertial_control,
            },
            PsoRule::Standard => swarm::Rule::Standard,
        };
        let settings = swarm::Settings {
            particles: self.particles,
            max_iterations: self.iterations,
            w_start: self.w,
            w_end: self.w,
            c1: self.c1,
            c2: self.c2,
            dt: self.dt,
            rule,
            ..swarm::Settings::default()
        };
        Options {
            method: self.method,
            model: self.model,
            per_sample: PerSampleOptions {
                settings,
                bias_half_width: self.bias_box_gauss * units_per_gauss(unit),
                scale_range: PAPER_SCALE_RANGE,
                init: if self.carry_over {
                    Init::CarryOver
                } else {
                    Init::Reinitialize
                },
                seed: self.seed,
                parallel: !self.carry_over,
            },
            seed: self.seed,
            window_s: self.window_s,
            disturbance_k: self.disturbance_k,
            limits: self.limits.plausibility(),
        }
    }
}
