//! `magswarm apply`: saved parameters applied to another log, streamed (see
//! [`crate::stream`]: memory independent of the number of rows).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use engine::{ReferenceSpec, RunInfo};
use logio::{MagUnit, Params, Reference as ParamsReference};

use crate::calibrate::{print_verdict, InputArgs, VerdictMode};
use crate::progress::Progress;
use crate::stream::{apply_streaming, StreamOptions, Streamed};

/// Arguments of `magswarm apply`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("logs").required(true).args(["input"])))]
#[command(group(clap::ArgGroup::new("outputs").required(true).args(["output"])))]
pub struct ApplyArgs {
    /// Parameters written by `calibrate --save-params`.
    #[arg(long)]
    pub params: PathBuf,
    #[command(flatten)]
    /// Input and output.
    pub io: InputArgs,
    /// Write the summary (JSON) of the calibrated log.
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// A failed verdict exits 1 (`fail`, as `calibrate`) or only warns (`warn`, exit 0).
    #[arg(long, value_enum, default_value_t = VerdictMode::Fail)]
    pub verdict: VerdictMode,
}

/// Runs `magswarm apply`; returns the exit code (1 when the verdict fails,
/// unless `--verdict warn`).
pub fn run(args: &ApplyArgs) -> Result<u8> {
    let params = Params::load(&args.params)?;
    let io = &args.io;
    if let Some(u) = io.mag_unit.filter(|u| *u != params.unit) {
        bail!(
            "--mag-unit {} differs from the unit {} of the parameters in {}",
            u.name(),
            params.unit.name(),
            args.params.display()
        );
    }
    let reference = match &params.reference {
        ParamsReference::Sphere { radius } => ReferenceSpec::Sphere(Some(*radius)),
        other => {
            let name = other.name();
            let model = crate::field::load_model(&name)
                .with_context(|| format!("the reference of {}", args.params.display()))?;
            ReferenceSpec::Model(model, name)
        }
    };
    let options = StreamOptions {
        params,
        reference,
        read: io.read_options()?,
    };
    let (source, info) = io.open()?;
    let format = info.format;
    let unit = options.params.unit;
    if format != logio::formats::SourceFormat::Csv && unit != MagUnit::MicroTesla {
        bail!(
            "{}: the parameters in {} are in {}, and a {format} log is read in uT; apply parameters that calibrate saved from a log of this kind (they are in uT), or calibrate this log",
            io.input().display(),
            args.params.display(),
            unit.name()
        );
    }
    let mut bar: Option<Progress> = None;
    let out = apply_streaming(&source, io.output(), &options, |done, total| {
        bar.get_or_insert_with(|| Progress::new(total, "applying"))
            .set(done)
    })?;
    if let Some(bar) = bar {
        bar.finish();
    }
    let params = &options.params;
    let unit = params.unit.name();
    eprintln!(
        "magswarm: {}: {} rows; unit {unit} (from the parameters); {} GPS fixes kept",
        io.input().display(),
        out.counts.rows,
        out.fixes_kept
    );
    for note in &out.notes {
        eprintln!("magswarm: note: {note}");
    }
    if let Some(path) = io
        .skip_bad_rows
        .as_ref()
        .filter(|_| out.counts.rejected_rows > 0)
    {
        eprintln!(
            "magswarm: {} bad rows set aside in {}",
            out.counts.rejected_rows,
            path.display()
        );
    }
    if let Some(s) = &out.scores.overall {
        eprintln!(
            "magswarm: {} rows; RMSE {:.6} {unit} STD {:.6} MEAN {:+.3e}",
            out.scores.rows, s.rmse, s.std, s.mean
        );
    }
    // Orientation coverage is required only of fits on the magnitude alone.
    let constrained = engine::constrained(&params.method, out.has_accel, &out.scores.quality);
    let verdict = engine::verdict(&out.scores.quality, constrained);
    print_verdict(&out.scores.quality, &verdict, params.mounting.as_ref());
    if let Some(path) = &args.summary {
        summary(&out, params, &verdict).save(path)?;
    }
    Ok(args.verdict.exit_code(verdict.pass))
}

/// The summary file: that of a batch run with the saved parameters.
fn summary(out: &Streamed, params: &Params, verdict: &calib::quality::Verdict) -> logio::Summary {
    let run = RunInfo {
        unit: params.unit,
        counts: out.counts,
        calibration: Some(params.calibration),
        method: format!("apply ({})", params.method),
        reason: format!("parameters from the params file ({})", params.method),
        reference: params.reference.name(),
        mounting: params.mounting,
        disturbance_limit: params.disturbance_limit,
        limits: None,
    };
    out.scores.summary(&run, verdict)
}
