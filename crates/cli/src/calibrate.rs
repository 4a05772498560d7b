//! `magswarm calibrate`: raw arguments -> validated options -> the pipeline
//! -> output log, summary, parameters, report and the verdict's exit code.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use engine::{CalibrateSettings, Calibrated, Method, Options, ReferenceSpec, Samples};
use logio::autopilot::{AutopilotFormat, AutopilotParams};
use logio::formats::{self, MagChoice, SourceFormat};
use logio::{MagUnit, ReadOptions, SensorLog, SensorLogSource};

use crate::pipeline::calibrate_log;
use crate::report_data;

/// `--verdict`: what a failed quality check does to the exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum VerdictMode {
    /// Exit 1 when the verdict fails (the default).
    Fail,
    /// Print the failed verdict and exit 0 (for scripts that judge themselves).
    Warn,
}

impl VerdictMode {
    /// The exit code of a run whose verdict is `pass`.
    pub fn exit_code(self, pass: bool) -> u8 {
        if pass || self == VerdictMode::Warn {
            0
        } else {
            crate::EXIT_QUALITY
        }
    }
}

/// `--reference`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReferenceKind {
    /// The geomagnetic model (`--field-model`) at each GPS fix.
    Model,
    /// A constant radius fitted to the data (for logs with no location).
    Sphere,
}

/// `--params-format`: the autopilot whose parameters `--save-params` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ParamsFormat {
    /// ArduPilot COMPASS_OFS*/DIA*/ODI*/SCALE* (Mission Planner's NAME,VALUE file).
    Ardupilot,
    /// PX4 CAL_MAGn_*OFF/*SCALE/*ODIAG (QGroundControl's parameter file).
    Px4,
}

impl From<ParamsFormat> for AutopilotFormat {
    fn from(f: ParamsFormat) -> AutopilotFormat {
        match f {
            ParamsFormat::Ardupilot => AutopilotFormat::ArduPilot,
            ParamsFormat::Px4 => AutopilotFormat::Px4,
        }
    }
}

/// What the input was: its format and, for a vehicle or phone log, the
/// magnetometer taken.
#[derive(Debug, Clone)]
pub struct InputInfo {
    /// The format recognised.
    pub format: SourceFormat,
    /// The magnetometer (None for the CSV).
    pub mag: Option<MagChoice>,
}

/// How the log is read: shared by `calibrate` and `apply` (each requires
/// `--input` and `--output`, or `calibrate` a fleet's files and `--output-dir`).
#[derive(Debug, Clone, clap::Args)]
pub struct InputArgs {
    /// The sensor log: the CSV (`-` for stdin), a PX4 .ulg, an ArduPilot .bin, or a Sensor
    /// Logger export (folder or .zip); recognised by content.
    #[arg(long, short)]
    pub input: Option<PathBuf>,
    /// The calibrated log (CSV; `-` for stdout).
    #[arg(long, short)]
    pub output: Option<PathBuf>,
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
    #[command(flatten)]
    /// Which magnetometer of a vehicle or phone log.
    pub source: crate::convert::SourceArgs,
    /// Of a vehicle log, take the magnetometer as the log holds it (ULog `sensor_mag` in its
    /// driver frame, DataFlash `MagX..Z` with the autopilot's calibration in it) instead of
    /// the raw field in the body frame (the default).
    #[arg(long)]
    pub logged_field: bool,
}

fn parse_unit(s: &str) -> Result<MagUnit, String> {
    s.parse::<MagUnit>().map_err(|e| e.to_string())
}

impl InputArgs {
    /// `--input` (clap's groups make it present where it is used).
    pub fn input(&self) -> &Path {
        self.input.as_deref().unwrap_or(Path::new("-"))
    }

    /// `--output` (as `--input`).
    pub fn output(&self) -> &Path {
        self.output.as_deref().unwrap_or(Path::new("-"))
    }

    /// The read options of these flags.
    pub fn read_options(&self) -> Result<ReadOptions> {
        let start_unix_s = match &self.start {
            Some(s) => Some(
                geomag::parse_rfc3339_unix_seconds(s).with_context(|| format!("--start {s:?}"))?,
            ),
            None => None,
        };
        Ok(ReadOptions {
            mag_unit: self.mag_unit,
            start_unix_s,
            fixed_location: self.lat.map(|lat_deg| logio::Position {
                lat_deg,
                lon_deg: self.lon.unwrap_or_default(),
                height_m: self.height_m.unwrap_or_default(),
            }),
            skip_bad_rows: self.skip_bad_rows.clone(),
        })
    }

    /// Opens the input: a sensor-log CSV as it is; a vehicle or phone log
    /// converted to it, in uT (on the raw field unless `--logged-field`),
    /// saying on stderr what was read: the format, topic, instance, field
    /// and frame.
    pub fn open(&self) -> Result<(SensorLogSource, InputInfo)> {
        if logio::same_file(self.output(), self.input()) {
            bail!(
                "{}: the output is the input file; write the calibrated log to another file",
                self.input().display()
            );
        }
        let options = self.source.options(!self.logged_field);
        let input = formats::open_input(self.input(), &options)?;
        if let Some(u) = self
            .mag_unit
            .filter(|u| input.format != SourceFormat::Csv && *u != MagUnit::MicroTesla)
        {
            bail!(
                "--mag-unit {}: a {} log is read in its own unit and converted to uT; leave --mag-unit out",
                u.name(),
                input.format
            );
        }
        for line in &input.notes {
            say!("magswarm: {line}");
        }
        if let Some(m) = &input.mag {
            let how = match (m.field, self.logged_field) {
                (formats::MagField::Raw, _) => "(--logged-field for the field as the log holds it)",
                (formats::MagField::Corrected, true) => "(--logged-field)",
                (formats::MagField::Corrected, false) => "(the log holds no raw field)",
            };
            say!(
                "magswarm: calibrating {} instance {}: {}, in {} {how}",
                m.topic,
                m.instance,
                m.field.describe(),
                m.frame.describe()
            );
        }
        let info = InputInfo {
            format: input.format,
            mag: input.mag,
        };
        Ok((input.source, info))
    }

    /// Reads the log with these options, printing what was assumed; speed
    /// and course come from the smoothed fixes where the log lacks them
    /// ([`Samples::derive_motion`]).
    pub fn read(&self) -> Result<(Samples, SensorLogSource, InputInfo)> {
        let options = self.read_options()?;
        let (source, info) = self.open()?;
        let log = SensorLog::from_source(source, &options)?;
        say!(
            "magswarm: {}: {} rows; unit {} ({})",
            log.source.name(),
            log.counts.rows,
            log.unit.name(),
            log.unit_note
        );
        for note in &log.notes {
            say!("magswarm: note: {note}");
        }
        if log.counts.rejected_rows > 0 {
            say!(
                "magswarm: {} bad rows set aside in {}",
                log.counts.rejected_rows,
                self.skip_bad_rows
                    .as_deref()
                    .unwrap_or(Path::new("?"))
                    .display()
            );
        }
        let (mut samples, source) = Samples::from_log(log);
        if let Some(derived) = samples.derive_motion() {
            say!("magswarm: {derived}");
        }
        Ok((samples, source, info))
    }

    /// The model named by `--field-model`.
    pub fn field_model(&self) -> Result<(geomag::Model, String)> {
        let model = crate::field::load_model(&self.field_model)?;
        Ok((model, self.field_model.clone()))
    }
}

/// Arguments of `magswarm calibrate`.
#[derive(Debug, Clone, clap::Args)]
#[command(group(clap::ArgGroup::new("logs").required(true).args(["input", "files"])))]
#[command(group(clap::ArgGroup::new("outputs").required(true).args(["output", "output_dir"])))]
pub struct CalibrateArgs {
    #[command(flatten)]
    /// Input and output.
    pub io: InputArgs,
    /// A fleet's logs (any of the formats), calibrated one by one, in parallel, into
    /// --output-dir.
    #[arg(conflicts_with = "output", requires = "output_dir")]
    pub files: Vec<PathBuf>,
    /// For a fleet: the folder for each log's calibrated CSV, summary, parameters, report and
    /// messages (named after the log), and the table of them all (summary.csv).
    #[arg(long, conflicts_with_all = ["output", "save_params", "summary", "report"])]
    pub output_dir: Option<PathBuf>,
    #[command(flatten)]
    /// The method and its settings (engine's, with their defaults).
    pub settings: CalibrateSettings,
    /// The reference magnitude.
    #[arg(long, value_enum, default_value_t = ReferenceKind::Model)]
    pub reference: ReferenceKind,
    /// Write the fitted parameters (JSON) for `magswarm apply`, or with --params-format the
    /// autopilot's parameter file.
    #[arg(long)]
    pub save_params: Option<PathBuf>,
    /// Write --save-params as an autopilot's compass parameters (for --mag-instance), in its
    /// own signs and units: ardupilot (COMPASS_OFS*/DIA*/ODI*) or px4 (CAL_MAGn_*).
    #[arg(long, value_enum)]
    pub params_format: Option<ParamsFormat>,
    /// Write the summary (JSON).
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Write the HTML report.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// A failed verdict exits 1 (`fail`) or only warns (`warn`, exit 0).
    #[arg(long, value_enum, default_value_t = VerdictMode::Fail)]
    pub verdict: VerdictMode,
    #[command(flatten)]
    /// Live calibration of a stream.
    pub follow: crate::follow::FollowArgs,
}

impl CalibrateArgs {
    /// The validated options for data in `unit`.
    pub fn options(&self, unit: MagUnit) -> Result<Options> {
        Ok(self.settings.options(unit)?)
    }

    /// The reference of `--reference`.
    pub fn reference(&self) -> Result<ReferenceSpec> {
        Ok(match self.reference {
            ReferenceKind::Model => {
                let (model, name) = self.io.field_model()?;
                ReferenceSpec::Model(model, name)
            }
            ReferenceKind::Sphere => ReferenceSpec::Sphere(None),
        })
    }
}

/// What one calibration gave (the fleet's table).
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The exit code: 0, or 1 when the verdict fails.
    pub code: u8,
    /// The input's format.
    pub format: String,
    /// The magnetometer calibrated, in words.
    pub magnetometer: String,
    /// Rows calibrated.
    pub rows: u64,
    /// The method run.
    pub method: String,
    /// The verdict.
    pub pass: bool,
    /// Why it failed.
    pub reasons: Vec<String>,
    /// The data's unit.
    pub unit: MagUnit,
    /// `err` over all rows.
    pub overall: Option<calib::metrics::ErrorStats>,
    /// The fitted hard iron, if one set was fitted.
    pub bias: Option<[f64; 3]>,
}

/// Runs `magswarm calibrate`; returns the exit code (1 when the verdict fails;
/// for a fleet, the worst of its files').
pub fn run(args: &CalibrateArgs) -> Result<u8> {
    if args.follow.follow {
        return crate::follow::run(args);
    }
    match &args.output_dir {
        Some(dir) => crate::fleet::run(args, dir),
        None => Ok(run_one(args)?.code),
    }
}

/// Calibrates the one log of `args`.
pub fn run_one(args: &CalibrateArgs) -> Result<Outcome> {
    let (samples, source, info) = args.io.read()?;
    let options = args.options(samples.unit())?;
    let spec = args.reference()?;
    if args.save_params.is_some() && args.settings.method == Method::PerSample {
        bail!("--save-params: the per-sample method has no single parameter set (its parameters are output columns)");
    }
    let out = calibrate_log(&samples, &source, &spec, &options, args.io.output())?;
    print_summary(&samples, &out);
    let unit = samples.unit();
    if let Some(path) = &args.save_params {
        let params = out.params(unit).context("--save-params")?;
        match args.params_format {
            None => params
                .save(path)
                .with_context(|| format!("--save-params {}", path.display()))?,
            Some(f) => save_autopilot(&params.calibration, unit, f.into(), args, &info, path)?,
        }
    }
    if let Some(path) = &args.summary {
        out.summary(samples.unit(), samples.counts()).save(path)?;
    }
    if let Some(path) = &args.report {
        report_data::write(&report_data::for_log(&samples, &out), path)?;
    }
    Ok(Outcome {
        code: args.verdict.exit_code(out.verdict.pass),
        format: info.format.name().to_string(),
        magnetometer: match &info.mag {
            Some(m) => format!(
                "{} instance {} ({})",
                m.topic,
                m.instance,
                match m.field {
                    formats::MagField::Raw => "raw",
                    formats::MagField::Corrected => "corrected",
                }
            ),
            None => "mx, my, mz".to_string(),
        },
        rows: out.scores.rows,
        method: out.choice.method.name().to_string(),
        pass: out.verdict.pass,
        reasons: out.verdict.reasons.clone(),
        unit,
        overall: out.scores.overall,
        bias: out.calibration.map(|c| c.bias),
    })
}

/// `--save-params` with `--params-format`: the calibration as the
/// autopilot's compass parameters. PX4's are written in the sensor's frame
/// through the rotation the ULog reader turned the raw field by.
fn save_autopilot(
    cal: &magtypes::Calibration,
    unit: MagUnit,
    format: AutopilotFormat,
    args: &CalibrateArgs,
    info: &InputInfo,
    path: &Path,
) -> Result<()> {
    let rotation = info.mag.as_ref().and_then(|m| m.sensor_to_body);
    let sensor_to_body = rotation.filter(|_| format == AutopilotFormat::Px4);
    let p = AutopilotParams::new(
        cal,
        unit,
        format,
        args.io.source.mag_instance,
        sensor_to_body,
    )
    .context("--save-params")?;
    if info
        .mag
        .as_ref()
        .is_some_and(|m| m.field == formats::MagField::Corrected)
    {
        say!("magswarm: warning: the field calibrated has the autopilot's own calibration in it; the parameters written replace that calibration only when fitted to the raw field");
    }
    for n in &p.notes {
        say!("magswarm: {}: {n}", path.display());
    }
    p.save(path)
        .with_context(|| format!("--save-params {}", path.display()))?;
    say!(
        "magswarm: wrote {} parameters to {}",
        p.values.len(),
        path.display()
    );
    Ok(())
}

fn print_summary(samples: &Samples, out: &Calibrated) {
    let unit = samples.unit().name();
    let (scores, verdict) = (&out.scores, &out.verdict);
    say!(
        "magswarm: {} rows calibrated with {}",
        scores.rows,
        out.choice.method.name()
    );
    if let Some(s) = &scores.overall {
        say!(
            "  all rows      RMSE {:.6} {unit}  STD {:.6}  MEAN {:+.3e}",
            s.rmse,
            s.std,
            s.mean
        );
    }
    for (label, s) in &scores.sections {
        say!(
            "  section {label:<5} RMSE {:.6} {unit}  STD {:.6}  MEAN {:+.3e}",
            s.rmse,
            s.std,
            s.mean
        );
    }
    if let Some(u) = &scores.quality.magnitude_undisturbed {
        say!(
            "  undisturbed   RMSE {:.6} {unit}  STD {:.6}  MEAN {:+.3e}  ({} rows flagged as disturbed, scored apart)",
            u.rmse, u.std, u.mean, scores.quality.disturbed_samples
        );
    }
    let mount = out.fit.as_ref().and_then(|f| f.mounting);
    print_verdict(&scores.quality, verdict, mount.as_ref());
}

/// The heading line and the verdict, as `calibrate` and `apply` print them.
pub fn print_verdict(
    quality: &calib::quality::Quality,
    verdict: &calib::quality::Verdict,
    mount: Option<&calib::batch::Mounting>,
) {
    if let Some(h) = &quality.heading {
        say!(
            "  heading vs GPS course: {:.2} deg RMS over {} rows above {} m/s turning below {} deg/s ({} turning, {} disturbed left out); mean offset {:+.2} deg removed",
            h.rms_deg,
            h.n,
            calib::quality::MIN_COURSE_SPEED_MPS,
            calib::quality::MAX_COURSE_RATE_DPS,
            h.turning,
            h.disturbed,
            h.offset_deg
        );
    }
    if let Some(m) = mount {
        let [r, p, y] = m.roll_pitch_yaw_deg;
        say!(
            "  mount: roll {r:+.2} pitch {p:+.2} yaw {y:+.2} deg (the sensor in the vehicle frame)"
        );
    }
    say!("  verdict: {}", if verdict.pass { "pass" } else { "FAIL" });
    for r in &verdict.reasons {
        say!("    - {r}");
    }
}
