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
use calib::heading::{magnetic_heading_deg, true_heading_deg};
use calib::metrics::{ErrorStats, SectionStats};
use calib::motion::{gravity_only, MotionBuilder, MotionCursor, MotionTrack, GRAVITY_WINDOW_S};
use calib::quality::{Quality, QualityAccumulator, QualitySample};
use calib::Calibration;
use csv::ByteRecord;
use logio::{GpsCell, LogCounts, LogError, LogReader, MagUnit, Position, RecordWriter, Row};

use crate::pipeline::{self, output_columns, Reference};

/// Where `F_ref` comes from in a streaming run.
pub enum StreamReference {
    /// The model at each GPS fix (or at the fixed location).
    Model(geomag::Model, String),
    /// A constant radius, data unit.
    Sphere(f64),
}

/// What a streaming `apply` needs besides the input and output paths.
pub struct StreamOptions {
    /// The magnetometer unit of the log (the parameters' unit).
    pub unit: MagUnit,
    /// The calibration of the magnetic field, sensor frame.
    pub calibration: Calibration,
    /// The mounting of a vector fit: heading and gravity are taken in the
    /// vehicle frame through it.
    pub mounting: Option<calib::batch::Mounting>,
    /// The reference.
    pub reference: StreamReference,
    /// `--start`: Unix seconds of `t_s = 0`.
    pub start_unix_s: Option<f64>,
    /// `--lat --lon --height-m`, for a log without GPS fixes.
    pub fixed_location: Option<Position>,
    /// `--skip-bad-rows`: set bad rows aside in this CSV instead of stopping.
    pub skip_bad_rows: Option<std::path::PathBuf>,
    /// Rows whose |err| exceeds this are scored as disturbed (the fit's
    /// outlier limit, from the params file).
    pub disturbance_limit: Option<f64>,
}

/// The result of a streaming run.
pub struct Streamed {
    /// Rows written (the kept rows).
    pub rows_written: u64,
    /// What pass 1 counted.
    pub counts: LogCounts,
    /// `err` over all rows.
    pub overall: Option<ErrorStats>,
    /// `err` per section label.
    pub sections: std::collections::BTreeMap<String, ErrorStats>,
    /// Quality figures.
    pub quality: Quality,
    /// True if the log has an accelerometer (for the verdict's thresholds).
    pub has_accel: bool,
    /// GPS fixes kept for the reference (the figure memory grows with).
    pub fixes_kept: usize,
    /// Remarks for the user, as [`logio::SensorLog::notes`].
    pub notes: Vec<String>,
}

/// A kept GPS fix: the row's time and position, height rounded to f32 as
/// [`logio::Fix`] keeps it.
#[derive(Debug, Clone, Copy)]
struct FixRow {
    line: u64,
    t_s: f64,
    lat_deg: f64,
    lon_deg: f64,
    height_m: f32,
}

/// What pass 1 keeps.
struct FirstPass {
    fixes: Vec<FixRow>,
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
    let first = first_pass(&source, options)?;
    let notes = notes(&first, options);
    let reference = build_reference(&first, options, &file)?;
    let fixes_kept = first.fixes.len();
    let total = first.counts.rows;
    drop(first.fixes);
    let motion = first.motion.finish();
    let sensor_to_vehicle = options.mounting.map(|m| m.sensor_to_vehicle);
    progress(0, total);

    let mut reader = LogReader::new(&source, options.start_unix_s)?;
    let mut writer = RecordWriter::create(
        output,
        &file,
        reader.header_record(),
        &output_columns(false, false),
    )?;
    let mut out = Output {
        writer: &mut writer,
        cursor: reference.cursor(),
        calibration: options.calibration,
        heading_calibration: options
            .mounting
            .as_ref()
            .map(|m| calib::vector::vehicle_calibration(&options.calibration, m)),
        sensor_to_vehicle,
        has_speed: false,
        has_course: false,
        sections: SectionStats::default(),
        quality: QualityAccumulator::default(),
        disturbance_limit: options.disturbance_limit,
        extra: Vec::with_capacity(8),
        written: 0,
    };
    out.has_speed = reader.has_speed();
    out.has_course = reader.has_course();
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
    let labels = reader.section_labels().to_vec();
    let Output {
        sections,
        quality,
        calibration,
        written,
        ..
    } = out;
    writer.finish()?;
    Ok(Streamed {
        rows_written: written,
        counts: first.counts,
        overall: sections.overall(),
        sections: sections
            .sections()
            .into_iter()
            .filter(|(label, _)| *label != 0)
            .map(|(label, s)| (labels[label as usize].clone(), s))
            .collect(),
        quality: quality.finish(Some(&calibration)),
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
    let mut pending_fix: Option<FixRow> = None;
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
                let fix = FixRow {
                    line: row.line,
                    t_s: row.t_s,
                    lat_deg,
                    lon_deg,
                    height_m: height_m as f32,
                };
                let same = p.fixes.last().is_some_and(|f| {
                    f.lat_deg == lat_deg && f.lon_deg == lon_deg && f.height_m == fix.height_m
                });
                if same {
                    pending_fix = Some(fix);
                } else {
                    p.fixes.extend(pending_fix.take());
                    p.fixes.push(fix);
                }
            }
        }
    }
    p.fixes.extend(pending_fix.take());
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
    p.fixes.shrink_to_fit();
    Ok(p)
}

/// The remarks [`logio::SensorLog::from_source`] makes, from pass 1's counts.
fn notes(p: &FirstPass, options: &StreamOptions) -> Vec<String> {
    let mut notes = Vec::new();
    if let Some(h) = p.header_unit.filter(|h| *h != options.unit) {
        notes.push(format!(
            "unit {} of the parameters overrides the header's {h}",
            options.unit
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
fn build_reference(p: &FirstPass, options: &StreamOptions, file: &str) -> Result<Reference> {
    let (model, name) = match &options.reference {
        StreamReference::Sphere(r) => return Ok(Reference::Sphere(*r)),
        StreamReference::Model(model, name) => (model, name),
    };
    pipeline::model_reference(
        model,
        name,
        file,
        options.unit,
        p.unix_s0,
        p.fixes.iter().map(|f| pipeline::GpsFix {
            t_s: f.t_s,
            lat_deg: f.lat_deg,
            lon_deg: f.lon_deg,
            height_m: f.height_m,
            line: f.line,
        }),
        options.fixed_location,
        (p.first_t_s, p.last_t_s),
    )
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
struct Output<'w, 'r> {
    writer: &'w mut RecordWriter,
    cursor: crate::pipeline::RefCursor<'r>,
    calibration: Calibration,
    heading_calibration: Option<Calibration>,
    sensor_to_vehicle: Option<[[f64; 3]; 3]>,
    has_speed: bool,
    has_course: bool,
    sections: SectionStats,
    quality: QualityAccumulator,
    disturbance_limit: Option<f64>,
    extra: Vec<f64>,
    written: u64,
}

impl Output<'_, '_> {
    fn emit(&mut self, r: Ready<'_>) -> Result<()> {
        let row = r.row;
        let p = self.cursor.at(row.t_s);
        let m_cal = self.calibration.apply(row.mag);
        let m_heading = self.heading_calibration.map_or(m_cal, |h| h.apply(row.mag));
        let accel_heading = r
            .gravity
            .map(|a| self.sensor_to_vehicle.map_or(a, |rot| mul(&rot, a)));
        let err = norm(m_cal) - p.f;
        let heading = magnetic_heading_deg(m_heading, accel_heading).unwrap_or(f64::NAN);
        let heading_true = match p.d_deg {
            Some(d) if heading.is_finite() => true_heading_deg(heading, d),
            _ => f64::NAN,
        };
        self.sections.push(err, row.section);
        self.quality.push(&QualitySample {
            m_cal,
            f_ref: p.f,
            heading_deg: heading_true.is_finite().then_some(heading_true),
            course_deg: self.has_course.then(|| f64::from(row.course_deg as f32)),
            speed_mps: self.has_speed.then(|| f64::from(row.speed_mps as f32)),
            accel: r.gravity,
            inclination_deg: p.i_deg,
            disturbed: self.disturbance_limit.is_some_and(|l| err.abs() > l),
        });
        self.extra.clear();
        self.extra.extend_from_slice(&m_cal);
        self.extra.extend([p.f, err, heading, heading_true]);
        self.writer.write(r.record, &self.extra)?;
        self.written += 1;
        Ok(())
    }
}

fn mul(r: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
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
