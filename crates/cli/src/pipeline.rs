//! One log through the engine, its rows written to the calibrated log on
//! their own thread a chunk behind the calibration, so that reading the
//! input's second pass and formatting the rows stay off the critical path.

use std::path::Path;

use anyhow::Result;
use engine::{output_columns, Calibrated, Method, Options, ReferenceSpec, RowOut, Samples};
use logio::{CalibratedWriter, SensorLogSource};

use crate::progress::Progress;

/// Calibrates `samples` (read from `source`), writing the calibrated log to
/// `output` when given; `keep` sees every calibrated row (the demo's truth
/// comparison).
pub fn calibrate_log(
    samples: &Samples,
    source: &SensorLogSource,
    spec: &ReferenceSpec,
    options: &Options,
    output: Option<&Path>,
    mut keep: impl FnMut(&[RowOut]),
) -> Result<Calibrated> {
    let reference = engine::Reference::build(samples, spec)?;
    let (fitted, choice) = engine::fit(samples, &reference, options)?;
    if options.method == Method::Auto {
        eprintln!(
            "magswarm: method {} ({})",
            choice.method.name(),
            choice.reason
        );
    }
    let per_sample = matches!(fitted, engine::Fitted::PerSample(_));
    let window = matches!(&fitted, engine::Fitted::Set { fit: Some(f), .. } if f.window.is_some());
    let columns = output_columns(per_sample, window);
    let progress = Progress::new(samples.len() as u64, "calibrating");
    let out = std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, Vec<f64>)>(2);
        let writer = output.map(|path| {
            let columns = &columns;
            scope.spawn(move || -> Result<u64> {
                let mut w = CalibratedWriter::create(source, path, columns)?;
                for (first, values) in rx {
                    for (k, row) in values.chunks(columns.len()).enumerate() {
                        w.write_row(first + k, row)?;
                    }
                }
                Ok(w.finish()?)
            })
        });
        let tx = writer.is_some().then_some(tx);
        let result = engine::calibrate_rows(samples, reference, fitted, choice, |start, rows| {
            keep(rows);
            progress.set((start + rows.len()) as u64);
            let Some(tx) = &tx else { return true };
            let mut values = Vec::with_capacity(rows.len() * columns.len());
            rows.iter().for_each(|r| r.extend_columns(&mut values));
            // A closed channel means the writer failed: its error is reported.
            tx.send((start, values)).is_ok()
        });
        drop(tx);
        if let Some(handle) = writer {
            handle.join().expect("the writer thread does not panic")?;
        }
        anyhow::Ok(result?)
    })?;
    progress.finish();
    Ok(out)
}
