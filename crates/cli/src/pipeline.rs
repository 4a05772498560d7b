//! One log through the engine, with the choice of method and a progress bar
//! on stderr, the calibrated log written by [`engine::calibrate_to_log`].

use std::path::Path;

use anyhow::Result;
use engine::{Calibrated, Method, Options, ReferenceSpec, Samples};
use logio::SensorLogSource;

use crate::progress::Progress;

/// Calibrates `samples` (read from `source`), writing the calibrated log to
/// `output`.
pub fn calibrate_log(
    samples: &Samples,
    source: &SensorLogSource,
    spec: &ReferenceSpec,
    options: &Options,
    output: &Path,
) -> Result<Calibrated> {
    let reference = engine::Reference::build(samples, spec)?;
    let (fitted, choice) = engine::fit(samples, &reference, options)?;
    if options.method == Method::Auto {
        print_choice(&choice);
    }
    let progress = Progress::new(samples.len() as u64, "calibrating");
    let out = engine::calibrate_to_log(
        samples,
        source,
        reference,
        fitted,
        choice,
        output,
        |start, rows| progress.set((start + rows.len()) as u64),
    )?;
    progress.finish();
    Ok(out)
}

/// The automatic method's choice, on stderr.
pub fn print_choice(choice: &engine::Choice) {
    say!(
        "magswarm: method {} ({})",
        choice.method.name(),
        choice.reason
    );
}
