//! ArduPilot DataFlash: a simulated drive (crates/sim) written by a small
//! DataFlash writer in the three MAG schemas (`TimeMS` with `MAG2`, `TimeUS`
//! with `MAG2`/`MAG3`, `TimeUS` with the instance field `I`), each compass
//! with its own offsets, scale and DIA/ODI matrix in PARM and a motor
//! compensation in its records; read back value for value, the raw field
//! recovered, damaged and cut files.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use logio::formats::dataflash::{gps_to_unix_us, read_dataflash_from};
use logio::formats::{read_source, MagField, SourceError, SourceFormat, SourceLog, SourceOptions};

/// A value for one column: `I` is stored as is (times, counts), `F` in
/// natural units is scaled to the column's storage (`c C e E` x 100, `L` x
/// 1e7, rounded for integer columns), `S` is text for `n N Z`.
#[derive(Clone, Copy)]
enum V<'a> {
    I(i64),
    F(f64),
    S(&'a str),
}

/// Writes FMT records and the records they define.
struct Writer {
    out: Vec<u8>,
    /// Name -> type, format characters, column names.
    formats: BTreeMap<String, (u8, String, Vec<String>)>,
    next: u8,
    /// Byte offset of every record written, with its message name.
    records: Vec<(usize, String)>,
}

fn size(c: char) -> usize {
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
    fn new() -> Writer {
        let mut w = Writer {
            out: Vec::new(),
            formats: BTreeMap::new(),
            next: 129,
            records: Vec::new(),
        };
        w.define_as(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
        w
    }

    fn define(&mut self, name: &str, format: &str, columns: &str) {
        let ty = self.next;
        self.next += 1;
        self.define_as(ty, name, format, columns);
    }

    fn define_as(&mut self, ty: u8, name: &str, format: &str, columns: &str) {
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
    fn offsets(&self, name: &str) -> Vec<usize> {
        self.records
            .iter()
            .filter(|(_, n)| n == name)
            .map(|(o, _)| *o)
            .collect()
    }

    /// A record of `name` with the columns given by name (others 0; names
    /// the format lacks are left out, so one call fits every schema).
    fn put(&mut self, name: &str, values: &[(&str, V)]) {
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
enum Schema {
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
    fn instances(self) -> u8 {
        if self == Schema::TimeMs {
            2
        } else {
            3
        }
    }
}

/// The calibration ArduPilot applies to compass `k`: offsets (mG; f32 as
/// PARM stores them), scale, DIA and ODI.
struct Cal {
    ofs: [f64; 3],
    scale: f64,
    dia: [f64; 3],
    odi: [f64; 3],
}

fn f32r(x: f64) -> f64 {
    f64::from(x as f32)
}

fn cal(k: u8) -> Cal {
    let k = f64::from(k);
    Cal {
        ofs: [-123.4 + 17.0 * k, 87.6 - 9.0 * k, -45.2 + 30.5 * k].map(f32r),
        scale: f32r(1.07 - 0.05 * k),
        dia: [1.031 - 0.01 * k, 0.962 + 0.02 * k, 1.018].map(f32r),
        odi: [0.021 + 0.01 * k, -0.034, 0.012 - 0.02 * k].map(f32r),
    }
}

impl Cal {
    fn matrix(&self) -> [[f64; 3]; 3] {
        let (d, o) = (self.dia, self.odi);
        [[d[0], o[0], o[1]], [o[0], d[1], o[2]], [o[1], o[2], d[2]]]
    }

    /// ArduPilot's `correct_field`: `M (scale (raw + ofs)) + motor`.
    fn corrected(&self, raw: [f64; 3], motor: [f64; 3]) -> [f64; 3] {
        let s = [0, 1, 2].map(|i| (raw[i] + self.ofs[i]) * self.scale);
        let m = self.matrix();
        [0, 1, 2].map(|i| m[i][0] * s[0] + m[i][1] * s[1] + m[i][2] * s[2] + motor[i])
    }

    /// A bound on |M^-1|_inf / scale, from |M^-1|_inf <= 1 / (1 - |M - I|_inf):
    /// how far a rounding of the logged field moves the raw one.
    fn gain(&self) -> f64 {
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
fn raw_mg(sim: &sim::Simulation, i: usize, k: u8) -> [f64; 3] {
    sim.rows[i]
        .mag_gauss
        .map(|g| g * 1000.0 + 3.0 * f64::from(k))
}

/// Motor compensation (mG, whole as logged): throttle-like, per record.
fn motor(i: usize, k: u8) -> [i64; 3] {
    let t = i as i64 % 200;
    [t / 10 - 5 + i64::from(k), 3 - t / 40, t / 25]
}

/// Boot time of row 0, microseconds (the log starts before the drive).
const BOOT_US: i64 = 12_345_678_000;
/// Geoid undulation ArduPilot logs (MSL above the ellipsoid), metres.
const UND_M: f64 = 32.25;
/// GPS - UTC on 2015-05-25.
const LEAP_2015_MS: i64 = 16_000;

fn t_us(sim: &sim::Simulation, i: usize) -> i64 {
    BOOT_US + (sim.rows[i].t_s * 1e6).round() as i64
}

fn sim_route() -> &'static sim::Simulation {
    static SIM: OnceLock<sim::Simulation> = OnceLock::new();
    SIM.get_or_init(|| {
        let mut s = sim::route(7).unwrap();
        // Three minutes are plenty for a reader.
        s.rows.truncate(9_000);
        s
    })
}

/// A log of `sim` in `schema`: PARM records first, as ArduPilot writes
/// them at the start of a log, then IMU, MAG, GPS and GPA by row.
fn write_log(sim: &sim::Simulation, schema: Schema) -> Writer {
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

fn opts(instance: u8, raw: bool) -> SourceOptions {
    SourceOptions {
        mag_instance: instance,
        raw_field: raw,
        ..SourceOptions::default()
    }
}

fn read(bytes: &[u8], o: &SourceOptions) -> Result<SourceLog, SourceError> {
    read_dataflash_from("sim.bin", bytes, o)
}

/// The logged MagX..Z of compass `k`, mG, as the writer stored them.
fn logged(sim: &sim::Simulation, i: usize, k: u8, schema: Schema) -> [f64; 3] {
    let c = cal(k);
    let m = c.corrected(raw_mg(sim, i, k), motor(i, k).map(|x| x as f64));
    if schema == Schema::InstanceF64 {
        m
    } else {
        m.map(f64::round)
    }
}

const SCHEMAS: [Schema; 4] = [
    Schema::TimeMs,
    Schema::TimeUs,
    Schema::Instance,
    Schema::InstanceF64,
];

#[test]
fn each_schema_reads_back_value_for_value() {
    let sim = sim_route();
    for schema in SCHEMAS {
        let w = write_log(sim, schema);
        for k in 0..schema.instances() {
            let log = read(&w.out, &opts(k, false)).unwrap();
            assert_eq!(log.format, SourceFormat::DataFlash);
            assert_eq!(log.mag.field, MagField::Corrected);
            assert_eq!(log.mag.samples.len(), sim.rows.len(), "{schema:?} {k}");
            assert_eq!(log.counts.damaged_records, 0);
            assert!(!log.counts.truncated);
            let rows = log.to_rows();
            assert_eq!(rows.rows.len(), sim.rows.len());
            for (i, row) in rows.rows.iter().enumerate() {
                let want = logged(sim, i, k, schema).map(|x| x * 0.1);
                for (got, want) in row.mag_ut.iter().zip(want) {
                    assert!(
                        (got - want).abs() < 1e-6,
                        "{schema:?} instance {k} row {i}: {got} vs {want}"
                    );
                }
                // t_s: the log's time from the first sample.
                let dt = (t_us(sim, i) - t_us(sim, 0)) as f64 * 1e-6;
                assert!(
                    (row.t_s - dt).abs() < 10e-6,
                    "{schema:?} row {i}: {} vs {dt}",
                    row.t_s
                );
                let acc = row.accel.unwrap();
                for (got, want) in acc.iter().zip(sim.rows[i].accel_mps2) {
                    assert!((got - f64::from(want as f32)).abs() < 1e-12);
                }
            }
            // Every fix on the row of its own record, position as logged.
            let fixes: Vec<(usize, &sim::Fix)> = sim
                .rows
                .iter()
                .enumerate()
                .filter_map(|(i, r)| r.fix.as_ref().map(|f| (i, f)))
                .collect();
            assert_eq!(rows.counts.fixes_placed as usize, fixes.len());
            for (i, f) in fixes {
                let got = rows.rows[i].fix.unwrap();
                assert!((got.lat_deg - f.position.lat_deg).abs() < 0.6e-7);
                assert!((got.lon_deg - f.position.lon_deg).abs() < 0.6e-7);
                // TimeMS and TimeUS-without-Und logs hold MSL only (here the
                // simulated height was written as Alt).
                assert!((got.height_m.unwrap() - f.position.height_m).abs() < 0.0051);
                assert!((got.speed_mps.unwrap() - f.speed_mps).abs() < 0.006);
                assert_eq!(got.utc_us, Some(sim.rows[i].unix_ms * 1000));
            }
            // UTC of the first row from the fixes.
            assert_eq!(rows.utc0_us, Some(sim.rows[0].unix_ms * 1000));
            let ms = schema == Schema::TimeMs;
            assert!(log
                .notes
                .iter()
                .any(|n| n.contains(if ms { "TimeMS" } else { "TimeUS" })));
            let und = matches!(schema, Schema::Instance | Schema::InstanceF64);
            assert!(
                log.notes.iter().any(|n| n.contains(if und {
                    "Alt - GPA.Und"
                } else {
                    "mean sea level"
                })),
                "{:?}",
                log.notes
            );
        }
    }
}

#[test]
fn raw_field_undoes_the_logged_calibration() {
    let sim = sim_route();
    for schema in SCHEMAS {
        let w = write_log(sim, schema);
        for k in 0..schema.instances() {
            let log = read(&w.out, &opts(k, true)).unwrap();
            assert_eq!(log.mag.field, MagField::Raw, "{:?}", log.notes);
            // Doubles: exact to 1e-6 uT. Whole milligauss: within the
            // rounding carried through M^-1 / scale.
            let tol_ut = if schema == Schema::InstanceF64 {
                1e-6
            } else {
                0.05 * cal(k).gain() + 1e-9
            };
            let mut worst = 0.0f64;
            for (i, s) in log.mag.samples.iter().enumerate() {
                let want = raw_mg(sim, i, k);
                for (got, want) in s.v.iter().zip(want) {
                    worst = worst.max((got * 0.1 - want * 0.1).abs());
                }
            }
            assert!(
                worst < tol_ut,
                "{schema:?} instance {k}: worst {worst} uT, tolerance {tol_ut}"
            );
        }
    }
}

#[test]
fn read_source_recognises_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("00000001.BIN");
    std::fs::write(&path, write_log(sim_route(), Schema::Instance).out).unwrap();
    let log = read_source(&path, &opts(2, false)).unwrap();
    assert_eq!(log.mag.instance, 2);
    assert_eq!(
        log.counts.other_instance_samples as usize,
        2 * sim_route().rows.len()
    );
    assert!(log.params.contains_key("COMPASS_OFS3_X"));
}

#[test]
fn damaged_records_are_skipped_and_counted() {
    let sim = sim_route();
    let w = write_log(sim, Schema::Instance);
    let mags = w.offsets("MAG");
    let mut bytes = w.out.clone();
    // Instance 0's records are every third MAG record.
    let (a, b) = (mags[3 * 1000], mags[3 * 5000]);
    bytes[a] = 0x00; // a bad head
    bytes[b + 2] = 250; // a type without FMT
    let log = read(&bytes, &opts(0, false)).unwrap();
    assert_eq!(log.counts.damaged_records, 2);
    assert!(!log.counts.truncated);
    assert_eq!(log.mag.samples.len(), sim.rows.len() - 2);
    assert!(log.notes.iter().any(|n| n.contains("2 damaged records")));
    // The others are untouched.
    let t0 = t_us(sim, 0);
    let mut i = 0;
    for s in &log.mag.samples {
        while t_us(sim, i) != s.t {
            i += 1;
        }
        assert_eq!(s.v, logged(sim, i, 0, Schema::Instance));
        assert!(i != 1000 && i != 5000);
    }
    assert!(log.mag.samples[0].t == t0);
    // A stretch of noise in the middle: one damaged stretch.
    let mut noisy = w.out.clone();
    let at = mags[3 * 2000] + 5;
    for (j, x) in noisy[at..at + 700].iter_mut().enumerate() {
        *x = (j * 37 % 251) as u8;
    }
    let log = read(&noisy, &opts(0, false)).unwrap();
    assert!(log.counts.damaged_records >= 1);
    assert!(log.mag.samples.len() >= sim.rows.len() - 10);
}

#[test]
fn a_cut_log_is_read_to_its_last_complete_record() {
    let sim = sim_route();
    let w = write_log(sim, Schema::TimeUs);
    let mags = w.offsets("MAG");
    // Cut inside instance 0's record (named MAG) of row 4000.
    let cut = mags[4000] + 7;
    let log = read(&w.out[..cut], &opts(0, false)).unwrap();
    assert!(log.counts.truncated);
    assert_eq!(log.mag.samples.len(), 4000);
    assert!(log
        .notes
        .iter()
        .any(|n| n.starts_with("warning: the log is cut short")));
}

#[test]
fn bad_files_name_what_is_missing() {
    let sim = sim_route();
    let w = write_log(sim, Schema::TimeMs);
    // Cut inside the FMT records.
    let e = read(&w.out[..200], &opts(0, false)).unwrap_err();
    assert!(matches!(e, SourceError::CutHeader { .. }), "{e}");
    assert!(e.to_string().contains("FMT"), "{e}");
    // Not a DataFlash log.
    let e = read(b"\xA3\x95\x81 nope", &opts(0, false)).unwrap_err();
    assert!(matches!(e, SourceError::WrongMagic { .. }), "{e}");
    let e = read(b"", &opts(0, false)).unwrap_err();
    assert!(e.to_string().contains("empty"), "{e}");
    // An instance the log does not have.
    let e = read(&w.out, &opts(2, false)).unwrap_err();
    assert!(matches!(e, SourceError::NoMagnetometer { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("MAG2 (instance 1") && msg.contains("--mag-instance"),
        "{msg}"
    );
    // No MAG at all.
    let mut w = Writer::new();
    w.define("PARM", "QNf", "TimeUS,Name,Value");
    w.put(
        "PARM",
        &[
            ("TimeUS", V::I(1)),
            ("Name", V::S("COMPASS_OFS_X")),
            ("Value", V::F(1.0)),
        ],
    );
    let e = read(&w.out, &opts(0, false)).unwrap_err();
    assert!(e.to_string().contains("no FMT definition of MAG"), "{e}");
}

#[test]
fn raw_field_needs_the_compass_parameters() {
    let sim = sim_route();
    let w = write_log(sim, Schema::Instance);
    // Drop every PARM record.
    let mut bytes = Vec::new();
    let mut ends: Vec<usize> = w.records.iter().map(|(o, _)| *o).skip(1).collect();
    ends.push(w.out.len());
    for ((o, n), end) in w.records.iter().zip(ends) {
        if n != "PARM" {
            bytes.extend_from_slice(&w.out[*o..end]);
        }
    }
    let log = read(&bytes, &opts(0, true)).unwrap();
    assert_eq!(log.mag.field, MagField::Corrected);
    assert!(
        log.notes.iter().any(|n| n.contains("no COMPASS_OFS_X/Y/Z")),
        "{:?}",
        log.notes
    );
}

#[test]
fn leap_seconds_follow_the_table() {
    // 2015-05-25T14:00:00Z, GPS - UTC = 16 s; 2025-01-01, 18 s.
    let gps = |unix_s: i64, leap: i64| {
        let g = unix_s + leap - 315_964_800;
        gps_to_unix_us(g / 604_800, g % 604_800 * 1000)
    };
    assert_eq!(gps(1_432_562_400, 16), 1_432_562_400_000_000);
    assert_eq!(gps(1_735_689_600, 18), 1_735_689_600_000_000);
}

/// A small log of each schema, for the arbitrary-damage property.
fn small_logs() -> &'static [Vec<u8>] {
    static LOGS: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    LOGS.get_or_init(|| {
        let mut sim = sim_route().clone();
        sim.rows.truncate(120);
        SCHEMAS.iter().map(|&s| write_log(&sim, s).out).collect()
    })
}

proptest::proptest! {
    /// Arbitrary damage (bytes overwritten, the file cut anywhere): a log
    /// or an error, never a panic; what is read is never more than what was
    /// written, and a cut alone keeps a prefix of the samples.
    #[test]
    fn arbitrary_damage_never_panics(
        schema in 0usize..4,
        hits in proptest::collection::vec((0usize..1 << 20, proptest::num::u8::ANY), 0..12),
        cut in 0usize..1 << 20,
        raw in proptest::bool::ANY,
    ) {
        let clean = &small_logs()[schema];
        let whole = read(clean, &opts(0, raw)).unwrap();
        let mut bytes = clean.clone();
        for (at, b) in &hits {
            let n = bytes.len();
            bytes[at % n] = *b;
        }
        let cut = cut % (bytes.len() + 1);
        if let Ok(log) = read(&bytes[..cut], &opts(0, raw)) {
            let rows = log.to_rows();
            proptest::prop_assert!(rows.rows.len() <= whole.mag.samples.len() + 3 * hits.len());
            if hits.is_empty() {
                proptest::prop_assert!(whole.mag.samples.starts_with(&log.mag.samples));
            }
        }
    }
}
