//! The calibrated log: every input column unchanged, then the new columns,
//! one output row per kept input row, in input order, streamed.

use std::fmt::Write as _;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use csv::ByteRecord;

use crate::error::LogError;
use crate::lines::LineIndex;
use crate::reader::{csv_error, csv_reader, read_header, record_line, CsvReader};
use crate::source::SensorLogSource;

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
    out: csv::Writer<Box<dyn Write>>,
    name: String,
    extra_len: usize,
    record: ByteRecord,
    number: String,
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
        let sink: Box<dyn Write> = if output == Path::new("-") {
            Box::new(BufWriter::with_capacity(1 << 16, io::stdout()))
        } else {
            let file = std::fs::File::create(output).map_err(|e| LogError::io(&name, e))?;
            Box::new(BufWriter::with_capacity(1 << 16, file))
        };
        let mut out = csv::WriterBuilder::new().from_writer(sink);
        let mut header = input_header.clone();
        for h in extra_headers {
            header.push_field(h.as_bytes());
        }
        out.write_byte_record(&header)
            .map_err(|e| csv_error(&name, e))?;
        Ok(RecordWriter {
            out,
            name,
            extra_len: extra_headers.len(),
            record: ByteRecord::new(),
            number: String::new(),
        })
    }

    /// Writes `input` unchanged followed by `extra` (one value per extra header).
    pub fn write(&mut self, input: &ByteRecord, extra: &[f64]) -> Result<(), LogError> {
        if extra.len() != self.extra_len {
            return Err(LogError::WriterMisuse {
                detail: format!(
                    "{} extra values for {} extra columns",
                    extra.len(),
                    self.extra_len
                ),
            });
        }
        self.record.clone_from(input);
        self.record.set_position(None);
        for &v in extra {
            self.number.clear();
            if !v.is_nan() {
                write!(self.number, "{v}").expect("writing to a String cannot fail");
            }
            self.record.push_field(self.number.as_bytes());
        }
        self.out
            .write_byte_record(&self.record)
            .map_err(|e| csv_error(&self.name, e))
    }

    /// Flushes the output.
    pub fn finish(mut self) -> Result<(), LogError> {
        self.out.flush().map_err(|e| LogError::io(&self.name, e))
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
    input: CsvReader<'a>,
    lines: LineIndex,
    record: ByteRecord,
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
        let (mut csv, lines) = csv_reader(input.reader()?);
        let (header, _) = read_header(&mut csv, &lines, input.name())?;
        // The line index is queried on every record below only to release
        // the line ends it holds: memory must not grow with the rows.
        let out = RecordWriter::create(output, input.name(), &header, extra_headers)?;
        Ok(CalibratedWriter {
            source: input,
            input: csv,
            lines,
            record: ByteRecord::new(),
            next_record: 0,
            next_rejected: 0,
            next_row: 0,
            out,
        })
    }

    /// Writes kept row `row` (0-based, as in the [`crate::SensorLog`] columns)
    /// with `extra` appended. Rows must come in order, each once.
    pub fn write_row(&mut self, row: usize, extra: &[f64]) -> Result<(), LogError> {
        if row as u64 != self.next_row {
            return Err(LogError::WriterMisuse {
                detail: format!("row {row} given where row {} was due", self.next_row),
            });
        }
        if !self.advance()? {
            return Err(self.changed(format!(
                "it ended after {} rows, the first read kept {}",
                self.next_row,
                self.source.kept_rows()
            )));
        }
        self.out.write(&self.record, extra)?;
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
        if self.advance()? {
            return Err(self.changed("it has more rows than the first read".into()));
        }
        let rows = self.next_row;
        self.out.finish()?;
        Ok(rows)
    }

    /// Reads up to the next kept record; false at the end of the input.
    fn advance(&mut self) -> Result<bool, LogError> {
        let rejected = &self.source.rejected;
        loop {
            if !self
                .input
                .read_byte_record(&mut self.record)
                .map_err(|e| csv_error(self.source.name(), e))?
            {
                return Ok(false);
            }
            record_line(&self.lines, &self.record);
            let index = self.next_record;
            self.next_record += 1;
            if rejected.get(self.next_rejected) == Some(&index) {
                self.next_rejected += 1;
                continue;
            }
            return Ok(true);
        }
    }

    fn changed(&self, detail: String) -> LogError {
        LogError::InputChanged {
            file: self.source.name().to_string(),
            detail,
        }
    }
}
