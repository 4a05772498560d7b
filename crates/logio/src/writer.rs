//! The calibrated log: every input column unchanged, then the new columns,
//! one output row per kept input row, in input order, streamed.

use std::io::{self, BufWriter, Write};
use std::path::Path;
use std::sync::mpsc::Receiver;

use csv::ByteRecord;

use crate::error::LogError;
use crate::reader::{csv_error, csv_reader, read_header};
use crate::records::{Record, Records};
use crate::source::SensorLogSource;

/// Creates `path` for writing, as `File::create` does, except that a file
/// already there is emptied at the first write (or flush) instead of at the
/// opening. Freeing a large previous output takes the kernel a while (0.1 s
/// for a 213 MB calibrated log); emptied on the thread that writes, it
/// overlaps the computing of the first rows. A device or a pipe
/// (`/dev/null`) is not emptied.
///
/// ```
/// use std::io::Write;
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("out.csv");
/// std::fs::write(&path, "an older and longer output").unwrap();
/// let mut out = logio::create_output(&path).unwrap();
/// assert_eq!(std::fs::read(&path).unwrap().len(), 26, "not emptied before the first write");
/// out.write_all(b"new").unwrap();
/// assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
/// ```
pub fn create_output(path: &Path) -> io::Result<OutputFile> {
    let file = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)?;
    let regular = file.metadata().is_ok_and(|m| m.is_file());
    Ok(OutputFile {
        file,
        emptied: !regular,
    })
}

/// A file from [`create_output`].
#[derive(Debug)]
pub struct OutputFile {
    file: std::fs::File,
    emptied: bool,
}

impl OutputFile {
    fn empty(&mut self) -> io::Result<()> {
        if !self.emptied {
            self.file.set_len(0)?;
            self.emptied = true;
        }
        Ok(())
    }
}

impl Write for OutputFile {
    fn write(&mut self, bytes: &[u8]) -> io::Result<usize> {
        self.empty()?;
        self.file.write(bytes)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.empty()?;
        self.file.flush()
    }
}

/// Writes records with appended numeric columns to a file or `-` (stdout).
/// Numbers are written in the shortest form that reads back to the same
/// f64; NaN is written as an empty cell (the log format's "no value").
///
/// `apply` can stream with it directly: [`crate::LogReader::record`] gives
/// each input record.
///
/// ```
/// use logio::{LogReader, RecordWriter, SensorLogSource};
/// let source = SensorLogSource::from_bytes("in.csv", b"t_s,mx,my,mz\n0,3,4,0\n1,0,0,5\n".to_vec());
/// let mut reader = LogReader::new(&source, None).unwrap();
/// let dir = tempfile::tempdir().unwrap();
/// let out = dir.path().join("out.csv");
/// let mut writer = RecordWriter::create(&out, reader.file(), reader.header_record(), &["norm"]).unwrap();
/// while let Some(row) = reader.next_row().unwrap() {
///     let norm = row.mag.iter().map(|v| v * v).sum::<f64>().sqrt();
///     writer.write(reader.record(), &[norm]).unwrap();
/// }
/// writer.finish().unwrap();
/// assert_eq!(std::fs::read_to_string(&out).unwrap(), "t_s,mx,my,mz,norm\n0,3,4,0,5\n1,0,0,5,5\n");
/// ```
pub struct RecordWriter {
    out: BufWriter<Box<dyn Write + Send>>,
    /// The records that need more than commas between their fields
    /// (quoting, a record of empty fields), encoded by csv's rules.
    encoded: Vec<u8>,
    name: String,
    /// Fields of the header: the input's and the extra ones.
    width: usize,
    extra_len: usize,
    record: ByteRecord,
    number: Vec<u8>,
    line: Vec<u8>,
}

impl RecordWriter {
    /// Creates `output` and writes the header: `input_header`, then `extra_headers`.
    /// `input_file` names the input in the error for a clashing column name.
    pub fn create(
        output: &Path,
        input_file: &str,
        input_header: &ByteRecord,
        extra_headers: &[&str],
    ) -> Result<RecordWriter, LogError> {
        for name in extra_headers {
            let clash = input_header
                .iter()
                .any(|f| std::str::from_utf8(f).is_ok_and(|s| s.trim() == *name));
            if clash {
                return Err(LogError::ColumnExists {
                    file: input_file.to_string(),
                    column: name.to_string(),
                });
            }
        }
        let name = output.display().to_string();
        let sink: Box<dyn Write + Send> = if output == Path::new("-") {
            Box::new(io::stdout())
        } else {
            Box::new(create_output(output).map_err(|e| LogError::io(&name, e))?)
        };
        let mut header = input_header.clone();
        for h in extra_headers {
            header.push_field(h.as_bytes());
        }
        let mut writer = RecordWriter {
            out: BufWriter::with_capacity(1 << 16, sink),
            encoded: Vec::new(),
            name,
            width: header.len(),
            extra_len: extra_headers.len(),
            record: ByteRecord::new(),
            number: Vec::new(),
            line: Vec::new(),
        };
        writer.encode(&header)?;
        Ok(writer)
    }

    /// Writes `input` unchanged followed by `extra` (one value per extra header).
    pub fn write(&mut self, input: &ByteRecord, extra: &[f64]) -> Result<(), LogError> {
        let suffix = self.suffix_of(extra)?;
        let written = self.write_suffix(input, &suffix);
        self.number = suffix;
        written
    }

    /// `extra` (one value per extra header) as the cells after a record,
    /// each after a comma, in the writer's reused buffer: hand it back to
    /// `self.number` once written.
    fn suffix_of(&mut self, extra: &[f64]) -> Result<Vec<u8>, LogError> {
        if extra.len() != self.extra_len {
            return Err(self.misuse_extra(extra.len()));
        }
        let mut suffix = std::mem::take(&mut self.number);
        suffix.clear();
        append_row(extra, &mut suffix);
        Ok(suffix)
    }

    /// Writes `input` unchanged followed by row `k` of `rows`, whose numbers
    /// were formatted ahead (on another thread): the same bytes as
    /// [`RecordWriter::write`] with those values.
    pub fn write_formatted(
        &mut self,
        input: &ByteRecord,
        rows: &FormattedRows,
        k: usize,
    ) -> Result<(), LogError> {
        if rows.width != self.extra_len {
            return Err(self.misuse_extra(rows.width));
        }
        self.write_suffix(input, rows.row(k))
    }

    fn misuse_extra(&self, given: usize) -> LogError {
        LogError::WriterMisuse {
            detail: format!("{given} extra values for {} extra columns", self.extra_len),
        }
    }

    /// Writes `line`, a whole input line that csv gives back unchanged
    /// ([`Record::Line`]), and then `suffix`: the bytes of
    /// [`RecordWriter::write_suffix`] on its fields.
    fn write_line_suffix(&mut self, line: &[u8], suffix: &[u8]) -> Result<(), LogError> {
        let fields = Record::Line(line).len();
        if fields + self.extra_len != self.width {
            return Err(self.misuse_width(fields));
        }
        (|| {
            self.out.write_all(line)?;
            self.out.write_all(suffix)?;
            self.out.write_all(b"\n")
        })()
        .map_err(|e| LogError::io(&self.name, e))
    }

    fn misuse_width(&self, fields: usize) -> LogError {
        LogError::WriterMisuse {
            detail: format!(
                "a record of {} fields for a header of {}",
                fields + self.extra_len,
                self.width
            ),
        }
    }

    /// Writes `input` and then `suffix`, the extra cells each after a comma.
    fn write_suffix(&mut self, input: &ByteRecord, suffix: &[u8]) -> Result<(), LogError> {
        if input.len() + self.extra_len != self.width {
            return Err(self.misuse_width(input.len()));
        }
        // Fields that hold no comma, quote or line end, not all empty, are
        // written as csv writes them: joined by commas. So are the numbers.
        let raw = input.as_slice();
        let plain = !raw.is_empty()
            && memchr::memchr3(b',', b'"', b'\n', raw).is_none()
            && memchr::memchr(b'\r', raw).is_none();
        if plain {
            self.line.clear();
            for (k, field) in input.iter().enumerate() {
                if k > 0 {
                    self.line.push(b',');
                }
                self.line.extend_from_slice(field);
            }
            self.line.extend_from_slice(suffix);
            self.line.push(b'\n');
            return self
                .out
                .write_all(&self.line)
                .map_err(|e| LogError::io(&self.name, e));
        }
        let mut record = std::mem::take(&mut self.record);
        record.clone_from(input);
        record.set_position(None);
        if self.extra_len > 0 {
            // Numbers hold no comma: the cells are the pieces after each one.
            for cell in suffix[1..].split(|&b| b == b',') {
                record.push_field(cell);
            }
        }
        let written = self.encode(&record);
        self.record = record;
        written
    }

    /// Writes `record` through csv's writer.
    fn encode(&mut self, record: &ByteRecord) -> Result<(), LogError> {
        self.encoded.clear();
        let mut csv = csv::Writer::from_writer(&mut self.encoded);
        csv.write_byte_record(record)
            .and_then(|()| Ok(csv.flush()?))
            .map_err(|e| csv_error(&self.name, e))?;
        drop(csv);
        self.out
            .write_all(&self.encoded)
            .map_err(|e| LogError::io(&self.name, e))
    }

    /// Flushes what was written so far (a live writer does after each row).
    pub fn flush(&mut self) -> Result<(), LogError> {
        self.out.flush().map_err(|e| LogError::io(&self.name, e))
    }

    /// Flushes the output.
    pub fn finish(mut self) -> Result<(), LogError> {
        self.out.flush().map_err(|e| LogError::io(&self.name, e))
    }
}

/// Appends `v` as `format!("{v}")` writes it (the shortest digits that read
/// back to the same f64, never an exponent), through `zmij`: the digits
/// `ryu` finds (which it replaced; the two agreed on 20 million values, half
/// random bits, half a log's magnitudes), in about half the time, and
/// several times faster than `core::fmt`. The test below holds it to
/// `Display`.
///
/// The two differ only where two shortest digit strings are equally near
/// (zmij and ryu take the even one, `core::fmt` the upper): that needs the
/// exact binary value to end one decimal digit after the shortest, which
/// only a value with about `0.7 * (52 - e)` trailing zero bits in its
/// significand can (e its binary exponent): 0.5 with 17 significant bits,
/// 340 with 24, any value from 2^50 up. Those, zero, subnormals and
/// non-finite values go through `core::fmt`; measured values with full
/// significands never do.
fn shortest(v: f64, out: &mut Vec<u8>) {
    let bits = v.to_bits();
    let e = ((bits >> 52) & 0x7ff) as i32 - 1023;
    let trailing = (bits | (1 << 52)).trailing_zeros() as i32;
    let may_tie = e >= 50 || 10 * trailing + 40 >= 7 * (52 - e);
    if may_tie || e == -1023 || e == 1024 {
        use std::io::Write as _;
        write!(out, "{v}").expect("writing to a Vec cannot fail");
        return;
    }
    let mut buffer = zmij::Buffer::new();
    let text = buffer.format_finite(v).as_bytes();
    // From 2^-16 (1.5e-5) up to 2^50 the digits come without an exponent
    // (zmij, as ryu, writes one below 1e-5 and from 1e16): no search.
    let exponent_at = if e >= -16 {
        None
    } else {
        memchr::memchr(b'e', text)
    };
    let Some(at) = exponent_at else {
        // zmij writes integers as "3.0", Display as "3".
        out.extend_from_slice(text.strip_suffix(b".0").unwrap_or(text));
        return;
    };
    // "-d.ddde-7" or "de+16": the digits with the point moved by the exponent.
    let (sign, mantissa) = match text[..at].strip_prefix(b"-") {
        Some(m) => (true, m),
        None => (false, &text[..at]),
    };
    let exponent = text[at + 1..]
        .iter()
        .filter(|b| b.is_ascii_digit())
        .fold(0i32, |x, b| 10 * x + i32::from(b - b'0'));
    let exponent = if text[at + 1] == b'-' {
        -exponent
    } else {
        exponent
    };
    // At most 17 significant digits.
    let mut digits = [0u8; 24];
    let mut len = 0;
    for &b in mantissa.iter().filter(|&&b| b != b'.') {
        digits[len] = b;
        len += 1;
    }
    let digits = &digits[..len];
    let point = 1 + exponent; // digits before the decimal point
    if sign {
        out.push(b'-');
    }
    if point <= 0 {
        out.extend_from_slice(b"0.");
        out.extend(std::iter::repeat_n(b'0', (-point) as usize));
        out.extend_from_slice(digits);
    } else if point as usize >= digits.len() {
        out.extend_from_slice(digits);
        out.extend(std::iter::repeat_n(b'0', point as usize - digits.len()));
    } else {
        out.extend_from_slice(&digits[..point as usize]);
        out.push(b'.');
        out.extend_from_slice(&digits[point as usize..]);
    }
}

/// Appends each of `values` after a comma, NaN as an empty cell.
fn append_row(values: &[f64], out: &mut Vec<u8>) {
    for &v in values {
        out.push(b',');
        if !v.is_nan() {
            shortest(v, out);
        }
    }
}

/// The extra columns of a run of rows, formatted ahead of the writer: the
/// formatting of the numbers is most of a calibrated log's writing, and can
/// run on a thread of its own between the calibration and the writer.
///
/// ```
/// let rows = logio::FormattedRows::new(&[0.5, f64::NAN, 3.0, 1e-7], 2);
/// assert_eq!(rows.len(), 2);
/// assert_eq!(rows.row(0), b",0.5,");
/// assert_eq!(rows.row(1), b",3,0.0000001");
/// ```
#[derive(Debug, Clone, Default)]
pub struct FormattedRows {
    text: Vec<u8>,
    ends: Vec<usize>,
    width: usize,
}

impl FormattedRows {
    /// Formats `values`, `width` per row, row after row (a length that is
    /// not a multiple of `width` leaves the last part out).
    pub fn new(values: &[f64], width: usize) -> FormattedRows {
        let rows = values.len().checked_div(width).unwrap_or(0);
        let mut text = Vec::with_capacity(values.len() * 20);
        let mut ends = Vec::with_capacity(rows);
        for row in values.chunks_exact(width.max(1)).take(rows) {
            append_row(row, &mut text);
            ends.push(text.len());
        }
        FormattedRows { text, ends, width }
    }

    /// Spawns on `scope` the stage between a calibration and its writer:
    /// each `(tag, values)` from `rx` comes out of the returned receiver as
    /// `(tag, FormattedRows::new(&values, width))`, in order. A thread of
    /// its own, not a rayon task: a fleet calibrates logs on rayon's
    /// workers, and a worker blocked on a full channel must not wait for a
    /// task queued behind it. It ends when `rx` closes, or when the writer
    /// drops its end (it failed, and reports).
    ///
    /// ```
    /// use std::sync::mpsc::sync_channel;
    /// std::thread::scope(|scope| {
    ///     let (tx, rx) = sync_channel(2);
    ///     let formatted = logio::FormattedRows::stage(scope, rx, 2);
    ///     tx.send(("first", vec![0.5, 1.0])).unwrap();
    ///     drop(tx);
    ///     let (tag, rows) = formatted.recv().unwrap();
    ///     assert_eq!((tag, rows.row(0)), ("first", &b",0.5,1"[..]));
    /// });
    /// ```
    pub fn stage<'scope, T: Send + 'scope>(
        scope: &'scope std::thread::Scope<'scope, '_>,
        rx: Receiver<(T, Vec<f64>)>,
        width: usize,
    ) -> Receiver<(T, FormattedRows)> {
        let (tx, formatted) = std::sync::mpsc::sync_channel(2);
        scope.spawn(move || {
            for (tag, values) in rx {
                if tx.send((tag, FormattedRows::new(&values, width))).is_err() {
                    break;
                }
            }
        });
        formatted
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    /// Row `k`'s cells, each after a comma.
    pub fn row(&self, k: usize) -> &[u8] {
        let start = if k == 0 { 0 } else { self.ends[k - 1] };
        &self.text[start..self.ends[k]]
    }
}

/// The second pass of `calibrate`: re-reads the input (the rows the first
/// pass rejected are left out) and appends the computed columns to each kept
/// row. Memory does not depend on the number of rows.
///
/// ```
/// use logio::{CalibratedWriter, ReadOptions, SensorLog, SensorLogSource, MagUnit};
/// let csv = "t_s,mx,my,mz,note\n0,1,2,3,a\n1,1,2,4,\"b, c\"\n";
/// let options = ReadOptions { mag_unit: Some(MagUnit::Gauss), ..Default::default() };
/// let log = SensorLog::from_source(SensorLogSource::from_bytes("in.csv", csv.into()), &options).unwrap();
/// let dir = tempfile::tempdir().unwrap();
/// let out = dir.path().join("out.csv");
/// let mut w = CalibratedWriter::create(&log.source, &out, &["err"]).unwrap();
/// for row in 0..log.len() {
///     w.write_row(row, &[0.25 * row as f64]).unwrap();
/// }
/// assert_eq!(w.finish().unwrap(), 2);
/// let text = std::fs::read_to_string(&out).unwrap();
/// assert_eq!(text, "t_s,mx,my,mz,note,err\n0,1,2,3,a,0\n1,1,2,4,\"b, c\",0.25\n");
/// ```
pub struct CalibratedWriter<'a> {
    source: &'a SensorLogSource,
    input: Records<'a>,
    next_record: u64,
    next_rejected: usize,
    next_row: u64,
    out: RecordWriter,
}

impl<'a> CalibratedWriter<'a> {
    /// Opens the input again and creates `output` (`-` for stdout) with the
    /// input's header followed by `extra_headers`.
    pub fn create(
        input: &'a SensorLogSource,
        output: &Path,
        extra_headers: &[&str],
    ) -> Result<CalibratedWriter<'a>, LogError> {
        if input.is_same_file(output) {
            return Err(LogError::OutputIsInput {
                file: input.name().to_string(),
            });
        }
        let mut records = Records::new(input.reader()?);
        let plain_header = match records.next_record() {
            Ok(Some(Record::Line(line))) if !line.starts_with(b"\xEF\xBB\xBF") => Some(
                ByteRecord::from(line.split(|&b| b == b',').collect::<Vec<_>>()),
            ),
            _ => None,
        };
        let header = match plain_header {
            Some(header) => header,
            None => {
                // A header with quotes, a byte order mark or an error: as
                // the first read took it, through csv.
                let (mut csv, lines) = csv_reader(input.reader()?);
                let (header, _) = read_header(&mut csv, &lines, input.name())?;
                records = Records::from_csv(csv, lines);
                header
            }
        };
        let out = RecordWriter::create(output, input.name(), &header, extra_headers)?;
        Ok(CalibratedWriter {
            source: input,
            input: records,
            next_record: 0,
            next_rejected: 0,
            next_row: 0,
            out,
        })
    }

    /// Writes kept row `row` (0-based, as in the [`crate::SensorLog`] columns)
    /// with `extra` appended. Rows must come in order, each once.
    pub fn write_row(&mut self, row: usize, extra: &[f64]) -> Result<(), LogError> {
        self.check_due(row)?;
        let suffix = self.out.suffix_of(extra)?;
        let written = self.write_next(&suffix);
        self.out.number = suffix;
        written
    }

    /// Writes kept rows `first..first + rows.len()` with their extra columns
    /// formatted ahead; the same bytes as [`CalibratedWriter::write_row`]
    /// on each.
    pub fn write_rows(&mut self, first: usize, rows: &FormattedRows) -> Result<(), LogError> {
        if rows.width != self.out.extra_len {
            return Err(self.out.misuse_extra(rows.width));
        }
        for k in 0..rows.len() {
            self.check_due(first + k)?;
            self.write_next(rows.row(k))?;
        }
        Ok(())
    }

    fn check_due(&self, row: usize) -> Result<(), LogError> {
        if row as u64 != self.next_row {
            return Err(LogError::WriterMisuse {
                detail: format!("row {row} given where row {} was due", self.next_row),
            });
        }
        Ok(())
    }

    /// Reads the input up to the next kept record and writes it with `suffix`.
    fn write_next(&mut self, suffix: &[u8]) -> Result<(), LogError> {
        let (source, out) = (self.source, &mut self.out);
        let Some(record) = next_kept(
            &mut self.input,
            source,
            &mut self.next_record,
            &mut self.next_rejected,
        )?
        else {
            return Err(changed(
                source,
                format!(
                    "it ended after {} rows, the first read kept {}",
                    self.next_row,
                    source.kept_rows()
                ),
            ));
        };
        match record {
            Record::Line(line) => out.write_line_suffix(line, suffix)?,
            Record::Fields(fields) => out.write_suffix(fields, suffix)?,
        }
        self.next_row += 1;
        Ok(())
    }

    /// Checks that every kept row was written and flushes; returns the row count.
    pub fn finish(mut self) -> Result<u64, LogError> {
        if self.next_row != self.source.kept_rows() {
            return Err(LogError::WriterMisuse {
                detail: format!(
                    "{} of {} rows written",
                    self.next_row,
                    self.source.kept_rows()
                ),
            });
        }
        let more = next_kept(
            &mut self.input,
            self.source,
            &mut self.next_record,
            &mut self.next_rejected,
        )?
        .is_some();
        if more {
            return Err(changed(
                self.source,
                "it has more rows than the first read".into(),
            ));
        }
        let rows = self.next_row;
        self.out.finish()?;
        Ok(rows)
    }
}

/// Reads up to the next kept record (the first read's rejected ones are
/// passed over); None at the end of the input.
fn next_kept<'r>(
    input: &'r mut Records<'_>,
    source: &SensorLogSource,
    next_record: &mut u64,
    next_rejected: &mut usize,
) -> Result<Option<Record<'r>>, LogError> {
    loop {
        let index = *next_record;
        let keep = source.rejected.get(*next_rejected) != Some(&index);
        if keep {
            // Borrowed for the caller only when kept.
            let record = input
                .next_record()
                .map_err(|e| csv_error(source.name(), e))?;
            *next_record += u64::from(record.is_some());
            return Ok(record);
        }
        match input.next_record() {
            Ok(Some(_)) => {
                *next_record += 1;
                *next_rejected += 1;
            }
            Ok(None) => return Ok(None),
            Err(e) => return Err(csv_error(source.name(), e)),
        }
    }
}

fn changed(source: &SensorLogSource, detail: String) -> LogError {
    LogError::InputChanged {
        file: source.name().to_string(),
        detail,
    }
}

#[cfg(test)]
mod tests {
    use super::{shortest, FormattedRows, RecordWriter};
    use csv::ByteRecord;

    #[test]
    fn records_are_written_as_csv_writes_them() {
        let records: &[&[&str]] = &[
            &["0.5", "1", "2"],
            &["", "", ""],
            &["", "x", ""],
            &["a,b", "c", "d"],
            &["say \"hi\"", "", "e"],
            &["two\nlines", "cr\r", "f"],
            &[" padded ", "#", "\u{e9}"],
        ];
        let extras: &[&[f64]] = &[&[0.1, -2.5], &[f64::NAN, f64::NAN], &[1e-7, f64::NAN]];
        let dir = tempfile::tempdir().unwrap();
        let header = ByteRecord::from(vec!["h1", "h,2", "h3"]);
        let mut expected = csv::Writer::from_writer(Vec::new());
        expected
            .write_record(["h1", "h,2", "h3", "e1", "e2"])
            .unwrap();
        for (k, fields) in records.iter().enumerate() {
            let mut full = ByteRecord::from(fields.to_vec());
            for &v in extras[k % extras.len()] {
                let mut text = Vec::new();
                if !v.is_nan() {
                    shortest(v, &mut text);
                }
                full.push_field(&text);
            }
            expected.write_byte_record(&full).unwrap();
        }
        let expected = String::from_utf8(expected.into_inner().unwrap()).unwrap();
        // Each value by itself, and the rows formatted ahead in one chunk.
        let values: Vec<f64> = (0..records.len())
            .flat_map(|k| extras[k % extras.len()].iter().copied())
            .collect();
        let formatted = FormattedRows::new(&values, 2);
        for ahead in [false, true] {
            let path = dir.path().join(format!("out_{ahead}.csv"));
            let mut w = RecordWriter::create(&path, "in.csv", &header, &["e1", "e2"]).unwrap();
            for (k, fields) in records.iter().enumerate() {
                let input = ByteRecord::from(fields.to_vec());
                if ahead {
                    w.write_formatted(&input, &formatted, k).unwrap();
                } else {
                    w.write(&input, extras[k % extras.len()]).unwrap();
                }
            }
            // A record of the wrong length, or rows of the wrong width, are refused.
            assert!(w
                .write(&ByteRecord::from(vec!["1", "2"]), &[1.0, 2.0])
                .is_err());
            let narrow = FormattedRows::new(&[1.0], 1);
            assert!(w
                .write_formatted(&ByteRecord::from(vec!["1", "2", "3"]), &narrow, 0)
                .is_err());
            w.finish().unwrap();
            let written = String::from_utf8(std::fs::read(&path).unwrap()).unwrap();
            assert_eq!(written, expected, "formatted ahead: {ahead}");
        }
    }

    fn check(v: f64) {
        let mut out = Vec::new();
        shortest(v, &mut out);
        assert_eq!(std::str::from_utf8(&out).unwrap(), format!("{v}"), "{v:e}");
    }

    #[test]
    fn shortest_writes_what_display_writes() {
        for v in [
            0.0,
            -0.0,
            1.0,
            -3.0,
            0.1,
            1e-7,
            -1.5e-300,
            1e15,
            1e16,
            1.5e17,
            123456789012345680.0,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            0.5404425929456976,
            339.8979006486743,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.000123,
            1e21,
            9007199254740993.0,
        ] {
            check(v);
        }
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        for k in 0..300_000u64 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x);
            if !v.is_nan() {
                check(v);
            }
            // Values as a log holds them: a few units, many digits.
            check((x >> 11) as f64 / (1u64 << 53) as f64 * 720.0 - 360.0);
            // Every exponent from 2^-70 to 2^70 with every count of trailing
            // zero bits, where the ties between two shortest strings are.
            let (exponent, zeros) = (k % 141 + 1023 - 70, (k / 141 % 53) as u32);
            let fraction = (x & ((1 << 52) - 1)) >> zeros << zeros | (1 << zeros.min(51));
            check(f64::from_bits(
                exponent << 52 | (fraction & ((1 << 52) - 1)),
            ));
        }
    }
}
