//! The streaming row reader: one validated [`Row`] at a time, memory
//! independent of the log's length. [`crate::SensorLog`] collects its rows
//! into columns; `apply` can use it directly.

use std::collections::{HashMap, VecDeque};
use std::io::Read;
use std::sync::mpsc::{Receiver, Sender, SyncSender};

use csv::ByteRecord;

use crate::columns::Columns;
use crate::error::LogError;
use crate::lines::{LineCounter, LineIndex};
use crate::source::SensorLogSource;
use crate::unit::MagUnit;

/// The GPS cells of one row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GpsCell {
    /// No GPS columns, or all GPS cells of the row empty.
    Absent,
    /// Latitude and longitude exactly 0, 0: a receiver's "no fix", not used.
    Zero,
    /// A valid fix.
    Fix {
        /// Geodetic WGS84 latitude, degrees.
        lat_deg: f64,
        /// Longitude, degrees.
        lon_deg: f64,
        /// Height above the WGS84 ellipsoid, metres (0 when the log has no `height_m`).
        height_m: f64,
    },
}

/// One validated data row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Line of the row in the file (1-based, the header is line 1).
    pub line: u64,
    /// Index of the data record (0-based, header excluded, rejected rows counted).
    pub record_index: u64,
    /// Seconds: the `t_s` column, or `utc` minus the time of `t_s = 0`.
    pub t_s: f64,
    /// Magnetometer, sensor frame, in the file's unit; finite.
    pub mag: [f64; 3],
    /// Accelerometer, sensor frame, m/s^2; None when the log has none or a cell is empty.
    pub accel: Option<[f64; 3]>,
    /// GPS ground speed, m/s; NaN when absent.
    pub speed_mps: f64,
    /// GPS course over ground, degrees from true north; NaN when absent.
    pub course_deg: f64,
    /// The row's GPS cells.
    pub gps: GpsCell,
    /// Index into [`LogReader::section_labels`]; 0 means no label.
    pub section: u16,
}

/// The csv reader both passes use (same settings, so they see the same
/// records), with the index that gives each record's line.
pub(crate) fn csv_reader<'a>(input: Box<dyn Read + 'a>) -> (CsvReader<'a>, LineIndex) {
    let (counter, index) = LineCounter::new(input);
    let input: Box<dyn Read + 'a> = Box::new(counter);
    let csv = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .buffer_capacity(1 << 16)
        .from_reader(input);
    (csv, index)
}

pub(crate) type CsvReader<'a> = csv::Reader<Box<dyn Read + 'a>>;

/// The value of a cell such as a log writes it, `-ddd.ddd` with at most 15
/// digits, as one division of two exact numbers: `m / 10^d` (m below 2^53,
/// d at most 22, both exact in f64) is rounded once, so it is the correctly
/// rounded value that `str::parse` and `fast-float2` give, in a fraction of
/// their time. None for anything else (exponents, signs `+`, more digits,
/// text), which the general parser takes.
#[inline]
pub(crate) fn plain_decimal(cell: &[u8]) -> Option<f64> {
    const POW10: [f64; 16] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
    ];
    let (negative, digits) = match cell.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, cell),
    };
    // 15 digits and a point at most: m stays below 10^15 < 2^53.
    if digits.is_empty() || digits.len() > 16 {
        return None;
    }
    let (mut m, mut point) = (0u64, None);
    for (i, &b) in digits.iter().enumerate() {
        let d = b.wrapping_sub(b'0');
        if d < 10 {
            m = 10 * m + u64::from(d);
        } else if b == b'.' && point.is_none() {
            point = Some(i);
        } else {
            return None;
        }
    }
    let (count, decimals) = match point {
        Some(i) => (digits.len() - 1, digits.len() - 1 - i),
        None => (digits.len(), 0),
    };
    if count == 0 || count > 15 {
        return None;
    }
    let v = m as f64 / POW10[decimals];
    Some(if negative { -v } else { v })
}

pub(crate) fn csv_error(file: &str, e: csv::Error) -> LogError {
    match e.into_kind() {
        csv::ErrorKind::Io(source) => LogError::io(file, source),
        other => LogError::io(file, std::io::Error::other(format!("{other:?}"))),
    }
}

pub(crate) fn record_line(lines: &LineIndex, record: &ByteRecord) -> u64 {
    lines.line_of_record(record.position().map_or(0, |p| p.byte()))
}

/// Reads the header: the raw record (BOM removed) and the trimmed names.
pub(crate) fn read_header(
    csv: &mut CsvReader<'_>,
    lines: &LineIndex,
    file: &str,
) -> Result<(ByteRecord, Vec<String>), LogError> {
    let mut record = ByteRecord::new();
    if !csv
        .read_byte_record(&mut record)
        .map_err(|e| csv_error(file, e))?
    {
        return Err(LogError::Empty {
            file: file.to_string(),
        });
    }
    let line = record_line(lines, &record);
    if record
        .get(0)
        .is_some_and(|f| f.starts_with(b"\xEF\xBB\xBF"))
    {
        let position = record.position().cloned();
        let mut stripped = ByteRecord::new();
        for (i, field) in record.iter().enumerate() {
            stripped.push_field(if i == 0 { &field[3..] } else { field });
        }
        stripped.set_position(position);
        record = stripped;
    }
    let mut names = Vec::with_capacity(record.len());
    for field in record.iter() {
        let text = std::str::from_utf8(field).map_err(|_| LogError::NotText {
            file: file.to_string(),
            line,
        })?;
        if text.chars().any(|c| c.is_control() && c != '\t') {
            return Err(LogError::NotText {
                file: file.to_string(),
                line,
            });
        }
        names.push(text.trim().to_string());
    }
    if names.iter().all(|n| n.is_empty()) {
        return Err(LogError::Empty {
            file: file.to_string(),
        });
    }
    Ok((record, names))
}

/// Reads a log row by row, validating each. A row error (see
/// [`LogError::is_row_error`]) leaves the reader ready for the next row, so a
/// caller may set the row aside and go on.
///
/// Opened on a [`SensorLogSource`] ([`LogReader::new`]), the reader splits
/// and parses the records on a thread of its own, a few batches ahead of
/// the rows' use: that half of the reading then overlaps whatever the
/// caller does with each row. What depends on earlier rows (the time
/// order, the UTC of `t_s = 0`, the section labels) is checked here, in
/// order, so rows and errors are exactly those of a read one row at a
/// time, which [`LogReader::from_reader`] does (a pipe, a growing file).
///
/// ```
/// let source = logio::SensorLogSource::from_bytes("log.csv", b"t_s,mx,my,mz\n0,1,2,3\n0.5,1,2,4\n".to_vec());
/// let mut reader = logio::LogReader::new(&source, None).unwrap();
/// let mut n = 0;
/// while let Some(row) = reader.next_row().unwrap() {
///     assert_eq!(row.mag[0], 1.0);
///     n += 1;
/// }
/// assert_eq!(n, 2);
/// ```
pub struct LogReader<'a> {
    feed: Feed<'a>,
    file: String,
    cols: Columns,
    header: ByteRecord,
    next_index: u64,
    /// csv's byte offset just past the row last read.
    end_byte: u64,
    /// Unix seconds of `t_s = 0`, once known.
    unix_s0: Option<f64>,
    prev_time: Option<(f64, u64)>,
    /// The previous kept row's time cell, as read (valid UTF-8: it parsed).
    prev_cell: Vec<u8>,
    labels: Vec<String>,
    label_ids: HashMap<String, u16>,
}

/// Where the records come from.
enum Feed<'a> {
    /// Read and parsed on the caller's thread, one at a time.
    Inline {
        csv: CsvReader<'a>,
        lines: LineIndex,
        record: ByteRecord,
    },
    /// Read and parsed a few batches ahead on a thread of its own.
    Ahead {
        batches: Receiver<Batch>,
        spent: Sender<Batch>,
        batch: Batch,
        /// Records of `batch` taken.
        next: usize,
    },
}

/// Records read ahead with what their cells say.
#[derive(Default)]
struct Batch {
    /// Reused from batch to batch; only the first `places.len()` are this batch's.
    records: Vec<ByteRecord>,
    /// Each record's line, and csv's byte offset just past it.
    places: Vec<(u64, u64)>,
    /// The records not yet taken, in order: parsed on the reading thread
    /// for every other batch, by the reader as it takes the batch for the
    /// rest, so that the parsing is shared between the two threads.
    parsed: VecDeque<Parsed>,
    /// The read failed after these records.
    failed: Option<LogError>,
}

/// Records per batch read ahead, and batches in flight: a few hundred kB.
const BATCH_RECORDS: usize = 1024;
const BATCHES_AHEAD: usize = 3;

/// What a record's cells say on their own, before the checks that depend
/// on earlier rows. Each part keeps its first error, which is reported in
/// the order a row's checks run: the field count and the time cells, then
/// the time order (not known here), then the other cells.
struct Parsed {
    line: u64,
    end_byte: u64,
    cells: Result<(TimeCell, Result<RowCells, LogError>), LogError>,
}

/// The time cell that orders the rows.
#[derive(Clone, Copy)]
enum TimeCell {
    /// The `t_s` column's value.
    Seconds(f64),
    /// The `utc` column's value, Unix seconds (the log has no `t_s`).
    Utc(f64),
}

/// The cells that depend on no other row.
struct RowCells {
    mag: [f64; 3],
    gps: GpsCell,
    accel: Option<[f64; 3]>,
    speed_mps: f64,
    course_deg: f64,
}

impl<'a> LogReader<'a> {
    /// Opens `source` and reads its header. `start_unix_s` (`--start`) is the
    /// UTC of `t_s = 0` in Unix seconds; it overrides a `utc` column's date.
    pub fn new(
        source: &'a SensorLogSource,
        start_unix_s: Option<f64>,
    ) -> Result<LogReader<'a>, LogError> {
        check_start(start_unix_s)?;
        let input = source.reader()?;
        let file = source.name().to_string();
        let (header_tx, header_rx) = std::sync::mpsc::sync_channel(1);
        let (batch_tx, batches) = std::sync::mpsc::sync_channel(BATCHES_AHEAD);
        let (spent, spent_rx) = std::sync::mpsc::channel();
        let name = file.clone();
        std::thread::Builder::new()
            .name("log-read".into())
            .spawn(move || read_ahead(input, &name, header_tx, batch_tx, spent_rx))
            .map_err(|e| LogError::io(&file, e))?;
        let (header, cols) = header_rx
            .recv()
            .expect("the reading thread sends the header or its error")?;
        let feed = Feed::Ahead {
            batches,
            spent,
            // One empty record: the record "last read" before any is.
            batch: Batch {
                records: vec![ByteRecord::new()],
                ..Batch::default()
            },
            next: 0,
        };
        Ok(LogReader::with_feed(feed, file, header, cols, start_unix_s))
    }

    /// Reads a log from any byte stream, once (a pipe, a file still being
    /// written); `name` stands for it in messages. A row is returned as soon
    /// as its line is complete.
    ///
    /// ```
    /// let bytes: &[u8] = b"t_s,mx,my,mz\n0,1,2,3\n";
    /// let mut reader = logio::LogReader::from_reader("-", Box::new(bytes), None).unwrap();
    /// assert_eq!(reader.next_row().unwrap().unwrap().mag, [1.0, 2.0, 3.0]);
    /// ```
    pub fn from_reader(
        name: &str,
        input: Box<dyn Read + 'a>,
        start_unix_s: Option<f64>,
    ) -> Result<LogReader<'a>, LogError> {
        check_start(start_unix_s)?;
        let file = name.to_string();
        let (mut csv, lines) = csv_reader(input);
        let (header, cols) = read_columns(&mut csv, &lines, &file)?;
        let feed = Feed::Inline {
            csv,
            lines,
            record: ByteRecord::new(),
        };
        Ok(LogReader::with_feed(feed, file, header, cols, start_unix_s))
    }

    fn with_feed(
        feed: Feed<'a>,
        file: String,
        header: ByteRecord,
        cols: Columns,
        start_unix_s: Option<f64>,
    ) -> LogReader<'a> {
        LogReader {
            feed,
            file,
            cols,
            header,
            next_index: 0,
            end_byte: 0,
            unix_s0: start_unix_s,
            prev_time: None,
            prev_cell: Vec::new(),
            labels: vec![String::new()],
            label_ids: HashMap::new(),
        }
    }

    /// The file's name as used in messages.
    pub fn file(&self) -> &str {
        &self.file
    }
    /// The header's names, trimmed, BOM removed.
    pub fn headers(&self) -> &[String] {
        &self.cols.names
    }
    /// The header as read (BOM removed, fields untrimmed), for writers.
    pub fn header_record(&self) -> &ByteRecord {
        &self.header
    }
    /// The raw record of the row last read (also after a row error).
    pub fn record(&self) -> &ByteRecord {
        current_record(&self.feed)
    }
    /// Data-record index of the row last read.
    pub fn current_record_index(&self) -> u64 {
        self.next_index.saturating_sub(1)
    }
    /// Byte offset reached in the input: just past the row last read.
    pub fn byte_offset(&self) -> u64 {
        self.end_byte
    }
    /// The unit the magnetometer headers name (`mx_uT`), if they do.
    pub fn header_unit(&self) -> Option<MagUnit> {
        self.cols.mag_unit
    }
    /// Section labels by index; index 0 is the empty label (no section).
    pub fn section_labels(&self) -> &[String] {
        &self.labels
    }
    /// Unix seconds of `t_s = 0`: `--start`, or from the first kept row's `utc`.
    pub fn unix_s0(&self) -> Option<f64> {
        self.unix_s0
    }
    /// `"t_s"` or `"utc"`: the column that gives each row's time.
    pub fn time_column(&self) -> &'static str {
        if self.cols.t_s.is_some() {
            "t_s"
        } else {
            "utc"
        }
    }
    /// True if the log has a `utc` column.
    pub fn has_utc(&self) -> bool {
        self.cols.utc.is_some()
    }
    /// True if the log has `lat_deg` and `lon_deg` columns.
    pub fn has_gps(&self) -> bool {
        self.cols.gps.is_some()
    }
    /// True if the log has GPS columns with `height_m`.
    pub fn has_height(&self) -> bool {
        self.cols.gps.is_some_and(|g| g.height.is_some())
    }
    /// True if the log has `ax, ay, az`.
    pub fn has_accel(&self) -> bool {
        self.cols.accel.is_some()
    }
    /// True if the log has `speed_mps`.
    pub fn has_speed(&self) -> bool {
        self.cols.speed.is_some()
    }
    /// True if the log has `course_deg`.
    pub fn has_course(&self) -> bool {
        self.cols.course.is_some()
    }
    /// True if the log has `section`.
    pub fn has_section(&self) -> bool {
        self.cols.section.is_some()
    }

    /// The next row: `Ok(None)` at the end, `Err` for a bad row (the reader
    /// can go on) or a read failure.
    pub fn next_row(&mut self) -> Result<Option<Row>, LogError> {
        let parsed = match &mut self.feed {
            Feed::Inline { csv, lines, record } => {
                if !csv
                    .read_byte_record(record)
                    .map_err(|e| csv_error(&self.file, e))?
                {
                    return Ok(None);
                }
                let line = record_line(lines, record);
                parse_cells(record, &self.cols, &self.file, line, csv.position().byte())
            }
            Feed::Ahead {
                batches,
                spent,
                batch,
                next,
            } => {
                let parsed = loop {
                    if let Some(parsed) = batch.parsed.pop_front() {
                        break parsed;
                    }
                    if let Some(e) = batch.failed.take() {
                        return Err(e);
                    }
                    let Ok(fresh) = batches.recv() else {
                        return Ok(None); // the end: the thread sent every batch
                    };
                    // The thread may be done: then the batch is not wanted back.
                    let _ = spent.send(std::mem::replace(batch, fresh));
                    *next = 0;
                    if batch.parsed.is_empty() {
                        let records = batch.records.iter().zip(&batch.places);
                        batch.parsed.extend(records.map(|(record, &(line, end))| {
                            parse_cells(record, &self.cols, &self.file, line, end)
                        }));
                    }
                };
                *next += 1;
                parsed
            }
        };
        let record_index = self.next_index;
        self.next_index += 1;
        self.end_byte = parsed.end_byte;
        self.commit(parsed, record_index).map(Some)
    }

    /// The checks that depend on earlier rows, and the row.
    fn commit(&mut self, parsed: Parsed, record_index: u64) -> Result<Row, LogError> {
        let line = parsed.line;
        let (time, row) = parsed.cells?;
        let record = current_record(&self.feed);
        let cells = Cells {
            record,
            names: &self.cols.names,
            file: &self.file,
            line,
        };
        let cols = &self.cols;

        // Time: the key that must increase, t_s, and the anchor of t_s = 0.
        let (time_column, key, t_s, unix_s0) = match time {
            TimeCell::Seconds(t) => {
                let unix_s0 = match (self.unix_s0, cols.utc) {
                    (Some(s0), _) => Some(s0),
                    (None, Some(u)) => Some(cells.utc(u)? - t),
                    (None, None) => None,
                };
                (cols.t_s.expect("a t_s value"), t, t, unix_s0)
            }
            TimeCell::Utc(u) => {
                let s0 = self.unix_s0.unwrap_or(u);
                (cols.utc.expect("a utc value"), u, u - s0, Some(s0))
            }
        };
        if let Some((previous, previous_line)) = self.prev_time {
            // Both finite (checked above), so `<=` is the negation of `>`.
            if key <= previous {
                return Err(LogError::TimeNotIncreasing {
                    file: self.file.clone(),
                    line,
                    column: cols.names[time_column].clone(),
                    value: cells.text(time_column)?.to_string(),
                    previous: String::from_utf8_lossy(&self.prev_cell).trim().to_string(),
                    previous_line,
                });
            }
        }
        let row = row?;

        let section = match cols.section {
            None => 0,
            Some(i) => {
                let label = cells.text(i)?;
                if label.is_empty() {
                    0
                } else if let Some(&id) = self.label_ids.get(label) {
                    id
                } else {
                    let Ok(id) = u16::try_from(self.labels.len()) else {
                        return Err(LogError::TooManySections {
                            file: self.file.clone(),
                            line,
                            column: cols.names[i].clone(),
                        });
                    };
                    self.labels.push(label.to_string());
                    self.label_ids.insert(label.to_string(), id);
                    id
                }
            }
        };

        // The row is good: commit the reader's state.
        self.prev_cell.clear();
        self.prev_cell.extend_from_slice(&record[time_column]);
        self.prev_time = Some((key, line));
        self.unix_s0 = unix_s0;
        Ok(Row {
            line,
            record_index,
            t_s,
            mag: row.mag,
            accel: row.accel,
            speed_mps: row.speed_mps,
            course_deg: row.course_deg,
            gps: row.gps,
            section,
        })
    }
}

fn current_record<'f>(feed: &'f Feed<'_>) -> &'f ByteRecord {
    match feed {
        Feed::Inline { record, .. } => record,
        Feed::Ahead { batch, next, .. } => &batch.records[next.saturating_sub(1)],
    }
}

fn check_start(start_unix_s: Option<f64>) -> Result<(), LogError> {
    match start_unix_s.filter(|s| !s.is_finite()) {
        Some(value) => Err(LogError::BadStart { value }),
        None => Ok(()),
    }
}

/// The header and the columns it names.
fn read_columns(
    csv: &mut CsvReader<'_>,
    lines: &LineIndex,
    file: &str,
) -> Result<(ByteRecord, Columns), LogError> {
    let (header, names) = read_header(csv, lines, file)?;
    let cols = Columns::from_header(names, file)?;
    Ok((header, cols))
}

/// The reading thread of [`LogReader::new`]: the header (or its error),
/// then batches of parsed records until the end, a read failure, or a
/// reader that stopped listening.
fn read_ahead(
    input: Box<dyn Read + Send>,
    file: &str,
    header_tx: SyncSender<Result<(ByteRecord, Columns), LogError>>,
    batches: SyncSender<Batch>,
    spent: Receiver<Batch>,
) {
    let (mut csv, lines) = csv_reader(input);
    let cols = match read_columns(&mut csv, &lines, file) {
        Ok((header, cols)) => {
            if header_tx.send(Ok((header, cols.clone()))).is_err() {
                return;
            }
            cols
        }
        Err(e) => {
            let _ = header_tx.send(Err(e));
            return;
        }
    };
    for parse_here in [true, false].into_iter().cycle() {
        let mut batch = spent.try_recv().unwrap_or_default();
        batch.places.clear();
        let mut more = true;
        while more && batch.places.len() < BATCH_RECORDS {
            let k = batch.places.len();
            if batch.records.len() == k {
                batch.records.push(ByteRecord::new());
            }
            let record = &mut batch.records[k];
            match csv.read_byte_record(record) {
                Ok(true) => {
                    let (line, end) = (record_line(&lines, record), csv.position().byte());
                    batch.places.push((line, end));
                    if parse_here {
                        let parsed = parse_cells(record, &cols, file, line, end);
                        batch.parsed.push_back(parsed);
                    }
                }
                Ok(false) => more = false,
                Err(e) => {
                    batch.failed = Some(csv_error(file, e));
                    more = false;
                }
            }
        }
        if batches.send(batch).is_err() || !more {
            return;
        }
    }
}

/// What `record`'s cells say on their own.
fn parse_cells(
    record: &ByteRecord,
    cols: &Columns,
    file: &str,
    line: u64,
    end_byte: u64,
) -> Parsed {
    let cells = Cells {
        record,
        names: &cols.names,
        file,
        line,
    };
    let time = if record.len() != cols.names.len() {
        Err(LogError::FieldCount {
            file: file.to_string(),
            line,
            found: record.len(),
            expected: cols.names.len(),
        })
    } else if let Some(i) = cols.t_s {
        cells.finite(i).map(TimeCell::Seconds)
    } else {
        let i = cols.utc.expect("columns require t_s or utc");
        cells.utc(i).map(TimeCell::Utc)
    };
    Parsed {
        line,
        end_byte,
        cells: time.map(|t| (t, row_cells(&cells, cols))),
    }
}

/// The magnetometer, GPS, accelerometer, speed and course cells.
fn row_cells(cells: &Cells<'_>, cols: &Columns) -> Result<RowCells, LogError> {
    let (file, line) = (cells.file, cells.line);
    let mag = [
        cells.finite(cols.mag[0])?,
        cells.finite(cols.mag[1])?,
        cells.finite(cols.mag[2])?,
    ];

    let gps = match cols.gps {
        None => GpsCell::Absent,
        Some(g) => {
            let lat = cells.number(g.lat)?;
            let lon = cells.number(g.lon)?;
            let height = match g.height {
                Some(h) => cells.number(h)?,
                None => Some(0.0),
            };
            match (lat, lon, height) {
                (None, None, _) if g.height.is_none() => GpsCell::Absent,
                (None, None, None) => GpsCell::Absent,
                (Some(lat), Some(lon), Some(height)) => {
                    cells.check_finite(g.lat, lat)?;
                    cells.check_finite(g.lon, lon)?;
                    if let Some(h) = g.height {
                        cells.check_finite(h, height)?;
                    }
                    if !(-90.0..=90.0).contains(&lat) {
                        return Err(LogError::LatitudeOutOfRange {
                            file: file.to_string(),
                            line,
                            column: cols.names[g.lat].clone(),
                            value: lat,
                        });
                    }
                    if !(-180.0..=180.0).contains(&lon) {
                        return Err(LogError::LongitudeOutOfRange {
                            file: file.to_string(),
                            line,
                            column: cols.names[g.lon].clone(),
                            value: lon,
                        });
                    }
                    if lat == 0.0 && lon == 0.0 {
                        GpsCell::Zero
                    } else {
                        GpsCell::Fix {
                            lat_deg: lat,
                            lon_deg: lon,
                            height_m: height,
                        }
                    }
                }
                (lat, lon, _) => {
                    let empty = if lat.is_none() {
                        g.lat
                    } else if lon.is_none() {
                        g.lon
                    } else {
                        g.height.expect("height empty only when the column exists")
                    };
                    return Err(LogError::IncompleteFix {
                        file: file.to_string(),
                        line,
                        column: cols.names[empty].clone(),
                    });
                }
            }
        }
    };

    let accel = match cols.accel {
        None => None,
        Some([x, y, z]) => {
            let a = [cells.optional(x)?, cells.optional(y)?, cells.optional(z)?];
            a.iter().all(|v| !v.is_nan()).then_some(a)
        }
    };
    let speed_mps = cols.speed.map_or(Ok(f64::NAN), |i| cells.optional(i))?;
    let course_deg = cols.course.map_or(Ok(f64::NAN), |i| cells.optional(i))?;
    Ok(RowCells {
        mag,
        gps,
        accel,
        speed_mps,
        course_deg,
    })
}

/// Cell access for one record, with errors that name file, line and column.
struct Cells<'r> {
    record: &'r ByteRecord,
    names: &'r [String],
    file: &'r str,
    line: u64,
}

/// Cells quoted in messages are cut to this many characters.
const QUOTED_CELL_CHARS: usize = 40;

impl<'r> Cells<'r> {
    fn text(&self, i: usize) -> Result<&'r str, LogError> {
        std::str::from_utf8(&self.record[i])
            .map(str::trim)
            .map_err(|_| LogError::InvalidUtf8 {
                file: self.file.to_string(),
                line: self.line,
                column: self.names[i].clone(),
            })
    }

    fn unparsable(&self, i: usize, text: &str, expected: &'static str) -> LogError {
        LogError::Unparsable {
            file: self.file.to_string(),
            line: self.line,
            column: self.names[i].clone(),
            text: text.chars().take(QUOTED_CELL_CHARS).collect(),
            expected,
        }
    }

    /// A number, or None for an empty cell; NaN and infinities pass through.
    fn number(&self, i: usize) -> Result<Option<f64>, LogError> {
        // A cell that parses whole as it stands is ASCII without spaces
        // around it: validating and trimming it first would change nothing.
        // Nor for an empty one (most GPS cells of a 50 Hz log).
        let cell = &self.record[i];
        if cell.is_empty() {
            return Ok(None);
        }
        if let Some(v) = plain_decimal(cell) {
            return Ok(Some(v));
        }
        if let Ok(v) = fast_float2::parse::<f64, _>(&self.record[i]) {
            return Ok(Some(v));
        }
        let text = self.text(i)?;
        if text.is_empty() {
            return Ok(None);
        }
        // fast-float2 reads what str::parse reads (the same values, NaN and
        // infinities, the same rejections), faster.
        fast_float2::parse::<f64, _>(text)
            .map(Some)
            .map_err(|_| self.unparsable(i, text, "a number"))
    }

    fn check_finite(&self, i: usize, value: f64) -> Result<f64, LogError> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(LogError::NotFinite {
                file: self.file.to_string(),
                line: self.line,
                column: self.names[i].clone(),
                text: self
                    .text(i)
                    .unwrap_or("")
                    .chars()
                    .take(QUOTED_CELL_CHARS)
                    .collect(),
            })
        }
    }

    /// A required finite number.
    fn finite(&self, i: usize) -> Result<f64, LogError> {
        match self.number(i)? {
            Some(v) => self.check_finite(i, v),
            None => Err(self.unparsable(i, "", "a number")),
        }
    }

    /// An optional number: empty or NaN give NaN, an infinity is an error.
    fn optional(&self, i: usize) -> Result<f64, LogError> {
        match self.number(i)? {
            Some(v) if v.is_nan() => Ok(f64::NAN),
            Some(v) => self.check_finite(i, v),
            None => Ok(f64::NAN),
        }
    }

    /// An RFC 3339 UTC time, in Unix seconds.
    fn utc(&self, i: usize) -> Result<f64, LogError> {
        let text = self.text(i)?;
        match geomag::parse_rfc3339_unix_seconds(text) {
            Ok(t) if t.is_finite() => Ok(t),
            _ => Err(self.unparsable(i, text, "an RFC 3339 UTC time such as 2015-05-25T14:00:00Z")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::plain_decimal;
    use proptest::prelude::*;

    /// What the general parser reads from `cell`, where the fast path reads anything.
    fn check(cell: &str) {
        if let Some(v) = plain_decimal(cell.as_bytes()) {
            let want: f64 = cell.parse().expect("the fast path reads only numbers");
            assert_eq!(v.to_bits(), want.to_bits(), "{cell}");
        }
    }

    #[test]
    fn plain_decimals_read_as_str_parse_reads_them() {
        for cell in [
            "0",
            "-0",
            "0.2527273",
            "-73.56730399",
            "45.50170456",
            "5.",
            ".5",
            "-.5",
            "12345",
            "999999999999999",
            "0.000000000000001",
            "-9.81646",
            "1.",
            "",
        ] {
            check(cell);
        }
        for cell in [
            "",
            "-",
            ".",
            "-.",
            "1e3",
            "+1",
            "1.2.3",
            " 1",
            "1 ",
            "nan",
            "1234567890123456",
        ] {
            assert_eq!(plain_decimal(cell.as_bytes()), None, "{cell:?}");
        }
        assert_eq!(
            plain_decimal(b"-0").map(f64::to_bits),
            Some((-0.0f64).to_bits())
        );
        assert_eq!(plain_decimal(b"0.2527273"), Some(0.2527273));
    }

    proptest! {
        #[test]
        fn any_decimal_reads_as_str_parse_reads_it(cell in "-?[0-9]{0,17}(\\.[0-9]{0,17})?") {
            check(&cell);
        }

        #[test]
        fn a_decimal_of_up_to_15_digits_takes_the_fast_path(
            int in "[0-9]{1,7}", frac in "[0-9]{0,8}", negative: bool,
        ) {
            let cell = format!("{}{int}.{frac}", if negative { "-" } else { "" });
            prop_assert!(plain_decimal(cell.as_bytes()).is_some());
            check(&cell);
        }
    }
}
