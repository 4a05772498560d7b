//! ArduPilot DataFlash (`.bin`) logs, read by their own `FMT` records.
//!
//! Why no crate: a DataFlash log describes itself. Every record is
//! `0xA3 0x95`, a type byte, then a fixed-length payload; the `FMT` records
//! (type 128) give each type its length, name, format characters and column
//! names. A reader driven by them is a few hundred lines, reads logs of any
//! age (the `TimeMS` logs of 2013-2015 as well as today's), and lets us
//! choose what to do with a damaged or cut record. `ardupilot-binlog` 0.2 was
//! the alternative: two releases, no resynchronisation policy of ours, and a
//! dependency for what the file itself already specifies.
//!
//! Format characters (as pymavlink's `DFReader` reads them): `b B h H i I q Q`
//! integers, `f d` floats, `n N Z` strings of 4, 16 and 64 bytes, `c C`
//! int16/uint16 x 0.01, `e E` int32/uint32 x 0.01, `L` int32 x 1e-7
//! (degrees), `M` uint8 (flight mode), `a` int16[32]. A type whose format has
//! other characters is still skipped by its length, just not decoded.
//!
//! What is read:
//!
//! - `MAG`: the instance field `I` (ArduPilot 4.1+), or `MAG`, `MAG2`,
//!   `MAG3` for instances 0, 1, 2 (older logs); time `TimeUS` (microseconds
//!   since boot) or `TimeMS` (milliseconds since boot, logs before 2015).
//!   `MagX..Z` are milligauss, in the body frame, and *corrected*: ArduPilot's
//!   `correct_field` adds the offsets, multiplies by `COMPASS_SCALE`, then by
//!   the soft-iron matrix `M` (diagonal `COMPASS_DIA_*`, off-diagonal
//!   `COMPASS_ODI_*`: xy, xz, yz), then adds the motor compensation logged as
//!   `MOX..MOZ` (`MOfsX..Z` in old logs). With `--raw-field` the reader
//!   undoes it: `raw = M^-1 (Mag - MO) / scale - Ofs`, with the parameters in
//!   force at each record (a `PARM` record that changes them applies from
//!   there on). `Ofs` (`COMPASS_OFS*`) is the negative of the hard iron.
//!   Parameter names by instance: `COMPASS_OFS_X`, `COMPASS_OFS2_X`,
//!   `COMPASS_OFS3_X`; `COMPASS_DIA_X`, `COMPASS_DIA2_X`, ...; `COMPASS_ODI_X`,
//!   ...; `COMPASS_SCALE`, `COMPASS_SCALE2`, `COMPASS_SCALE3`. A DIA of all
//!   zeros is the identity and a scale of 0 is 1, as ArduPilot reads them.
//! - `GPS` (instance 0): `Lat`/`Lng` degrees, `Alt` metres above mean sea
//!   level, `Spd` m/s, `GCrs` degrees; UTC from `GWk`/`GMS` (`Week`/`TimeMS`
//!   in old logs, whose boot time is then `T`, milliseconds) less the leap
//!   seconds ([`gps_to_unix_us`]). The ellipsoidal height is `Alt - GPA.Und`:
//!   ArduPilot's undulation is the height of mean sea level above the
//!   ellipsoid, `Und = h_msl - h_ellipsoid` (its drivers set it so; `GPA.AEl`
//!   where logged is built the same way). Where the log has no `GPA.Und`,
//!   `height_m` is `Alt`, above mean sea level, and a note says so (the geoid
//!   is within about 110 m of the ellipsoid: under 3 nT of model field).
//!   Status 3 or more is a 3D fix; status 2 (2D) gives the position only.
//! - `IMU` (instance 0): `AccX..Z` m/s^2 and `GyrX..Z` rad/s, body frame.
//! - `PARM`: `Name`, `Value`; [`SourceLog::params`] holds the first value of
//!   each (changes are noted).
//!
//! Damage: a record whose head is not `0xA3 0x95`, or whose type has no
//! `FMT`, is skipped by resynchronising on the next `0xA3 0x95` that starts a
//! known type, and counted ([`SourceCounts::damaged_records`]). A file that
//! ends inside a record is read up to its last complete record
//! ([`SourceCounts::truncated`]). Errors (exit 2) only for a file that does not
//! start with `0xA3 0x95 0x80` (the first `FMT`), one that ends before any
//! record other than `FMT`, and one with no `MAG` samples of the asked
//! instance. The input is read in bounded chunks (the longest record is 255
//! bytes), so memory is the samples kept, not the file.

use std::collections::{BTreeMap, BTreeSet};
use std::io::Read;
use std::path::Path;

use magtypes::mat3;

use super::window::Window;
use super::{
    GpsFix, ImuSeries, MagField, MagFrame, MagSeries, SourceClock, SourceCounts, SourceError,
    SourceFormat, SourceLog, SourceOptions, TimedVec3, DATAFLASH_HEAD,
};
use crate::MagUnit;

/// The type of the `FMT` record.
pub const FMT_TYPE: u8 = 128;
/// The length of an `FMT` record, head included.
pub const FMT_LENGTH: usize = 89;
/// `FMT`'s own layout: type, length, name, format, columns.
pub const FMT_FORMAT: &str = "BBnNZ";

/// GPS time (1980-01-06T00:00:00Z) in Unix seconds.
const GPS_EPOCH_UNIX_S: i64 = 315_964_800;

/// GPS - UTC in seconds from each UTC instant on (IERS Bulletin C; none
/// since 2017-01-01). Unix seconds of the UTC instant, offset after it.
pub const LEAP_SECONDS: [(i64, i64); 18] = [
    (362_793_600, 1),    // 1981-07-01
    (394_329_600, 2),    // 1982-07-01
    (425_865_600, 3),    // 1983-07-01
    (489_024_000, 4),    // 1985-07-01
    (567_993_600, 5),    // 1988-01-01
    (631_152_000, 6),    // 1990-01-01
    (662_688_000, 7),    // 1991-01-01
    (709_948_800, 8),    // 1992-07-01
    (741_484_800, 9),    // 1993-07-01
    (773_020_800, 10),   // 1994-07-01
    (820_454_400, 11),   // 1996-01-01
    (867_715_200, 12),   // 1997-07-01
    (915_148_800, 13),   // 1999-01-01
    (1_136_073_600, 14), // 2006-01-01
    (1_230_768_000, 15), // 2009-01-01
    (1_341_100_800, 16), // 2012-07-01
    (1_435_708_800, 17), // 2015-07-01
    (1_483_228_800, 18), // 2017-01-01
];

/// UTC, microseconds since the Unix epoch, of a GPS week and millisecond of
/// the week: GPS time less the leap seconds of [`LEAP_SECONDS`].
///
/// ```
/// use logio::formats::dataflash::gps_to_unix_us;
/// // GPS week 1846, 136816 s into it: 2015-05-25T14:00:00Z (GPS - UTC = 16 s).
/// assert_eq!(gps_to_unix_us(1846, 136_816_000), 1_432_562_400_000_000);
/// ```
pub fn gps_to_unix_us(week: i64, ms_of_week: i64) -> i64 {
    let gps_us = (GPS_EPOCH_UNIX_S + week * 604_800) * 1_000_000 + ms_of_week * 1_000;
    let leap = LEAP_SECONDS
        .iter()
        .rev()
        .find(|&&(utc_s, off)| gps_us >= (utc_s + off) * 1_000_000)
        .map_or(0, |&(_, off)| off);
    gps_us - leap * 1_000_000
}

/// Read a DataFlash log.
///
/// ```no_run
/// use logio::formats::{dataflash::read_dataflash, SourceOptions};
/// let log = read_dataflash("00000042.BIN".as_ref(), &SourceOptions::default()).unwrap();
/// println!("{} MAG samples", log.mag.samples.len());
/// ```
pub fn read_dataflash(path: &Path, options: &SourceOptions) -> Result<SourceLog, SourceError> {
    super::read_file(path, options, read_dataflash_from)
}

/// Read a DataFlash stream (a file, or bytes in memory) under a display name.
///
/// ```
/// use logio::formats::{dataflash::read_dataflash_from, SourceError, SourceOptions};
/// let err = read_dataflash_from("x.bin", &b"t_s,mx\n"[..], &SourceOptions::default());
/// assert!(matches!(err, Err(SourceError::WrongMagic { .. })));
/// ```
pub fn read_dataflash_from<R: Read>(
    name: &str,
    input: R,
    options: &SourceOptions,
) -> Result<SourceLog, SourceError> {
    let mut input = Window::new(input, CHUNK);
    let head = input.fill(3, name)?;
    if head < 3 || input.at(0, 3) != [DATAFLASH_HEAD[0], DATAFLASH_HEAD[1], FMT_TYPE] {
        let shown: Vec<String> = input
            .at(0, head)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        return Err(SourceError::WrongMagic {
            file: name.to_string(),
            format: SourceFormat::DataFlash,
            what: format!(
                "the first bytes are {}; a DataFlash log starts with a3 95 80 (its first FMT record)",
                if shown.is_empty() { "none (the file is empty)".to_string() } else { shown.join(" ") }
            ),
        });
    }

    let mut reader = Reader::new(options);
    let mut counts = SourceCounts::default();
    let mut skipped_bytes = 0u64;
    loop {
        let have = input.fill(3, name)?;
        if have == 0 {
            break;
        }
        if have < 3 {
            counts.truncated = true;
            break;
        }
        let h = input.at(0, 3);
        let length = if h[..2] == DATAFLASH_HEAD {
            reader.length(h[2])
        } else {
            None
        };
        let Some(length) = length else {
            // A bad head or a type without FMT: skip to the next record.
            counts.damaged_records += 1;
            let skip = resync(&mut input, &reader, name)?;
            skipped_bytes += skip as u64;
            input.consume(skip);
            continue;
        };
        if input.fill(length, name)? < length {
            counts.truncated = true;
            break;
        }
        if !reader.take(input.at(0, length), input.offset()) {
            counts.damaged_records += 1;
        }
        input.consume(length);
    }
    counts.bytes = input.offset() + input.available() as u64;
    if !reader.seen_data {
        return Err(SourceError::CutHeader {
            file: name.to_string(),
            format: SourceFormat::DataFlash,
            offset: counts.bytes,
            what: "the file ends inside its FMT format definitions, before any data record"
                .to_string(),
        });
    }
    reader.finish(name, counts, skipped_bytes)
}

/// How many bytes to skip, from a bad record's start, to the next
/// `0xA3 0x95` that starts a record of a known type (or to the end).
fn resync<R: Read>(
    input: &mut Window<R>,
    reader: &Reader,
    name: &str,
) -> Result<usize, SourceError> {
    let mut at = 1;
    loop {
        let have = input.fill(at + 3, name)?;
        if have < at + 3 {
            return Ok(have);
        }
        let h = input.at(at, 3);
        if h[..2] == DATAFLASH_HEAD && reader.length(h[2]).is_some() {
            return Ok(at);
        }
        at += 1;
    }
}

/// How many bytes the reader reads at least at a time.
const CHUNK: usize = 1 << 16;

/// One column of a message: where it is and how it is stored.
#[derive(Debug, Clone, Copy)]
struct Col {
    kind: u8,
    offset: usize,
}

/// The bytes a format character takes.
fn char_size(c: u8) -> Option<usize> {
    Some(match c {
        b'b' | b'B' | b'M' => 1,
        b'h' | b'H' | b'c' | b'C' => 2,
        b'i' | b'I' | b'f' | b'e' | b'E' | b'L' | b'n' => 4,
        b'd' | b'q' | b'Q' => 8,
        b'N' => 16,
        b'Z' | b'a' => 64,
        _ => return None,
    })
}

impl Col {
    fn bytes<const N: usize>(self, rec: &[u8]) -> [u8; N] {
        let mut b = [0u8; N];
        b.copy_from_slice(&rec[self.offset..self.offset + N]);
        b
    }

    /// The value as pymavlink gives it (with the 0.01 and 1e-7 scales).
    fn f64(self, rec: &[u8]) -> f64 {
        let scale = match self.kind {
            b'c' | b'C' | b'e' | b'E' => 0.01,
            b'L' => 1e-7,
            _ => 1.0,
        };
        let v = match self.kind {
            b'f' => f64::from(f32::from_le_bytes(self.bytes(rec))),
            b'd' => f64::from_le_bytes(self.bytes(rec)),
            _ => self.i64(rec) as f64,
        };
        v * scale
    }

    /// Integer columns exactly (times, weeks); floats truncated; strings 0.
    fn i64(self, rec: &[u8]) -> i64 {
        match self.kind {
            b'b' => i64::from(i8::from_le_bytes(self.bytes(rec))),
            b'B' | b'M' => i64::from(rec[self.offset]),
            b'h' | b'c' => i64::from(i16::from_le_bytes(self.bytes(rec))),
            b'H' | b'C' => i64::from(u16::from_le_bytes(self.bytes(rec))),
            b'i' | b'e' | b'L' => i64::from(i32::from_le_bytes(self.bytes(rec))),
            b'I' | b'E' => i64::from(u32::from_le_bytes(self.bytes(rec))),
            b'q' => i64::from_le_bytes(self.bytes(rec)),
            b'Q' => i64::try_from(u64::from_le_bytes(self.bytes(rec))).unwrap_or(i64::MAX),
            b'f' => f32::from_le_bytes(self.bytes(rec)) as i64,
            b'd' => f64::from_le_bytes(self.bytes(rec)) as i64,
            _ => 0,
        }
    }

    /// A NUL-padded string column.
    fn str(self, rec: &[u8]) -> String {
        let n = char_size(self.kind).unwrap_or(0);
        let b = &rec[self.offset..self.offset + n];
        let end = b.iter().position(|&c| c == 0).unwrap_or(n);
        String::from_utf8_lossy(&b[..end]).into_owned()
    }
}

/// A message's definition from its `FMT` record.
#[derive(Debug, Clone)]
struct Format {
    name: String,
    length: usize,
    /// Columns by name; None when the format has characters we do not
    /// decode or its sizes do not add up to the length.
    cols: Option<BTreeMap<String, Col>>,
}

impl Format {
    /// Parse `format` and `columns` against `length` (head included).
    fn new(name: String, length: usize, format: &str, columns: &str) -> Format {
        let names: Vec<&str> = columns.split(',').collect();
        let mut cols = BTreeMap::new();
        let mut offset = 3;
        let mut ok = names.len() == format.len();
        for (c, n) in format.bytes().zip(&names) {
            match char_size(c) {
                Some(size) => {
                    cols.insert((*n).to_string(), Col { kind: c, offset });
                    offset += size;
                }
                None => ok = false,
            }
        }
        Format {
            name,
            length,
            cols: (ok && offset == length).then_some(cols),
        }
    }

    fn col(&self, name: &str) -> Option<Col> {
        self.cols.as_ref()?.get(name).copied()
    }
}

/// The time column of a message, and microseconds per its tick.
#[derive(Debug, Clone, Copy)]
struct TimeCol {
    col: Col,
    us_per_tick: i64,
    /// Whether the magnetometer's clock is `TimeMS`.
    ms: bool,
}

impl TimeCol {
    fn find(f: &Format, old_gps: bool) -> Option<TimeCol> {
        let ms = |col| TimeCol {
            col,
            us_per_tick: 1_000,
            ms: true,
        };
        if let Some(col) = f.col("TimeUS") {
            return Some(TimeCol {
                col,
                us_per_tick: 1,
                ms: false,
            });
        }
        // Old GPS records: TimeMS is the GPS time of week, T the boot time.
        if old_gps {
            return f.col("T").map(ms);
        }
        f.col("TimeMS").map(ms)
    }

    /// Microseconds since boot; None for a time no log has (negative, or
    /// past 2^53 us, 285 years): the record is damaged.
    fn us(self, rec: &[u8]) -> Option<i64> {
        let t = self.col.i64(rec).checked_mul(self.us_per_tick)?;
        (0..=1 << 53).contains(&t).then_some(t)
    }
}

/// Which instance a sensor record is of, and when it was taken: what the
/// MAG, GPS, GPA and IMU records share.
#[derive(Debug, Clone, Copy)]
struct Head {
    /// From the name (`MAG2`) or the `I` column.
    instance: Instance,
    t: TimeCol,
}

impl Head {
    /// For the messages named `base` (and `base2`, `base3`).
    fn of(f: &Format, base: &str, old_gps: bool) -> Option<Head> {
        Some(Head {
            instance: Instance::of(f, base)?,
            t: TimeCol::find(f, old_gps)?,
        })
    }

    /// Whether the record is of the first instance (the only GPS, GPA and
    /// IMU read).
    fn first(self, rec: &[u8]) -> bool {
        self.instance.get(rec) == 0
    }
}

fn xyz(f: &Format, names: [&str; 3]) -> Option<[Col; 3]> {
    Some([f.col(names[0])?, f.col(names[1])?, f.col(names[2])?])
}

/// What a record type is to us.
#[derive(Debug, Clone, Copy)]
enum Role {
    Ignore,
    Parm {
        name: Col,
        value: Col,
    },
    Mag {
        head: Head,
        v: [Col; 3],
        motor: Option<[Col; 3]>,
    },
    Gps {
        head: Head,
        status: Option<Col>,
        lat: Col,
        lng: Col,
        alt: Option<Col>,
        speed: Option<Col>,
        course: Option<Col>,
        /// GPS week and milliseconds of the week.
        week: Option<(Col, Col)>,
    },
    Gpa {
        head: Head,
        und: Col,
    },
    Imu {
        head: Head,
        acc: [Col; 3],
        gyr: Option<[Col; 3]>,
    },
}

#[derive(Debug, Clone, Copy)]
enum Instance {
    Fixed(u8),
    Column(Col),
}

impl Instance {
    /// From the `I` column, or the name's digit suffix (`MAG2` is 1).
    fn of(f: &Format, base: &str) -> Option<Instance> {
        match f.name.strip_prefix(base)? {
            "" => Some(f.col("I").map_or(Instance::Fixed(0), Instance::Column)),
            "2" => Some(Instance::Fixed(1)),
            "3" => Some(Instance::Fixed(2)),
            _ => None,
        }
    }

    fn get(self, rec: &[u8]) -> i64 {
        match self {
            Instance::Fixed(i) => i64::from(i),
            Instance::Column(c) => c.i64(rec),
        }
    }
}

impl Role {
    fn of(f: &Format) -> Role {
        let role = || -> Option<Role> {
            let name = f.name.as_str();
            if name == "PARM" {
                return Some(Role::Parm {
                    name: f.col("Name")?,
                    value: f.col("Value")?,
                });
            }
            if name.starts_with("MAG") {
                return Some(Role::Mag {
                    head: Head::of(f, "MAG", false)?,
                    v: xyz(f, ["MagX", "MagY", "MagZ"])?,
                    motor: xyz(f, ["MOX", "MOY", "MOZ"])
                        .or_else(|| xyz(f, ["MOfsX", "MOfsY", "MOfsZ"])),
                });
            }
            if name.starts_with("GPS") {
                let week = match (f.col("GWk"), f.col("GMS")) {
                    (Some(w), Some(ms)) => Some((w, ms)),
                    _ => f.col("Week").zip(f.col("TimeMS")),
                };
                let old = f.col("GWk").is_none() && f.col("Week").is_some();
                return Some(Role::Gps {
                    head: Head::of(f, "GPS", old)?,
                    status: f.col("Status"),
                    lat: f.col("Lat")?,
                    lng: f.col("Lng")?,
                    alt: f.col("Alt"),
                    speed: f.col("Spd"),
                    course: f.col("GCrs"),
                    week,
                });
            }
            if name.starts_with("GPA") {
                return Some(Role::Gpa {
                    head: Head::of(f, "GPA", false)?,
                    und: f.col("Und")?,
                });
            }
            if name.starts_with("IMU") {
                return Some(Role::Imu {
                    head: Head::of(f, "IMU", false)?,
                    acc: xyz(f, ["AccX", "AccY", "AccZ"])?,
                    gyr: xyz(f, ["GyrX", "GyrY", "GyrZ"]),
                });
            }
            None
        };
        role().unwrap_or(Role::Ignore)
    }
}

/// A soft-iron matrix, scale and offsets of one compass, from `PARM`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Correction {
    ofs: [f64; 3],
    scale: f64,
    /// `M^-1`.
    inverse: [[f64; 3]; 3],
}

/// The parameter name suffix of a compass instance (`""`, `"2"`, `"3"`).
fn compass_suffix(instance: u8) -> Option<&'static str> {
    match instance {
        0 => Some(""),
        1 => Some("2"),
        2 => Some("3"),
        _ => None,
    }
}

impl Correction {
    /// From the parameters in force; None when the log holds no
    /// `COMPASS_OFS*` of the instance (nothing to undo from).
    fn from_params(params: &BTreeMap<String, f64>, instance: u8) -> Option<Correction> {
        let s = compass_suffix(instance)?;
        let get = |k: String| params.get(&k).copied();
        let axes = |base: &str| ["X", "Y", "Z"].map(|a| get(format!("COMPASS_{base}{s}_{a}")));
        let ofs = axes("OFS");
        if ofs.iter().any(Option::is_none) {
            return None;
        }
        let ofs = ofs.map(|v| v.unwrap_or(0.0));
        let mut dia = axes("DIA").map(|v| v.unwrap_or(0.0));
        if dia == [0.0; 3] {
            dia = [1.0; 3];
        }
        let odi = axes("ODI").map(|v| v.unwrap_or(0.0));
        let scale = match get(format!("COMPASS_SCALE{s}")) {
            Some(v) if v != 0.0 => v,
            _ => 1.0,
        };
        let m = [
            [dia[0], odi[0], odi[1]],
            [odi[0], dia[1], odi[2]],
            [odi[1], odi[2], dia[2]],
        ];
        Some(Correction {
            ofs,
            scale,
            inverse: mat3::inverse(&m)?,
        })
    }

    /// `M^-1 (mag - motor) / scale - ofs`.
    fn raw(&self, mag: [f64; 3], motor: [f64; 3]) -> [f64; 3] {
        let d = [0, 1, 2].map(|i| mag[i] - motor[i]);
        let wd = mat3::mul_mv(&self.inverse, d);
        [0, 1, 2].map(|i| wd[i] / self.scale - self.ofs[i])
    }
}

/// What the record loop keeps.
struct Reader {
    formats: Vec<Option<Format>>,
    roles: Vec<Role>,
    seen_data: bool,
    instance: u8,
    raw_field: bool,
    /// Parameters in force, and the first value of each.
    params: BTreeMap<String, f64>,
    first_params: BTreeMap<String, f64>,
    changed: BTreeSet<String>,
    /// The compass correction in force (None: not yet built or none).
    correction: Option<Option<Correction>>,
    mag: Vec<TimedVec3>,
    /// The record type of the magnetometer read.
    mag_type: Option<u8>,
    mag_ms: bool,
    /// Samples whose raw field could not be made (no COMPASS_OFS* then).
    mag_not_raw: u64,
    /// (Record type, instance) -> samples.
    seen_mag: BTreeMap<(u8, i64), u64>,
    other_instances: u64,
    accel: Vec<TimedVec3>,
    gyro: Vec<TimedVec3>,
    fixes: Vec<GpsFix>,
    /// The log time (us) of the last fix, whose height awaits its GPA.
    last_fix_t: Option<i64>,
    undulations: u64,
    no_position: u64,
    bad_formats: BTreeSet<String>,
    redefined: u64,
}

impl Reader {
    fn new(options: &SourceOptions) -> Reader {
        let mut formats = vec![None; 256];
        formats[usize::from(FMT_TYPE)] = Some(Format::new(
            "FMT".into(),
            FMT_LENGTH,
            FMT_FORMAT,
            "Type,Length,Name,Format,Columns",
        ));
        Reader {
            formats,
            roles: vec![Role::Ignore; 256],
            seen_data: false,
            instance: options.mag_instance,
            raw_field: options.raw_field,
            params: BTreeMap::new(),
            first_params: BTreeMap::new(),
            changed: BTreeSet::new(),
            correction: None,
            mag: Vec::new(),
            mag_type: None,
            mag_ms: false,
            mag_not_raw: 0,
            seen_mag: BTreeMap::new(),
            other_instances: 0,
            accel: Vec::new(),
            gyro: Vec::new(),
            fixes: Vec::new(),
            last_fix_t: None,
            undulations: 0,
            no_position: 0,
            bad_formats: BTreeSet::new(),
            redefined: 0,
        }
    }

    /// The record length of a type, head included, if it has an `FMT`.
    fn length(&self, ty: u8) -> Option<usize> {
        self.formats[usize::from(ty)].as_ref().map(|f| f.length)
    }

    /// Take one whole record; false if it is damaged (an `FMT` that makes
    /// no sense).
    fn take(&mut self, rec: &[u8], _offset: u64) -> bool {
        let ty = rec[2];
        if ty == FMT_TYPE {
            return self.take_fmt(rec);
        }
        self.seen_data = true;
        match self.roles[usize::from(ty)] {
            Role::Ignore => {}
            Role::Parm { name, value } => {
                let key = name.str(rec);
                let v = value.f64(rec);
                if key.starts_with("COMPASS_") && self.params.get(&key) != Some(&v) {
                    self.correction = None;
                }
                match self.first_params.get(&key) {
                    None => {
                        self.first_params.insert(key.clone(), v);
                    }
                    Some(&first) if first != v => {
                        self.changed.insert(key.clone());
                    }
                    Some(_) => {}
                }
                self.params.insert(key, v);
            }
            Role::Mag { head, v, motor } => {
                let inst = head.instance.get(rec);
                let Some(us) = head.t.us(rec) else {
                    return false;
                };
                let mut m = v.map(|c| c.f64(rec));
                if !m.iter().all(|x| x.is_finite()) {
                    return false;
                }
                *self.seen_mag.entry((ty, inst)).or_default() += 1;
                if inst != i64::from(self.instance) {
                    self.other_instances += 1;
                    return true;
                }
                if self.mag_type.is_none() {
                    self.mag_type = Some(ty);
                    self.mag_ms = head.t.ms;
                }
                if self.raw_field {
                    if self.correction.is_none() {
                        self.correction =
                            Some(Correction::from_params(&self.params, self.instance));
                    }
                    match self.correction.flatten() {
                        Some(c) => {
                            let mo = motor.map_or([0.0; 3], |mo| mo.map(|c| c.f64(rec)));
                            m = c.raw(m, mo);
                        }
                        None => self.mag_not_raw += 1,
                    }
                }
                self.mag.push(TimedVec3 { t: us, v: m });
            }
            Role::Gps {
                head,
                status,
                lat,
                lng,
                alt,
                speed,
                course,
                week,
            } => {
                if !head.first(rec) {
                    return true;
                }
                let status = status.map_or(3, |s| s.i64(rec));
                let (lat, lon) = (lat.f64(rec), lng.f64(rec));
                let Some(t) = head.t.us(rec) else {
                    return false;
                };
                if status < 2
                    || (lat == 0.0 && lon == 0.0)
                    || !(-90.0..=90.0).contains(&lat)
                    || !(-180.0..=180.0).contains(&lon)
                {
                    self.no_position += 1;
                    return true;
                }
                let finite = |v: f64| v.is_finite().then_some(v);
                let utc_us = week.and_then(|(w, ms)| {
                    let (w, ms) = (w.i64(rec), ms.i64(rec));
                    // Week 0 is "no time yet"; beyond 100000 is damage.
                    (1..100_000).contains(&w).then(|| gps_to_unix_us(w, ms))
                });
                self.fixes.push(GpsFix {
                    t,
                    lat_deg: lat,
                    lon_deg: lon,
                    height_m: alt
                        .filter(|_| status >= 3)
                        .map(|a| a.f64(rec))
                        .and_then(finite),
                    speed_mps: speed.map(|s| s.f64(rec)).and_then(finite),
                    course_deg: course
                        .map(|c| c.f64(rec))
                        .and_then(finite)
                        .map(|c| c.rem_euclid(360.0)),
                    utc_us,
                });
                self.last_fix_t = Some(t);
            }
            Role::Gpa { head, und } => {
                if !head.first(rec) {
                    return true;
                }
                let u = und.f64(rec);
                // The GPA of a fix has the fix's time; 0 means "no undulation".
                if let (Some(ft), Some(fix)) = (self.last_fix_t, self.fixes.last_mut()) {
                    if Some(ft) == head.t.us(rec) && u != 0.0 && u.is_finite() {
                        if let Some(h) = fix.height_m.as_mut() {
                            *h -= u;
                            self.undulations += 1;
                        }
                        self.last_fix_t = None;
                    }
                }
            }
            Role::Imu { head, acc, gyr } => {
                if !head.first(rec) {
                    return true;
                }
                let Some(t) = head.t.us(rec) else {
                    return false;
                };
                self.accel.push(TimedVec3 {
                    t,
                    v: acc.map(|c| c.f64(rec)),
                });
                if let Some(g) = gyr {
                    self.gyro.push(TimedVec3 {
                        t,
                        v: g.map(|c| c.f64(rec)),
                    });
                }
            }
        }
        true
    }

    fn take_fmt(&mut self, rec: &[u8]) -> bool {
        let Some(fmt) = &self.formats[usize::from(FMT_TYPE)] else {
            return false;
        };
        let col = |n: &str| fmt.col(n);
        let (Some(ty), Some(len), Some(name), Some(format), Some(columns)) = (
            col("Type"),
            col("Length"),
            col("Name"),
            col("Format"),
            col("Columns"),
        ) else {
            return false;
        };
        let ty = ty.i64(rec) as u8;
        let length = len.i64(rec) as usize;
        let (name, format, columns) = (name.str(rec), format.str(rec), columns.str(rec));
        if ty == FMT_TYPE {
            return length == FMT_LENGTH && name == "FMT";
        }
        if length < 3 || name.is_empty() || !name.bytes().all(|b| b.is_ascii_graphic()) {
            return false;
        }
        let f = Format::new(name, length, &format, &columns);
        if let Some(old) = &self.formats[usize::from(ty)] {
            // A log defines each type once; a second, different definition
            // is damage (keep the first).
            if old.name != f.name || old.length != f.length {
                self.redefined += 1;
                return false;
            }
            return true;
        }
        if f.cols.is_none() {
            self.bad_formats.insert(f.name.clone());
        }
        self.roles[usize::from(ty)] = Role::of(&f);
        self.formats[usize::from(ty)] = Some(f);
        true
    }

    fn finish(
        self,
        name: &str,
        mut counts: SourceCounts,
        skipped_bytes: u64,
    ) -> Result<SourceLog, SourceError> {
        let mut notes = Vec::new();
        let type_name = |ty: u8| {
            self.formats[usize::from(ty)]
                .as_ref()
                .map_or(String::new(), |f| f.name.clone())
        };
        if self.mag.is_empty() {
            let mut by_name: BTreeMap<String, Vec<String>> = BTreeMap::new();
            for (&(ty, i), n) in &self.seen_mag {
                by_name
                    .entry(type_name(ty))
                    .or_default()
                    .push(format!("instance {i}: {n} samples"));
            }
            let there: Vec<String> = by_name
                .iter()
                .map(|(msg, list)| format!("{msg} ({})", list.join(", ")))
                .collect();
            let defined = self
                .formats
                .iter()
                .flatten()
                .any(|f| f.name.starts_with("MAG"));
            let what = if !there.is_empty() {
                format!(
                    "no MAG instance {} samples; the log has {}; pick one with --mag-instance N",
                    self.instance,
                    there.join("; ")
                )
            } else if defined {
                "the log defines MAG but holds no MAG records; enable compass logging (LOG_BITMASK bit COMPASS) and log again".to_string()
            } else {
                format!(
                    "the log has no FMT definition of MAG (and no MAG records){}; enable compass logging (LOG_BITMASK bit COMPASS), or convert the log with another tool if it is not an ArduPilot flight log",
                    if counts.damaged_records > 0 {
                        format!(", and {} damaged records were skipped", counts.damaged_records)
                    } else {
                        String::new()
                    }
                )
            };
            return Err(SourceError::NoMagnetometer {
                file: name.to_string(),
                what,
            });
        }
        counts.other_instance_samples = self.other_instances;
        counts.fixes_without_position = self.no_position;
        let mag_name = self.mag_type.map_or(String::new(), type_name);
        notes.push(format!(
            "magnetometer: {mag_name} instance {} ({}), milligauss, body frame",
            self.instance,
            if self.mag_ms {
                "TimeMS, milliseconds since boot"
            } else {
                "TimeUS, microseconds since boot"
            }
        ));
        if counts.truncated {
            notes.push(format!(
                "warning: the log is cut short (it ends inside a record at byte {}); read up to its last complete record",
                counts.bytes
            ));
        }
        if counts.damaged_records > 0 {
            notes.push(format!(
                "warning: {} damaged records skipped ({} bytes), resynchronised on the next a3 95 head",
                counts.damaged_records, skipped_bytes
            ));
        }
        if self.redefined > 0 {
            notes.push(format!(
                "{} FMT records redefine a type differently; the first definition is kept",
                self.redefined
            ));
        }
        if !self.bad_formats.is_empty() {
            let list: Vec<&str> = self.bad_formats.iter().map(String::as_str).collect();
            notes.push(format!(
                "messages with a format this reader does not decode (skipped by length): {}",
                list.join(", ")
            ));
        }

        let mut field = MagField::Corrected;
        if self.raw_field {
            let total = self.mag.len() as u64;
            if self.mag_not_raw == 0 {
                field = MagField::Raw;
                let s = compass_suffix(self.instance).unwrap_or("");
                notes.push(format!(
                    "raw field: the logged calibration undone, raw = M^-1 (Mag - MO) / COMPASS_SCALE{s} - COMPASS_OFS{s}, M from COMPASS_DIA{s}/COMPASS_ODI{s}, the parameters in force at each record"
                ));
            } else if self.mag_not_raw == total {
                notes.push(format!(
                    "--raw-field: the log holds no COMPASS_OFS{}_X/Y/Z parameters for instance {} (or its soft-iron matrix is singular), so the logged calibration cannot be undone; MAG is used as logged (corrected)",
                    compass_suffix(self.instance).unwrap_or("?"),
                    self.instance
                ));
            } else {
                return Err(SourceError::Malformed {
                    file: name.to_string(),
                    what: format!(
                        "--raw-field: {} of {total} MAG samples come before the log's COMPASS_OFS parameters, so their calibration cannot be undone; convert without --raw-field",
                        self.mag_not_raw
                    ),
                });
            }
        }
        let compass: Vec<&str> = self
            .changed
            .iter()
            .map(String::as_str)
            .filter(|k| k.starts_with("COMPASS_"))
            .collect();
        if !compass.is_empty() {
            notes.push(format!(
                "compass parameters change during the log ({}); the raw field uses those in force at each record",
                compass.join(", ")
            ));
        }

        if !self.fixes.is_empty() {
            if self.undulations as usize
                == self.fixes.iter().filter(|f| f.height_m.is_some()).count()
                && self.undulations > 0
            {
                notes.push(
                    "GPS: instance 0; height_m = Alt - GPA.Und, above the WGS84 ellipsoid"
                        .to_string(),
                );
            } else if self.undulations == 0 {
                notes.push("GPS: instance 0; the log has no GPA.Und (geoid undulation), so height_m is GPS Alt above mean sea level, not the ellipsoid (the geoid is within about 110 m of it: under 3 nT of model field)".to_string());
            } else {
                notes.push(format!(
                    "GPS: instance 0; {} fixes have GPA.Und and take height_m = Alt - Und above the ellipsoid; the others keep Alt above mean sea level",
                    self.undulations
                ));
            }
            if self.fixes.iter().all(|f| f.utc_us.is_none()) {
                notes.push("GPS: no GPS week in the fixes, so no UTC".to_string());
            }
        }

        // Times are microseconds internally; the log's own base for TimeMS.
        let (clock, div) = if self.mag_ms {
            (SourceClock::BOOT_MS, 1_000)
        } else {
            (SourceClock::BOOT_US, 1)
        };
        let to_clock = |mut v: Vec<TimedVec3>| {
            for s in &mut v {
                s.t = s.t.div_euclid(div);
            }
            v
        };
        let mut fixes = self.fixes;
        for f in &mut fixes {
            f.t = f.t.div_euclid(div);
        }
        let imu = |samples: Vec<TimedVec3>| {
            (!samples.is_empty()).then(|| ImuSeries {
                topic: "IMU".to_string(),
                frame: MagFrame::Body,
                samples: to_clock(samples),
            })
        };
        Ok(SourceLog {
            file: name.to_string(),
            format: SourceFormat::DataFlash,
            clock,
            mag: MagSeries {
                topic: mag_name,
                instance: self.instance,
                frame: MagFrame::Body,
                field,
                unit: MagUnit::MilliGauss,
                samples: to_clock(self.mag),
                sensor_to_body: None,
            },
            accel: imu(self.accel),
            gyro: imu(self.gyro),
            fixes,
            params: self.first_params,
            notes,
            counts,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leap_seconds_at_their_boundaries() {
        // 2016-12-31T23:59:59Z is GPS 2017-01-01T00:00:16 (17 s); one
        // second later UTC is 2017-01-01T00:00:00Z and GPS - UTC = 18 s.
        let unix = |gps_s: i64| {
            let s = gps_s - GPS_EPOCH_UNIX_S;
            gps_to_unix_us(s / 604_800, (s % 604_800) * 1_000) / 1_000_000
        };
        assert_eq!(unix(1_483_228_799 + 17), 1_483_228_799);
        assert_eq!(unix(1_483_228_800 + 18), 1_483_228_800);
        // GPS epoch: no leap seconds yet.
        assert_eq!(gps_to_unix_us(0, 0), GPS_EPOCH_UNIX_S * 1_000_000);
    }

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn inverse_undoes_the_matrix() {
        let m = [[1.02, 0.01, -0.02], [0.01, 0.97, 0.03], [-0.02, 0.03, 1.05]];
        let w = mat3::inverse(&m).unwrap();
        for (i, row) in w.iter().enumerate() {
            for j in 0..3 {
                let p: f64 = (0..3).map(|k| row[k] * m[k][j]).sum();
                assert!((p - f64::from(u8::from(i == j))).abs() < 1e-14);
            }
        }
        assert!(mat3::inverse(&[[0.0; 3]; 3]).is_none());
    }

    #[test]
    fn formats_must_add_up_to_their_length() {
        let f = Format::new("MAG".into(), 3 + 8 + 6, "Qhhh", "TimeUS,MagX,MagY,MagZ");
        assert!(f.cols.is_some());
        assert_eq!(f.col("MagY").unwrap().offset, 13);
        assert!(
            Format::new("MAG".into(), 20, "Qhhh", "TimeUS,MagX,MagY,MagZ")
                .cols
                .is_none()
        );
        assert!(Format::new("X".into(), 5, "g", "A").cols.is_none());
    }
}
