//! Errors of the log reader and writer. Each names the file, and where a row
//! is at fault the line (1-based, the header is line 1) and the column, in the
//! form `file:line: column "name": what is wrong`.

use std::path::PathBuf;

/// Everything that can go wrong reading or writing a sensor log.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LogError {
    /// Reading or writing a file failed.
    #[error("{file}: {source}")]
    Io {
        /// The file (`-` for stdin or stdout).
        file: String,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// The file has no bytes, or only blank lines.
    #[error(
        "{file}: the file is empty; a sensor log needs a header row and at least one data row"
    )]
    Empty {
        /// The file.
        file: String,
    },
    /// A header and no data rows.
    #[error("{file}: the file has a header but no data rows")]
    HeaderOnly {
        /// The file.
        file: String,
    },
    /// The header is not UTF-8 text (a binary file, or another encoding).
    #[error("{file}:{line}: not UTF-8 text, and its first bytes are not those of a PX4 ULog, an ArduPilot DataFlash log or a Sensor Logger zip: a log of those kinds is damaged at its start (copy it again from the vehicle or phone); a CSV must be saved as UTF-8")]
    NotText {
        /// The file.
        file: String,
        /// The line.
        line: u64,
    },
    /// A required column is absent.
    #[error("{file}: missing required column \"{column}\" ({why}); the header has: {found}")]
    MissingColumn {
        /// The file.
        file: String,
        /// The column that is needed.
        column: String,
        /// Why it is needed, or what else would do.
        why: &'static str,
        /// The header's column names, comma separated.
        found: String,
    },
    /// Two header columns map to the same quantity.
    #[error("{file}:1: columns \"{first}\" and \"{second}\" both give {what}; keep one")]
    DuplicateColumn {
        /// The file.
        file: String,
        /// What the columns give (e.g. `mx`).
        what: String,
        /// The first column's header name.
        first: String,
        /// The second column's header name.
        second: String,
    },
    /// The magnetometer columns carry unit suffixes that disagree.
    #[error("{file}:1: the magnetometer columns name different units ({units}); use one unit")]
    HeaderUnitsDisagree {
        /// The file.
        file: String,
        /// The units named, comma separated.
        units: String,
    },
    /// A row with a different number of fields from the header.
    #[error("{file}:{line}: the row has {found} fields, the header has {expected}")]
    FieldCount {
        /// The file.
        file: String,
        /// The line.
        line: u64,
        /// Fields in the row.
        found: usize,
        /// Fields in the header.
        expected: usize,
    },
    /// A cell that is not a number (or not a time, for `utc`).
    #[error("{file}:{line}: column \"{column}\": cannot read {text:?} as {expected}")]
    Unparsable {
        /// The file.
        file: String,
        /// The line.
        line: u64,
        /// The column's header name.
        column: String,
        /// The cell, trimmed (at most 40 characters).
        text: String,
        /// What was expected, e.g. `a number`.
        expected: &'static str,
    },
    /// NaN or infinity where a finite number is required.
    #[error("{file}:{line}: column \"{column}\": {text:?} is not a finite number")]
    NotFinite {
        /// The file.
        file: String,
        /// The line.
        line: u64,
        /// The column's header name.
        column: String,
        /// The cell.
        text: String,
    },
    /// A cell that is not UTF-8.
    #[error("{file}:{line}: column \"{column}\": the cell is not UTF-8 text")]
    InvalidUtf8 {
        /// The file.
        file: String,
        /// The line.
        line: u64,
        /// The column's header name.
        column: String,
    },
    /// Time that does not strictly increase (a repeated timestamp included).
    #[error("{file}:{line}: column \"{column}\": time {value} is not after {previous} on line {previous_line}; rows must be in strictly increasing time (a repeated time is an error too)")]
    TimeNotIncreasing {
        /// The file.
        file: String,
        /// The line.
        line: u64,
        /// `t_s` or `utc`.
        column: String,
        /// This row's time cell, as written.
        value: String,
        /// The previous kept row's time cell, as written.
        previous: String,
        /// The previous kept row's line.
        previous_line: u64,
    },
    /// A GPS latitude outside -90..=90 degrees.
    #[error("{file}:{line}: column \"{column}\": latitude {value} deg is outside -90 to 90")]
    LatitudeOutOfRange {
        /// The file.
        file: String,
        /// The line.
        line: u64,
        /// The column's header name.
        column: String,
        /// The value read.
        value: f64,
    },
    /// A GPS longitude outside -180..=180 degrees.
    #[error("{file}:{line}: column \"{column}\": longitude {value} deg is outside -180 to 180")]
    LongitudeOutOfRange {
        /// The file.
        file: String,
        /// The line.
        line: u64,
        /// The column's header name.
        column: String,
        /// The value read.
        value: f64,
    },
    /// Some GPS cells of a row are filled and others empty.
    #[error("{file}:{line}: column \"{column}\": empty while other GPS cells of the row are filled; give lat_deg, lon_deg and height_m together or leave all empty")]
    IncompleteFix {
        /// The file.
        file: String,
        /// The line.
        line: u64,
        /// The empty column.
        column: String,
    },
    /// More than 65,535 distinct section labels.
    #[error("{file}:{line}: column \"{column}\": more than 65535 distinct section labels")]
    TooManySections {
        /// The file.
        file: String,
        /// The line.
        line: u64,
        /// The column's header name.
        column: String,
    },
    /// More rows than the compact storage indexes (2^32 - 1).
    #[error("{file}:{line}: more than 4294967295 rows; split the log")]
    TooManyRows {
        /// The file.
        file: String,
        /// The line.
        line: u64,
    },
    /// A date is needed (for the model field) and the log gives none.
    #[error("{file}: the log has no date: it has no \"utc\" column, so give --start (the UTC time of t_s = 0, e.g. --start 2015-05-25T14:00:00Z)")]
    NoDate {
        /// The file.
        file: String,
    },
    /// A unit name that is not known.
    #[error("unknown magnetometer unit {text:?}; known units: gauss, mG, uT, nT")]
    UnknownUnit {
        /// The name given.
        text: String,
    },
    /// The unit could not be inferred safely.
    #[error(
        "{file}: cannot infer the magnetometer unit: {detail}; give --mag-unit gauss|mG|uT|nT"
    )]
    UnitNotInferred {
        /// The file.
        file: String,
        /// What was measured.
        detail: String,
    },
    /// Every data row was rejected (with `skip_bad_rows`).
    #[error("{file}: all {rejected} data rows were rejected; see the rejected-rows file")]
    NoRowsKept {
        /// The file.
        file: String,
        /// Rows rejected.
        rejected: u64,
    },
    /// A fixed location was given for a log that has GPS fixes.
    #[error("{file}: the log has GPS fixes in \"{column}\"; --lat/--lon/--height-m are for logs without GPS columns")]
    FixedLocationWithGps {
        /// The file.
        file: String,
        /// The GPS column.
        column: String,
    },
    /// A fixed location outside the valid ranges.
    #[error("fixed location: {what}")]
    BadFixedLocation {
        /// What is wrong.
        what: String,
    },
    /// `--start` is not a finite number of Unix seconds.
    #[error("--start: {value} is not a finite time")]
    BadStart {
        /// The value given.
        value: f64,
    },
    /// The output would repeat an input column's name.
    #[error("{file}:1: the input already has a column \"{column}\"; rename or drop it before writing calibrated columns")]
    ColumnExists {
        /// The input file.
        file: String,
        /// The clashing name.
        column: String,
    },
    /// The output path is the input file.
    #[error("{file}: the output is the input file; write the calibrated log to another file")]
    OutputIsInput {
        /// The input file.
        file: String,
    },
    /// The input changed between the first and the second pass.
    #[error("{file}: the file changed while it was being read ({detail}); do not edit a log during calibration")]
    InputChanged {
        /// The input file.
        file: String,
        /// What differs.
        detail: String,
    },
    /// Rows handed to the writer out of order, or with the wrong number of values.
    #[error("calibrated writer: {detail}")]
    WriterMisuse {
        /// What the caller did wrong.
        detail: String,
    },
    /// A vehicle or phone log (ULog, Sensor Logger) could not be read.
    #[error(transparent)]
    Source(#[from] crate::formats::SourceError),
}

impl From<magtypes::UnknownUnit> for LogError {
    fn from(e: magtypes::UnknownUnit) -> LogError {
        LogError::UnknownUnit { text: e.text }
    }
}

impl LogError {
    /// True for a fault confined to one data row: such rows can be set aside
    /// with `skip_bad_rows` instead of stopping the read.
    pub fn is_row_error(&self) -> bool {
        matches!(
            self,
            LogError::FieldCount { .. }
                | LogError::Unparsable { .. }
                | LogError::NotFinite { .. }
                | LogError::InvalidUtf8 { .. }
                | LogError::TimeNotIncreasing { .. }
                | LogError::LatitudeOutOfRange { .. }
                | LogError::LongitudeOutOfRange { .. }
                | LogError::IncompleteFix { .. }
        )
    }

    /// The line a row error names, if any.
    pub fn line(&self) -> Option<u64> {
        match self {
            LogError::FieldCount { line, .. }
            | LogError::Unparsable { line, .. }
            | LogError::NotFinite { line, .. }
            | LogError::InvalidUtf8 { line, .. }
            | LogError::TimeNotIncreasing { line, .. }
            | LogError::LatitudeOutOfRange { line, .. }
            | LogError::LongitudeOutOfRange { line, .. }
            | LogError::IncompleteFix { line, .. }
            | LogError::TooManySections { line, .. }
            | LogError::TooManyRows { line, .. }
            | LogError::NotText { line, .. } => Some(*line),
            _ => None,
        }
    }

    /// The column a row error names, if any.
    pub fn column(&self) -> Option<&str> {
        match self {
            LogError::Unparsable { column, .. }
            | LogError::NotFinite { column, .. }
            | LogError::InvalidUtf8 { column, .. }
            | LogError::TimeNotIncreasing { column, .. }
            | LogError::LatitudeOutOfRange { column, .. }
            | LogError::LongitudeOutOfRange { column, .. }
            | LogError::IncompleteFix { column, .. }
            | LogError::TooManySections { column, .. }
            | LogError::MissingColumn { column, .. }
            | LogError::ColumnExists { column, .. } => Some(column),
            _ => None,
        }
    }

    pub(crate) fn io(file: &str, source: std::io::Error) -> LogError {
        LogError::Io {
            file: file.to_string(),
            source,
        }
    }
}

/// Errors of the params and summary JSON files.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum JsonFileError {
    /// Reading or writing failed.
    #[error("{}: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// Not valid JSON, or a field of the wrong shape.
    #[error("{}:{line}:{column}: {message}", file.display())]
    Json {
        /// The file.
        file: PathBuf,
        /// Line of the fault, 1-based.
        line: usize,
        /// Column of the fault, 1-based.
        column: usize,
        /// serde_json's description.
        message: String,
    },
    /// Valid JSON with a value that cannot be used.
    #[error("{}: \"{key}\": {what}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// The offending key.
        key: &'static str,
        /// What is wrong.
        what: String,
    },
}
