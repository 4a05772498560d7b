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
//! [`logio::SensorLog`] stores them, and the gravity window is the running
//! sum of [`calib::motion::GravitySmoother`] in the same order.

use std::collections::VecDeque;
use std::path::Path;

use anyhow::{bail, Context, Result};
use calib::motion::{gravity_only, MotionBuilder, MotionCursor, MotionTrack, GRAVITY_WINDOW_S};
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
    let mut gravity = Lookahead::new(first.has_accel, &motion, sensor_to_vehicle);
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
        gravity.push(row, reader.record(), |r| out.emit(r))?;
        if out.written.is_multiple_of(65_536) {
            progress(out.written, total);
        }
    }
    gravity.finish(|r| out.emit(r))?;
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

/// A row waiting for its gravity window to close.
struct Pending {
    row: Row,
    record: ByteRecord,
    /// The accelerometer as [`logio::SensorLog`] stores it (f32), None where absent.
    accel: Option<[f64; 3]>,
}

/// A row ready to be written, with its smoothed gravity (sensor frame).
struct Ready<'r> {
    row: &'r Row,
    record: &'r ByteRecord,
    gravity: Option<[f64; 3]>,
}

/// [`calib::motion::GravitySmoother`] over a stream: a row leaves once a row
/// more than half the window after it has arrived (or the input ended). The
/// running sum is added to and taken from in the same order as the
/// smoother's, so the means are the same to the bit.
struct Lookahead<'m> {
    has_accel: bool,
    /// Half the gravity window, seconds: 0 unless GPS shows a moving vehicle
    /// (as the smoother decides).
    h: f64,
    motion: MotionCursor<'m>,
    sensor_to_vehicle: Option<[[f64; 3]; 3]>,
    pending: VecDeque<Pending>,
    /// Leading entries of `pending` already in the window.
    pushed: usize,
    window: VecDeque<(f64, [f64; 3])>,
    sum: [f64; 3],
    spare: Vec<ByteRecord>,
    /// The most rows ever waiting: the buffer's bound, for the tests.
    max_pending: usize,
}

impl<'m> Lookahead<'m> {
    fn new(
        has_accel: bool,
        motion: &'m MotionTrack,
        sensor_to_vehicle: Option<[[f64; 3]; 3]>,
    ) -> Lookahead<'m> {
        Lookahead {
            has_accel,
            h: if motion.is_vehicle() {
                0.5 * GRAVITY_WINDOW_S
            } else {
                0.0
            },
            motion: motion.cursor(),
            sensor_to_vehicle,
            pending: VecDeque::new(),
            pushed: 0,
            window: VecDeque::new(),
            sum: [0.0; 3],
            spare: Vec::new(),
            max_pending: 0,
        }
    }

    /// Takes a row in; emits every earlier row whose window it closes.
    fn push(
        &mut self,
        row: Row,
        record: &ByteRecord,
        mut emit: impl FnMut(Ready<'_>) -> Result<()>,
    ) -> Result<()> {
        let h = self.h;
        while let Some(front) = self.pending.front() {
            if self.has_accel && row.t_s <= front.row.t_s + h {
                break;
            }
            self.emit_front(&mut emit)?;
        }
        let mut copy = self.spare.pop().unwrap_or_default();
        copy.clone_from(record);
        let accel = row.accel.and_then(|a| {
            let a = a.map(|v| v as f32);
            a.iter().all(|v| v.is_finite()).then(|| a.map(f64::from))
        });
        self.pending.push_back(Pending {
            row,
            record: copy,
            accel,
        });
        self.max_pending = self.max_pending.max(self.pending.len());
        if !self.has_accel {
            self.emit_front(&mut emit)?;
        }
        Ok(())
    }

    /// Emits the rows still waiting at the end of the input.
    fn finish(&mut self, mut emit: impl FnMut(Ready<'_>) -> Result<()>) -> Result<()> {
        while !self.pending.is_empty() {
            self.emit_front(&mut emit)?;
        }
        Ok(())
    }

    fn emit_front(&mut self, emit: &mut impl FnMut(Ready<'_>) -> Result<()>) -> Result<()> {
        let h = self.h;
        let t_r = self.pending[0].row.t_s;
        let mut gravity = None;
        if self.has_accel {
            while self.pushed < self.pending.len() && self.pending[self.pushed].row.t_s <= t_r + h {
                let p = &self.pending[self.pushed];
                if let Some(a) = p.accel {
                    let m = self.motion.at(p.row.t_s);
                    let m = match &self.sensor_to_vehicle {
                        Some(r) => std::array::from_fn(|k| {
                            r[0][k] * m[0] + r[1][k] * m[1] + r[2][k] * m[2]
                        }),
                        None => m,
                    };
                    let g = gravity_only(a, m);
                    self.window.push_back((p.row.t_s, g));
                    (0..3).for_each(|k| self.sum[k] += g[k]);
                }
                self.pushed += 1;
            }
            while let Some(&(t, g)) = self.window.front() {
                if t >= t_r - h {
                    break;
                }
                (0..3).for_each(|k| self.sum[k] -= g[k]);
                self.window.pop_front();
            }
            if self.pending[0].accel.is_some() && !self.window.is_empty() {
                let k = self.window.len() as f64;
                gravity = Some(self.sum.map(|s| s / k));
            }
        }
        let p = self.pending.pop_front().expect("a pending row");
        self.pushed = self.pushed.saturating_sub(1);
        emit(Ready {
            row: &p.row,
            record: &p.record,
            gravity,
        })?;
        self.spare.push(p.record);
        Ok(())
    }
}

/// Pass 2's per-row work: the calibrated columns, the metrics, the write.
struct Output<'w> {
    writer: &'w mut RecordWriter,
    rows: RowCalibrator,
    extra: Vec<f64>,
    written: u64,
}

impl Output<'_> {
    fn emit(&mut self, r: Ready<'_>) -> Result<()> {
        let row = r.row;
        let out = self.rows.push(&Sample {
            t_s: row.t_s,
            mag: row.mag,
            gravity: r.gravity,
            speed_mps: f64::from(row.speed_mps as f32),
            course_deg: f64::from(row.course_deg as f32),
            section: row.section,
        });
        self.extra.clear();
        out.extend_columns(&mut self.extra);
        self.writer.write(r.record, &self.extra)?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use calib::motion::GravitySmoother;

    /// A 50 Hz log with vibration, gaps in the accelerometer, and GPS speed
    /// and course at 10 Hz with a 5 s outage: time, accelerometer (f32, as
    /// the log stores it), speed, course.
    type Synthetic = (Vec<f64>, Vec<Option<[f64; 3]>>, Vec<f32>, Vec<f32>);

    fn synthetic(rows: usize) -> Synthetic {
        synthetic_at(rows, 10.0)
    }

    /// As [`synthetic`], at `speed_mps` (0: a sensor at a fixed place).
    fn synthetic_at(rows: usize, speed_mps: f32) -> Synthetic {
        let t: Vec<f64> = (0..rows).map(|k| k as f64 * 0.02).collect();
        let accel = (0..rows)
            .map(|k| {
                let x = (k as f64 * 0.37).sin();
                (k % 97 != 5).then(|| [x as f32, (0.5 * x) as f32, (-9.8 + 0.1 * x) as f32])
            })
            .map(|a| a.map(|a| a.map(f64::from)))
            .collect();
        let gps = |k: usize| k.is_multiple_of(5) && !(1000..1250).contains(&k);
        let speed = (0..rows)
            .map(|k| {
                if gps(k) {
                    speed_mps * (1.0 + 0.1 * (k as f32 * 0.01).sin())
                } else {
                    f32::NAN
                }
            })
            .collect();
        let course = (0..rows)
            .map(|k| {
                if gps(k) {
                    (k as f32 * 0.05) % 360.0
                } else {
                    f32::NAN
                }
            })
            .collect();
        (t, accel, speed, course)
    }

    fn row(t_s: f64, accel: Option<[f64; 3]>) -> Row {
        Row {
            line: 0,
            record_index: 0,
            t_s,
            mag: [0.0; 3],
            accel,
            speed_mps: f64::NAN,
            course_deg: f64::NAN,
            gps: GpsCell::Absent,
            section: 0,
        }
    }

    /// Streams `rows` rows; returns each row's gravity and the buffer's bound.
    fn streamed(
        (t, accel, speed, course): &Synthetic,
        rotation: Option<[[f64; 3]; 3]>,
    ) -> (Vec<Option<[f64; 3]>>, usize) {
        let motion = MotionTrack::from_gps(t, speed, course);
        let mut look = Lookahead::new(true, &motion, rotation);
        let mut out = Vec::new();
        let record = ByteRecord::new();
        for (k, &t_s) in t.iter().enumerate() {
            look.push(row(t_s, accel[k]), &record, |r| {
                out.push(r.gravity);
                Ok(())
            })
            .unwrap();
        }
        look.finish(|r| {
            out.push(r.gravity);
            Ok(())
        })
        .unwrap();
        (out, look.max_pending)
    }

    #[test]
    fn the_stream_gives_the_smoothers_gravity_to_the_bit() {
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let turned = Some([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]);
        for (speed_mps, rotation) in [(10.0, None), (10.0, turned), (0.0, None)] {
            let data = synthetic_at(5000, speed_mps);
            let (t, accel, speed, course) = &data;
            let motion = MotionTrack::from_gps(t, speed, course);
            let want: Vec<_> = GravitySmoother::new(t, |r| accel[r], &motion, rotation).collect();
            let (got, _) = streamed(&data, rotation);
            assert_eq!(got.len(), want.len());
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                assert_eq!(g, w, "row {k}, rotation {rotation:?}");
            }
            assert!(got.iter().any(Option::is_none) && got.iter().any(Option::is_some));
        }
    }

    #[test]
    fn the_buffer_holds_half_a_window_of_rows_whatever_the_length() {
        // Rows within half a window after the oldest waiting row, plus the
        // row that closes it.
        let bound = (0.5 * GRAVITY_WINDOW_S / 0.02).round() as usize + 2;
        let (_, short) = streamed(&synthetic(2_000), None);
        let (_, long) = streamed(&synthetic(20_000), None);
        assert_eq!(short, long);
        assert!(long <= bound, "{long} rows buffered, bound {bound}");
    }
}
