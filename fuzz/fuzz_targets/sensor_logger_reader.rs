//! Arbitrary bytes as a Sensor Logger export: as a zip archive, and split
//! into the magnetometer, location and accelerometer files of a folder. The
//! reader returns a log or an error, never panics.
#![no_main]

use libfuzzer_sys::fuzz_target;
use logio::formats::{sensor_logger::read_sensor_logger, write_rows_csv, SourceOptions};

fuzz_target!(|data: &[u8]| {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let zip = dir.path().join("export.zip");
    std::fs::write(&zip, data).expect("write");
    let _ = read_sensor_logger(&zip, &SourceOptions::default()).map(|log| log.to_rows());

    let folder = dir.path().join("export");
    std::fs::create_dir(&folder).expect("mkdir");
    let mut parts = data.splitn(3, |&b| b == 0);
    for name in ["MagnetometerUncalibrated.csv", "Location.csv", "AccelerometerUncalibrated.csv"] {
        let mut text = b"time,x,y,z,latitude,longitude,altitude,speed,bearing\n".to_vec();
        text.extend_from_slice(parts.next().unwrap_or_default());
        std::fs::write(folder.join(name), text).expect("write");
    }
    if let Ok(log) = read_sensor_logger(&folder, &SourceOptions::default()) {
        let rows = log.to_rows();
        write_rows_csv(&rows, true, &mut std::io::sink()).expect("a sink takes every row");
    }
});
