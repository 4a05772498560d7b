//! A whole sensor log in compact column storage, for `calibrate`.
//!
//! Memory per row: `t_s` 8 B; `mag` 12 B as decimal mantissas (24 B when
//! its values have more digits than an `i32` holds: [`Vec3Column`]);
//! accelerometer 12 B (f32); speed and course 8 B per row that has one, or
//! 4 B a row when more than half the rows do ([`SparseColumn`]); section
//! 6 B per run of a label ([`RunColumn`]); plus 40 B per kept GPS fix (runs
//! of an identical fix keep only their first and last row). The route
//! driven to 10,000,000 rows (speed and course on about one row in twelve,
//! 861,995 fixes kept) holds 33.3 B a row and 34.5 MB of fixes, 367.9 MB
//! in all, where plain vectors (54 B a row) held 574.5 MB
//! ([`SensorLog::heap_bytes`] gives the figure of a given log). The storage
//! is sized from the file length, not doubled.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::compact::{RunColumn, SparseColumn, Vec3Column};
use crate::error::LogError;
use crate::reader::{GpsCell, LogReader, Row};
use crate::source::SensorLogSource;
use crate::unit::{infer_unit_of, MagUnit};

/// Options of a read (the CLI's flags).
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    /// `--mag-unit`; None to take it from the header or infer it.
    pub mag_unit: Option<MagUnit>,
    /// `--start`: Unix seconds (UTC) of `t_s = 0`.
    pub start_unix_s: Option<f64>,
    /// `--lat --lon --height-m`: a fixed location for a log without GPS fixes.
    pub fixed_location: Option<Position>,
    /// `--skip-bad-rows`: write rejected rows with their reasons to this CSV
    /// and go on, instead of stopping at the first bad row.
    pub skip_bad_rows: Option<PathBuf>,
}

pub use magtypes::Position;

/// A GPS fix at a row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// Row index (into the log's columns).
    pub row: u32,
    /// The row's time, seconds (the log's `t_s` axis).
    pub t_s: f64,
    /// The row's line in the file (the header is line 1); 0 for samples
    /// that did not come from a file.
    pub line: u64,
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Height above the WGS84 ellipsoid, metres.
    pub height_m: f32,
}

/// Where a row lies between two fixes: interpolate anything evaluated at the
/// fixes (the model field) as `(1 - weight_after) * v[before] + weight_after * v[after]`.
/// Before the first fix and after the last, both indices are that fix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixBracket {
    /// Index into [`SensorLog::fixes`] of the fix at or before the row.
    pub before: usize,
    /// Index of the fix after the row (equal to `before` at the ends).
    pub after: usize,
    /// Weight of `after`, 0..=1, linear in time.
    pub weight_after: f64,
}

/// Counts of what the read saw: nothing is dropped without being counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LogCounts {
    /// Data rows kept (the rows of the columns and of the calibrated output).
    pub rows: u64,
    /// Data rows rejected into the `skip_bad_rows` file.
    pub rejected_rows: u64,
    /// Rows with a valid GPS fix.
    pub fix_rows: u64,
    /// Rows with GPS exactly 0, 0 (a receiver's "no fix"): counted, not used.
    pub no_fix_zero_rows: u64,
    /// Rows of a log with an accelerometer whose accelerometer cells are empty.
    pub accel_missing_rows: u64,
}

/// How each row's UTC time is known.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeBase {
    /// `"t_s"` or `"utc"`: the column that gives each row's time.
    pub column: &'static str,
    /// Unix seconds of `t_s = 0` (`--start`, or the first row's `utc`); None
    /// when the log carries no date.
    pub unix_s0: Option<f64>,
    /// How it was chosen, for the CLI to print.
    pub note: String,
}

/// A sensor log read into columns. All vectors have one entry per kept row,
/// in input order, unless stated otherwise.
#[derive(Debug)]
pub struct SensorLog {
    /// The input, for the calibrated writer's second pass.
    pub source: SensorLogSource,
    /// Header names, trimmed.
    pub headers: Vec<String>,
    /// The magnetometer unit (all magnetometer data stay in it).
    pub unit: MagUnit,
    /// How the unit was chosen, for the CLI to print.
    pub unit_note: String,
    /// How each row's UTC is known.
    pub time: TimeBase,
    /// Seconds: the `t_s` column as given, or `utc` minus `time.unix_s0`;
    /// strictly increasing.
    pub t_s: Vec<f64>,
    /// Magnetometer, sensor frame, in `unit`.
    pub mag: Vec3Column,
    /// Accelerometer, sensor frame, m/s^2; NaN where the row's cells are empty.
    pub accel: Option<Vec<[f32; 3]>>,
    /// GPS ground speed, m/s; NaN where empty.
    pub speed_mps: Option<SparseColumn>,
    /// GPS course over ground, degrees from true north; NaN where empty.
    pub course_deg: Option<SparseColumn>,
    /// GPS fixes in row order (only rows with a fix; of a run of identical
    /// consecutive fixes only the first and last row).
    pub fixes: Vec<Fix>,
    /// The fixed location (`ReadOptions::fixed_location`) when the log has no fixes.
    pub fixed_location: Option<Position>,
    /// Section index per row into `section_labels`; None without a `section` column.
    pub section: Option<RunColumn>,
    /// Section labels; index 0 is the empty label (no section).
    pub section_labels: Vec<String>,
    /// What the read counted.
    pub counts: LogCounts,
    /// Remarks for the user (assumptions made, rows set aside).
    pub notes: Vec<String>,
}

/// After this many rows the column storage is sized from the file length.
const ROWS_BEFORE_RESERVE: u64 = 1024;

impl SensorLog {
    /// Reads a log from a path, or `-` for stdin.
    ///
    /// ```
    /// let dir = tempfile::tempdir().unwrap();
    /// let path = dir.path().join("log.csv");
    /// std::fs::write(&path, "t_s,mx_uT,my_uT,mz_uT\n0,20,0,45\n0.02,19.9,1.2,45\n").unwrap();
    /// let log = logio::SensorLog::read(&path, &logio::ReadOptions::default()).unwrap();
    /// assert_eq!(log.unit, logio::MagUnit::MicroTesla);
    /// assert_eq!(log.mag.len(), 2);
    /// ```
    pub fn read(path: &Path, options: &ReadOptions) -> Result<SensorLog, LogError> {
        SensorLog::from_source(SensorLogSource::open(path)?, options)
    }

    /// Reads a log from a source (see [`SensorLogSource::from_bytes`]).
    pub fn from_source(
        mut source: SensorLogSource,
        options: &ReadOptions,
    ) -> Result<SensorLog, LogError> {
        let file = source.name().to_string();
        let len_bytes = source.len_bytes();
        let mut scan = LogScan::new(&source, options)?;
        let reader = scan.reader();
        let headers = reader.headers().to_vec();
        let mut t_s = Vec::new();
        let mut mag = Vec3Column::default();
        let mut accel = reader.has_accel().then(Vec::new);
        let mut speed = reader.has_speed().then(SparseColumn::default);
        let mut course = reader.has_course().then(SparseColumn::default);
        let mut section = reader.has_section().then(RunColumn::default);
        while let Some(row) = scan.next_row()? {
            let done = scan.counts().rows - 1;
            if let (ROWS_BEFORE_RESERVE, Some(total)) = (done, len_bytes) {
                let per_row = (scan.reader().byte_offset() as f64 / done as f64).max(1.0);
                let extra = ((total as f64 / per_row) * 1.02) as usize;
                t_s.reserve(extra);
                mag.reserve(extra);
                accel.iter_mut().for_each(|v| v.reserve(extra));
            }
            t_s.push(row.t_s);
            mag.push(row.mag);
            if let Some(v) = accel.as_mut() {
                let a = row.accel.unwrap_or([f64::NAN; 3]);
                v.push([a[0] as f32, a[1] as f32, a[2] as f32]);
            }
            if let Some(v) = speed.as_mut() {
                v.push(row.speed_mps as f32);
            }
            if let Some(v) = course.as_mut() {
                v.push(row.course_deg as f32);
            }
            if let Some(v) = section.as_mut() {
                v.push(row.section);
            }
        }
        let scanned = scan.finish()?;
        t_s.shrink_to_fit();
        mag.shrink_to_fit();
        accel.iter_mut().for_each(Vec::shrink_to_fit);
        speed.iter_mut().for_each(SparseColumn::shrink_to_fit);
        course.iter_mut().for_each(SparseColumn::shrink_to_fit);
        section.iter_mut().for_each(RunColumn::shrink_to_fit);

        let (unit, unit_note) = match (options.mag_unit, scanned.header_unit) {
            (Some(u), None) => (u, format!("unit {u} from --mag-unit")),
            (Some(u), Some(h)) if u == h => (u, format!("unit {u} from --mag-unit and the header")),
            (Some(u), Some(h)) => (
                u,
                format!("unit {u} from --mag-unit, overriding the header's {h}"),
            ),
            (None, Some(h)) => (h, format!("unit {h} from the header's column names")),
            (None, None) => infer_unit_of(mag.len(), |r| mag.get(r), &file)?,
        };
        let mut notes = scanned.notes();
        let counts = scanned.counts;
        if counts.rejected_rows > 0 {
            notes.push(format!(
                "{} rows rejected and written to {}",
                counts.rejected_rows,
                options
                    .skip_bad_rows
                    .as_ref()
                    .map_or(String::new(), |p| p.display().to_string())
            ));
        }
        let time_note = match (options.start_unix_s, scanned.time_column, scanned.has_utc) {
            (Some(_), _, true) => "the date from --start (the utc column is not used for it)",
            (Some(_), _, false) => "the date from --start",
            (None, "utc", _) => "times from the utc column; t_s counts from its first row",
            (None, _, true) => "times from t_s; the date from the first row's utc",
            (None, _, false) => "times from t_s; no date (give --start if the model needs one)",
        }
        .to_string();

        source.rejected = scanned.rejected;
        source.kept = counts.rows;
        Ok(SensorLog {
            source,
            headers,
            unit,
            unit_note,
            time: TimeBase {
                column: scanned.time_column,
                unix_s0: scanned.unix_s0,
                note: time_note,
            },
            t_s,
            mag,
            accel,
            speed_mps: speed,
            course_deg: course,
            fixes: scanned.fixes,
            fixed_location: scanned.fixed_location,
            section,
            section_labels: scanned.section_labels,
            counts,
            notes,
        })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// True if the log has no rows (never, for a log that was read).
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The UTC of `t_s = 0` in Unix seconds, or the error asking for `--start`.
    pub fn require_date(&self) -> Result<f64, LogError> {
        self.time.unix_s0.ok_or_else(|| LogError::NoDate {
            file: self.source.name().to_string(),
        })
    }

    /// A row's UTC time in Unix seconds (or the error asking for `--start`).
    pub fn unix_s(&self, row: usize) -> Result<f64, LogError> {
        Ok(self.require_date()? + self.t_s[row])
    }

    /// True if rows have a location: GPS fixes or a fixed location.
    pub fn has_location(&self) -> bool {
        !self.fixes.is_empty() || self.fixed_location.is_some()
    }

    /// A row's section label, `""` for none.
    pub fn section_label(&self, row: usize) -> &str {
        self.section
            .as_ref()
            .map_or("", |s| &self.section_labels[s.get(row) as usize])
    }

    /// The accelerometer of a row in f64, None where absent or empty.
    pub fn accel_f64(&self, row: usize) -> Option<[f64; 3]> {
        let a = self.accel.as_ref()?[row];
        a.iter().all(|v| v.is_finite()).then(|| a.map(f64::from))
    }

    /// The accelerometer column widened to f64 (NaN where empty), for
    /// `calib::Inputs`; 24 B a row on top of the 12 B of the log.
    pub fn accel_f64_vec(&self) -> Option<Vec<[f64; 3]>> {
        Some(
            self.accel
                .as_ref()?
                .iter()
                .map(|a| a.map(f64::from))
                .collect(),
        )
    }

    /// The speed column widened to f64 (NaN where empty), for `calib::Inputs`.
    pub fn speed_f64_vec(&self) -> Option<Vec<f64>> {
        Some(widen(self.speed_mps.as_ref()?))
    }

    /// The course column widened to f64 (NaN where empty), for `calib::Inputs`.
    pub fn course_f64_vec(&self) -> Option<Vec<f64>> {
        Some(widen(self.course_deg.as_ref()?))
    }

    /// The fixes around a row (None when the log has no fix).
    ///
    /// ```
    /// let csv = "t_s,mx,my,mz,lat_deg,lon_deg,height_m\n0,20,0,45,45,-73,10\n1,20,0,45,,,\n2,20,0,45,46,-73,30\n";
    /// let options = logio::ReadOptions { mag_unit: Some(logio::MagUnit::MicroTesla), ..Default::default() };
    /// let log = logio::SensorLog::from_source(logio::SensorLogSource::from_bytes("g.csv", csv.into()), &options).unwrap();
    /// let b = log.fix_bracket(1).unwrap();
    /// assert_eq!((b.before, b.after, b.weight_after), (0, 1, 0.5));
    /// assert_eq!(log.position(1).unwrap().height_m, 20.0);
    /// ```
    pub fn fix_bracket(&self, row: usize) -> Option<FixBracket> {
        fix_bracket(&self.fixes, row, self.t_s[row])
    }

    /// A row's position: the fixes interpolated linearly in time (longitude
    /// across the antimeridian the short way), held before the first and after
    /// the last; or the fixed location; None without either.
    pub fn position(&self, row: usize) -> Option<Position> {
        position_at(&self.fixes, row, self.t_s[row]).or(self.fixed_location)
    }

    /// Heap bytes held by the columns: the figure behind the memory budget.
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        self.t_s.capacity() * size_of::<f64>()
            + self.mag.heap_bytes()
            + self
                .accel
                .as_ref()
                .map_or(0, |v| v.capacity() * size_of::<[f32; 3]>())
            + self.speed_mps.as_ref().map_or(0, SparseColumn::heap_bytes)
            + self.course_deg.as_ref().map_or(0, SparseColumn::heap_bytes)
            + self.section.as_ref().map_or(0, RunColumn::heap_bytes)
            + self.fixes.capacity() * size_of::<Fix>()
    }
}

fn widen(column: &SparseColumn) -> Vec<f64> {
    let mut c = column.cursor();
    (0..column.len()).map(|r| f64::from(c.at(r))).collect()
}

/// Where row `row` (at time `t_s`) lies between `fixes` (in row order);
/// None without fixes.
pub fn fix_bracket(fixes: &[Fix], row: usize, t_s: f64) -> Option<FixBracket> {
    fixes.first()?;
    let after = fixes.partition_point(|f| (f.row as usize) <= row);
    if after == 0 {
        return Some(FixBracket {
            before: 0,
            after: 0,
            weight_after: 0.0,
        });
    }
    let before = after - 1;
    if after == fixes.len() || fixes[before].row as usize == row {
        return Some(FixBracket {
            before,
            after: before,
            weight_after: 0.0,
        });
    }
    let (t0, t1) = (fixes[before].t_s, fixes[after].t_s);
    Some(FixBracket {
        before,
        after,
        weight_after: (t_s - t0) / (t1 - t0),
    })
}

/// Row `row`'s position (at time `t_s`) from `fixes`: interpolated linearly
/// in time, longitude across the antimeridian the short way, held before the
/// first fix and after the last; None without fixes.
pub fn position_at(fixes: &[Fix], row: usize, t_s: f64) -> Option<Position> {
    let b = fix_bracket(fixes, row, t_s)?;
    let (f0, f1, w) = (fixes[b.before], fixes[b.after], b.weight_after);
    let mut dlon = f1.lon_deg - f0.lon_deg;
    if dlon > 180.0 {
        dlon -= 360.0;
    } else if dlon < -180.0 {
        dlon += 360.0;
    }
    let mut lon_deg = f0.lon_deg + w * dlon;
    if lon_deg > 180.0 {
        lon_deg -= 360.0;
    } else if lon_deg < -180.0 {
        lon_deg += 360.0;
    }
    Some(Position {
        lat_deg: f0.lat_deg + w * (f1.lat_deg - f0.lat_deg),
        lon_deg,
        height_m: f64::from(f0.height_m) + w * f64::from(f1.height_m - f0.height_m),
    })
}

/// Collects GPS fixes in row order, keeping of a run of identical
/// consecutive fixes only the first and the last (a receiver repeats its
/// last fix on every row between updates; the run's ends carry its timing).
///
/// ```
/// let fix = |row: u32, lat_deg: f64| logio::Fix { row, t_s: row as f64, line: 0, lat_deg, lon_deg: 7.0, height_m: 0.0 };
/// let mut c = logio::FixCollector::default();
/// for (row, lat) in [(0, 45.0), (1, 45.0), (2, 45.0), (3, 46.0)] {
///     c.push(fix(row, lat));
/// }
/// let rows: Vec<u32> = c.finish().iter().map(|f| f.row).collect();
/// assert_eq!(rows, [0, 2, 3]);
/// ```
#[derive(Debug, Clone, Default)]
pub struct FixCollector {
    fixes: Vec<Fix>,
    pending: Option<Fix>,
}

impl FixCollector {
    /// The next fix in row order.
    pub fn push(&mut self, fix: Fix) {
        let same = self.fixes.last().is_some_and(|f| {
            f.lat_deg == fix.lat_deg && f.lon_deg == fix.lon_deg && f.height_m == fix.height_m
        });
        if same {
            self.pending = Some(fix);
        } else {
            self.fixes.extend(self.pending.take());
            self.fixes.push(fix);
        }
    }

    /// The fixes kept.
    pub fn finish(mut self) -> Vec<Fix> {
        self.fixes.extend(self.pending.take());
        self.fixes.shrink_to_fit();
        self.fixes
    }
}

/// One pass over a log: the kept rows one at a time, with what every
/// reader of a log needs besides them (bad rows set aside and counted, GPS
/// fixes collected, the fixed location checked). [`SensorLog`] keeps the
/// rows' columns; a streaming reader keeps only what it needs.
///
/// ```
/// let source = logio::SensorLogSource::from_bytes("log.csv", b"t_s,mx,my,mz,lat_deg,lon_deg\n0,1,2,3,45,7\n0.5,1,2,4,,\n".to_vec());
/// let mut scan = logio::LogScan::new(&source, &logio::ReadOptions::default())?;
/// while let Some(row) = scan.next_row()? {
///     assert_eq!(row.mag[0], 1.0);
/// }
/// let scanned = scan.finish()?;
/// assert_eq!((scanned.counts.rows, scanned.fixes.len()), (2, 1));
/// # Ok::<(), logio::LogError>(())
/// ```
pub struct LogScan<'a> {
    reader: LogReader<'a>,
    file: String,
    rejects: Option<RejectWriter>,
    rejected: Vec<u64>,
    counts: LogCounts,
    fixes: FixCollector,
    fixed_location: Option<Position>,
    span_s: (f64, f64),
}

/// What a [`LogScan`] saw besides the rows.
#[derive(Debug, Clone)]
pub struct Scanned {
    /// What the pass counted.
    pub counts: LogCounts,
    /// The GPS fixes (of a run of identical fixes, the first and last).
    pub fixes: Vec<Fix>,
    /// The fixed location, when given (the log then has no fixes).
    pub fixed_location: Option<Position>,
    /// Time of the first and the last kept row, seconds.
    pub span_s: (f64, f64),
    /// Unix seconds of `t_s = 0`, if known.
    pub unix_s0: Option<f64>,
    /// `"t_s"` or `"utc"`.
    pub time_column: &'static str,
    /// The unit the magnetometer headers name, if they do.
    pub header_unit: Option<MagUnit>,
    /// Section labels; index 0 is the empty label.
    pub section_labels: Vec<String>,
    /// Data-record indices set aside as bad rows.
    pub rejected: Vec<u64>,
    /// The log has GPS columns.
    pub has_gps: bool,
    /// The log has a `height_m` column.
    pub has_height: bool,
    /// The log has a `utc` column.
    pub has_utc: bool,
}

impl<'a> LogScan<'a> {
    /// Opens `source` with the read options (`mag_unit` is not used here).
    pub fn new(
        source: &'a SensorLogSource,
        options: &ReadOptions,
    ) -> Result<LogScan<'a>, LogError> {
        if let Some(p) = options.fixed_location {
            check_fixed_location(&p)?;
        }
        let reader = LogReader::new(source, options.start_unix_s)?;
        let rejects = match &options.skip_bad_rows {
            Some(path) => Some(RejectWriter::create(path, reader.header_record())?),
            None => None,
        };
        Ok(LogScan {
            reader,
            file: source.name().to_string(),
            rejects,
            rejected: Vec::new(),
            counts: LogCounts::default(),
            fixes: FixCollector::default(),
            fixed_location: options.fixed_location,
            span_s: (f64::NAN, f64::NAN),
        })
    }

    /// The reader (its header and columns).
    pub fn reader(&self) -> &LogReader<'a> {
        &self.reader
    }

    /// What has been counted so far.
    pub fn counts(&self) -> LogCounts {
        self.counts
    }

    /// The next kept row; bad rows go to the `skip_bad_rows` file when one
    /// is given, else the first is the error.
    pub fn next_row(&mut self) -> Result<Option<Row>, LogError> {
        let row = loop {
            match self.reader.next_row() {
                Ok(Some(row)) => break row,
                Ok(None) => return Ok(None),
                Err(e) if e.is_row_error() && self.rejects.is_some() => {
                    let w = self.rejects.as_mut().expect("checked above");
                    w.write(&e, self.reader.record())?;
                    self.rejected.push(self.reader.current_record_index());
                    self.counts.rejected_rows += 1;
                }
                Err(e) => return Err(e),
            }
        };
        let Ok(index) = u32::try_from(self.counts.rows) else {
            return Err(LogError::TooManyRows {
                file: self.file.clone(),
                line: row.line,
            });
        };
        if self.counts.rows == 0 {
            self.span_s.0 = row.t_s;
        }
        self.span_s.1 = row.t_s;
        self.counts.rows += 1;
        if self.reader.has_accel() && row.accel.is_none() {
            self.counts.accel_missing_rows += 1;
        }
        match row.gps {
            GpsCell::Absent => {}
            GpsCell::Zero => self.counts.no_fix_zero_rows += 1,
            GpsCell::Fix {
                lat_deg,
                lon_deg,
                height_m,
            } => {
                self.counts.fix_rows += 1;
                self.fixes.push(Fix {
                    row: index,
                    t_s: row.t_s,
                    line: row.line,
                    lat_deg,
                    lon_deg,
                    height_m: height_m as f32,
                });
            }
        }
        Ok(Some(row))
    }

    /// The end of the pass: an error for a log without rows, or with both a
    /// fixed location and GPS fixes.
    pub fn finish(self) -> Result<Scanned, LogError> {
        let file = self.file;
        if let Some(w) = self.rejects {
            w.finish()?;
        }
        let counts = self.counts;
        if counts.rows == 0 {
            return Err(if counts.rejected_rows > 0 {
                LogError::NoRowsKept {
                    file,
                    rejected: counts.rejected_rows,
                }
            } else {
                LogError::HeaderOnly { file }
            });
        }
        let fixes = self.fixes.finish();
        if self.fixed_location.is_some() && !fixes.is_empty() {
            return Err(LogError::FixedLocationWithGps {
                file,
                column: "lat_deg".into(),
            });
        }
        let r = &self.reader;
        Ok(Scanned {
            counts,
            fixes,
            fixed_location: self.fixed_location,
            span_s: self.span_s,
            unix_s0: r.unix_s0(),
            time_column: r.time_column(),
            header_unit: r.header_unit(),
            section_labels: r.section_labels().to_vec(),
            rejected: self.rejected,
            has_gps: r.has_gps(),
            has_height: r.has_height(),
            has_utc: r.has_utc(),
        })
    }
}

impl Scanned {
    /// The remarks for the user: assumptions made, rows not used.
    pub fn notes(&self) -> Vec<String> {
        let mut notes = Vec::new();
        if self.fixed_location.is_some() && self.has_gps {
            notes.push("the GPS columns hold no fix; using the fixed location given".to_string());
        }
        if self.has_gps && !self.has_height && !self.fixes.is_empty() {
            notes.push(
                "no height_m column: GPS fixes are taken at 0 m above the WGS84 ellipsoid"
                    .to_string(),
            );
        }
        if self.counts.no_fix_zero_rows > 0 {
            notes.push(format!(
                "{} rows have GPS 0, 0 (no fix): not used as positions",
                self.counts.no_fix_zero_rows
            ));
        }
        if self.counts.accel_missing_rows > 0 {
            notes.push(format!(
                "{} rows have empty accelerometer cells",
                self.counts.accel_missing_rows
            ));
        }
        notes
    }
}

fn check_fixed_location(p: &Position) -> Result<(), LogError> {
    let bad = |what: String| Err(LogError::BadFixedLocation { what });
    if !(p.lat_deg.is_finite() && p.lon_deg.is_finite() && p.height_m.is_finite()) {
        return bad("--lat, --lon and --height-m must be finite numbers".into());
    }
    if !(-90.0..=90.0).contains(&p.lat_deg) {
        return bad(format!("--lat {} is outside -90 to 90", p.lat_deg));
    }
    if !(-180.0..=180.0).contains(&p.lon_deg) {
        return bad(format!("--lon {} is outside -180 to 180", p.lon_deg));
    }
    Ok(())
}

/// The `skip_bad_rows` file: `line,column,reason`, then the row's own fields
/// under the input's header.
struct RejectWriter {
    path: String,
    out: csv::Writer<std::io::BufWriter<std::fs::File>>,
}

impl RejectWriter {
    fn create(path: &Path, header: &csv::ByteRecord) -> Result<RejectWriter, LogError> {
        let name = path.display().to_string();
        let file = std::fs::File::create(path).map_err(|e| LogError::io(&name, e))?;
        let mut out = csv::WriterBuilder::new()
            .flexible(true)
            .from_writer(std::io::BufWriter::new(file));
        let mut record = csv::ByteRecord::new();
        record.push_field(b"line");
        record.push_field(b"column");
        record.push_field(b"reason");
        for field in header.iter() {
            record.push_field(field);
        }
        out.write_byte_record(&record)
            .map_err(|e| crate::reader::csv_error(&name, e))?;
        Ok(RejectWriter { path: name, out })
    }

    fn write(&mut self, error: &LogError, raw: &csv::ByteRecord) -> Result<(), LogError> {
        let line = error.line().unwrap_or(0);
        let mut record = csv::ByteRecord::new();
        record.push_field(line.to_string().as_bytes());
        record.push_field(error.column().unwrap_or("").as_bytes());
        record.push_field(error.to_string().as_bytes());
        for field in raw.iter() {
            record.push_field(field);
        }
        self.out
            .write_byte_record(&record)
            .map_err(|e| crate::reader::csv_error(&self.path, e))
    }

    fn finish(mut self) -> Result<(), LogError> {
        self.out.flush().map_err(|e| LogError::io(&self.path, e))?;
        Ok(())
    }
}
