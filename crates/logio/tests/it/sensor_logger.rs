//! Sensor Logger: a simulated phone drive (crates/sim) written in the
//! Android layout (a folder) and the iOS layout (a zip, gravity's sign, g
//! units, -1 for invalid speed and bearing), read back row for row.

use std::path::Path;

use logio::formats::sensor_logger::read_sensor_logger;
use logio::formats::{read_source, MagField, SourceError, SourceFormat, SourceOptions};

use crate::writers::{android, ios_zip};

fn check_rows(sim: &sim::Simulation, path: &Path, accel_tol: f64) {
    assert_eq!(
        SourceFormat::detect(path).unwrap(),
        SourceFormat::SensorLogger
    );
    let log = read_source(path, &SourceOptions::default()).unwrap();
    assert_eq!(log.mag.topic, "MagnetometerUncalibrated.csv");
    assert_eq!(log.mag.field, MagField::Raw);
    let rows = log.to_rows();
    assert_eq!(rows.rows.len(), sim.rows.len());
    let fixes = sim.rows.iter().filter(|r| r.fix.is_some()).count() as u64;
    assert_eq!(rows.counts.fixes_placed, fixes);
    assert!(
        !rows.has_speed && !rows.has_course,
        "no speed or course in either layout"
    );
    for (got, want) in rows.rows.iter().zip(&sim.rows) {
        assert!(
            (got.t_s - want.t_s).abs() < 1e-9,
            "{} vs {}",
            got.t_s,
            want.t_s
        );
        assert_eq!(got.utc_us, Some(want.unix_ms * 1000));
        for k in 0..3 {
            assert!((got.mag_ut[k] - want.mag_gauss[k] * 100.0).abs() < 1e-9);
            let a = got.accel.unwrap()[k];
            assert!(
                (a - want.accel_mps2[k]).abs() < accel_tol,
                "{a} vs {}",
                want.accel_mps2[k]
            );
        }
        match (&got.fix, &want.fix) {
            (Some(g), Some(w)) => {
                assert_eq!(
                    (g.lat_deg, g.lon_deg),
                    (w.position.lat_deg, w.position.lon_deg)
                );
                assert_eq!(g.height_m, Some(w.position.height_m));
            }
            (None, None) => {}
            _ => panic!("fix on the wrong row at t_s {}", want.t_s),
        }
    }
    // The CSV the rows make is read by the sensor-log reader as the same log.
    let mut csv = Vec::new();
    logio::formats::write_rows_csv(&rows, true, &mut csv).unwrap();
    let back = logio::SensorLog::from_source(
        logio::SensorLogSource::from_bytes("sl.csv", csv),
        &logio::ReadOptions::default(),
    )
    .unwrap();
    assert_eq!(back.len(), sim.rows.len());
    assert_eq!(back.unit, logio::MagUnit::MicroTesla);
    assert_eq!(back.fixes.len() as u64, fixes);
}

#[test]
fn android_folder_reads_back_the_simulated_phone_row_for_row() {
    let sim = sim::phone(3).unwrap();
    let dir = tempfile::tempdir().unwrap();
    android(&sim, dir.path());
    check_rows(&sim, dir.path(), 1e-12);
    let log = read_sensor_logger(dir.path(), &SourceOptions::default()).unwrap();
    assert!(
        log.notes
            .iter()
            .any(|n| n.contains("it reads the specific force, kept")),
        "{:?}",
        log.notes
    );
}

#[test]
fn ios_zip_is_flipped_to_the_specific_force_and_scaled_from_g() {
    let sim = sim::phone(4).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("export.zip");
    ios_zip(&sim, &path);
    check_rows(&sim, &path, 1e-9);
    let log = read_sensor_logger(&path, &SourceOptions::default()).unwrap();
    let notes = log.notes.join("\n");
    assert!(notes.contains("negated to the specific force"), "{notes}");
    assert!(notes.contains("in g: scaled"), "{notes}");
    assert!(notes.contains("platform: ios"), "{notes}");
}

#[test]
fn missing_magnetometer_and_bad_cells_name_the_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("Magnetometer.csv"),
        "time,x,y,z\n1000,1,2,3\n2000,1,oops,3\n",
    )
    .unwrap();
    let err = read_sensor_logger(dir.path(), &SourceOptions::default()).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("Magnetometer.csv:3") && msg.contains("column \"y\""),
        "{msg}"
    );

    let other = tempfile::tempdir().unwrap();
    std::fs::write(
        other.path().join("Location.csv"),
        "time,latitude,longitude\n",
    )
    .unwrap();
    let err = read_sensor_logger(other.path(), &SourceOptions::default()).unwrap_err();
    assert!(matches!(err, SourceError::NoMagnetometer { .. }), "{err}");
    assert!(err.to_string().contains("Location.csv"), "{err}");
}
