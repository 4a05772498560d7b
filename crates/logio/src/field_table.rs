//! The geomagnetic field for every row of a CSV of points (`magswarm field
//! --input`): the columns found by name, each cell read with its file, line
//! and column named on a fault, the rows evaluated in parallel chunks with
//! [`Model::field_many`] and written in input order with a fixed number of
//! decimals, in memory independent of the file's length.

use std::io::{self, BufWriter, Read, Write};

use geomag::{DecimalYear, Geodetic, GeomagError, MagneticField, Model};

/// Why a CSV of points could not be turned into a field table. Each names
/// the input (`file`), and where a row is at fault its line (the header is
/// line 1) and column; the cause, where there is one, is the source.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FieldTableError {
    /// Reading the input failed.
    #[error("{file}")]
    Read {
        /// The input's name.
        file: String,
        /// The operating-system error.
        source: io::Error,
    },
    /// The CSV reader refused a record (`line`, where known, is where it starts).
    #[error("{file}{}", at_line(*line))]
    Csv {
        /// The input's name.
        file: String,
        /// The record's line.
        line: Option<u64>,
        /// The reader's objection.
        source: csv::Error,
    },
    /// The text is not UTF-8.
    #[error("{file}{}: the text is not UTF-8 (is this a CSV file of points?)", at_line(*line))]
    NotUtf8 {
        /// The input's name.
        file: String,
        /// The record's line.
        line: Option<u64>,
    },
    /// No header row.
    #[error("{file}: the file is empty; expected a header row with {NEEDED}")]
    Empty {
        /// The input's name.
        file: String,
    },
    /// The header lacks a column.
    #[error("{file}: line 1: missing column {name} (need {NEEDED})")]
    MissingColumn {
        /// The input's name.
        file: String,
        /// The column (or columns, one of which is needed).
        name: &'static str,
    },
    /// A cell that is not what its column needs.
    #[error("{file}: line {line}, column {column} ({name}): {message}")]
    Cell {
        /// The input's name.
        file: String,
        /// The row's line.
        line: u64,
        /// The column, 1-based.
        column: usize,
        /// The column's header.
        name: String,
        /// What is wrong.
        message: String,
    },
    /// A header and no data rows.
    #[error("{file}: no data rows after the header (need {NEEDED})")]
    NoRows {
        /// The input's name.
        file: String,
    },
    /// Writing the output failed.
    #[error("cannot write the output")]
    Write {
        /// The operating-system error.
        #[from]
        source: io::Error,
    },
}

fn at_line(line: Option<u64>) -> String {
    line.map(|l| format!(": line {l}")).unwrap_or_default()
}

/// Columns the input needs, with where they are.
struct Columns {
    date: usize,
    date_is_utc: bool,
    lat: usize,
    lon: usize,
    height: usize,
}

/// The input columns, by name (in any order, others ignored).
pub const NEEDED: &str = "date_decimal_year (or time_utc), lat_deg, lon_deg, height_km";

/// Output columns after the four echoed input columns.
pub const OUTPUT_COLUMNS: [&str; 11] = [
    "X_nT",
    "Y_nT",
    "Z_nT",
    "F_nT",
    "H_nT",
    "D_deg",
    "I_deg",
    "dX_nT_per_yr",
    "dY_nT_per_yr",
    "dZ_nT_per_yr",
    "dF_nT_per_yr",
];

/// A csv reading error; `line` is where the record starts.
fn csv_error(file: &str, line: Option<u64>, e: csv::Error) -> FieldTableError {
    let file = file.to_string();
    match e.kind() {
        csv::ErrorKind::Utf8 { .. } => FieldTableError::NotUtf8 { file, line },
        _ => FieldTableError::Csv {
            file,
            line,
            source: e,
        },
    }
}

fn find_columns(file: &str, headers: &csv::StringRecord) -> Result<Columns, FieldTableError> {
    if headers.iter().all(|h| h.trim().is_empty()) {
        return Err(FieldTableError::Empty {
            file: file.to_string(),
        });
    }
    let find = |name: &str| headers.iter().position(|h| h.trim() == name);
    let missing = |name: &'static str| FieldTableError::MissingColumn {
        file: file.to_string(),
        name,
    };
    let (date, date_is_utc) = match (find("date_decimal_year"), find("time_utc")) {
        (Some(i), _) => (i, false),
        (None, Some(i)) => (i, true),
        (None, None) => return Err(missing("date_decimal_year or time_utc")),
    };
    Ok(Columns {
        date,
        date_is_utc,
        lat: find("lat_deg").ok_or_else(|| missing("lat_deg"))?,
        lon: find("lon_deg").ok_or_else(|| missing("lon_deg"))?,
        height: find("height_km").ok_or_else(|| missing("height_km"))?,
    })
}

/// A row's fault, before the file and line are added.
struct CellError {
    column: usize,
    message: String,
}

fn cell<'r>(
    record: &'r csv::StringRecord,
    headers: &csv::StringRecord,
    column: usize,
) -> Result<&'r str, CellError> {
    record.get(column).map(str::trim).ok_or_else(|| CellError {
        column,
        message: format!(
            "the row has {} fields, so column {} is missing",
            record.len(),
            headers.get(column).unwrap_or("").trim()
        ),
    })
}

/// A finite number. `fast-float2` reads exactly what `str::parse` reads
/// (same values, same rejections), about a quarter faster; a plain decimal
/// ([`crate::reader::plain_decimal`]) faster still, to the same bits.
fn number(
    record: &csv::StringRecord,
    headers: &csv::StringRecord,
    column: usize,
) -> Result<f64, CellError> {
    let text = cell(record, headers, column)?;
    if let Some(v) = crate::reader::plain_decimal(text.as_bytes()) {
        return Ok(v);
    }
    match fast_float2::parse::<f64, _>(text) {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(CellError {
            column,
            message: format!("{text:?} is not a finite number"),
        }),
        Err(_) => Err(CellError {
            column,
            message: format!("cannot read {text:?} as a number"),
        }),
    }
}

/// Reads one row's position and time.
fn read_point(
    cols: &Columns,
    headers: &csv::StringRecord,
    record: &csv::StringRecord,
) -> Result<(Geodetic, DecimalYear), CellError> {
    let at = |column: usize| {
        move |e: GeomagError| CellError {
            column,
            message: e.to_string(),
        }
    };
    let time = if cols.date_is_utc {
        DecimalYear::parse(cell(record, headers, cols.date)?).map_err(at(cols.date))?
    } else {
        DecimalYear::new(number(record, headers, cols.date)?).map_err(at(cols.date))?
    };
    let lat = number(record, headers, cols.lat)?;
    let lon = number(record, headers, cols.lon)?;
    let height = number(record, headers, cols.height)?;
    let position = Geodetic::new(lat, lon, height).map_err(|e| {
        let column = match e {
            GeomagError::HeightOutOfRange { .. } => cols.height,
            GeomagError::NotFinite { what: "longitude" } => cols.lon,
            GeomagError::NotFinite { what: "height" } => cols.height,
            _ => cols.lat,
        };
        at(column)(e)
    })?;
    Ok((position, time))
}

/// Input bytes per parallel job, cut at a record boundary.
const CHUNK_BYTES: usize = 1 << 19;
/// Jobs in flight per thread: what bounds the memory (a few MB).
const JOBS_PER_THREAD: usize = 2;

/// The input as chunks that each end at a record boundary: a line break
/// outside quotes, so that every chunk parses on its own.
struct Chunks<R> {
    reader: R,
    /// Bytes read past the last chunk's end (a partial record).
    carry: Vec<u8>,
    eof: bool,
}

impl<R: Read> Chunks<R> {
    /// Fills `buf` (cleared, its capacity reused) with the next chunk;
    /// false at the end of the input.
    fn fill(&mut self, buf: &mut Vec<u8>) -> io::Result<bool> {
        buf.clear();
        buf.append(&mut self.carry);
        let (mut scanned, mut target) = (0, CHUNK_BYTES);
        loop {
            if !self.eof && buf.len() < target {
                let want = (target - buf.len()) as u64;
                let got = (&mut self.reader).take(want).read_to_end(buf)?;
                self.eof = (got as u64) < want;
            }
            if self.eof {
                return Ok(!buf.is_empty());
            }
            if let Some(cut) = record_boundary(buf, scanned) {
                self.carry.extend_from_slice(&buf[cut..]);
                buf.truncate(cut);
                return Ok(true);
            }
            // One record longer than the chunk: read more.
            scanned = buf.len();
            target = 2 * buf.len();
        }
    }
}

/// The end (just past a `\n`) of the last complete record in `bytes`,
/// which start at a record boundary; `None` if there is none after `from`.
fn record_boundary(bytes: &[u8], from: usize) -> Option<usize> {
    if memchr::memchr(b'"', bytes).is_none() {
        return memchr::memrchr(b'\n', &bytes[from..]).map(|i| from + i + 1);
    }
    // Quotes toggle; a doubled quote inside a quoted field toggles twice.
    let mut quoted = false;
    let mut cut = None;
    for i in memchr::memchr2_iter(b'"', b'\n', bytes) {
        if bytes[i] == b'"' {
            quoted = !quoted;
        } else if !quoted && i >= from {
            cut = Some(i + 1);
        }
    }
    cut
}

/// One job's chunk, its working buffers (kept from chunk to chunk, so that
/// memory is allocated once) and what it found.
#[derive(Default)]
struct Slot {
    chunk: Vec<u8>,
    positions: Vec<Geodetic>,
    times: Vec<DecimalYear>,
    /// Each row's echoed cells ("a,b,c,d,") end at `echo_ends`; `starts` is
    /// where each row's read began, for the line of a fault found later.
    echo: Vec<u8>,
    echo_ends: Vec<usize>,
    starts: Vec<u64>,
    fields: Vec<MagneticField>,
    /// The output rows (those before the fault if there is one).
    out: Vec<u8>,
    rows: u64,
    newlines: u64,
    fault: Option<Fault>,
}

/// A fault at byte `at` of a chunk (the start of the read that met it).
enum Fault {
    Cell { at: u64, error: CellError },
    Csv { at: u64, error: csv::Error },
}

/// 1-based line, within `chunk`, of the record whose read starts at `at`:
/// the record itself, after any blank lines and the `\n` of a CRLF.
fn line_in(chunk: &[u8], at: u64) -> u64 {
    let at = (at as usize).min(chunk.len());
    let start = chunk[at..]
        .iter()
        .position(|&b| b != b'\n' && b != b'\r')
        .map_or(chunk.len(), |i| at + i);
    1 + memchr::memchr_iter(b'\n', &chunk[..start]).count() as u64
}

/// Parses a slot's records, evaluates them with [`Model::field_many`] and
/// formats the output rows.
fn job(model: &Model, cols: &Columns, headers: &csv::StringRecord, slot: &mut Slot) {
    let chunk = &slot.chunk[..];
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(chunk);
    let echoed = [cols.date, cols.lat, cols.lon, cols.height];
    let mut record = csv::StringRecord::new();
    slot.positions.clear();
    slot.times.clear();
    slot.echo.clear();
    slot.echo_ends.clear();
    slot.starts.clear();
    slot.fault = None;
    loop {
        let at = rdr.position().byte();
        match rdr.read_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(error) => {
                let at = error.position().map_or(at, |p| p.byte());
                slot.fault = Some(Fault::Csv { at, error });
                break;
            }
        }
        if record.iter().all(|f| f.trim().is_empty()) {
            continue; // a blank line
        }
        match read_point(cols, headers, &record) {
            Ok((p, t)) => {
                slot.positions.push(p);
                slot.times.push(t);
                slot.starts.push(at);
                // The echoed cells parsed as numbers or RFC 3339 times, so
                // they hold no comma, quote or line break and need no quoting.
                for &c in &echoed {
                    slot.echo.extend_from_slice(record[c].trim().as_bytes());
                    slot.echo.push(b',');
                }
                slot.echo_ends.push(slot.echo.len());
            }
            Err(error) => {
                slot.fault = Some(Fault::Cell { at, error });
                break;
            }
        }
    }
    let mut rows = slot.positions.len();
    slot.fields.clear();
    slot.fields.resize(rows, MagneticField::default());
    let (positions, times) = (&slot.positions, &slot.times);
    if let Err(e) = model.field_many(positions, times, &mut slot.fields) {
        let geomag::FieldManyError::Point { index, source } = e else {
            unreachable!("the slices have one entry per row")
        };
        // The first row whose date is outside the model comes before any
        // row that did not parse: evaluate up to it and stop there.
        rows = index;
        model
            .field_many(&positions[..rows], &times[..rows], &mut slot.fields[..rows])
            .expect("the dates before the first bad one are in the model");
        let error = CellError {
            column: cols.date,
            message: source.to_string(),
        };
        slot.fault = Some(Fault::Cell {
            at: slot.starts[index],
            error,
        });
    }
    slot.out.clear();
    let mut row = [0u8; 11 * (VALUE_ROOM + 1)];
    let mut echo_start = 0;
    for (b, &echo_end) in slot.fields[..rows].iter().zip(&slot.echo_ends) {
        slot.out.extend_from_slice(&slot.echo[echo_start..echo_end]);
        echo_start = echo_end;
        push_row(&mut slot.out, &mut row, b);
    }
    slot.rows = rows as u64;
    slot.newlines = memchr::memchr_iter(b'\n', chunk).count() as u64;
}

/// Room for the eleven computed columns of a row.
type RowBuffer = [u8; 11 * (VALUE_ROOM + 1)];

/// The eleven computed columns of a row and its line break, written into
/// `row` and appended in one copy.
fn push_row(out: &mut Vec<u8>, row: &mut RowBuffer, b: &MagneticField) {
    let values = [
        (b.x_nt, 6),
        (b.y_nt, 6),
        (b.z_nt, 6),
        (b.f_nt, 6),
        (b.h_nt, 6),
        (b.d_deg, 9),
        (b.i_deg, 9),
        (b.dx_nt_per_yr, 6),
        (b.dy_nt_per_yr, 6),
        (b.dz_nt_per_yr, 6),
        (b.df_nt_per_yr, 6),
    ];
    let mut at = 0;
    for (v, decimals) in values {
        let dst = (&mut row[at..at + VALUE_ROOM])
            .try_into()
            .expect("room for a value");
        let Some(len) = put_fixed_6_or_9(dst, v, decimals) else {
            return push_row_with_std(out, &values);
        };
        at += len;
        row[at] = b',';
        at += 1;
    }
    row[at - 1] = b'\n';
    out.extend_from_slice(&row[..at]);
}

/// A row with a value beyond the integer range (never a field value):
/// the standard formatter for that value.
#[cold]
fn push_row_with_std(out: &mut Vec<u8>, values: &[(f64, u32); 11]) {
    for (i, &(v, decimals)) in values.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        let mut tmp = [0u8; VALUE_ROOM];
        match put_fixed_6_or_9(&mut tmp, v, decimals) {
            Some(len) => out.extend_from_slice(&tmp[..len]),
            None => {
                let _ = write!(out, "{v:.prec$}", prec = decimals as usize);
            }
        }
    }
    out.push(b'\n');
}

#[inline(always)]
fn put_fixed_6_or_9(dst: &mut [u8; VALUE_ROOM], v: f64, decimals: u32) -> Option<usize> {
    if decimals == 9 {
        put_fixed::<9>(dst, v)
    } else {
        put_fixed::<6>(dst, v)
    }
}

/// Streams the CSV of points `reader` (named `file` in errors) to `writer`:
/// the four input columns echoed, then [`OUTPUT_COLUMNS`], one row per
/// input row in input order (blank lines skipped); returns the rows written.
/// The header goes out with the first good row, so that bad input leaves no
/// output that looks like a start; a fault stops at its row, after the rows
/// before it. Reads the header on this thread, then hands chunks of records
/// to the rayon pool a window at a time.
///
/// ```
/// let model = geomag::Model::builtin("igrf14").unwrap();
/// let points = "date_decimal_year,lat_deg,lon_deg,height_km\n2015.394,45.5,-73.6,0.1\n";
/// let mut table = Vec::new();
/// let rows = logio::field_table::stream(&model, "points.csv", points.as_bytes(), &mut table)?;
/// assert_eq!(rows, 1);
/// let table = String::from_utf8(table).unwrap();
/// assert!(table.starts_with("date_decimal_year,lat_deg,lon_deg,height_km,X_nT,Y_nT,"));
/// assert!(table.lines().nth(1).unwrap().starts_with("2015.394,45.5,-73.6,0.1,"));
///
/// let bad = "date_decimal_year,lat_deg,lon_deg,height_km\n2015.394,91,-73.6,0.1\n";
/// let e = logio::field_table::stream(&model, "points.csv", bad.as_bytes(), Vec::new()).unwrap_err();
/// assert!(e.to_string().starts_with("points.csv: line 2, column 2 (lat_deg): "));
/// # Ok::<(), logio::field_table::FieldTableError>(())
/// ```
pub fn stream<R: Read, W: Write + Send>(
    model: &Model,
    file: &str,
    reader: R,
    writer: W,
) -> Result<u64, FieldTableError> {
    use rayon::prelude::*;
    let read_error = |source: io::Error| FieldTableError::Read {
        file: file.to_string(),
        source,
    };
    let mut chunks = Chunks {
        reader,
        carry: Vec::new(),
        eof: false,
    };
    let window = JOBS_PER_THREAD * rayon::current_num_threads();
    let mut slots: Vec<Slot> = (0..window).map(|_| Slot::default()).collect();
    chunks.fill(&mut slots[0].chunk).map_err(read_error)?;
    // The header through the csv reader (a byte-order mark, blank lines and
    // quotes as usual); the rest of the first chunk is the first job.
    let first = &slots[0].chunk;
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .from_reader(&first[..]);
    let headers = match rdr.headers() {
        Ok(h) => h.clone(),
        Err(e) => {
            let line = e.position().map(|p| line_in(first, p.byte()));
            return Err(csv_error(file, line, e));
        }
    };
    let cols = find_columns(file, &headers)?;
    let body = (rdr.position().byte() as usize).min(first.len());
    let mut line_base = memchr::memchr_iter(b'\n', &first[..body]).count() as u64;
    slots[0].chunk.drain(..body);

    // The output goes to a thread of its own, a window behind the
    // computing one, so the kernel's copying of it overlaps the next window.
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<u8>>(2 * window);
        let (back, returned) = std::sync::mpsc::channel::<Vec<u8>>();
        let writing = scope.spawn(move || -> io::Result<()> {
            let mut out = BufWriter::with_capacity(1 << 16, writer);
            for bytes in rx {
                out.write_all(&bytes)?;
                // The computing side may be done: then it is not wanted back.
                let _ = back.send(bytes);
            }
            out.flush()
        });
        let computed = (|| {
            let send = |bytes: Vec<u8>| tx.send(bytes).is_ok();
            let mut rows = 0u64;
            let mut first_is_filled = true;
            loop {
                let mut used = 0;
                for slot in &mut slots {
                    if std::mem::take(&mut first_is_filled)
                        || chunks.fill(&mut slot.chunk).map_err(read_error)?
                    {
                        used += 1;
                    } else {
                        break;
                    }
                }
                if used == 0 {
                    break;
                }
                slots[..used]
                    .par_iter_mut()
                    .for_each(|slot| job(model, &cols, &headers, slot));
                for slot in &mut slots[..used] {
                    if rows == 0 && slot.rows > 0 {
                        // The header goes out with the first good row, so bad
                        // input leaves no output that looks like a start.
                        let mut header = Vec::new();
                        for c in [cols.date, cols.lat, cols.lon, cols.height] {
                            header.extend_from_slice(headers[c].trim().as_bytes());
                            header.push(b',');
                        }
                        header.extend_from_slice(OUTPUT_COLUMNS.join(",").as_bytes());
                        header.push(b'\n');
                        if !send(header) {
                            return Ok(rows);
                        }
                    }
                    let spare = returned.try_recv().unwrap_or_default();
                    if !send(std::mem::replace(&mut slot.out, spare)) {
                        return Ok(rows);
                    }
                    rows += slot.rows;
                    let line = |at| line_base + line_in(&slot.chunk, at);
                    match slot.fault.take() {
                        None => {}
                        Some(Fault::Csv { at, error }) => {
                            return Err(csv_error(file, Some(line(at)), error));
                        }
                        Some(Fault::Cell { at, error }) => {
                            return Err(FieldTableError::Cell {
                                file: file.to_string(),
                                line: line(at),
                                column: error.column + 1,
                                name: headers.get(error.column).unwrap_or("").trim().to_string(),
                                message: error.message,
                            });
                        }
                    }
                    line_base += slot.newlines;
                }
            }
            if rows == 0 {
                return Err(FieldTableError::NoRows {
                    file: file.to_string(),
                });
            }
            Ok(rows)
        })();
        drop(tx);
        // A write error stops the writer first: it is the one to report.
        writing.join().expect("the writer thread does not panic")?;
        computed
    })
}

/// Bytes a value may take in [`put_fixed`]: sign, 10 integer digits,
/// point, 9 decimals, with room to spare.
const VALUE_ROOM: usize = 32;

/// Writes `v` at the start of `dst` with exactly `DECIMALS` (at most 9)
/// decimals and returns its length, like `{v:.DECIMALS$}` but through
/// integers: rounding `|v| 10^DECIMALS` to the nearest integer (half away
/// from zero), which can differ from exact decimal rounding only by one unit
/// in the last place at near-ties. A value that rounds to zero prints
/// without a minus sign. The digits go two at a time from a table, as
/// `itoa` does. `None` for NaN and where `|v| 10^DECIMALS` reaches 9e15,
/// beyond exact integers (never for field values).
#[inline(always)]
fn put_fixed<const DECIMALS: u32>(dst: &mut [u8; VALUE_ROOM], v: f64) -> Option<usize> {
    const POW10: [f64; 10] = [1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9];
    let d = DECIMALS as usize;
    let x = v.abs() * POW10[d];
    if x.is_nan() || x >= 9.0e15 {
        return None;
    }
    // `x.round()` without the library call: below 2^53 the truncation and
    // the fraction `x - i` are exact.
    let i = x as u64;
    let n = i + u64::from(x - i as f64 >= 0.5);
    let unit = 10u64.pow(DECIMALS);
    let (int, frac) = (n / unit, n % unit);
    let mut len = usize::from(v < 0.0 && n != 0);
    dst[0] = b'-';
    let digits = int.checked_ilog10().map_or(1, |l| l as usize + 1);
    put_digits(&mut dst[len..len + digits], int);
    len += digits;
    if d > 0 {
        dst[len] = b'.';
        put_digits(&mut dst[len + 1..len + 1 + d], frac);
        len += 1 + d;
    }
    Some(len)
}

/// Writes `v` as exactly `out.len()` decimal digits (zero-padded; the high
/// digits beyond that are dropped).
fn put_digits(out: &mut [u8], mut v: u64) {
    const PAIRS: &[u8; 200] = b"0001020304050607080910111213141516171819\
        2021222324252627282930313233343536373839\
        4041424344454647484950515253545556575859\
        6061626364656667686970717273747576777879\
        8081828384858687888990919293949596979899";
    let mut i = out.len();
    while i >= 2 {
        let p = (v % 100) as usize * 2;
        v /= 100;
        out[i - 2..i].copy_from_slice(&PAIRS[p..p + 2]);
        i -= 2;
    }
    if i == 1 {
        out[0] = b'0' + (v % 10) as u8;
    }
}

#[cfg(test)]
mod tests {
    use super::{put_fixed, record_boundary, VALUE_ROOM};
    use proptest::prelude::*;

    /// The rule `put_fixed` implements, written the slow and obvious way.
    fn reference(v: f64, decimals: u32) -> String {
        let scaled = (v.abs() * 10f64.powi(decimals as i32)).round();
        if scaled.is_nan() || scaled >= 9.0e15 {
            return format!("{v:.prec$}", prec = decimals as usize);
        }
        let n = scaled as u64;
        let digits = format!("{n:0>width$}", width = decimals as usize + 1);
        let (int, frac) = digits.split_at(digits.len() - decimals as usize);
        let sign = if v < 0.0 && n != 0 { "-" } else { "" };
        if decimals == 0 {
            format!("{sign}{int}")
        } else {
            format!("{sign}{int}.{frac}")
        }
    }

    /// `put_fixed` with the standard formatter beyond its range, as the
    /// rows use it.
    fn fixed(v: f64, d: u32) -> String {
        let mut b = [0u8; VALUE_ROOM];
        let len = match d {
            0 => put_fixed::<0>(&mut b, v),
            1 => put_fixed::<1>(&mut b, v),
            2 => put_fixed::<2>(&mut b, v),
            3 => put_fixed::<3>(&mut b, v),
            4 => put_fixed::<4>(&mut b, v),
            5 => put_fixed::<5>(&mut b, v),
            6 => put_fixed::<6>(&mut b, v),
            7 => put_fixed::<7>(&mut b, v),
            8 => put_fixed::<8>(&mut b, v),
            _ => put_fixed::<9>(&mut b, v),
        };
        match len {
            Some(len) => String::from_utf8(b[..len].to_vec()).unwrap(),
            None => format!("{v:.prec$}", prec = d as usize),
        }
    }

    #[test]
    fn fixed_decimals_match_the_standard_formatter() {
        let cases = [
            0.0,
            1.0,
            -1.0,
            0.7e-6,
            1.25e-7,
            -4.4e-7,
            17691.03347,
            -4604.780301,
            88.161284396,
            123456789.123456,
            -0.000001,
            9.9999996,
        ];
        for v in cases {
            for d in [0u32, 1, 6, 9] {
                let std = format!("{v:.prec$}", prec = d as usize);
                let std = if std
                    .trim_start_matches('-')
                    .bytes()
                    .all(|c| c == b'0' || c == b'.')
                {
                    std.trim_start_matches('-').to_string()
                } else {
                    std
                };
                assert_eq!(fixed(v, d), std, "{v} with {d}");
            }
        }
        assert!(fixed(1e300, 6).starts_with("1000000000"));
        assert_eq!(fixed(f64::NAN, 6), "NaN");
    }

    #[test]
    fn fixed_decimals_at_ties_and_limits_follow_the_rule() {
        let mut cases = vec![0.5e-6, 2.5e-6, -0.5e-6, 0.4999999e-6, -0.0, 4.5e9, 8.99e9];
        cases.extend([0.5f64, 1.5, 2.5].map(|v| v / 1e6));
        // Around 2^52 / 1e6 and 9e15 / 1e6, where the exact-integer range ends.
        for base in [4.503_599_627_370_496e9, 9.0e9, 9.0e6] {
            cases.extend((-3..=3).map(|k| base + f64::from(k) * 1e-6));
        }
        for v in cases {
            for d in [0u32, 6, 9] {
                assert_eq!(fixed(v, d), reference(v, d), "{v:e} with {d}");
            }
        }
    }

    proptest! {
        #[test]
        fn fixed_decimals_follow_the_rule(
            v in prop_oneof![-1e6f64..1e6, -1.0f64..1.0, -1e-5f64..1e-5, any::<f64>()],
            d in prop_oneof![Just(6u32), Just(9u32), 0u32..=9],
        ) {
            prop_assert_eq!(fixed(v, d), reference(v, d));
        }
    }

    #[test]
    fn records_are_cut_outside_quotes() {
        assert_eq!(record_boundary(b"a,b\nc,d\ne", 0), Some(8));
        assert_eq!(record_boundary(b"a,b", 0), None);
        assert_eq!(record_boundary(b"a,\"x\ny\"\nc", 0), Some(8));
        assert_eq!(record_boundary(b"a,\"x\ny", 0), None);
        assert_eq!(record_boundary(b"\"a\"\"\nb\"\n", 0), Some(8));
        assert_eq!(record_boundary(b"a\nb\n", 3), Some(4));
    }
}
