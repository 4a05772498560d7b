//! Sensor-log CSV reading and writing, the magnetometer unit's inference,
//! GPS interpolation, and the params and summary JSON files of magswarm
//! (`docs/INTERFACE.md`).
//!
//! Data flow for `calibrate`: [`SensorLog::read`] (first pass, columns in
//! memory) -> the calibration -> [`CalibratedWriter`] (second pass over the
//! same input, every input column preserved, new columns appended). `apply`
//! can stream with [`LogReader`] and [`RecordWriter`] instead.
//!
//! [`field_table::stream`] is `magswarm field --input`: the model's field for
//! every row of a CSV of points, streamed.
//!
//! Every error names the file, and where a row is at fault the line (the
//! header is line 1) and the column.
//!
//! Decisions: a repeated timestamp is an error like a decreasing one (rows
//! must be strictly increasing in time); GPS cells `0, 0` are a receiver's
//! "no fix" (counted in [`LogCounts::no_fix_zero_rows`], not used); a row
//! whose GPS cells are partly filled is a bad row; `NaN` or empty optional
//! cells (accelerometer, speed, course) mean "absent" while an infinity is a
//! bad row.

pub mod autopilot;
mod columns;
mod compact;
mod error;
pub mod field_table;
pub mod formats;
mod lines;
mod log;
mod params;
mod reader;
mod records;
mod source;
mod summary;
mod unit;
mod writer;

pub use compact::{RunColumn, RunCursor, SparseColumn, SparseCursor, Vec3Column};
pub use error::{JsonFileError, LogError};
pub use log::{
    fix_bracket, position_at, Fix, FixBracket, FixCollector, LogCounts, LogScan, Position,
    ReadOptions, Scanned, SensorLog, TimeBase,
};
pub use params::{Params, Reference};
pub use reader::{GpsCell, LogReader, Row};
pub use source::{same_file, SensorLogSource};
pub use summary::{ErrorMetrics, HeadingMetrics, Summary};
pub use unit::{infer_unit, MagUnit, EARTH_FIELD_RANGE_NT, PLAUSIBLE_RAW_MAGNITUDE_NT};
pub use writer::{create_output, CalibratedWriter, FormattedRows, OutputFile, RecordWriter};
