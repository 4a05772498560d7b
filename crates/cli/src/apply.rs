//! `magswarm apply`: saved parameters applied to another log.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use logio::{Params, Reference as ParamsReference};

use crate::calibrate::{summary_for, InputArgs};
use crate::pipeline::{self, Choice, Fitted, Method, Reference, ReferenceSpec, RunOptions};
use crate::progress::Progress;

/// Arguments of `magswarm apply`.
#[derive(Debug, clap::Args)]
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
}

/// Runs `magswarm apply`.
pub fn run(args: &ApplyArgs) -> Result<u8> {
    let params = Params::load(&args.params)?;
    let mut io = args.io.clone();
    match io.mag_unit {
        Some(u) if u != params.unit => bail!(
            "--mag-unit {} differs from the unit {} of the parameters in {}",
            u.name(),
            params.unit.name(),
            args.params.display()
        ),
        _ => io.mag_unit = Some(params.unit),
    }
    let log = io.read()?;
    let reference = match &params.reference {
        ParamsReference::Sphere { radius } => ReferenceSpec::Sphere(Some(*radius)),
        other => {
            let name = other.name();
            let model = crate::field::load_model(&name)
                .with_context(|| format!("the reference of {}", args.params.display()))?;
            ReferenceSpec::Model(model, name)
        }
    };
    let mounting: Option<calib::batch::Mounting> = match params.extra.get("mounting") {
        Some(v) => Some(
            serde_json::from_value(v.clone())
                .with_context(|| format!("{}: key \"mounting\"", args.params.display()))?,
        ),
        None => None,
    };
    let calibration = params.calibration;
    let fitted = Fitted::Set {
        fit: None,
        calibration,
        heading_calibration: mounting
            .as_ref()
            .map(|m| calib::vector::vehicle_calibration(&calibration, m)),
    };
    let options = RunOptions {
        method: Method::Batch,
        model: None,
        per_sample: calib::per_sample::PerSampleOptions::paper(1.0, swarm::Settings::default()),
        seed: 0,
        window_s: 60.0,
        disturbance_k: 4.0,
        reference,
        keep_rows: false,
    };
    let built = Reference::build(&log, &options.reference)?;
    let choice = Choice {
        method: Method::Batch,
        reason: format!(
            "parameters from {} ({})",
            args.params.display(),
            params.method
        ),
    };
    let progress = Progress::new(log.len() as u64, "applying");
    let out = pipeline::calibrate_rows(
        &log,
        &built,
        fitted,
        choice,
        &options,
        Some(&io.output),
        |n| progress.set(n),
    )?;
    progress.finish();
    let verdict = calib::quality::verdict(&out.quality, &crate::calibrate::thresholds(&log, &out));
    if let Some(s) = &out.overall {
        eprintln!(
            "magswarm: {} rows; RMSE {:.6} {} STD {:.6} MEAN {:+.3e}",
            out.rows_written,
            s.rmse,
            log.unit.name(),
            s.std,
            s.mean
        );
    }
    if let Some(path) = &args.summary {
        let mut summary = summary_for(&log, &out, &verdict, &options.reference.name());
        summary.method = Some(format!("apply ({})", params.method));
        summary.save(path)?;
    }
    Ok(0)
}
