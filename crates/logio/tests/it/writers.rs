//! Writers of the vehicle and phone formats, for the tests, the reader bench
//! and the binary's tests (which include this file by path): a PX4 ULog
//! written record by record, a simulation (crates/sim) as a ULog, as an
//! ArduPilot DataFlash log in each of its schemas ([`dataflash`]), and as a
//! Sensor Logger export in the Android layout (a folder) and the iOS layout
//! (a zip).
#![allow(dead_code)]

use std::io::Write;
use std::path::Path;

/// Standard gravity, m/s^2.
pub const G0: f64 = 9.806_65;

/// A ULog written by hand: header, flag bits, then records.
pub struct Writer(pub Vec<u8>);

impl Writer {
    pub fn new() -> Writer {
        let mut w = Writer(b"ULog\x01\x12\x35\x01".to_vec());
        w.0.extend_from_slice(&1_000u64.to_le_bytes());
        w.record(b'B', &[0u8; 40]);
        w
    }

    pub fn record(&mut self, kind: u8, body: &[u8]) {
        self.0.extend_from_slice(&(body.len() as u16).to_le_bytes());
        self.0.push(kind);
        self.0.extend_from_slice(body);
    }

    pub fn keyed(&mut self, kind: u8, key: &str, value: &[u8]) {
        let mut b = vec![key.len() as u8];
        b.extend_from_slice(key.as_bytes());
        b.extend_from_slice(value);
        self.record(kind, &b);
    }

    pub fn param_f32(&mut self, name: &str, v: f32) {
        self.keyed(b'P', &format!("float {name}"), &v.to_le_bytes());
    }

    pub fn param_i32(&mut self, name: &str, v: i32) {
        self.keyed(b'P', &format!("int32_t {name}"), &v.to_le_bytes());
    }

    pub fn add(&mut self, multi: u8, id: u16, name: &str) {
        let mut b = vec![multi];
        b.extend_from_slice(&id.to_le_bytes());
        b.extend_from_slice(name.as_bytes());
        self.record(b'A', &b);
    }

    pub fn data(&mut self, id: u16, payload: &[u8]) {
        let mut b = id.to_le_bytes().to_vec();
        b.extend_from_slice(payload);
        self.record(b'D', &b);
    }
}

/// The definitions and parameters of a v1.14-style log: raw sensor_mag
/// (external, CAL_MAG0_ROT = 2, yaw 90: body = (-y, x, z)), sensor_accel
/// (internal, SENS_BOARD_ROT = 4, yaw 180: body = (-x, -y, z)), sensor_gps
/// (the float layout), subscribed as ids 0, 1, 2.
pub fn modern_header() -> Writer {
    let mut w = Writer::new();
    w.keyed(
        b'I',
        "uint32_t ver_sw_release",
        &0x010e_00ffu32.to_le_bytes(),
    );
    w.record(
        b'F',
        b"sensor_mag:uint64_t timestamp;uint32_t device_id;float x;float y;float z",
    );
    w.record(
        b'F',
        b"sensor_accel:uint64_t timestamp;uint32_t device_id;float x;float y;float z",
    );
    w.record(
        b'F',
        b"sensor_gps:uint64_t timestamp;double latitude_deg;double longitude_deg;double altitude_ellipsoid_m;uint64_t time_utc_usec;float vel_m_s;float cog_rad;bool vel_ned_valid;uint8_t fix_type",
    );
    w.param_i32("CAL_MAG0_ID", 77);
    w.param_i32("CAL_MAG0_ROT", 2);
    w.param_i32("CAL_ACC0_ID", 88);
    w.param_i32("CAL_ACC0_ROT", -1);
    w.param_i32("SENS_BOARD_ROT", 4);
    w.param_f32("SENS_BOARD_X_OFF", 0.0);
    w.add(0, 0, "sensor_mag");
    w.add(0, 1, "sensor_accel");
    w.add(0, 2, "sensor_gps");
    w
}

/// A sensor record (sensor_mag, sensor_accel): time, device id, x, y, z.
pub fn sensor_record(t_us: u64, device: u32, v: [f32; 3]) -> Vec<u8> {
    let mut p = t_us.to_le_bytes().to_vec();
    p.extend_from_slice(&device.to_le_bytes());
    for x in v {
        p.extend_from_slice(&x.to_le_bytes());
    }
    p
}

/// A sensor_gps record of [`modern_header`].
pub fn gps_record(
    t_us: u64,
    lat_lon_h: [f64; 3],
    utc_us: u64,
    speed: f32,
    cog_rad: f32,
) -> Vec<u8> {
    let mut g = t_us.to_le_bytes().to_vec();
    for v in lat_lon_h {
        g.extend_from_slice(&v.to_le_bytes());
    }
    g.extend_from_slice(&utc_us.to_le_bytes());
    g.extend_from_slice(&speed.to_le_bytes());
    g.extend_from_slice(&cog_rad.to_le_bytes());
    g.extend_from_slice(&[1, 3]);
    g
}

/// A v1.14-style log ([`modern_header`]) of the samples `mags` (gauss, in
/// the magnetometer's frame), sensor_accel after each, and sensor_gps after
/// every other. Returns the bytes and each magnetometer record's offset.
pub fn modern_log(mags: &[(u64, [f32; 3])]) -> (Vec<u8>, Vec<usize>) {
    let mut w = modern_header();
    let mut offsets = Vec::new();
    for (k, (t, m)) in mags.iter().enumerate() {
        offsets.push(w.0.len());
        w.data(0, &sensor_record(*t, 77, *m));
        w.data(1, &sensor_record(t + 1, 88, [0.5, -0.25, -9.8]));
        if k % 2 == 0 {
            let p = [45.5, -73.5, 100.0 + k as f64];
            let utc = 1_700_000_000_000_000u64 + t;
            w.data(
                2,
                &gps_record(t + 3, p, utc, 3.0, -std::f32::consts::FRAC_PI_2),
            );
        }
    }
    (w.0, offsets)
}

/// Boot time of a simulation's first row in [`sim_ulog`], microseconds.
pub const ULOG_BOOT_US: u64 = 61_000_000;

/// A simulation as a v1.14-style ULog ([`modern_header`]): its raw
/// magnetometer (gauss) turned into the external compass's frame and its
/// accelerometer into the board's, so that the reader's rotations into the
/// body frame give the simulation's sensor frame back; the fixes as
/// sensor_gps with their UTC.
pub fn sim_ulog(sim: &sim::Simulation) -> Vec<u8> {
    let mut w = modern_header();
    let f = |v: [f64; 3]| v.map(|x| x as f32);
    for r in &sim.rows {
        let t = ULOG_BOOT_US + (r.t_s * 1e6).round() as u64;
        let [x, y, z] = r.mag_gauss;
        w.data(0, &sensor_record(t, 77, f([y, -x, z])));
        let [ax, ay, az] = r.accel_mps2;
        w.data(1, &sensor_record(t + 1, 88, f([-ax, -ay, az])));
        if let Some(fix) = &r.fix {
            let p = fix.position;
            let cog = fix.course_deg.map_or(f32::NAN, |c| c.to_radians() as f32);
            let utc = r.unix_ms as u64 * 1000;
            let lat_lon_h = [p.lat_deg, p.lon_deg, p.height_m];
            w.data(
                2,
                &gps_record(t + 3, lat_lon_h, utc, fix.speed_mps as f32, cog),
            );
        }
    }
    w.0
}

/// `n` magnetometer samples at 50 Hz from 2 s, gauss.
pub fn mags(n: usize) -> Vec<(u64, [f32; 3])> {
    (0..n)
        .map(|i| {
            (
                2_000_000 + 20_000 * i as u64,
                [0.2 + (i % 100) as f32 * 0.001, -0.1, 0.4],
            )
        })
        .collect()
}

fn ns(unix_ms: i64) -> i64 {
    unix_ms * 1_000_000
}

/// `time,seconds_elapsed,z,y,x`, the order Sensor Logger writes.
fn sensor_csv(sim: &sim::Simulation, v: impl Fn(&sim::Row) -> [f64; 3]) -> String {
    let t0 = sim.rows[0].unix_ms;
    let mut s = String::from("time,seconds_elapsed,z,y,x\n");
    for r in &sim.rows {
        let [x, y, z] = v(r);
        s.push_str(&format!(
            "{},{},{z},{y},{x}\n",
            ns(r.unix_ms),
            (r.unix_ms - t0) as f64 / 1e3
        ));
    }
    s
}

/// The Android layout in `dir`: uncalibrated and calibrated magnetometer,
/// the accelerometer with gravity (specific force), position-only fixes.
pub fn android(sim: &sim::Simulation, dir: &Path) {
    let w = |name: &str, text: String| std::fs::write(dir.join(name), text).unwrap();
    w(
        "MagnetometerUncalibrated.csv",
        sensor_csv(sim, |r| r.mag_gauss.map(|x| x * 100.0)),
    );
    w(
        "Magnetometer.csv",
        sensor_csv(sim, |r| r.true_mag_gauss.map(|x| x * 100.0)),
    );
    w(
        "AccelerometerUncalibrated.csv",
        sensor_csv(sim, |r| r.accel_mps2),
    );
    let mut loc = String::from("time,seconds_elapsed,bearingAccuracy,speedAccuracy,verticalAccuracy,horizontalAccuracy,altitude,longitude,latitude\n");
    for r in &sim.rows {
        if let Some(f) = &r.fix {
            let p = f.position;
            loc.push_str(&format!(
                "{},0,0,0,3,5,{},{},{}\n",
                ns(r.unix_ms),
                p.height_m,
                p.lon_deg,
                p.lat_deg
            ));
        }
    }
    w("Location.csv", loc);
    w(
        "Metadata.csv",
        "version,device name,platform,appVersion\n3,Pixel,android,1.0\n".to_string(),
    );
}

/// The iOS layout as a zip at `path` (members in a folder): gravity's
/// direction and g units (Core Motion), the user acceleration apart, -1 for
/// the invalid speed and bearing.
pub fn ios_zip(sim: &sim::Simulation, path: &Path) {
    let file = std::fs::File::create(path).unwrap();
    let mut zip = zip::ZipWriter::new(file);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let mut put = |name: &str, text: String| {
        zip.start_file(format!("2015-05-25_14-00-00/{name}"), opts)
            .unwrap();
        zip.write_all(text.as_bytes()).unwrap();
    };
    put(
        "MagnetometerUncalibrated.csv",
        sensor_csv(sim, |r| r.mag_gauss.map(|x| x * 100.0)),
    );
    put(
        "Magnetometer.csv",
        sensor_csv(sim, |r| r.true_mag_gauss.map(|x| x * 100.0)),
    );
    put(
        "Gravity.csv",
        sensor_csv(sim, |r| r.accel_mps2.map(|a| -a / G0)),
    );
    put("Accelerometer.csv", sensor_csv(sim, |_| [0.0; 3]));
    let mut loc = String::from("time,seconds_elapsed,altitude,speedAccuracy,bearingAccuracy,latitude,altitudeAboveMeanSeaLevel,bearing,horizontalAccuracy,verticalAccuracy,longitude,speed\n");
    for r in &sim.rows {
        if let Some(f) = &r.fix {
            let p = f.position;
            loc.push_str(&format!(
                "{},0,{},-1,-1,{},{},-1,5,3,{},-1\n",
                ns(r.unix_ms),
                p.height_m,
                p.lat_deg,
                p.height_m - 30.0,
                p.lon_deg
            ));
        }
    }
    put("Location.csv", loc);
    put(
        "Metadata.csv",
        "platform,deviceName\nios,iPhone\n".to_string(),
    );
    zip.finish().unwrap();
}

/// An ArduPilot DataFlash writer driven by its own FMT records, and a
/// simulation written in the three MAG schemas, each compass with its own
/// offsets, scale and DIA/ODI matrix in PARM and a motor compensation in its
/// records.
pub mod dataflash {
    use std::collections::BTreeMap;

    /// A value for one column: `I` is stored as is (times, counts), `F` in
    /// natural units is scaled to the column's storage (`c C e E` x 100, `L` x
    /// 1e7, rounded for integer columns), `S` is text for `n N Z`.
    #[derive(Clone, Copy)]
    pub enum V<'a> {
        I(i64),
        F(f64),
        S(&'a str),
    }

    /// Writes FMT records and the records they define.
    pub struct Writer {
        pub out: Vec<u8>,
        /// Name -> type, format characters, column names.
        pub formats: BTreeMap<String, (u8, String, Vec<String>)>,
        pub next: u8,
        /// Byte offset of every record written, with its message name.
        pub records: Vec<(usize, String)>,
    }

    pub fn size(c: char) -> usize {
        match c {
            'b' | 'B' | 'M' => 1,
            'h' | 'H' | 'c' | 'C' => 2,
            'i' | 'I' | 'f' | 'e' | 'E' | 'L' | 'n' => 4,
            'd' | 'q' | 'Q' => 8,
            'N' => 16,
            'Z' | 'a' => 64,
            _ => panic!("format char {c}"),
        }
    }

    impl Writer {
        pub fn new() -> Writer {
            let mut w = Writer {
                out: Vec::new(),
                formats: BTreeMap::new(),
                next: 129,
                records: Vec::new(),
            };
            w.define_as(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
            w
        }

        pub fn define(&mut self, name: &str, format: &str, columns: &str) {
            let ty = self.next;
            self.next += 1;
            self.define_as(ty, name, format, columns);
        }

        pub fn define_as(&mut self, ty: u8, name: &str, format: &str, columns: &str) {
            let len = 3 + format.chars().map(size).sum::<usize>();
            let cols = columns.split(',').map(String::from).collect();
            self.formats.insert(name.into(), (ty, format.into(), cols));
            self.put(
                "FMT",
                &[
                    ("Type", V::I(ty.into())),
                    ("Length", V::I(len as i64)),
                    ("Name", V::S(name)),
                    ("Format", V::S(format)),
                    ("Columns", V::S(columns)),
                ],
            );
        }

        /// The byte offsets of the records of `name`.
        pub fn offsets(&self, name: &str) -> Vec<usize> {
            self.records
                .iter()
                .filter(|(_, n)| n == name)
                .map(|(o, _)| *o)
                .collect()
        }

        /// A record of `name` with the columns given by name (others 0; names
        /// the format lacks are left out, so one call fits every schema).
        pub fn put(&mut self, name: &str, values: &[(&str, V)]) {
            let (ty, format, cols) = self.formats[name].clone();
            self.records.push((self.out.len(), name.to_string()));
            self.out.extend([0xA3, 0x95, ty]);
            for (c, col) in format.chars().zip(&cols) {
                let v = values
                    .iter()
                    .find(|(n, _)| n == col)
                    .map_or(V::I(0), |(_, v)| *v);
                let scaled = |x: f64| match c {
                    'c' | 'C' | 'e' | 'E' => (x * 100.0).round() as i64,
                    'L' => (x * 1e7).round() as i64,
                    _ => x.round() as i64,
                };
                let (int, float) = match v {
                    V::I(x) => (x, x as f64),
                    V::F(x) => (scaled(x), x),
                    V::S(_) => (0, 0.0),
                };
                let o = &mut self.out;
                match c {
                    'b' => o.extend(i8::try_from(int).unwrap().to_le_bytes()),
                    'B' | 'M' => o.push(u8::try_from(int).unwrap()),
                    'h' | 'c' => o.extend(i16::try_from(int).unwrap().to_le_bytes()),
                    'H' | 'C' => o.extend(u16::try_from(int).unwrap().to_le_bytes()),
                    'i' | 'e' | 'L' => o.extend(i32::try_from(int).unwrap().to_le_bytes()),
                    'I' | 'E' => o.extend(u32::try_from(int).unwrap().to_le_bytes()),
                    'q' => o.extend(int.to_le_bytes()),
                    'Q' => o.extend(u64::try_from(int).unwrap().to_le_bytes()),
                    'f' => o.extend((float as f32).to_le_bytes()),
                    'd' => o.extend(float.to_le_bytes()),
                    _ => {
                        let mut b = match v {
                            V::S(s) => s.as_bytes().to_vec(),
                            _ => Vec::new(),
                        };
                        b.resize(size(c), 0);
                        o.extend(b);
                    }
                }
            }
        }
    }

    /// The three layouts (and a fourth: the newest with MagX..Z as doubles, for
    /// the raw field without the milligauss rounding).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub enum Schema {
        /// ArduCopter 3.2: `TimeMS`, `MAG` and `MAG2`, GPS `Week`/`TimeMS`/`T`.
        TimeMs,
        /// ArduCopter 3.4-4.0: `TimeUS`, `MAG`, `MAG2`, `MAG3`; GPA without `Und`.
        TimeUs,
        /// ArduPilot 4.1+: `TimeUS` and the instance field `I`; GPA with `Und`.
        Instance,
        /// As `Instance`, MagX..Z stored as `d`.
        InstanceF64,
    }

    impl Schema {
        pub fn instances(self) -> u8 {
            if self == Schema::TimeMs {
                2
            } else {
                3
            }
        }
    }

    /// The calibration ArduPilot applies to compass `k`: offsets (mG; f32 as
    /// PARM stores them), scale, DIA and ODI.
    pub struct Cal {
        pub ofs: [f64; 3],
        pub scale: f64,
        pub dia: [f64; 3],
        pub odi: [f64; 3],
    }

    pub fn f32r(x: f64) -> f64 {
        f64::from(x as f32)
    }

    pub fn cal(k: u8) -> Cal {
        let k = f64::from(k);
        Cal {
            ofs: [-123.4 + 17.0 * k, 87.6 - 9.0 * k, -45.2 + 30.5 * k].map(f32r),
            scale: f32r(1.07 - 0.05 * k),
            dia: [1.031 - 0.01 * k, 0.962 + 0.02 * k, 1.018].map(f32r),
            odi: [0.021 + 0.01 * k, -0.034, 0.012 - 0.02 * k].map(f32r),
        }
    }

    impl Cal {
        pub fn matrix(&self) -> [[f64; 3]; 3] {
            let (d, o) = (self.dia, self.odi);
            [[d[0], o[0], o[1]], [o[0], d[1], o[2]], [o[1], o[2], d[2]]]
        }

        /// ArduPilot's `correct_field`: `M (scale (raw + ofs)) + motor`.
        pub fn corrected(&self, raw: [f64; 3], motor: [f64; 3]) -> [f64; 3] {
            let s = [0, 1, 2].map(|i| (raw[i] + self.ofs[i]) * self.scale);
            let ms = magtypes::mat3::mul_mv(&self.matrix(), s);
            [0, 1, 2].map(|i| ms[i] + motor[i])
        }

        /// A bound on |M^-1|_inf / scale, from |M^-1|_inf <= 1 / (1 - |M - I|_inf):
        /// how far a rounding of the logged field moves the raw one.
        pub fn gain(&self) -> f64 {
            let m = self.matrix();
            let off: f64 = (0..3)
                .map(|i| {
                    (0..3)
                        .map(|j| (m[i][j] - f64::from(u8::from(i == j))).abs())
                        .sum::<f64>()
                })
                .fold(0.0, f64::max);
            assert!(off < 0.5);
            1.0 / (1.0 - off) / self.scale
        }
    }

    /// The raw field of compass `k` on row `i`, mG: the simulated sensor's, each
    /// compass a little apart so that a swapped instance shows.
    pub fn raw_mg(sim: &sim::Simulation, i: usize, k: u8) -> [f64; 3] {
        sim.rows[i]
            .mag_gauss
            .map(|g| g * 1000.0 + 3.0 * f64::from(k))
    }

    /// Motor compensation (mG, whole as logged): throttle-like, per record.
    pub fn motor(i: usize, k: u8) -> [i64; 3] {
        let t = i as i64 % 200;
        [t / 10 - 5 + i64::from(k), 3 - t / 40, t / 25]
    }

    /// Boot time of row 0, microseconds (the log starts before the drive).
    pub const BOOT_US: i64 = 12_345_678_000;
    /// Geoid undulation ArduPilot logs (MSL above the ellipsoid), metres.
    pub const UND_M: f64 = 32.25;
    /// GPS - UTC on 2015-05-25.
    pub const LEAP_2015_MS: i64 = 16_000;

    pub fn t_us(sim: &sim::Simulation, i: usize) -> i64 {
        BOOT_US + (sim.rows[i].t_s * 1e6).round() as i64
    }

    /// A log of `sim` in `schema`: PARM records first, as ArduPilot writes
    /// them at the start of a log, then IMU, MAG, GPS and GPA by row.
    pub fn write_log(sim: &sim::Simulation, schema: Schema) -> Writer {
        let mut w = Writer::new();
        let ms = schema == Schema::TimeMs;
        match schema {
            Schema::TimeMs => w.define("PARM", "Nf", "Name,Value"),
            Schema::TimeUs => w.define("PARM", "QNf", "TimeUS,Name,Value"),
            _ => w.define("PARM", "QNff", "TimeUS,Name,Value,Default"),
        }
        for k in 0..schema.instances() {
            let c = cal(k);
            let s = ["", "2", "3"][usize::from(k)];
            let mut p = |name: String, v: f64| {
                w.put(
                    "PARM",
                    &[
                        ("TimeUS", V::I(BOOT_US - 1_000_000)),
                        ("Name", V::S(&name)),
                        ("Value", V::F(v)),
                    ],
                );
            };
            for (a, axis) in ["X", "Y", "Z"].iter().enumerate() {
                p(format!("COMPASS_OFS{s}_{axis}"), c.ofs[a]);
                p(format!("COMPASS_DIA{s}_{axis}"), c.dia[a]);
                p(format!("COMPASS_ODI{s}_{axis}"), c.odi[a]);
            }
            p(format!("COMPASS_SCALE{s}"), c.scale);
        }
        let mag_names: Vec<&str> = match schema {
            Schema::Instance | Schema::InstanceF64 => vec!["MAG"],
            _ => ["MAG", "MAG2", "MAG3"][..usize::from(schema.instances())].to_vec(),
        };
        let (mag_format, mag_columns) = match schema {
            Schema::TimeMs => (
                "Ihhhhhhhhh",
                "TimeMS,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOfsX,MOfsY,MOfsZ",
            ),
            Schema::TimeUs => (
                "QhhhhhhhhhBI",
                "TimeUS,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOfsX,MOfsY,MOfsZ,Health,S",
            ),
            Schema::Instance => (
                "QBhhhhhhhhhBI",
                "TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,Health,S",
            ),
            Schema::InstanceF64 => (
                "QBddddhhhhhhBI",
                "TimeUS,I,MagX,MagY,MagZ,Spare,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,Health,S",
            ),
        };
        for n in &mag_names {
            w.define(n, mag_format, mag_columns);
        }
        match schema {
            Schema::TimeMs => {
                w.define(
                    "GPS",
                    "BIHBcLLeeEefI",
                    "Status,TimeMS,Week,NSats,HDop,Lat,Lng,RelAlt,Alt,Spd,GCrs,VZ,T",
                );
                w.define(
                    "IMU",
                    "IffffffIIf",
                    "TimeMS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,ErrG,ErrA,Temp",
                );
            }
            Schema::TimeUs => {
                w.define(
                    "GPS",
                    "QBIHBcLLefffB",
                    "TimeUS,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,U",
                );
                w.define("GPA", "QCCCCBIH", "TimeUS,VDop,HAcc,VAcc,SAcc,VV,SMS,Delta");
                w.define(
                    "IMU",
                    "QffffffIIfBBHH",
                    "TimeUS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz",
                );
            }
            _ => {
                w.define(
                    "GPS",
                    "QBBIHBcLLeffffB",
                    "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw,U",
                );
                w.define(
                    "GPA",
                    "QBCCCCfBIHfB",
                    "TimeUS,I,VDop,HAcc,VAcc,SAcc,YAcc,VV,SMS,Delta,Und,cn0",
                );
                w.define(
                    "IMU",
                    "QBffffffIIfBBHH",
                    "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz",
                );
            }
        }
        for (i, r) in sim.rows.iter().enumerate() {
            let time = if ms {
                ("TimeMS", V::I(t_us(sim, i) / 1000))
            } else {
                ("TimeUS", V::I(t_us(sim, i)))
            };
            let a = r.accel_mps2;
            w.put(
                "IMU",
                &[
                    time,
                    ("AccX", V::F(a[0])),
                    ("AccY", V::F(a[1])),
                    ("AccZ", V::F(a[2])),
                ],
            );
            for k in 0..schema.instances() {
                let c = cal(k);
                let mo = motor(i, k);
                let m = c.corrected(raw_mg(sim, i, k), mo.map(|x| x as f64));
                let (ofs, mo) = (c.ofs, mo.map(V::I));
                let name = mag_names[usize::from(k).min(mag_names.len() - 1)];
                w.put(
                    name,
                    &[
                        time,
                        ("I", V::I(k.into())),
                        ("MagX", V::F(m[0])),
                        ("MagY", V::F(m[1])),
                        ("MagZ", V::F(m[2])),
                        ("OfsX", V::F(ofs[0])),
                        ("OfsY", V::F(ofs[1])),
                        ("OfsZ", V::F(ofs[2])),
                        ("MOX", mo[0]),
                        ("MOY", mo[1]),
                        ("MOZ", mo[2]),
                        ("MOfsX", mo[0]),
                        ("MOfsY", mo[1]),
                        ("MOfsZ", mo[2]),
                        ("Health", V::I(1)),
                    ],
                );
            }
            if let Some(f) = &r.fix {
                let p = f.position;
                let gps_ms = r.unix_ms + LEAP_2015_MS - 315_964_800_000;
                let (wk, gms) = (V::I(gps_ms / 604_800_000), V::I(gps_ms % 604_800_000));
                // Alt is above MSL: the ellipsoidal height plus ArduPilot's Und
                // where the log has it; else the simulated height is written.
                let und = matches!(schema, Schema::Instance | Schema::InstanceF64);
                let alt = p.height_m + if und { UND_M } else { 0.0 };
                let week: [(&str, V); 3] = if ms {
                    [
                        ("TimeMS", gms),
                        ("Week", wk),
                        ("T", V::I(t_us(sim, i) / 1000)),
                    ]
                } else {
                    [time, ("GMS", gms), ("GWk", wk)]
                };
                let mut gps = vec![
                    ("Status", V::I(3)),
                    ("NSats", V::I(9)),
                    ("HDop", V::F(1.2)),
                    ("Lat", V::F(p.lat_deg)),
                    ("Lng", V::F(p.lon_deg)),
                    ("Alt", V::F(alt)),
                    ("Spd", V::F(f.speed_mps)),
                    ("GCrs", V::F(f.course_deg.unwrap_or(0.0))),
                ];
                gps.extend(week);
                w.put("GPS", &gps);
                if !ms {
                    w.put(
                        "GPA",
                        &[
                            time,
                            ("SMS", gms),
                            ("Und", V::F(if und { UND_M } else { 0.0 })),
                        ],
                    );
                }
            }
        }
        w
    }
}
