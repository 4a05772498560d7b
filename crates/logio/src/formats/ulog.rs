//! PX4 ULog, read with `px4-ulog` (PX4's own Rust reader) one record at a
//! time.
//!
//! `px4-ulog` parses the header, the format definitions (nested types,
//! arrays, padding) and the parameters, and decodes each data record against
//! its definition. It stops at the first bad record, though (resynchronising
//! is "planned" upstream), so this reader frames the records itself: it hands
//! the parser one whole record at a time, and when one fails in the data
//! section it counts it and moves on to the next record header that looks
//! sound. A file that ends inside a record is read up to its last complete
//! record. The field values are taken from each record's bytes at the offsets
//! of the parser's flattened definitions.
//!
//! Frames. Since PX4 v1.12 `sensor_mag` holds the raw field in the sensor's
//! (driver's) frame: the offsets, scale and the rotation into the body frame
//! (`CAL_MAGn_ROT` for an external magnetometer, `SENS_BOARD_ROT` for an
//! internal one, then the `SENS_BOARD_[XYZ]_OFF` levelling) are applied later
//! by the sensors module. In v1.11 and older logs the driver applied them, so
//! `sensor_mag` is already corrected and in the body frame (in the test log,
//! a v1.11.2 flight, `sensor_mag` instance 1 equals `vehicle_magnetometer`
//! value for value); the version comes from the `ver_sw_release` info.

use std::collections::{BTreeMap, BTreeSet};
use std::io::Read;
use std::path::Path;

use magtypes::mat3::{mul_mm, mul_mv, transpose, Mat3};
use px4_ulog::stream_parser::model::{FlattenedFieldType, FlattenedFormat};
use px4_ulog::stream_parser::{DataMessage, LogParser, ParameterMessage};

use super::window::Window;
use super::{
    GpsFix, ImuSeries, MagField, MagFrame, MagSeries, SourceClock, SourceCounts, SourceError,
    SourceFormat, SourceLog, SourceOptions, TimedVec3, ULOG_MAGIC,
};
use crate::MagUnit;

/// The default magnetometer topic: raw, in the sensor's frame (PX4 v1.12+).
pub const DEFAULT_MAG_TOPIC: &str = "sensor_mag";
/// The calibrated magnetometer in the body frame (`--mag-topic`).
pub const VEHICLE_MAG_TOPIC: &str = "vehicle_magnetometer";
/// A median magnetometer interval at least this long (seconds) is the default
/// logging profile's 1 Hz.
const SPARSE_INTERVAL_S: f64 = 0.5;

/// Read a ULog file.
///
/// ```no_run
/// use logio::formats::{ulog::read_ulog, SourceOptions};
/// let log = read_ulog("flight.ulg".as_ref(), &SourceOptions::default()).unwrap();
/// println!("{} magnetometer samples", log.mag.samples.len());
/// ```
pub fn read_ulog(path: &Path, options: &SourceOptions) -> Result<SourceLog, SourceError> {
    super::read_file(path, options, read_ulog_from)
}

/// Read a ULog stream (a file, or bytes in memory), under a display name.
///
/// ```
/// use logio::formats::{ulog::read_ulog_from, SourceError, SourceOptions};
/// let err = read_ulog_from("x.ulg", &b"ULog\x01\x12\x35\x01"[..], &SourceOptions::default());
/// assert!(matches!(err, Err(SourceError::CutHeader { .. })));
/// ```
pub fn read_ulog_from<R: Read>(
    name: &str,
    input: R,
    options: &SourceOptions,
) -> Result<SourceLog, SourceError> {
    let mut buf = Window::new(input, CHUNK);
    let cut = |offset: u64, what: &str| SourceError::CutHeader {
        file: name.to_string(),
        format: SourceFormat::Ulog,
        offset,
        what: what.to_string(),
    };
    if !buf.fill_to(16, name)? {
        if buf.available() >= ULOG_MAGIC.len() && !buf.bytes().starts_with(&ULOG_MAGIC) {
            return Err(wrong_magic(name, buf.bytes()));
        }
        if !ULOG_MAGIC.starts_with(&buf.bytes()[..buf.available().min(7)]) {
            return Err(wrong_magic(name, buf.bytes()));
        }
        return Err(cut(buf.available() as u64, "the 16-byte file header"));
    }
    if !buf.bytes().starts_with(&ULOG_MAGIC) {
        return Err(wrong_magic(name, buf.bytes()));
    }

    let mag_topic = options
        .mag_topic
        .clone()
        .unwrap_or_else(|| DEFAULT_MAG_TOPIC.to_string());
    let mut data = Collector::new(
        mag_topic.clone(),
        options.mag_instance,
        options.mag_topic.is_none(),
    );
    let mut params = BTreeMap::new();
    let mut changed_params = BTreeSet::new();
    let mut version: Option<u32> = None;

    let mut on_data = |m: &DataMessage| data.take(m);
    let mut on_param = |p: &ParameterMessage| {
        let (key, value, stage) = match p {
            ParameterMessage::Float(k, v, s) => (*k, f64::from(*v), s),
            ParameterMessage::Int32(k, v, s) => (*k, f64::from(*v), s),
        };
        match stage {
            px4_ulog::stream_parser::LogStage::Definitions => {
                params.insert(key.to_string(), value);
            }
            px4_ulog::stream_parser::LogStage::Data => {
                if params.get(key) != Some(&value) {
                    changed_params.insert(key.to_string());
                }
            }
        }
    };
    let mut on_info = |i: &px4_ulog::stream_parser::model::InfoMessage| {
        if i.key == "ver_sw_release" && i.value.len() == 4 {
            version = Some(u32::from_le_bytes([
                i.value[0], i.value[1], i.value[2], i.value[3],
            ]));
        }
    };
    let mut parser = LogParser::default();
    parser.set_data_message_callback(&mut on_data);
    parser.set_parameter_message_callback(&mut on_param);
    parser.set_info_message_callback(&mut on_info);

    let mut counts = SourceCounts::default();
    parser
        .consume_bytes(&buf.bytes()[..16])
        .map_err(|e| malformed(name, 0, &e.to_string()))?;
    buf.consume(16);
    let mut sizes = SeenSizes::default();
    loop {
        if !buf.fill_to(3, name)? {
            if buf.available() > 0 {
                counts.truncated = true;
            }
            break;
        }
        let size = usize::from(u16::from_le_bytes([buf.bytes()[0], buf.bytes()[1]]));
        buf.fill_to(5, name)?;
        // A data record whose length differs from its message's is damaged
        // (its length may point past the end of the file).
        let fits = sizes.fits(&buf.bytes()[..buf.available().min(5)]);
        if fits && !buf.fill_to(3 + size, name)? {
            counts.truncated = true;
            break;
        }
        let ok = fits && {
            let record = &buf.bytes()[..3 + size];
            sound(record) && parser.consume_bytes(record).is_ok()
        };
        if ok {
            sizes.note(&buf.bytes()[..3 + size]);
            buf.consume(3 + size);
            continue;
        }
        if !parser.in_data() {
            return Err(malformed(
                name,
                buf.offset(),
                "a bad record in the header or format definitions; the file is damaged or not a PX4 log",
            ));
        }
        counts.damaged_records += 1;
        // Resynchronise: the record's own length if the next header there
        // looks sound, else the first offset where two sound headers follow.
        buf.consume(1);
        let skip_to = resync(&mut buf, name, &sizes, 2 + size)?;
        buf.consume(skip_to);
    }
    if !parser.in_data() {
        return Err(cut(
            buf.offset(),
            "the file ends before the first data record (no topic subscribed)",
        ));
    }
    counts.bytes = buf.offset();
    drop(parser);

    data.finish(name, params, changed_params, version, options, counts)
}

fn wrong_magic(name: &str, head: &[u8]) -> SourceError {
    let shown: Vec<String> = head.iter().take(7).map(|b| format!("{b:02x}")).collect();
    SourceError::WrongMagic {
        file: name.to_string(),
        format: SourceFormat::Ulog,
        what: format!(
            "the first bytes are {}, a ULog starts with 55 4c 6f 67 01 12 35 (\"ULog\")",
            shown.join(" ")
        ),
    }
}

fn malformed(name: &str, offset: u64, what: &str) -> SourceError {
    SourceError::Malformed {
        file: format!("{name}: byte {offset}"),
        what: what.to_string(),
    }
}

/// Record kinds of the ULog format.
const KNOWN_TYPES: &[u8] = b"BFIMPQADLCSOR";

/// Checks that `px4-ulog` 0.6 leaves to the caller (it indexes these
/// records without a length check).
fn sound(record: &[u8]) -> bool {
    let body = &record[3..];
    match record[2] {
        b'A' => body.len() >= 3,
        b'P' => !body.is_empty() && usize::from(body[0]) < body.len(),
        t => KNOWN_TYPES.contains(&t),
    }
}

/// The size of each data record's message id, as seen so far.
#[derive(Default)]
struct SeenSizes(BTreeMap<u16, usize>);

impl SeenSizes {
    fn note(&mut self, record: &[u8]) {
        if record[2] == b'D' && record.len() >= 5 {
            self.0
                .insert(u16::from_le_bytes([record[3], record[4]]), record.len() - 3);
        }
    }

    /// False for a data record whose message id was seen with another size.
    fn fits(&self, h: &[u8]) -> bool {
        if h.len() < 5 || h[2] != b'D' {
            return true;
        }
        let size = usize::from(u16::from_le_bytes([h[0], h[1]]));
        let id = u16::from_le_bytes([h[3], h[4]]);
        self.0.get(&id).is_none_or(|&s| s == size)
    }

    /// Whether a record header at `h` (3 bytes, or 5 for a data record) is
    /// plausible.
    fn plausible(&self, h: &[u8]) -> bool {
        if h.len() < 3 || !KNOWN_TYPES.contains(&h[2]) || h[2] == b'F' || h[2] == b'B' {
            return false;
        }
        let size = usize::from(u16::from_le_bytes([h[0], h[1]]));
        if h[2] == b'D' {
            if h.len() < 5 {
                return false;
            }
            let id = u16::from_le_bytes([h[3], h[4]]);
            return self.0.get(&id) == Some(&size);
        }
        size < 2048
    }
}

/// After a bad record: how many bytes to skip (from the current position,
/// one past the bad record's start) to the next sound record.
fn resync<R: Read>(
    buf: &mut Window<R>,
    name: &str,
    sizes: &SeenSizes,
    own_end: usize,
) -> Result<usize, SourceError> {
    let header_at = |buf: &Window<R>, at: usize| -> Option<usize> {
        let b = buf.bytes();
        let h = b.get(at..(at + 5).min(b.len()))?;
        if !sizes.plausible(h) {
            return None;
        }
        Some(at + 3 + usize::from(u16::from_le_bytes([h[0], h[1]])))
    };
    buf.fill_to(own_end + 5, name)?;
    if header_at(buf, own_end).is_some() {
        return Ok(own_end);
    }
    let mut at = 0;
    loop {
        if !buf.fill_to(at + 5, name)? && buf.available() < at + 3 {
            return Ok(buf.available());
        }
        if let Some(next) = header_at(buf, at) {
            buf.fill_to(next + 5, name)?;
            if next >= buf.available() || header_at(buf, next).is_some() {
                return Ok(at);
            }
        }
        at += 1;
    }
}

/// How many bytes the reader reads at least at a time.
const CHUNK: usize = 1 << 18;

/// A number field of a flattened definition, by byte offset.
#[derive(Debug, Clone, Copy)]
struct Num {
    kind: Kind,
    offset: usize,
}

/// `FlattenedFieldType`, but `Copy`.
#[derive(Debug, Clone, Copy)]
enum Kind {
    F32,
    F64,
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
}

impl Num {
    fn find(format: &FlattenedFormat, name: &str) -> Option<Num> {
        format
            .field_iter()
            .find(|f| f.flattened_field_name == name)
            .map(|f| {
                use FlattenedFieldType as T;
                let kind = match f.field_type {
                    T::Float => Kind::F32,
                    T::Double => Kind::F64,
                    T::Int8 => Kind::I8,
                    T::UInt8 | T::Bool | T::Char => Kind::U8,
                    T::Int16 => Kind::I16,
                    T::UInt16 => Kind::U16,
                    T::Int32 => Kind::I32,
                    T::UInt32 => Kind::U32,
                    T::Int64 => Kind::I64,
                    T::UInt64 => Kind::U64,
                };
                Num {
                    kind,
                    offset: usize::from(f.offset),
                }
            })
    }

    fn bytes<const N: usize>(self, data: &[u8]) -> Option<[u8; N]> {
        data.get(self.offset..self.offset + N)?.try_into().ok()
    }

    fn f64(self, data: &[u8]) -> Option<f64> {
        Some(match self.kind {
            Kind::F32 => f64::from(f32::from_le_bytes(self.bytes(data)?)),
            Kind::F64 => f64::from_le_bytes(self.bytes(data)?),
            Kind::I8 => f64::from(i8::from_le_bytes(self.bytes(data)?)),
            Kind::U8 => f64::from(u8::from_le_bytes(self.bytes(data)?)),
            Kind::I16 => f64::from(i16::from_le_bytes(self.bytes(data)?)),
            Kind::U16 => f64::from(u16::from_le_bytes(self.bytes(data)?)),
            Kind::I32 => f64::from(i32::from_le_bytes(self.bytes(data)?)),
            Kind::U32 => f64::from(u32::from_le_bytes(self.bytes(data)?)),
            Kind::I64 => i64::from_le_bytes(self.bytes(data)?) as f64,
            Kind::U64 => u64::from_le_bytes(self.bytes(data)?) as f64,
        })
    }

    /// Integer fields exactly (timestamps, device ids).
    fn i64(self, data: &[u8]) -> Option<i64> {
        match self.kind {
            Kind::U64 => i64::try_from(u64::from_le_bytes(self.bytes(data)?)).ok(),
            Kind::I64 => Some(i64::from_le_bytes(self.bytes(data)?)),
            Kind::U32 => Some(i64::from(u32::from_le_bytes(self.bytes(data)?))),
            Kind::I32 => Some(i64::from(i32::from_le_bytes(self.bytes(data)?))),
            _ => self.f64(data).map(|v| v as i64),
        }
    }
}

/// Three axes and a time.
#[derive(Debug, Clone, Copy)]
struct VecDec {
    t: Num,
    /// Added to `t` (sensor_combined's accelerometer_timestamp_relative).
    t_rel: Option<Num>,
    v: [Num; 3],
    device_id: Option<Num>,
}

impl VecDec {
    fn new(f: &FlattenedFormat, names: [&str; 3], rel: Option<&str>) -> Option<VecDec> {
        Some(VecDec {
            t: Num::find(f, "timestamp")?,
            t_rel: rel.and_then(|r| Num::find(f, r)),
            v: [
                Num::find(f, names[0])?,
                Num::find(f, names[1])?,
                Num::find(f, names[2])?,
            ],
            device_id: Num::find(f, "device_id"),
        })
    }

    fn xyz(f: &FlattenedFormat) -> Option<VecDec> {
        VecDec::new(f, ["x", "y", "z"], None)
    }

    fn array(f: &FlattenedFormat, field: &str, rel: Option<&str>) -> Option<VecDec> {
        let n = |i: usize| format!("{field}[{i}]");
        VecDec::new(f, [&n(0), &n(1), &n(2)], rel)
    }

    fn read(&self, data: &[u8]) -> Option<TimedVec3> {
        let mut t = self.t.i64(data)?;
        if let Some(r) = self.t_rel {
            t += r.i64(data)?;
        }
        Some(TimedVec3 {
            t,
            v: [
                self.v[0].f64(data)?,
                self.v[1].f64(data)?,
                self.v[2].f64(data)?,
            ],
        })
    }
}

/// A GPS topic in either field layout.
#[derive(Debug, Clone, Copy)]
struct GpsDec {
    t: Num,
    lat: Num,
    lon: Num,
    /// Units of `lat`/`lon` per degree (1e7 for the int layout).
    units_per_deg: f64,
    height: Option<Num>,
    /// Units of the height per metre (1000 for `alt_ellipsoid` in mm).
    units_per_m: f64,
    speed: Option<Num>,
    cog: Option<Num>,
    vel_valid: Option<Num>,
    utc: Option<Num>,
    fix_type: Option<Num>,
}

impl GpsDec {
    fn new(f: &FlattenedFormat) -> Option<GpsDec> {
        let t = Num::find(f, "timestamp")?;
        let (lat, lon, units_per_deg) = match (Num::find(f, "lat"), Num::find(f, "lon")) {
            (Some(a), Some(b)) => (a, b, 1e7),
            _ => (
                Num::find(f, "latitude_deg")?,
                Num::find(f, "longitude_deg")?,
                1.0,
            ),
        };
        let (height, units_per_m) = match Num::find(f, "alt_ellipsoid") {
            Some(h) => (Some(h), 1e3),
            None => (Num::find(f, "altitude_ellipsoid_m"), 1.0),
        };
        Some(GpsDec {
            t,
            lat,
            lon,
            units_per_deg,
            height,
            units_per_m,
            speed: Num::find(f, "vel_m_s"),
            cog: Num::find(f, "cog_rad"),
            vel_valid: Num::find(f, "vel_ned_valid"),
            utc: Num::find(f, "time_utc_usec"),
            fix_type: Num::find(f, "fix_type"),
        })
    }

    /// The fix, or None (no fix, 0,0, or a position out of range).
    fn read(&self, data: &[u8]) -> Option<GpsFix> {
        if let Some(ft) = self.fix_type {
            if ft.f64(data)? < 2.0 {
                return None;
            }
        }
        let lat = self.lat.f64(data)? / self.units_per_deg;
        let lon = self.lon.f64(data)? / self.units_per_deg;
        if (lat == 0.0 && lon == 0.0)
            || !(-90.0..=90.0).contains(&lat)
            || !(-180.0..=180.0).contains(&lon)
        {
            return None;
        }
        let vel_ok = self
            .vel_valid
            .and_then(|v| v.f64(data))
            .is_none_or(|v| v != 0.0);
        let finite = |v: f64| v.is_finite().then_some(v);
        Some(GpsFix {
            t: self.t.i64(data)?,
            lat_deg: lat,
            lon_deg: lon,
            height_m: self
                .height
                .and_then(|h| h.f64(data))
                .map(|h| h / self.units_per_m)
                .and_then(finite),
            speed_mps: self
                .speed
                .filter(|_| vel_ok)
                .and_then(|s| s.f64(data))
                .and_then(finite),
            course_deg: self
                .cog
                .filter(|_| vel_ok)
                .and_then(|c| c.f64(data))
                .and_then(finite)
                .map(|c| c.to_degrees().rem_euclid(360.0)),
            utc_us: self.utc.and_then(|u| u.i64(data)).filter(|&u| u > 0),
        })
    }
}

#[derive(Debug, Clone, Copy)]
enum Slot {
    Unseen,
    Ignore,
    Mag(VecDec),
    AltMag(VecDec),
    SensorAccel(VecDec),
    SensorGyro(VecDec),
    Combined(Option<VecDec>, Option<VecDec>),
    Gps(GpsDec, bool),
}

/// What the data callback keeps.
struct Collector {
    mag_topic: String,
    instance: u8,
    slots: Vec<Slot>,
    mag: Vec<TimedVec3>,
    mag_device: Option<i64>,
    /// vehicle_magnetometer of the same instance, kept when the topic is the
    /// default: a log from before PX4 v1.12 has no raw field, and may log
    /// sensor_mag far more sparsely.
    alt_mag: Option<Vec<TimedVec3>>,
    sensor_accel: Vec<TimedVec3>,
    accel_device: Option<i64>,
    sensor_gyro: Vec<TimedVec3>,
    gyro_device: Option<i64>,
    combined_accel: Vec<TimedVec3>,
    combined_gyro: Vec<TimedVec3>,
    /// vehicle_gps_position, then sensor_gps.
    gps: [Vec<GpsFix>; 2],
    no_position: [u64; 2],
    /// Topic -> (instance -> samples), for messages.
    seen: BTreeMap<String, BTreeMap<u8, u64>>,
}

impl Collector {
    fn new(mag_topic: String, instance: u8, default_topic: bool) -> Collector {
        Collector {
            mag_topic,
            instance,
            slots: Vec::new(),
            mag: Vec::new(),
            mag_device: None,
            alt_mag: default_topic.then(Vec::new),
            sensor_accel: Vec::new(),
            accel_device: None,
            sensor_gyro: Vec::new(),
            gyro_device: None,
            combined_accel: Vec::new(),
            combined_gyro: Vec::new(),
            gps: [Vec::new(), Vec::new()],
            no_position: [0, 0],
            seen: BTreeMap::new(),
        }
    }

    fn slot_for(&self, m: &DataMessage) -> Slot {
        let f = m.flattened_format;
        let name = f.message_name();
        let multi = m.multi_id.value();
        let decoded = if name == self.mag_topic {
            VecDec::xyz(f)
                .or_else(|| VecDec::array(f, "magnetometer_ga", None))
                .map(Slot::Mag)
        } else if name == VEHICLE_MAG_TOPIC && self.alt_mag.is_some() {
            VecDec::array(f, "magnetometer_ga", None).map(Slot::AltMag)
        } else if name == "sensor_accel" && multi == 0 {
            VecDec::xyz(f).map(Slot::SensorAccel)
        } else if name == "sensor_gyro" && multi == 0 {
            VecDec::xyz(f).map(Slot::SensorGyro)
        } else if name == "sensor_combined" && multi == 0 {
            Some(Slot::Combined(
                VecDec::array(
                    f,
                    "accelerometer_m_s2",
                    Some("accelerometer_timestamp_relative"),
                ),
                VecDec::array(f, "gyro_rad", None),
            ))
        } else if (name == "vehicle_gps_position" || name == "sensor_gps") && multi == 0 {
            GpsDec::new(f).map(|g| Slot::Gps(g, name == "sensor_gps"))
        } else {
            None
        };
        decoded.unwrap_or(Slot::Ignore)
    }

    fn take(&mut self, m: &DataMessage) {
        let name = m.flattened_format.message_name();
        let multi = m.multi_id.value();
        if name == self.mag_topic || name == DEFAULT_MAG_TOPIC || name == VEHICLE_MAG_TOPIC {
            *self
                .seen
                .entry(name.to_string())
                .or_default()
                .entry(multi)
                .or_default() += 1;
        }
        let id = usize::from(m.msg_id);
        if id >= self.slots.len() {
            self.slots.resize(id + 1, Slot::Unseen);
        }
        if let Slot::Unseen = self.slots[id] {
            self.slots[id] = self.slot_for(m);
        }
        let data = m.data;
        match self.slots[id] {
            Slot::Unseen | Slot::Ignore => {}
            // Other instances are only counted (in `seen`).
            Slot::Mag(d) if multi == self.instance => {
                if let Some(s) = d.read(data) {
                    self.mag.push(s);
                    if self.mag_device.is_none() {
                        self.mag_device = d.device_id.and_then(|n| n.i64(data));
                    }
                }
            }
            Slot::AltMag(d) if multi == self.instance => {
                if let (Some(alt), Some(s)) = (self.alt_mag.as_mut(), d.read(data)) {
                    alt.push(s);
                }
            }
            Slot::Mag(_) | Slot::AltMag(_) => {}
            Slot::SensorAccel(d) => {
                if let Some(s) = d.read(data) {
                    self.sensor_accel.push(s);
                    self.accel_device = self.accel_device.or(d.device_id.and_then(|n| n.i64(data)));
                }
            }
            Slot::SensorGyro(d) => {
                if let Some(s) = d.read(data) {
                    self.sensor_gyro.push(s);
                    self.gyro_device = self.gyro_device.or(d.device_id.and_then(|n| n.i64(data)));
                }
            }
            Slot::Combined(a, g) => {
                if let Some(s) = a.and_then(|a| a.read(data)) {
                    self.combined_accel.push(s);
                }
                if let Some(s) = g.and_then(|g| g.read(data)) {
                    self.combined_gyro.push(s);
                }
            }
            Slot::Gps(g, sensor_gps) => {
                let k = usize::from(sensor_gps);
                match g.read(data) {
                    Some(fix) => self.gps[k].push(fix),
                    None => self.no_position[k] += 1,
                }
            }
        }
    }

    fn finish(
        self,
        name: &str,
        params: BTreeMap<String, f64>,
        changed: BTreeSet<String>,
        version: Option<u32>,
        options: &SourceOptions,
        mut counts: SourceCounts,
    ) -> Result<SourceLog, SourceError> {
        let mut notes = Vec::new();
        let legacy = version.is_some_and(|v| {
            let (major, minor) = (v >> 24, (v >> 16) & 0xff);
            major == 1 && minor < 12 || major == 0
        });
        let (mut mag_topic, mut mag) = (self.mag_topic, self.mag);
        if let Some(alt) = self.alt_mag.filter(|a| legacy && a.len() > mag.len()) {
            notes.push(format!(
                "{VEHICLE_MAG_TOPIC} instance {} is used: it has {} samples, {mag_topic} {}, and a log from before PX4 v1.12 holds no raw field in either (--mag-topic {mag_topic} to use it all the same)",
                self.instance,
                alt.len(),
                mag.len()
            ));
            (mag_topic, mag) = (VEHICLE_MAG_TOPIC.to_string(), alt);
        }
        if mag.is_empty() {
            let there: Vec<String> = self
                .seen
                .iter()
                .map(|(topic, inst)| {
                    let list: Vec<String> = inst
                        .iter()
                        .map(|(i, n)| format!("instance {i}: {n} samples"))
                        .collect();
                    format!("{topic} ({})", list.join(", "))
                })
                .collect();
            let what = if there.is_empty() {
                format!(
                    "the log has no {} samples and no other magnetometer topic (sensor_mag, vehicle_magnetometer); log sensor_mag (it is in PX4's default logging profile)",
                    mag_topic
                )
            } else {
                format!(
                    "no {} instance {} samples; the log has {}; pick one with --mag-topic NAME and --mag-instance N",
                    mag_topic,
                    self.instance,
                    there.join("; ")
                )
            };
            return Err(SourceError::NoMagnetometer {
                file: name.to_string(),
                what,
            });
        }
        counts.other_instance_samples = self.seen.get(&mag_topic).map_or(0, |inst| {
            inst.iter()
                .filter(|(i, _)| **i != self.instance)
                .map(|(_, n)| n)
                .sum()
        });

        if let Some(v) = version {
            notes.push(format!(
                "PX4 v{}.{}.{} (ver_sw_release 0x{v:08x})",
                v >> 24,
                (v >> 16) & 0xff,
                (v >> 8) & 0xff
            ));
        }
        if !changed.is_empty() {
            let list: Vec<&str> = changed.iter().map(String::as_str).take(8).collect();
            notes.push(format!(
                "{} parameters change during the log ({}{}); their values at the start are used",
                changed.len(),
                list.join(", "),
                if changed.len() > 8 { ", ..." } else { "" }
            ));
        }

        let is_sensor_mag = mag_topic == DEFAULT_MAG_TOPIC;
        let (field, mut frame) = if !is_sensor_mag {
            (MagField::Corrected, MagFrame::Body)
        } else if legacy {
            notes.push(
                "PX4 before v1.12 calibrates and rotates sensor_mag in the driver: the values are corrected and in the body frame, and the log holds no raw field"
                    .to_string(),
            );
            (MagField::Corrected, MagFrame::Body)
        } else {
            (MagField::Raw, MagFrame::Sensor)
        };
        if !is_sensor_mag {
            notes.push(format!(
                "{} is the field after PX4's own calibration, in the body frame",
                mag_topic
            ));
        }

        // The rotation from the magnetometer's frame into the body frame.
        let mag_rot = if frame == MagFrame::Sensor {
            let (r, how) = sensor_rotation(&params, "CAL_MAG", self.mag_device);
            notes.push(format!("{} instance {}: {how}", mag_topic, self.instance));
            Some(r)
        } else {
            None
        };
        if options.raw_field && field == MagField::Corrected && is_sensor_mag {
            notes.push(
                "--raw-field: no raw field in this log; sensor_mag as logged is used".to_string(),
            );
        }
        let sensor_to_body = mag_rot.filter(|_| options.raw_field);
        if let Some(r) = sensor_to_body {
            for s in &mut mag {
                s.v = mul_mv(&r, s.v);
            }
            frame = MagFrame::Body;
            notes.push(
                "the raw field is rotated into the body frame with that rotation".to_string(),
            );
        }

        let interval = median_interval_s(&mag);
        if is_sensor_mag && interval.is_some_and(|i| i >= SPARSE_INTERVAL_S) {
            notes.push(format!(
                "warning: sensor_mag is logged about every {:.1} s (PX4's default logging profile logs it at 1 Hz): too sparse for most calibrations; set SDLOG_PROFILE bit 11 (\"High rate sensors\", add 2048) to log it at full rate, or bit 6 (\"Sensor comparison\", add 64) for 10 Hz",
                interval.unwrap_or(0.0)
            ));
        }

        // Accelerometer and gyro into the magnetometer's frame.
        let to_frame = |body: Vec<TimedVec3>| -> Vec<TimedVec3> {
            match (frame, mag_rot) {
                (MagFrame::Sensor, Some(r)) => {
                    let rt = transpose(&r);
                    body.into_iter()
                        .map(|s| TimedVec3 {
                            t: s.t,
                            v: mul_mv(&rt, s.v),
                        })
                        .collect()
                }
                _ => body,
            }
        };
        let imu = |combined: Vec<TimedVec3>,
                   sensor: Vec<TimedVec3>,
                   device: Option<i64>,
                   prefix: &str,
                   topic: &str,
                   notes: &mut Vec<String>|
         -> Option<ImuSeries> {
            let (body, source) = if !combined.is_empty() {
                (combined, "sensor_combined".to_string())
            } else if !sensor.is_empty() {
                let source = format!("{topic} instance 0");
                if legacy {
                    notes.push(format!("{source} is taken to be in the body frame (PX4 before v1.12 rotates it in the driver)"));
                    (sensor, source)
                } else {
                    let (r, how) = sensor_rotation(&params, prefix, device);
                    notes.push(format!("{source}: {how}"));
                    let rotated = sensor
                        .into_iter()
                        .map(|s| TimedVec3 {
                            t: s.t,
                            v: mul_mv(&r, s.v),
                        })
                        .collect();
                    (rotated, source)
                }
            } else {
                return None;
            };
            if frame == MagFrame::Sensor {
                notes.push(format!(
                    "{source}: expressed in the magnetometer's frame, like the field"
                ));
            }
            Some(ImuSeries {
                topic: source,
                frame,
                samples: to_frame(body),
            })
        };
        let accel = imu(
            self.combined_accel,
            self.sensor_accel,
            self.accel_device,
            "CAL_ACC",
            "sensor_accel",
            &mut notes,
        );
        let gyro = imu(
            self.combined_gyro,
            self.sensor_gyro,
            self.gyro_device,
            "CAL_GYRO",
            "sensor_gyro",
            &mut notes,
        );

        let [vgp, sgps] = self.gps;
        let (fixes, gps_topic, no_pos) = if !vgp.is_empty() {
            (vgp, "vehicle_gps_position", self.no_position[0])
        } else {
            (sgps, "sensor_gps", self.no_position[1])
        };
        counts.fixes_without_position = no_pos;
        if !fixes.is_empty() {
            notes.push(format!("GPS: {gps_topic}, {} fixes", fixes.len()));
        }

        Ok(SourceLog {
            file: name.to_string(),
            format: SourceFormat::Ulog,
            clock: SourceClock::BOOT_US,
            mag: MagSeries {
                topic: mag_topic,
                instance: self.instance,
                frame,
                field,
                unit: MagUnit::Gauss,
                samples: mag,
                sensor_to_body,
            },
            accel,
            gyro,
            fixes,
            params,
            notes,
            counts,
        })
    }
}

fn median_interval_s(samples: &[TimedVec3]) -> Option<f64> {
    let mut d: Vec<i64> = samples.windows(2).map(|w| w[1].t - w[0].t).collect();
    if d.is_empty() {
        return None;
    }
    let mid = d.len() / 2;
    Some(*d.select_nth_unstable(mid).1 as f64 * 1e-6)
}

/// PX4's direction cosine matrix of Euler angles (roll, pitch, yaw in
/// degrees, applied yaw-pitch-roll): body = R sensor.
fn euler_dcm(roll: f64, pitch: f64, yaw: f64) -> Mat3 {
    let (sr, cr) = roll.to_radians().sin_cos();
    let (sp, cp) = pitch.to_radians().sin_cos();
    let (sy, cy) = yaw.to_radians().sin_cos();
    let clean = |x: f64| if x.abs() < 1e-15 { 0.0 } else { x };
    [
        [cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy],
        [cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy],
        [-sp, sr * cp, cr * cp],
    ]
    .map(|r| r.map(clean))
}

/// PX4's `enum Rotation` (src/lib/conversion/rotation.h): roll, pitch, yaw
/// in degrees, by the parameter's value.
const PX4_ROTATIONS: [(f64, f64, f64); 42] = [
    (0.0, 0.0, 0.0),
    (0.0, 0.0, 45.0),
    (0.0, 0.0, 90.0),
    (0.0, 0.0, 135.0),
    (0.0, 0.0, 180.0),
    (0.0, 0.0, 225.0),
    (0.0, 0.0, 270.0),
    (0.0, 0.0, 315.0),
    (180.0, 0.0, 0.0),
    (180.0, 0.0, 45.0),
    (180.0, 0.0, 90.0),
    (180.0, 0.0, 135.0),
    (0.0, 180.0, 0.0),
    (180.0, 0.0, 225.0),
    (180.0, 0.0, 270.0),
    (180.0, 0.0, 315.0),
    (90.0, 0.0, 0.0),
    (90.0, 0.0, 45.0),
    (90.0, 0.0, 90.0),
    (90.0, 0.0, 135.0),
    (270.0, 0.0, 0.0),
    (270.0, 0.0, 45.0),
    (270.0, 0.0, 90.0),
    (270.0, 0.0, 135.0),
    (0.0, 90.0, 0.0),
    (0.0, 270.0, 0.0),
    (0.0, 180.0, 90.0),
    (0.0, 180.0, 270.0),
    (90.0, 90.0, 0.0),
    (180.0, 90.0, 0.0),
    (270.0, 90.0, 0.0),
    (90.0, 180.0, 0.0),
    (270.0, 180.0, 0.0),
    (90.0, 270.0, 0.0),
    (180.0, 270.0, 0.0),
    (270.0, 270.0, 0.0),
    (90.0, 180.0, 90.0),
    (90.0, 0.0, 270.0),
    (90.0, 68.8, 293.3),
    (0.0, 315.0, 0.0),
    (90.0, 315.0, 0.0),
    (270.0, 0.0, 180.0),
];

/// The rotation from a sensor's frame into the body frame, as PX4's sensors
/// module builds it: the sensor's `<prefix>n_ROT` where `<prefix>n_ID` is its
/// device id and the rotation is not -1 (external), else `SENS_BOARD_ROT`;
/// then the `SENS_BOARD_[XYZ]_OFF` levelling. With the words for stderr.
fn sensor_rotation(
    params: &BTreeMap<String, f64>,
    prefix: &str,
    device: Option<i64>,
) -> (Mat3, String) {
    let get = |k: &str| params.get(k).copied();
    let slot = device.and_then(|id| {
        (0..4).find(|n| get(&format!("{prefix}{n}_ID")).is_some_and(|v| v as i64 == id))
    });
    let own = slot.and_then(|n| get(&format!("{prefix}{n}_ROT")).map(|r| (n, r)));
    let (rot, what) = match own {
        Some((n, r)) if r >= 0.0 => (r, format!("{prefix}{n}_ROT = {r}")),
        _ => {
            let r = get("SENS_BOARD_ROT").unwrap_or(0.0);
            let whose = match slot {
                Some(n) => format!("{prefix}{n}_ROT = -1, internal: "),
                None if device.is_some() => {
                    format!("no {prefix}n_ID matches device {}: ", device.unwrap_or(0))
                }
                None => String::new(),
            };
            (r, format!("{whose}SENS_BOARD_ROT = {r}"))
        }
    };
    let index = rot as usize;
    let (roll, pitch, yaw) = if rot >= 0.0 && index < PX4_ROTATIONS.len() && rot.fract() == 0.0 {
        PX4_ROTATIONS[index]
    } else {
        return (
            euler_dcm(0.0, 0.0, 0.0),
            format!("{what} is not a rotation PX4 knows; no rotation applied"),
        );
    };
    let off = |k: &str| get(k).unwrap_or(0.0);
    let (xo, yo, zo) = (
        off("SENS_BOARD_X_OFF"),
        off("SENS_BOARD_Y_OFF"),
        off("SENS_BOARD_Z_OFF"),
    );
    let r = mul_mm(&euler_dcm(xo, yo, zo), &euler_dcm(roll, pitch, yaw));
    (
        r,
        format!(
            "rotation into the body frame from the log's parameters: {what} (roll {roll}, pitch {pitch}, yaw {yaw} deg), levelled by SENS_BOARD_X/Y/Z_OFF = {xo:.3}, {yo:.3}, {zo:.3} deg"
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn rotations_match_px4_swaps() {
        let v = [1.0, 2.0, 3.0];
        let r = |i: usize| {
            let (a, b, c) = PX4_ROTATIONS[i];
            mul_mv(&euler_dcm(a, b, c), v)
        };
        // From rotate_swap() in PX4's rotation.h.
        assert!(close(r(2), [-2.0, 1.0, 3.0])); // YAW_90: x = -y, y = x
        assert!(close(r(4), [-1.0, -2.0, 3.0])); // YAW_180
        assert!(close(r(8), [1.0, -2.0, -3.0])); // ROLL_180
        assert!(close(r(16), [1.0, -3.0, 2.0])); // ROLL_90: z = y, y = -z
        assert!(close(r(24), [3.0, 2.0, -1.0])); // PITCH_90: z = -x, x = z
        assert!(close(r(28), [2.0, -3.0, -1.0])); // ROLL_90_PITCH_90
        assert!(close(r(36), [3.0, -1.0, -2.0])); // ROLL_90_PITCH_180_YAW_90
    }

    #[test]
    fn sensor_rotation_picks_the_calibration_slot_by_device_id() {
        let mut p = BTreeMap::new();
        p.insert("CAL_MAG0_ID".to_string(), 11.0);
        p.insert("CAL_MAG0_ROT".to_string(), -1.0);
        p.insert("CAL_MAG1_ID".to_string(), 22.0);
        p.insert("CAL_MAG1_ROT".to_string(), 2.0);
        p.insert("SENS_BOARD_ROT".to_string(), 4.0);
        let (r, how) = sensor_rotation(&p, "CAL_MAG", Some(22));
        assert!(
            close(mul_mv(&r, [1.0, 2.0, 3.0]), [-2.0, 1.0, 3.0]),
            "{how}"
        );
        let (r, how) = sensor_rotation(&p, "CAL_MAG", Some(11));
        assert!(
            close(mul_mv(&r, [1.0, 2.0, 3.0]), [-1.0, -2.0, 3.0]),
            "{how}"
        );
        assert!(how.contains("SENS_BOARD_ROT = 4"));
    }

    #[test]
    fn not_a_ulog() {
        let err = read_ulog_from(
            "x",
            &b"t_s,mx,my,mz\n0,1,2,3\n"[..],
            &SourceOptions::default(),
        );
        assert!(
            matches!(err, Err(SourceError::WrongMagic { .. })),
            "{err:?}"
        );
        let err = read_ulog_from("x", &b""[..], &SourceOptions::default());
        assert!(matches!(err, Err(SourceError::CutHeader { .. })), "{err:?}");
    }
}
