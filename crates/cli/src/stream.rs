//! `apply` without holding the log: two streaming passes over the input.
//!
//! Pass 1 ([`LogScan`], as [`logio::SensorLog`] reads) keeps only what the
//! reference field and the vehicle-motion track need: the GPS fixes (runs of
//! an identical consecutive fix keep their first and last) and the GPS speed
//! and course thinned to 10 Hz ([`calib::motion::MotionBuilder`]). Pass 2
//! reads the rows again and writes each one as soon as its centred gravity
//! window is complete, so it holds only about a second of rows.
//!
//! A log without speed or course (a phone's position export) gets them
//! from the smoothed fixes as `calibrate` does
//! ([`engine::Positions::derived_motion`]): pass 1 then keeps each row's
//! time and GPS values (16 B a row) until the fixes are known, and pass 2
//! each row's speed and course (8 B a row).
//!
//! Memory therefore does not grow with the rows as such for a log with
//! speed and course, but it does grow
//! with the GPS data: about 80 B per distinct fix (the fix, then the model
//! field at it) and 40 B per 0.1 s of GPS speed (kept, then the motion
//! track). Measured peak RSS on a 50 Hz log with a fix on every fifth row
//! and a speed on every row (`logio` example `memory gen`, 10,000,000 rows,
//! 2,000,000 fixes), 2026-12-15: 246 MB (`calibrate --method batch --model
//! bias`, which holds the log's columns, 40 B a row there: 674 MB).
//!
//! Every value matches the in-memory calibration bit for bit: the
//! accelerometer, speed and course are rounded to f32 as
//! [`logio::SensorLog`] stores them, gravity comes from the same
//! [`GravityWindow`] (its width from the same fix interval), and each row goes through the same
//! [`engine::RowCalibrator`].

use std::path::Path;

use anyhow::{bail, Context, Result};
use calib::motion::{GravityWindow, MotionBuilder};
use csv::ByteRecord;
use engine::{output_columns, Positions, Reference, ReferenceSpec, RowCalibrator, Sample, Scores};
use logio::{
    FormattedRows, LogCounts, LogError, LogReader, LogScan, Params, ReadOptions, RecordWriter,
};

/// What a streaming `apply` needs besides the input and output paths.
pub struct StreamOptions {
    /// The saved parameters (their unit is the log's).
    pub params: Params,
    /// The reference (a sphere's radius is given).
    pub reference: ReferenceSpec,
    /// `--start`, `--lat --lon --height-m`, `--skip-bad-rows`.
    pub read: ReadOptions,
}

/// The result of a streaming run.
pub struct Streamed {
    /// What pass 1 counted.
    pub counts: LogCounts,
    /// The rows' scores.
    pub scores: Scores,
    /// True if the log has an accelerometer (for the verdict's thresholds).
    pub has_accel: bool,
    /// GPS fixes kept for the reference (the figure memory grows with).
    pub fixes_kept: usize,
    /// Remarks for the user, as [`logio::SensorLog::notes`].
    pub notes: Vec<String>,
}

/// Reads the log of `source` twice and writes the calibrated log to `output`
/// (`-` for stdout); `progress` is told the rows done in pass 2 out of the
/// first value it is given (the kept rows).
pub fn apply_streaming(
    source: &logio::SensorLogSource,
    output: &Path,
    options: &StreamOptions,
    mut progress: impl FnMut(u64, u64),
) -> Result<Streamed> {
    if source.is_same_file(output) {
        return Err(LogError::OutputIsInput {
            file: source.name().to_string(),
        }
        .into());
    }
    let file = source.name().to_string();

    // Pass 1. The motion track only corrects gravity: not needed without an
    // accelerometer. A log without speed or course keeps each row's time and
    // GPS values until the fixes give the missing ones.
    let mut scan = LogScan::new(source, &options.read)?;
    let r = scan.reader();
    let (has_accel, has_speed, has_course) = (r.has_accel(), r.has_speed(), r.has_course());
    let logged_motion = has_speed && has_course;
    let mut motion = MotionBuilder::default();
    let mut rows_gps: Vec<(f64, f32, f32)> = Vec::new();
    while let Some(row) = scan.next_row()? {
        let (speed, course) = (row.speed_mps as f32, row.course_deg as f32);
        if logged_motion {
            if has_accel {
                motion.push(row.t_s, speed, course);
            }
        } else {
            rows_gps.push((row.t_s, speed, course));
        }
    }
    let first = scan.finish()?;
    let unit = options.params.unit;
    let mut notes = Vec::new();
    if let Some(h) = first.header_unit.filter(|h| *h != unit) {
        notes.push(format!(
            "unit {unit} of the parameters overrides the header's {h}"
        ));
    }
    notes.extend(first.notes());
    let (counts, fixes_kept, total) = (first.counts, first.fixes.len(), first.counts.rows);
    let positions = Positions {
        unix_s0: first.unix_s0,
        fixes: first.fixes,
        fixed_location: first.fixed_location,
    };
    // Speed and course where the log lacks them, as `calibrate` derives them.
    let times: Vec<f64> = rows_gps.iter().map(|r| r.0).collect();
    let derivable = if logged_motion {
        None
    } else {
        positions.derived_motion(&times)
    };
    let derived = derivable.map(|d| {
        notes.push(d.note(has_speed, has_course));
        rows_gps
            .iter()
            .zip(&d.rows)
            .map(|(&(t, v, c), &(dv, dc))| {
                let gps = (
                    if has_speed { v } else { dv },
                    if has_course { c } else { dc },
                );
                if has_accel {
                    motion.push(t, gps.0, gps.1);
                }
                gps
            })
            .collect::<Vec<(f32, f32)>>()
    });
    drop((times, rows_gps));
    let reference = match &options.reference {
        ReferenceSpec::Sphere(r) => {
            Reference::sphere(r.context("a sphere reference needs its radius")?)
        }
        ReferenceSpec::Model(model, name) => {
            Reference::model(model, name, &file, unit, &positions, first.span_s)?
        }
    };
    let motion = if logged_motion || derived.is_some() {
        motion
            .finish()
            .with_fix_interval(positions.fix_interval_s())
    } else {
        motion.finish()
    };
    progress(0, total);

    // Pass 2: each row waits (with a copy of its record) until its gravity
    // window closes; the calibrated rows go in chunks, in order, to a thread
    // that formats and writes them.
    let mut reader = LogReader::new(source, options.read.start_unix_s)?;
    let columns = output_columns(false, false);
    let mut writer = RecordWriter::create(output, &file, reader.header_record(), &columns)?;
    let rows = RowCalibrator::from_params(&options.params, reference);
    let mut gravity = GravityWindow::new(has_accel, &motion, rows.sensor_to_vehicle());
    let width = columns.len();
    let (read, rows, written) = std::thread::scope(|scope| {
        // The numbers are formatted on a thread between this one and the
        // writer's.
        let (tx, rx) = std::sync::mpsc::sync_channel::<(Vec<ByteRecord>, Vec<f64>)>(2);
        let rx_rows = FormattedRows::stage(scope, rx, width);
        let (back, returned) = std::sync::mpsc::channel::<Vec<ByteRecord>>();
        let writing = scope.spawn(move || -> Result<(), LogError> {
            for (records, rows) in rx_rows {
                for (k, record) in records.iter().enumerate() {
                    writer.write_formatted(record, &rows, k)?;
                }
                // The reader may be done: then the records are not wanted back.
                let _ = back.send(records);
            }
            writer.finish()
        });
        let mut out = Output {
            rows,
            derived: derived.as_deref(),
            chunk: Chunk::default(),
            tx,
            returned,
            spare: Vec::new(),
            written: 0,
        };
        let mut rejected = 0u64;
        let read = (|| -> Result<u64> {
            loop {
                let row = match reader.next_row() {
                    Ok(Some(row)) => row,
                    Ok(None) => break,
                    Err(e) if e.is_row_error() && options.read.skip_bad_rows.is_some() => {
                        rejected += 1;
                        continue;
                    }
                    Err(e) => return Err(e.into()),
                };
                let mut record = out.spare.pop().unwrap_or_default();
                record.clone_from(reader.record());
                // The accelerometer as `logio::SensorLog` stores it (f32).
                let accel = row.accel.and_then(|a| {
                    let a = a.map(|v| v as f32);
                    a.iter().all(|v| v.is_finite()).then(|| a.map(f64::from))
                });
                gravity.push(row.t_s, accel, (row, record), |(row, rec), g| {
                    out.emit(row, rec, g)
                })?;
                if out.written.is_multiple_of(65_536) {
                    progress(out.written, total);
                }
            }
            gravity.finish(|(row, rec), g| out.emit(row, rec, g))?;
            out.send()?;
            Ok(rejected)
        })();
        let Output {
            rows, written, tx, ..
        } = out;
        drop(tx);
        // A write error ends the writer first: it is the one to report.
        let writing = writing.join().expect("the writer thread does not panic");
        (
            writing.map_err(anyhow::Error::from).and(read),
            rows,
            written,
        )
    });
    let rejected = read?;
    if rejected != counts.rejected_rows || written != total {
        bail!(
            "{file}: the file changed while it was being read (first pass kept {total} rows \
             and rejected {}, second pass {written} and {rejected}); do not edit a log during apply",
            counts.rejected_rows,
        );
    }
    progress(total, total);
    let scores = rows.finish(reader.section_labels());
    Ok(Streamed {
        counts,
        scores,
        has_accel,
        fixes_kept,
        notes,
    })
}

/// Rows pass 2 hands to the writer thread at a time.
const WRITE_CHUNK_ROWS: usize = 4096;

/// The calibrated rows gathered for the writer: the input records and the
/// extra columns' values, row after row.
#[derive(Default)]
struct Chunk {
    records: Vec<ByteRecord>,
    values: Vec<f64>,
}

/// Pass 2's per-row work: the calibrated columns, the metrics, the chunks.
struct Output<'d> {
    rows: RowCalibrator,
    /// Each row's speed and course, where the fixes gave what the log lacks.
    derived: Option<&'d [(f32, f32)]>,
    chunk: Chunk,
    tx: std::sync::mpsc::SyncSender<(Vec<ByteRecord>, Vec<f64>)>,
    /// Chunks the writer is done with, for reuse.
    returned: std::sync::mpsc::Receiver<Vec<ByteRecord>>,
    /// Records written, for reuse.
    spare: Vec<ByteRecord>,
    written: u64,
}

impl Output<'_> {
    fn emit(
        &mut self,
        row: logio::Row,
        record: ByteRecord,
        gravity: Option<[f64; 3]>,
    ) -> Result<()> {
        let (speed, course) = match self.derived {
            Some(d) => d[self.written as usize],
            None => (row.speed_mps as f32, row.course_deg as f32),
        };
        let out = self.rows.push(&Sample {
            t_s: row.t_s,
            mag: row.mag,
            gravity,
            speed_mps: f64::from(speed),
            course_deg: f64::from(course),
            section: row.section,
        });
        out.extend_columns(&mut self.chunk.values);
        self.chunk.records.push(record);
        self.written += 1;
        if self.chunk.records.len() == WRITE_CHUNK_ROWS {
            self.send()?;
        }
        Ok(())
    }

    /// Sends the rows gathered so far to the writer.
    fn send(&mut self) -> Result<()> {
        if self.chunk.records.is_empty() {
            return Ok(());
        }
        let mut next = self.returned.try_recv().unwrap_or_default();
        self.spare.append(&mut next);
        let records = std::mem::replace(&mut self.chunk.records, next);
        let values = std::mem::take(&mut self.chunk.values);
        // A closed channel means the writer failed: its error is reported.
        self.tx
            .send((records, values))
            .map_err(|_| anyhow::anyhow!("the writer stopped"))
    }
}
