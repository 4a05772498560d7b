//! `magswarm calibrate`: raw arguments -> validated options -> the pipeline
//! -> output log, summary, parameters, report and the verdict's exit code.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use calib::per_sample::{PerSampleOptions, PAPER_SCALE_RANGE};
use logio::{ErrorMetrics, MagUnit, Params, ReadOptions, Reference as ParamsReference, SensorLog};
use serde_json::json;

use crate::pipeline::{
    self, units_per_gauss, Calibrated, Method, Reference, ReferenceSpec, RunOptions,
};
use crate::progress::Progress;
use crate::report_data;

/// The PSO update rule of `--pso`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PsoRule {
    /// Paper eq. 7-8: random inertia and the inertial control m.
    Improved,
    /// Paper eq. 5-6.
    Standard,
}

/// The soft-iron model of `--model`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SoftIron {
    /// Bias only.
    Bias,
    /// Bias and a diagonal scale (the paper's six parameters).
    Diag,
    /// Bias and a symmetric 3x3 soft-iron matrix.
    Sym,
}

/// `--reference`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReferenceKind {
    /// The geomagnetic model (`--field-model`) at each GPS fix.
    Model,
    /// A constant radius fitted to the data (for logs with no location).
    Sphere,
}

/// How the log is read: shared by `calibrate` and `apply`.
#[derive(Debug, Clone, clap::Args)]
pub struct InputArgs {
    /// The sensor log (CSV; `-` for stdin).
    #[arg(long, short)]
    pub input: PathBuf,
    /// The calibrated log (CSV; `-` for stdout).
    #[arg(long, short)]
    pub output: PathBuf,
    /// Magnetometer unit: gauss, mG, uT or nT (inferred when absent).
    #[arg(long, value_parser = parse_unit)]
    pub mag_unit: Option<MagUnit>,
    /// UTC time of t_s = 0 (RFC 3339), for logs without a `utc` column.
    #[arg(long)]
    pub start: Option<String>,
    /// Fixed latitude, degrees (logs without GPS columns).
    #[arg(long, requires_all = ["lon", "height_m"], allow_hyphen_values = true)]
    pub lat: Option<f64>,
    /// Fixed longitude, degrees.
    #[arg(long, requires_all = ["lat", "height_m"], allow_hyphen_values = true)]
    pub lon: Option<f64>,
    /// Fixed height above the WGS84 ellipsoid, metres.
    #[arg(long, requires_all = ["lat", "lon"], allow_hyphen_values = true)]
    pub height_m: Option<f64>,
    /// Go on past bad rows: write them with their reasons to this CSV.
    #[arg(long)]
    pub skip_bad_rows: Option<PathBuf>,
    /// Geomagnetic model: igrf14, wmm2025, or a .shc / .COF file.
    #[arg(long, default_value = "igrf14")]
    pub field_model: String,
}

fn parse_unit(s: &str) -> Result<MagUnit, String> {
    s.parse::<MagUnit>().map_err(|e| e.to_string())
}

impl InputArgs {
    /// Reads the log with these options, printing what was assumed.
    pub fn read(&self) -> Result<SensorLog> {
        let start_unix_s = match &self.start {
            Some(s) => Some(
                geomag::parse_rfc3339_unix_seconds(s).with_context(|| format!("--start {s:?}"))?,
            ),
            None => None,
        };
        let fixed_location = self.lat.map(|lat_deg| logio::Position {
            lat_deg,
            lon_deg: self.lon.unwrap_or_default(),
            height_m: self.height_m.unwrap_or_default(),
        });
        let options = ReadOptions {
            mag_unit: self.mag_unit,
            start_unix_s,
            fixed_location,
            skip_bad_rows: self.skip_bad_rows.clone(),
        };
        let log = SensorLog::read(&self.input, &options)?;
        eprintln!(
            "magswarm: {}: {} rows; unit {} ({})",
            log.source.name(),
            log.counts.rows,
            log.unit.name(),
            log.unit_note
        );
        for note in &log.notes {
            eprintln!("magswarm: note: {note}");
        }
        if log.counts.rejected_rows > 0 {
            eprintln!(
                "magswarm: {} bad rows set aside in {}",
                log.counts.rejected_rows,
                self.skip_bad_rows
                    .as_deref()
                    .unwrap_or(Path::new("?"))
                    .display()
            );
        }
        Ok(log)
    }

    /// The model named by `--field-model`.
    pub fn field_model(&self) -> Result<(geomag::Model, String)> {
        let model = crate::field::load_model(&self.field_model)?;
        Ok((model, self.field_model.clone()))
    }
}

/// Arguments of `magswarm calibrate`.
#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    #[command(flatten)]
    /// Input and output.
    pub io: InputArgs,
    /// Calibration method.
    #[arg(long, value_enum, default_value_t = Method::Auto)]
    pub method: Method,
    /// PSO update rule of the per-sample method.
    #[arg(long, value_enum, default_value_t = PsoRule::Improved)]
    pub pso: PsoRule,
    /// Soft-iron model of the one-set methods [default: diag for batch and window
    /// (the paper's), sym for vector].
    #[arg(long, value_enum)]
    pub model: Option<SoftIron>,
    /// The reference magnitude.
    #[arg(long, value_enum, default_value_t = ReferenceKind::Model)]
    pub reference: ReferenceKind,
    /// Seed of every random choice (same seed, same output).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Particles of the per-sample PSO (paper: 18).
    #[arg(long, default_value_t = 18)]
    pub particles: usize,
    /// Iterations of the per-sample PSO (paper: 45).
    #[arg(long, default_value_t = 45)]
    pub iterations: usize,
    /// Inertia weight w (paper: 0.9).
    #[arg(long, default_value_t = 0.9)]
    pub w: f64,
    /// Cognitive coefficient c1 (paper: 2).
    #[arg(long, default_value_t = 2.0)]
    pub c1: f64,
    /// Social coefficient c2 (paper: 2).
    #[arg(long, default_value_t = 2.0)]
    pub c2: f64,
    /// Inertial control m of the improved rule (paper: 0.74).
    #[arg(long, default_value_t = 0.74)]
    pub inertial_control: f64,
    /// PSO time step dt (paper: 1).
    #[arg(long, default_value_t = 1.0)]
    pub dt: f64,
    /// Half-width of the per-sample bias box, gauss (paper: 2).
    #[arg(long, default_value_t = 2.0)]
    pub bias_box_gauss: f64,
    /// Carry each sample's swarm over to the next instead of re-initialising it
    /// (sequential; the default re-initialises, as the paper's eq. 3-4, and runs in parallel).
    #[arg(long)]
    pub carry_over: bool,
    /// Window length of --method window, seconds.
    #[arg(long, default_value_t = 60.0)]
    pub window_s: f64,
    /// Disturbance threshold of --method window, robust sigmas.
    #[arg(long, default_value_t = 4.0)]
    pub disturbance_k: f64,
    /// Write the fitted parameters (JSON) for `magswarm apply`.
    #[arg(long)]
    pub save_params: Option<PathBuf>,
    /// Write the summary (JSON).
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Write the HTML report.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

impl CalibrateArgs {
    /// The validated run options for `log`.
    pub fn run_options(&self, log: &SensorLog) -> Result<RunOptions> {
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
        settings.validate().context("the PSO settings")?;
        let per_sample = PerSampleOptions {
            settings,
            bias_half_width: self.bias_box_gauss * units_per_gauss(log.unit),
            scale_range: PAPER_SCALE_RANGE,
            init: pipeline::init_from_carry(self.carry_over),
            seed: self.seed,
            parallel: !self.carry_over,
        };
        let reference = match self.reference {
            ReferenceKind::Model => {
                let (model, name) = self.io.field_model()?;
                ReferenceSpec::Model(model, name)
            }
            ReferenceKind::Sphere => ReferenceSpec::Sphere(None),
        };
        if !(self.window_s.is_finite() && self.window_s > 0.0) {
            bail!(
                "--window-s {} must be a positive number of seconds",
                self.window_s
            );
        }
        Ok(RunOptions {
            method: self.method,
            model: self.model.map(|m| match m {
                SoftIron::Bias => calib::batch::Model::Bias,
                SoftIron::Diag => calib::batch::Model::Diag,
                SoftIron::Sym => calib::batch::Model::Sym,
            }),
            per_sample,
            seed: self.seed,
            window_s: self.window_s,
            disturbance_k: self.disturbance_k,
            reference,
            keep_rows: false,
        })
    }
}

/// Runs the whole calibration of one log: reference, fit, output pass.
pub fn calibrate_log(
    log: &SensorLog,
    options: &RunOptions,
    output: Option<&Path>,
) -> Result<Calibrated> {
    let reference = Reference::build(log, &options.reference)?;
    let (fitted, choice) = pipeline::fit(log, &reference, options)?;
    if options.method == Method::Auto {
        eprintln!(
            "magswarm: method {} ({})",
            choice.method.name(),
            choice.reason
        );
    }
    let progress = Progress::new(log.len() as u64, "calibrating");
    let out = pipeline::calibrate_rows(log, &reference, fitted, choice, options, output, |n| {
        progress.set(n)
    })?;
    progress.finish();
    Ok(out)
}

/// Runs `magswarm calibrate`; returns the exit code (1 when the verdict fails).
pub fn run(args: &CalibrateArgs) -> Result<u8> {
    let log = args.io.read()?;
    let options = args.run_options(&log)?;
    if args.save_params.is_some() && args.method == Method::PerSample {
        bail!("--save-params: the per-sample method has no single parameter set (its parameters are output columns)");
    }
    let out = calibrate_log(&log, &options, Some(&args.io.output))?;
    let verdict = calib::quality::verdict(&out.quality, &thresholds(constrained(&log, &out)));
    let reference_name = options.reference.name();
    print_summary(&log, &out, &verdict);
    if let Some(path) = &args.save_params {
        let calibration = out
            .calibration
            .context("--save-params: this method gave no single parameter set")?;
        params_for(&log, &out, &options, calibration)?
            .save(path)
            .with_context(|| format!("--save-params {}", path.display()))?;
    }
    if let Some(path) = &args.summary {
        Scored::of(&log, &out, &reference_name)
            .summary(&verdict)
            .save(path)?;
    }
    if let Some(path) = &args.report {
        let data = report_data::for_log(&log, &out, &verdict, &reference_name);
        report_data::write(&data, path)?;
    }
    Ok(if verdict.pass { 0 } else { crate::EXIT_QUALITY })
}

/// The verdict's thresholds: orientation coverage is required only of fits
/// that rest on the magnitude alone (`constrained` false); the vector, dip and
/// course constraints do not need the sensor tumbled.
pub fn thresholds(constrained: bool) -> calib::quality::Thresholds {
    calib::quality::Thresholds {
        min_coverage: if constrained {
            None
        } else {
            calib::quality::Thresholds::default().min_coverage
        },
        ..Default::default()
    }
}

/// True if the method ran rests on more than the magnitude.
fn constrained(log: &SensorLog, out: &Calibrated) -> bool {
    match out.choice.method {
        Method::Vector => true,
        Method::Batch | Method::Window | Method::Auto => {
            log.accel.is_some() && out.quality.dip.is_some()
        }
        Method::PerSample | Method::Ellipsoid => false,
    }
}

/// The params key of the fit's outlier limit on |err| (data unit), with which
/// `apply` scores disturbed rows apart as `calibrate` did.
pub const DISTURBANCE_LIMIT_KEY: &str = "disturbance_limit";

/// The params file content of a one-set calibration.
pub fn params_for(
    log: &SensorLog,
    out: &Calibrated,
    options: &RunOptions,
    calibration: calib::Calibration,
) -> Result<Params> {
    let reference = match &options.reference {
        ReferenceSpec::Model(_, name) => match name.as_str() {
            "igrf14" => ParamsReference::Igrf14,
            "wmm2025" => ParamsReference::Wmm2025,
            path => ParamsReference::ModelFile(path.into()),
        },
        ReferenceSpec::Sphere(_) => ParamsReference::Sphere {
            radius: out.quality.mean_f_ref.context("no reference radius")?,
        },
    };
    let mut params = Params::new(calibration, log.unit, out.choice.method.name(), reference);
    if let Some(limit) = out.disturbance_limit {
        params
            .extra
            .insert(DISTURBANCE_LIMIT_KEY.into(), json!(limit));
    }
    if let Some(fit) = &out.fit {
        params.extra.insert("model".into(), json!(fit.model.name()));
        if let Some(m) = &fit.mounting {
            params.extra.insert("mounting".into(), json!(m));
        }
        let sigma: serde_json::Map<String, serde_json::Value> = fit
            .param_names
            .iter()
            .zip(&fit.param_sigma)
            .map(|(n, s)| (n.to_string(), json!(finite_or_null(*s))))
            .collect();
        params.extra.insert("param_sigma".into(), sigma.into());
    }
    Ok(params)
}

fn finite_or_null(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

fn metrics(s: &calib::metrics::ErrorStats) -> ErrorMetrics {
    ErrorMetrics {
        rmse: s.rmse,
        std: s.std,
        mean: s.mean,
        samples: s.n as u64,
    }
}

/// What a summary file reports of a calibrated log, whichever command made it.
pub struct Scored<'a> {
    /// Rows written.
    pub rows: u64,
    /// The log's unit.
    pub unit: MagUnit,
    /// What the read counted.
    pub counts: logio::LogCounts,
    /// `err` over all rows.
    pub overall: Option<&'a calib::metrics::ErrorStats>,
    /// `err` per section label.
    pub sections: &'a std::collections::BTreeMap<String, calib::metrics::ErrorStats>,
    /// Quality figures.
    pub quality: &'a calib::quality::Quality,
    /// The one parameter set, if any.
    pub calibration: Option<&'a calib::Calibration>,
    /// The method, as the summary names it.
    pub method: String,
    /// Why that method.
    pub reason: String,
    /// The reference's name.
    pub reference: String,
}

impl Scored<'_> {
    /// The view of a `calibrate` run.
    pub fn of<'a>(log: &SensorLog, out: &'a Calibrated, reference: &str) -> Scored<'a> {
        Scored {
            rows: out.rows_written,
            unit: log.unit,
            counts: log.counts,
            overall: out.overall.as_ref(),
            sections: &out.sections,
            quality: &out.quality,
            calibration: out.calibration.as_ref(),
            method: out.choice.method.name().into(),
            reason: out.choice.reason.clone(),
            reference: reference.into(),
        }
    }

    /// The summary file.
    pub fn summary(&self, verdict: &calib::quality::Verdict) -> logio::Summary {
        let overall = self.overall.map(metrics).unwrap_or(ErrorMetrics {
            rmse: 0.0,
            std: 0.0,
            mean: 0.0,
            samples: 0,
        });
        let mut s = logio::Summary::new(self.rows, self.unit, overall);
        s.sections = self
            .sections
            .iter()
            .map(|(k, v)| (k.clone(), metrics(v)))
            .collect();
        s.method = Some(self.method.clone());
        s.reference = Some(self.reference.clone());
        s.verdict = Some(if verdict.pass { "pass" } else { "fail" }.into());
        s.reasons = verdict.reasons.clone();
        s.heading = self.quality.heading.map(|h| logio::HeadingMetrics {
            rms_vs_course_deg: h.rms_deg,
            mean_offset_deg: h.offset_deg,
            samples: h.n as u64,
            min_speed_mps: calib::quality::MIN_COURSE_SPEED_MPS,
        });
        if let Some(c) = self.calibration {
            s.parameters = Some(json!({"bias": c.bias, "soft_iron": c.soft_iron}));
        }
        s.input = Some(self.counts);
        s.extra.insert("method_reason".into(), json!(self.reason));
        s.extra.insert("quality".into(), json!(self.quality));
        s
    }
}

fn print_summary(log: &SensorLog, out: &Calibrated, verdict: &calib::quality::Verdict) {
    let unit = log.unit.name();
    eprintln!(
        "magswarm: {} rows calibrated with {}",
        out.rows_written,
        out.choice.method.name()
    );
    if let Some(s) = &out.overall {
        eprintln!(
            "  all rows      RMSE {:.6} {unit}  STD {:.6}  MEAN {:+.3e}",
            s.rmse, s.std, s.mean
        );
    }
    for (label, s) in &out.sections {
        eprintln!(
            "  section {label:<5} RMSE {:.6} {unit}  STD {:.6}  MEAN {:+.3e}",
            s.rmse, s.std, s.mean
        );
    }
    if let Some(u) = &out.quality.magnitude_undisturbed {
        eprintln!(
            "  undisturbed   RMSE {:.6} {unit}  STD {:.6}  MEAN {:+.3e}  ({} rows flagged as disturbed, scored apart)",
            u.rmse, u.std, u.mean, out.quality.disturbed_samples
        );
    }
    if let Some(h) = &out.quality.heading {
        eprintln!(
            "  heading vs GPS course: {:.2} deg RMS (offset {:+.2} deg, {} rows)",
            h.rms_deg, h.offset_deg, h.n
        );
    }
    eprintln!("  verdict: {}", if verdict.pass { "pass" } else { "FAIL" });
    for r in &verdict.reasons {
        eprintln!("    - {r}");
    }
}
