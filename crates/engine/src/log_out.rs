//! The calibrated log written while the rows are calibrated.

use std::path::Path;

use logio::{CalibratedWriter, FormattedRows, SensorLogSource};

use crate::fit::{Choice, Fitted};
use crate::reference::Reference;
use crate::row::{output_columns, RowOut};
use crate::run::{calibrate_rows, Calibrated};
use crate::samples::Samples;
use crate::EngineError;

/// [`calibrate_rows`] with the calibrated log written to `output`: every
/// column of `source` (the log `samples` were read from), then
/// [`output_columns`]. The rows are written on their own thread a chunk
/// behind the calibration, so that reading the input's second pass and
/// formatting the rows stay off the critical path. `on_chunk(first_row,
/// rows)` sees every chunk (a progress bar, the demo's truth comparison).
///
/// ```
/// use engine::{calibrate_to_log, fit, Options, Reference, ReferenceSpec, Samples};
/// use logio::{MagUnit, ReadOptions, SensorLog};
/// let dir = tempfile::tempdir().unwrap();
/// let (input, output) = (dir.path().join("log.csv"), dir.path().join("cal.csv"));
/// let mut csv = String::from("t_s,mx,my,mz\n");
/// for k in 0..400 {
///     let (a, b) = (k as f64 * 0.1, k as f64 * 0.0131);
///     let m = [0.5 * a.cos() * b.sin() + 0.1, 0.5 * a.sin() * b.sin(), 0.5 * b.cos() - 0.05];
///     csv += &format!("{},{},{},{}\n", k as f64 * 0.1, m[0], m[1], m[2]);
/// }
/// std::fs::write(&input, csv).unwrap();
/// let read = ReadOptions { mag_unit: Some(MagUnit::Gauss), ..ReadOptions::default() };
/// let (samples, source) = Samples::from_log(SensorLog::read(&input, &read)?);
/// let reference = Reference::build(&samples, &ReferenceSpec::Sphere(None))?;
/// let (fitted, choice) = fit(&samples, &reference, &Options::new(samples.unit()))?;
/// let cal = calibrate_to_log(&samples, &source, reference, fitted, choice, &output, |_, _| {})?;
/// assert!(cal.verdict.pass, "{:?}", cal.verdict.reasons);
/// let written = std::fs::read_to_string(&output).unwrap();
/// assert!(written.starts_with("t_s,mx,my,mz,mx_cal,my_cal,mz_cal,"));
/// assert_eq!(written.lines().count(), 401);
/// # Ok::<(), engine::EngineError>(())
/// ```
pub fn calibrate_to_log(
    samples: &Samples,
    source: &SensorLogSource,
    reference: Reference,
    fitted: Fitted,
    choice: Choice,
    output: &Path,
    mut on_chunk: impl FnMut(usize, &[RowOut]),
) -> Result<Calibrated, EngineError> {
    let per_sample = matches!(fitted, Fitted::PerSample(_));
    let window = matches!(&fitted, Fitted::Set { fit: Some(f), .. } if f.window.is_some());
    let columns = output_columns(per_sample, window);
    std::thread::scope(|scope| {
        // Three stages on threads of their own, in order: the calibration
        // (here), the numbers' formatting, the writing (which also re-reads
        // the input).
        let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, Vec<f64>)>(2);
        let (columns, width) = (&columns, columns.len());
        let rx_rows = FormattedRows::stage(scope, rx, width);
        let writer = scope.spawn(move || -> Result<u64, EngineError> {
            let mut w = CalibratedWriter::create(source, output, columns)?;
            for (first, rows) in rx_rows {
                w.write_rows(first, &rows)?;
            }
            Ok(w.finish()?)
        });
        let result = calibrate_rows(samples, reference, fitted, choice, |start, rows| {
            on_chunk(start, rows);
            let mut values = Vec::with_capacity(rows.len() * width);
            rows.iter().for_each(|r| r.extend_columns(&mut values));
            // A closed channel means the writer failed: its error is reported.
            tx.send((start, values)).is_ok()
        });
        drop(tx);
        writer.join().expect("the writer thread does not panic")?;
        result
    })
}
