//! The logs that vehicles and phones write, read into one [`SourceLog`] and
//! turned into the rows of the sensor-log CSV (`shared/spec/INTERFACE.md`,
//! "Logs in the formats that vehicles and phones write").
//!
//! Every reader produces the same thing: the magnetometer samples of one
//! instance, with the time in the log's own time base and unit
//! ([`SourceClock`]), the frame the field is in and whether the log's own
//! calibration is in it ([`MagFrame`], [`MagField`]); the accelerometer and
//! gyro samples; the GPS fixes; the log's parameters; notes and counts for
//! stderr. [`SourceLog::to_rows`] then makes one CSV row per magnetometer
//! sample, which [`write_rows_csv`] writes, so that everything downstream
//! (`calibrate`, `apply`) reads one format.
//!
//! Formats are recognised by content ([`SourceFormat::detect`]): the ULog
//! magic, the DataFlash `0xA3 0x95` head, the Sensor Logger file names in a
//! folder or zip, and otherwise text (the CSV). Not by extension alone.
//!
//! Crates chosen per format, and why:
//!
//! | format | crate | why |
//! |---|---|---|
//! | PX4 ULog | `px4-ulog` 0.6 (PX4's own reader, MIT), fed one record at a time ([`ulog`]) | it knows the format definitions (nested types, arrays, padding), parameters and info; it streams; it stops at the first bad record, so we frame the records ourselves to skip a damaged one and read a cut file to its last whole record |
//! | ArduPilot DataFlash | none: a reader driven by the file's own `FMT` records ([`dataflash`]) | the format describes itself (type, length, name, format characters, columns), so a few hundred lines read logs of every age (`TimeMS` 2013-2015 to `TimeUS` with the instance field `I`) and resynchronise on damage our way; `ardupilot-binlog` 0.2 (two releases) adds a dependency for what the file already specifies |
//! | Sensor Logger | `csv` (already ours), `zip` 9 (deflate only, pure Rust) for the zipped export ([`sensor_logger`]) | columns by name; the same reader for the folder and the zip; `zip` is the maintained zip crate |

mod assemble;
pub mod dataflash;
pub mod sensor_logger;
pub mod ulog;
mod window;

use std::collections::BTreeMap;
use std::fmt;
use std::io::Read;
use std::path::Path;

pub use assemble::{write_rows_csv, RowCounts, SensorRow, SensorRows, NEAREST_LIMIT_S};

/// Which format a file holds, decided by its content.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceFormat {
    /// The sensor-log CSV of the contract (any text).
    Csv,
    /// PX4 ULog (`ULog` magic, then `0x01 0x12 0x35`).
    Ulog,
    /// ArduPilot DataFlash binary log (records start with `0xA3 0x95`).
    DataFlash,
    /// A Sensor Logger export: a folder, or a zip archive, of per-sensor CSVs.
    SensorLogger,
}

/// The first bytes of every ULog file.
pub const ULOG_MAGIC: [u8; 7] = [0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35];
/// The two bytes that start every DataFlash record.
pub const DATAFLASH_HEAD: [u8; 2] = [0xA3, 0x95];
/// The first bytes of a zip archive's first local file header.
pub const ZIP_MAGIC: [u8; 4] = [0x50, 0x4b, 0x03, 0x04];
/// The Sensor Logger file names that hold a magnetometer, preferred first.
pub const SENSOR_LOGGER_MAG_FILES: [&str; 2] = ["MagnetometerUncalibrated.csv", "Magnetometer.csv"];

impl SourceFormat {
    /// The format of the file or folder at `path`, from its first bytes (a
    /// folder is a Sensor Logger export if it holds one of
    /// [`SENSOR_LOGGER_MAG_FILES`]; a zip archive is taken to be one, and its
    /// reader checks the names). `-` (stdin) and any other stream (a pipe,
    /// a FIFO) are the CSV.
    ///
    /// ```
    /// use logio::formats::SourceFormat;
    /// let dir = tempfile::tempdir().unwrap();
    /// let ulg = dir.path().join("flight.bin");
    /// std::fs::write(&ulg, b"ULog\x01\x12\x35\x01rest").unwrap();
    /// assert_eq!(SourceFormat::detect(&ulg).unwrap(), SourceFormat::Ulog);
    /// std::fs::write(dir.path().join("Magnetometer.csv"), "time,x,y,z\n").unwrap();
    /// assert_eq!(SourceFormat::detect(dir.path()).unwrap(), SourceFormat::SensorLogger);
    /// ```
    pub fn detect(path: &Path) -> Result<SourceFormat, SourceError> {
        // A stream (stdin, a pipe, a FIFO) is read as the CSV: its first
        // bytes cannot be looked at and then read again.
        if path == Path::new("-") {
            return Ok(SourceFormat::Csv);
        }
        let name = path.display().to_string();
        let meta = std::fs::metadata(path).map_err(|e| SourceError::io(&name, e))?;
        if crate::source::is_stream(&meta) {
            return Ok(SourceFormat::Csv);
        }
        if meta.is_dir() {
            if SENSOR_LOGGER_MAG_FILES
                .iter()
                .any(|f| path.join(f).is_file())
            {
                return Ok(SourceFormat::SensorLogger);
            }
            return Err(SourceError::UnknownFolder { file: name });
        }
        let mut head = [0u8; 8];
        let mut file = std::fs::File::open(path).map_err(|e| SourceError::io(&name, e))?;
        let mut n = 0;
        while n < head.len() {
            match file.read(&mut head[n..]) {
                Ok(0) => break,
                Ok(k) => n += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(SourceError::io(&name, e)),
            }
        }
        Ok(SourceFormat::from_head(&head[..n]))
    }

    /// The format from a file's first bytes (at least 7 for ULog).
    ///
    /// ```
    /// use logio::formats::SourceFormat;
    /// assert_eq!(SourceFormat::from_head(&[0xA3, 0x95, 0x80]), SourceFormat::DataFlash);
    /// assert_eq!(SourceFormat::from_head(b"t_s,mx,my,mz\n"), SourceFormat::Csv);
    /// ```
    pub fn from_head(head: &[u8]) -> SourceFormat {
        if head.starts_with(&ULOG_MAGIC) {
            SourceFormat::Ulog
        } else if head.starts_with(&DATAFLASH_HEAD) {
            SourceFormat::DataFlash
        } else if head.starts_with(&ZIP_MAGIC) {
            SourceFormat::SensorLogger
        } else {
            SourceFormat::Csv
        }
    }

    /// The name used in messages.
    pub fn name(self) -> &'static str {
        match self {
            SourceFormat::Csv => "sensor-log CSV",
            SourceFormat::Ulog => "PX4 ULog",
            SourceFormat::DataFlash => "ArduPilot DataFlash",
            SourceFormat::SensorLogger => "Sensor Logger export",
        }
    }
}

impl fmt::Display for SourceFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A log's own time base: integer ticks of a fixed length, counted from boot
/// or from the Unix epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SourceClock {
    /// Ticks per second (1,000,000 for ULog and DataFlash `TimeUS`, 1,000 for
    /// `TimeMS`, 1,000,000,000 for Sensor Logger's nanoseconds).
    pub ticks_per_s: i64,
    /// What tick 0 is.
    pub epoch: ClockEpoch,
}

/// What tick 0 of a [`SourceClock`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClockEpoch {
    /// The vehicle's boot: UTC comes from the GPS, if at all.
    Boot,
    /// 1970-01-01T00:00:00Z (ticks are UTC).
    Unix,
}

impl SourceClock {
    /// Microseconds since boot (ULog, DataFlash `TimeUS`).
    pub const BOOT_US: SourceClock = SourceClock {
        ticks_per_s: 1_000_000,
        epoch: ClockEpoch::Boot,
    };
    /// Milliseconds since boot (old DataFlash `TimeMS`).
    pub const BOOT_MS: SourceClock = SourceClock {
        ticks_per_s: 1_000,
        epoch: ClockEpoch::Boot,
    };
    /// Nanoseconds since the Unix epoch (Sensor Logger `time`).
    pub const UNIX_NS: SourceClock = SourceClock {
        ticks_per_s: 1_000_000_000,
        epoch: ClockEpoch::Unix,
    };

    /// Seconds from tick `from` to tick `to`, rounded once.
    ///
    /// ```
    /// use logio::formats::SourceClock;
    /// assert_eq!(SourceClock::BOOT_US.seconds_between(1_000_000, 3_500_000), 2.5);
    /// ```
    pub fn seconds_between(self, from: i64, to: i64) -> f64 {
        let d = i128::from(to) - i128::from(from);
        // Exact below 2^53 ticks (104 days of nanoseconds): one rounding.
        d as f64 / self.ticks_per_s as f64
    }

    /// Ticks to whole microseconds (rounded toward minus infinity).
    pub fn to_us(self, ticks: i64) -> i64 {
        let t = i128::from(ticks) * 1_000_000;
        t.div_euclid(i128::from(self.ticks_per_s)) as i64
    }

    /// Words for stderr, e.g. `microseconds since boot`.
    pub fn describe(self) -> String {
        let unit = match self.ticks_per_s {
            1_000 => "milliseconds".to_string(),
            1_000_000 => "microseconds".to_string(),
            1_000_000_000 => "nanoseconds".to_string(),
            n => format!("1/{n} s"),
        };
        match self.epoch {
            ClockEpoch::Boot => format!("{unit} since boot"),
            ClockEpoch::Unix => format!("{unit} since the Unix epoch (UTC)"),
        }
    }
}

/// The axes a vector sample is expressed in (the shared [`magtypes::Frame`]).
pub use magtypes::Frame as MagFrame;

/// Whether the log's own calibration is in the magnetometer values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MagField {
    /// As the sensor measured it: no offsets or scale applied.
    Raw,
    /// With the autopilot's or phone's calibration applied.
    Corrected,
}

impl MagField {
    /// Words for stderr.
    pub fn describe(self) -> &'static str {
        match self {
            MagField::Raw => "raw (no calibration applied)",
            MagField::Corrected => "corrected (the log's own calibration applied)",
        }
    }
}

/// One vector sample at a tick of the log's clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedVec3 {
    /// Ticks of the log's [`SourceClock`].
    pub t: i64,
    /// The three axes.
    pub v: [f64; 3],
}

/// The magnetometer of one instance.
#[derive(Debug, Clone, PartialEq)]
pub struct MagSeries {
    /// Where it came from, e.g. `sensor_mag` or `MAG`.
    pub topic: String,
    /// The instance picked (`--mag-instance`).
    pub instance: u8,
    /// The axes of [`MagSeries::samples`].
    pub frame: MagFrame,
    /// Raw or corrected.
    pub field: MagField,
    /// The unit of [`MagSeries::samples`] (gauss for ULog, mG for
    /// DataFlash, uT for Sensor Logger).
    pub unit: crate::MagUnit,
    /// In the order read; [`SourceLog::to_rows`] sorts them by time.
    pub samples: Vec<TimedVec3>,
    /// The rotation the reader turned the samples by, from the sensor's
    /// frame into the body frame (a ULog's raw field: `CAL_MAGn_ROT` or
    /// `SENS_BOARD_ROT`), row-major; None where it turned them by none. PX4
    /// parameters fitted in the body frame are written back through it.
    pub sensor_to_body: Option<[[f64; 3]; 3]>,
}

/// Accelerometer (m/s^2, gravity included) or gyro (rad/s) samples.
#[derive(Debug, Clone, PartialEq)]
pub struct ImuSeries {
    /// Where it came from, e.g. `sensor_accel` or `IMU`.
    pub topic: String,
    /// The axes of the samples: the same as the magnetometer's after the
    /// reader's rotation, so that tilt uses one frame.
    pub frame: MagFrame,
    /// In the order read.
    pub samples: Vec<TimedVec3>,
}

/// One GPS fix, in the log's time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsFix {
    /// Ticks of the log's [`SourceClock`].
    pub t: i64,
    /// WGS84 latitude, degrees.
    pub lat_deg: f64,
    /// WGS84 longitude, degrees.
    pub lon_deg: f64,
    /// Height above the WGS84 ellipsoid, m (None where the log has only MSL
    /// and no undulation).
    pub height_m: Option<f64>,
    /// Ground speed, m/s.
    pub speed_mps: Option<f64>,
    /// Course over ground, degrees clockwise from true north, 0..360.
    pub course_deg: Option<f64>,
    /// UTC of the fix, microseconds since the Unix epoch.
    pub utc_us: Option<i64>,
}

/// Counts of what a reader skipped or could not use, for stderr.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SourceCounts {
    /// Bytes read.
    pub bytes: u64,
    /// Damaged records in the middle of the file, skipped.
    pub damaged_records: u64,
    /// The file ends inside a record (a log cut short, e.g. by a crash).
    pub truncated: bool,
    /// GPS records without a usable fix (no fix, or 0,0), not used.
    pub fixes_without_position: u64,
    /// Magnetometer samples of other instances, not used.
    pub other_instance_samples: u64,
}

/// What every reader produces.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceLog {
    /// The file or folder, as named to the user.
    pub file: String,
    /// Its format.
    pub format: SourceFormat,
    /// The time base of every `t`.
    pub clock: SourceClock,
    /// The magnetometer.
    pub mag: MagSeries,
    /// The accelerometer, if the log has one.
    pub accel: Option<ImuSeries>,
    /// The gyro, if the log has one.
    pub gyro: Option<ImuSeries>,
    /// The GPS fixes (may be empty).
    pub fixes: Vec<GpsFix>,
    /// The log's parameters (their values at the start of the log), by name.
    pub params: BTreeMap<String, f64>,
    /// What the reader decided or noticed, one sentence each, for stderr.
    pub notes: Vec<String>,
    /// What it skipped.
    pub counts: SourceCounts,
}

/// Which magnetometer a reader returns.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SourceOptions {
    /// The instance where a log holds several (`--mag-instance`).
    pub mag_instance: u8,
    /// The topic or message to read instead of the default (`--mag-topic`).
    pub mag_topic: Option<String>,
    /// The raw field (`--raw-field`, `calibrate`'s default): the log's own
    /// calibration undone, or the driver frame rotated into the body frame.
    pub raw_field: bool,
}

/// Reading a vehicle or phone log failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SourceError {
    /// Reading the file failed.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// A folder that holds no Sensor Logger magnetometer file.
    #[error("{file}: a folder, but not a Sensor Logger export (no MagnetometerUncalibrated.csv or Magnetometer.csv in it); give a log file, or the export's folder or zip")]
    UnknownFolder {
        /// The folder.
        file: String,
    },
    /// The file's header or format definitions are cut short.
    #[error("{file}: the {format} header or format definitions end at byte {offset}, before any data: {what}; the file is cut short or not a complete {format} log")]
    CutHeader {
        /// The file.
        file: String,
        /// The format.
        format: SourceFormat,
        /// Where the file ends.
        offset: u64,
        /// What was being read.
        what: String,
    },
    /// The magic bytes are not those of the format.
    #[error("{file}: not a {format} file ({what})")]
    WrongMagic {
        /// The file.
        file: String,
        /// The format expected.
        format: SourceFormat,
        /// What was found.
        what: String,
    },
    /// No magnetometer samples of the asked topic and instance.
    #[error("{file}: no magnetometer: {what}")]
    NoMagnetometer {
        /// The file.
        file: String,
        /// What is missing and what is there (topics, instances), and what to do.
        what: String,
    },
    /// The file's content does not follow the format (a bad definition, a
    /// bad CSV cell in a Sensor Logger file).
    #[error("{file}: {what}")]
    Malformed {
        /// The file (and record or line where known).
        file: String,
        /// What is wrong.
        what: String,
    },
    /// Text, not a vehicle or phone log: the sensor-log CSV has its own
    /// reader ([`crate::SensorLog::read`], or [`open_input`]).
    #[error(
        "{file}: this is text ({format}), not a PX4 ULog, ArduPilot DataFlash or Sensor Logger log"
    )]
    NotSupported {
        /// The file.
        file: String,
        /// The format.
        format: SourceFormat,
    },
}

impl SourceError {
    pub(crate) fn io(file: &str, source: std::io::Error) -> SourceError {
        SourceError::Io {
            file: file.to_string(),
            source,
        }
    }
}

/// Open the file at `path` and read it with a format's stream reader
/// (`read_*_from`), under the path's display name (which its errors carry).
fn read_file(
    path: &Path,
    options: &SourceOptions,
    read_from: fn(&str, std::fs::File, &SourceOptions) -> Result<SourceLog, SourceError>,
) -> Result<SourceLog, SourceError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|e| SourceError::io(&name, e))?;
    read_from(&name, file, options)
}

/// Read a vehicle or phone log of any format but the CSV.
///
/// ```
/// use logio::formats::{read_source, SourceError, SourceOptions};
/// let dir = tempfile::tempdir().unwrap();
/// let csv = dir.path().join("log.csv");
/// std::fs::write(&csv, "t_s,mx,my,mz\n").unwrap();
/// // The CSV has its own reader (`SensorLog::read`).
/// assert!(matches!(read_source(&csv, &SourceOptions::default()), Err(SourceError::NotSupported { .. })));
/// ```
pub fn read_source(path: &Path, options: &SourceOptions) -> Result<SourceLog, SourceError> {
    match SourceFormat::detect(path)? {
        SourceFormat::Ulog => ulog::read_ulog(path, options),
        SourceFormat::SensorLogger => sensor_logger::read_sensor_logger(path, options),
        SourceFormat::DataFlash => dataflash::read_dataflash(path, options),
        format @ SourceFormat::Csv => Err(SourceError::NotSupported {
            file: path.display().to_string(),
            format,
        }),
    }
}

/// An input ready for the sensor-log reader ([`crate::SensorLog::from_source`],
/// [`crate::LogReader`]).
#[derive(Debug)]
pub struct Input {
    /// The CSV itself, or the converted log in a temporary file.
    pub source: crate::SensorLogSource,
    /// The format of the file given.
    pub format: SourceFormat,
    /// What the conversion read and did, one line each (empty for a CSV).
    pub notes: Vec<String>,
    /// The magnetometer the conversion took (None for a CSV).
    pub mag: Option<MagChoice>,
}

/// Which magnetometer a conversion took, and in what state: for the line
/// that says what a calibration works on.
#[derive(Debug, Clone, PartialEq)]
pub struct MagChoice {
    /// The topic or message, e.g. `sensor_mag` or `MAG`.
    pub topic: String,
    /// The instance.
    pub instance: u8,
    /// The axes of the values.
    pub frame: MagFrame,
    /// Raw or corrected.
    pub field: MagField,
    /// [`MagSeries::sensor_to_body`].
    pub sensor_to_body: Option<[[f64; 3]; 3]>,
}

/// Open any input: a sensor-log CSV as it is; a PX4 ULog, ArduPilot
/// DataFlash log or Sensor Logger export converted to the CSV (in a temporary file) so that `calibrate` and
/// `apply` read one format. `-` is stdin, a CSV.
///
/// ```
/// use logio::formats::{open_input, SourceFormat, SourceOptions};
/// let dir = tempfile::tempdir().unwrap();
/// std::fs::write(dir.path().join("MagnetometerUncalibrated.csv"), "time,x,y,z\n1000000,10,20,30\n").unwrap();
/// let input = open_input(dir.path(), &SourceOptions::default()).unwrap();
/// assert_eq!(input.format, SourceFormat::SensorLogger);
/// let log = logio::SensorLog::from_source(input.source, &logio::ReadOptions::default()).unwrap();
/// assert_eq!(log.len(), 1);
/// ```
pub fn open_input(path: &Path, options: &SourceOptions) -> Result<Input, crate::LogError> {
    let format = SourceFormat::detect(path)?;
    if format == SourceFormat::Csv {
        return Ok(Input {
            source: crate::SensorLogSource::open(path)?,
            format,
            notes: Vec::new(),
            mag: None,
        });
    }
    let log = read_source(path, options)?;
    let rows = log.to_rows();
    let notes = log.describe(&rows);
    let name = format!("{} (as CSV)", log.file);
    let mut spool = tempfile::NamedTempFile::new().map_err(|e| crate::LogError::io(&name, e))?;
    {
        let mut out = std::io::BufWriter::new(spool.as_file_mut());
        write_rows_csv(&rows, rows.counts.fixes_placed > 0, &mut out)
            .and_then(|()| std::io::Write::flush(&mut out))
            .map_err(|e| crate::LogError::io(&name, e))?;
    }
    Ok(Input {
        source: crate::SensorLogSource::converted(name, spool),
        format,
        notes,
        mag: Some(MagChoice {
            topic: log.mag.topic,
            instance: log.mag.instance,
            frame: log.mag.frame,
            field: log.mag.field,
            sensor_to_body: log.mag.sensor_to_body,
        }),
    })
}

impl SourceLog {
    /// What was read, for stderr: the format, topics, instance, frames and
    /// field, counts, the time span, and what is missing.
    pub fn describe(&self, rows: &SensorRows) -> Vec<String> {
        let c = &rows.counts;
        let mut out = vec![format!("{}: {}", self.file, self.format)];
        out.extend(self.notes.iter().map(|n| format!("  {n}")));
        out.push(format!(
            "  magnetometer: {} instance {}, {} samples, {} in {}; written in uT",
            self.mag.topic,
            self.mag.instance,
            c.mag_samples,
            self.mag.field.describe(),
            self.mag.frame.describe()
        ));
        if c.repeated_time > 0 {
            out.push(format!(
                "  {} magnetometer samples repeat the time of the one before and are not written",
                c.repeated_time
            ));
        }
        if c.reordered {
            out.push(
                "  the magnetometer samples were not in time order and were sorted".to_string(),
            );
        }
        if self.counts.other_instance_samples > 0 {
            out.push(format!(
                "  {} samples of other {} instances not used (--mag-instance picks one)",
                self.counts.other_instance_samples, self.mag.topic
            ));
        }
        out.push(format!(
            "  time: the log's {}, {:.3} s from the first sample to the last{}",
            self.clock.describe(),
            rows.span_s,
            match rows.utc0_us {
                Some(_) => ", utc from the log's clock or the GPS",
                None => ", no UTC in the log (give --start to calibrate)",
            }
        ));
        match &self.accel {
            Some(a) => out.push(format!(
                "  accelerometer: {}, {} samples, the nearest in time on every row{}",
                a.topic,
                a.samples.len(),
                if c.accel_far_rows > 0 {
                    format!(
                        "; {} rows have none within 1 s (left empty)",
                        c.accel_far_rows
                    )
                } else {
                    String::new()
                }
            )),
            None => {
                out.push("  accelerometer: none in the log (no tilt for the heading)".to_string())
            }
        }
        if c.fixes == 0 {
            out.push(
                "  GPS: no fixes in the log; calibrate needs --lat/--lon or --reference sphere"
                    .to_string(),
            );
        } else {
            let mut gps = format!("  GPS: {} fixes, {} on rows", c.fixes, c.fixes_placed);
            if c.fixes_shadowed > 0 {
                gps.push_str(&format!(
                    "; {} fell nearest to a row that took a fix nearer in time",
                    c.fixes_shadowed
                ));
            }
            if c.fixes_far > 0 {
                gps.push_str(&format!("; {} more than 1 s from any row", c.fixes_far));
            }
            if !rows.has_height && c.fixes_placed > 0 {
                gps.push_str("; no ellipsoidal height (height_m left out)");
            }
            out.push(gps);
        }
        if self.counts.fixes_without_position > 0 {
            out.push(format!(
                "  {} GPS records without a fix not used",
                self.counts.fixes_without_position
            ));
        }
        if self.counts.damaged_records > 0 {
            out.push(format!(
                "  warning: {} damaged records skipped",
                self.counts.damaged_records
            ));
        }
        if self.counts.truncated {
            out.push(format!(
                "  warning: the log is cut short (it ends inside a record after byte {}); read up to its last complete record",
                self.counts.bytes
            ));
        }
        out
    }
}
