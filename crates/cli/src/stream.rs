//! `apply` without holding the log: two streaming passes over the input.
//!
//! Pass 1 reads every row with [`LogReader`] and keeps only what the
//! reference field and the vehicle-motion track need: the GPS fixes (runs of
//! an identical consecutive fix keep their first and last, as
//! [`logio::SensorLog`] does) and the GPS speed and course thinned to 10 Hz
//! ([`calib::motion::MotionBuilder`]). Pass 2 reads the rows again and writes
//! each one as soon as its centred gravity window is complete, so it holds
//! only about a second of rows.
//!
//! Memory therefore does not grow with the rows as such, but it does grow
//! with the GPS data: about 130 B per distinct fix (the fix, then the model
//! field at it) and 16 B per 0.1 s of GPS speed. Measured peak RSS on a 50 Hz
//! log with a fix on every fifth row and a speed on every row (`logio`
//! example `memory gen`, 10,000,000 rows, 2,000,000 fixes): 376 MB
//! (`calibrate`, which holds the log's columns: 849 MB).
//!
//! Every value matches the in-memory pipeline bit for bit: the
//! accelerometer, speed and course are rounded to f32 as
//! [`logio::SensorLog`] stores them, and gravity comes from the same
//! [`calib::motion::GravityWindow`] as the in-memory calibration's.

use std::path::Path;

use anyhow::{bail, Context, Result};
use calib::motion::{GravityWindow, MotionBuilder};
use csv::ByteRecord;
use engine::{output_columns, Positions, Reference, ReferenceSpec, RowCalibrator, Sample, Scores};
use logio::{
    Fix, FixCollector, GpsCell, LogCounts, LogError, LogReader, MagUnit, Params, Position,
    RecordWriter, Row,
};

/// What a streaming `apply` needs besides the input and output paths.
pub struct StreamOptions {
    /// The saved parameters (their unit is the log's).
    pub params: Params,
    /// The reference (a sphere's radius is given).
    pub reference: ReferenceSpec,
    /// `--start`: Unix seconds of `t_s = 0`.
    pub start_unix_s: Option<f64>,
    /// `--lat --lon --height-m`, for a log without GPS fixes.
    pub fixed_location: Option<Position>,
    /// `--skip-bad-rows`: set bad rows aside in this CSV instead of stopping.
    pub skip_bad_rows: Option<std::path::PathBuf>,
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

/// What pass 1 keeps.
struct FirstPass {
    fixes: Vec<Fix>,
    motion: MotionBuilder,
    counts: LogCounts,
    first_t_s: f64,
    last_t_s: f64,
    unix_s0: Option<f64>,
    has_gps: bool,
    has_height: bool,
    has_accel: bool,
    header_unit: Option<MagUnit>,
}

/// Reads the log at `input` twice and writes the calibrated log to `output`
/// (`-` for stdout); `progress` is told the rows done in pass 2 out of the
/// first value it is given (the kept rows).
pub fn apply_streaming(
    input: &Path,
    output: &Path,
    options: &StreamOptions,
    mut progress: impl FnMut(u64, u64),
) -> Result<Streamed> {
    let source = logio::SensorLogSource::open(input)?;
    if source.is_same_file(output) {
        return Err(LogError::OutputIsInput {
            file: source.name().to_string(),
        }
        .into());
    }
    let file = source.name().to_string();
    let mut first = first_pass(&source, options)?;
    let notes = notes(&first, options);
    let fixes = std::mem::take(&mut first.fixes);
    let fixes_kept = fixes.len();
    let reference = build_reference(&first, fixes, options, &file)?;
    let total = first.counts.rows;
    let motion = first.motion.finish();
    progress(0, total);

    let mut reader = LogReader::new(&source, options.start_unix_s)?;
    let mut writer = RecordWriter::create(
        output,
        &file,
        reader.header_record(),
        &output_columns(false, false),
    )?;
    let rows = RowCalibrator::from_params(&options.params, reference)?;
    let sensor_to_vehicle = rows.sensor_to_vehicle();
    let mut out = Output {
        writer: &mut writer,
        rows,
        extra: Vec::with_capacity(8),
        written: 0,
    };
    // Each row waits (with a copy of its record) until its gravity window closes.
    let mut gravity = GravityWindow::new(first.has_accel, &motion, sensor_to_vehicle);
    let mut spare: Vec<ByteRecord> = Vec::new();
    let mut rejected = 0u64;
    loop {
        let row = match reader.next_row() {
            Ok(Some(row)) => row,
            Ok(None) => break,
            Err(e) if e.is_row_error() && options.skip_bad_rows.is_some() => {
                rejected += 1;
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        let mut record = spare.pop().unwrap_or_default();
        record.clone_from(reader.record());
        // The accelerometer as `logio::SensorLog` stores it (f32).
        let accel = row.accel.and_then(|a| {
            let a = a.map(|v| v as f32);
            a.iter().all(|v| v.is_finite()).then(|| a.map(f64::from))
        });
        gravity.push(row.t_s, accel, (row, record), |(row, record), g| {
            out.emit(&row, &record, g)?;
            spare.push(record);
            anyhow::Ok(())
        })?;
        if out.written.is_multiple_of(65_536) {
            progress(out.written, total);
        }
    }
    gravity.finish(|(row, record), g| out.emit(&row, &record, g))?;
    if rejected != first.counts.rejected_rows || out.written != total {
        bail!(
            "{file}: the file changed while it was being read (first pass kept {total} rows \
             and rejected {}, second pass {} and {rejected}); do not edit a log during apply",
            first.counts.rejected_rows,
            out.written
        );
    }
    progress(total, total);
    let scores = out.rows.finish(reader.section_labels());
    writer.finish()?;
    Ok(Streamed {
        counts: first.counts,
        scores,
        has_accel: first.has_accel,
        fixes_kept,
        notes,
    })
}

/// Pass 1: counts, fixes, GPS speed rows; writes the rejected rows.
fn first_pass(source: &logio::SensorLogSource, options: &StreamOptions) -> Result<FirstPass> {
    let file = source.name().to_string();
    let mut reader = LogReader::new(source, options.start_unix_s)?;
    let mut rejects = match &options.skip_bad_rows {
        Some(path) => Some(RejectWriter::create(path, reader.header_record())?),
        None => None,
    };
    // The motion track only corrects gravity: not needed without an accelerometer.
    let motion = reader.has_speed() && reader.has_course() && reader.has_accel();
    let mut p = FirstPass {
        fixes: Vec::new(),
        motion: MotionBuilder::default(),
        counts: LogCounts::default(),
        first_t_s: f64::NAN,
        last_t_s: f64::NAN,
        unix_s0: None,
        has_gps: reader.has_gps(),
        has_height: reader.has_height(),
        has_accel: reader.has_accel(),
        header_unit: reader.header_unit(),
    };
    let mut fixes = FixCollector::default();
    loop {
        let row = match reader.next_row() {
            Ok(Some(row)) => row,
            Ok(None) => break,
            Err(e) if e.is_row_error() && rejects.is_some() => {
                let w = rejects.as_mut().expect("checked above");
                w.write(&e, reader.record())?;
                p.counts.rejected_rows += 1;
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        if p.counts.rows == 0 {
            p.first_t_s = row.t_s;
        }
        p.last_t_s = row.t_s;
        p.counts.rows += 1;
        if p.has_accel && row.accel.is_none() {
            p.counts.accel_missing_rows += 1;
        }
        let speed = row.speed_mps as f32;
        if motion && speed.is_finite() {
            p.motion.push(row.t_s, speed, row.course_deg as f32);
        }
        match row.gps {
            GpsCell::Absent => {}
            GpsCell::Zero => p.counts.no_fix_zero_rows += 1,
            GpsCell::Fix {
                lat_deg,
                lon_deg,
                height_m,
            } => {
                p.counts.fix_rows += 1;
                fixes.push(Fix {
                    row: (p.counts.rows - 1) as u32,
                    t_s: row.t_s,
                    line: row.line,
                    lat_deg,
                    lon_deg,
                    height_m: height_m as f32,
                });
            }
        }
    }
    p.fixes = fixes.finish();
    if let Some(w) = rejects {
        w.finish()?;
    }
    p.unix_s0 = reader.unix_s0();
    if p.counts.rows == 0 {
        return Err(if p.counts.rejected_rows > 0 {
            LogError::NoRowsKept {
                file,
                rejected: p.counts.rejected_rows,
            }
        } else {
            LogError::HeaderOnly { file }
        }
        .into());
    }
    if options.fixed_location.is_some() && !p.fixes.is_empty() {
        return Err(LogError::FixedLocationWithGps {
            file,
            column: "lat_deg".into(),
        }
        .into());
    }
    Ok(p)
}

/// The remarks [`logio::SensorLog::from_source`] makes, from pass 1's counts.
fn notes(p: &FirstPass, options: &StreamOptions) -> Vec<String> {
    let mut notes = Vec::new();
    if let Some(h) = p.header_unit.filter(|h| *h != options.params.unit) {
        notes.push(format!(
            "unit {} of the parameters overrides the header's {h}",
            options.params.unit
        ));
    }
    if options.fixed_location.is_some() && p.has_gps {
        notes.push("the GPS columns hold no fix; using the fixed location given".to_string());
    }
    if p.has_gps && !p.has_height && !p.fixes.is_empty() {
        notes.push(
            "no height_m column: GPS fixes are taken at 0 m above the WGS84 ellipsoid".to_string(),
        );
    }
    if p.counts.no_fix_zero_rows > 0 {
        notes.push(format!(
            "{} rows have GPS 0, 0 (no fix): not used as positions",
            p.counts.no_fix_zero_rows
        ));
    }
    if p.counts.accel_missing_rows > 0 {
        notes.push(format!(
            "{} rows have empty accelerometer cells",
            p.counts.accel_missing_rows
        ));
    }
    notes
}

/// The reference as [`Reference::build`] makes it, from pass 1's fixes.
fn build_reference(
    p: &FirstPass,
    fixes: Vec<Fix>,
    options: &StreamOptions,
    file: &str,
) -> Result<Reference> {
    Ok(match &options.reference {
        ReferenceSpec::Sphere(r) => {
            Reference::sphere(r.context("a sphere reference needs its radius")?)
        }
        ReferenceSpec::Model(model, name) => Reference::model(
            model,
            name,
            file,
            options.params.unit,
            &Positions {
                unix_s0: p.unix_s0,
                fixes,
                fixed_location: options.fixed_location,
            },
            (p.first_t_s, p.last_t_s),
        )?,
    })
}

/// Pass 2's per-row work: the calibrated columns, the metrics, the write.
struct Output<'w> {
    writer: &'w mut RecordWriter,
    rows: RowCalibrator,
    extra: Vec<f64>,
    written: u64,
}

impl Output<'_> {
    fn emit(&mut self, row: &Row, record: &ByteRecord, gravity: Option<[f64; 3]>) -> Result<()> {
        let out = self.rows.push(&Sample {
            t_s: row.t_s,
            mag: row.mag,
            gravity,
            speed_mps: f64::from(row.speed_mps as f32),
            course_deg: f64::from(row.course_deg as f32),
            section: row.section,
        });
        self.extra.clear();
        out.extend_columns(&mut self.extra);
        self.writer.write(record, &self.extra)?;
        self.written += 1;
        Ok(())
    }
}

/// The `--skip-bad-rows` file, in the format of [`logio::SensorLog`]'s:
/// `line,column,reason`, then the row's own fields under the input's header.
struct RejectWriter {
    path: String,
    out: csv::Writer<std::io::BufWriter<std::fs::File>>,
}

impl RejectWriter {
    fn create(path: &Path, header: &ByteRecord) -> Result<RejectWriter> {
        let name = path.display().to_string();
        let file = std::fs::File::create(path)
            .with_context(|| format!("{name}: cannot create the rejected-rows file"))?;
        let mut out = csv::WriterBuilder::new()
            .flexible(true)
            .from_writer(std::io::BufWriter::new(file));
        let mut record = ByteRecord::new();
        record.push_field(b"line");
        record.push_field(b"column");
        record.push_field(b"reason");
        for field in header.iter() {
            record.push_field(field);
        }
        out.write_byte_record(&record)
            .with_context(|| format!("{name}: write failed"))?;
        Ok(RejectWriter { path: name, out })
    }

    fn write(&mut self, error: &LogError, raw: &ByteRecord) -> Result<()> {
        let mut record = ByteRecord::new();
        record.push_field(error.line().unwrap_or(0).to_string().as_bytes());
        record.push_field(error.column().unwrap_or("").as_bytes());
        record.push_field(error.to_string().as_bytes());
        for field in raw.iter() {
            record.push_field(field);
        }
        self.out
            .write_byte_record(&record)
            .with_context(|| format!("{}: write failed", self.path))
    }

    fn finish(mut self) -> Result<()> {
        self.out
            .flush()
            .with_context(|| format!("{}: write failed", self.path))
    }
}
