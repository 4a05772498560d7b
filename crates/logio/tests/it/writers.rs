//! Writers of the vehicle and phone formats, for the tests and the reader
//! bench (which includes this file by path): a PX4 ULog written record by
//! record, and a simulated phone drive (crates/sim) as a Sensor Logger export
//! in the Android layout (a folder) and the iOS layout (a zip).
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

/// A v1.14-style log: raw sensor_mag (external, CAL_MAG0_ROT = 2, yaw 90),
/// sensor_accel (internal, SENS_BOARD_ROT = 4, yaw 180) after each, and
/// sensor_gps (the float layout) after every other. Returns the bytes and
/// each magnetometer record's offset.
pub fn modern_log(mags: &[(u64, [f32; 3])]) -> (Vec<u8>, Vec<usize>) {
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
    let mut offsets = Vec::new();
    for (k, (t, m)) in mags.iter().enumerate() {
        let mut p = t.to_le_bytes().to_vec();
        p.extend_from_slice(&77u32.to_le_bytes());
        for v in m {
            p.extend_from_slice(&v.to_le_bytes());
        }
        offsets.push(w.0.len());
        w.data(0, &p);
        let mut a = (t + 1).to_le_bytes().to_vec();
        a.extend_from_slice(&88u32.to_le_bytes());
        for v in [0.5f32, -0.25, -9.8] {
            a.extend_from_slice(&v.to_le_bytes());
        }
        w.data(1, &a);
        if k % 2 == 0 {
            let mut g = (t + 3).to_le_bytes().to_vec();
            for v in [45.5f64, -73.5, 100.0 + k as f64] {
                g.extend_from_slice(&v.to_le_bytes());
            }
            g.extend_from_slice(&(1_700_000_000_000_000u64 + t).to_le_bytes());
            g.extend_from_slice(&3.0f32.to_le_bytes());
            g.extend_from_slice(&(-std::f32::consts::FRAC_PI_2).to_le_bytes());
            g.extend_from_slice(&[1, 3]);
            w.data(2, &g);
        }
    }
    (w.0, offsets)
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
