//! PX4 ULog: the shared test log against pyulog 1.3.0's values (golden file
//! made by scripts/ulog_golden.py), and hand-written logs for the layouts,
//! rotations and damage that the test log does not have.

use std::collections::BTreeMap;

use logio::formats::ulog::{read_ulog, read_ulog_from};
use logio::formats::{MagField, MagFrame, SourceError, SourceOptions};

use crate::shared;

/// mx..mz agree with pyulog x 100 within this, uT.
const MAG_TOL_UT: f64 = 1e-6;
/// t_s agrees with the log's time within this, s.
const TIME_TOL_S: f64 = 1e-5;

/// (topic, instance) -> [(timestamp us, a, b, c)].
/// (timestamp us, three values) per record.
type Records = Vec<(i64, [f64; 3])>;

fn golden() -> BTreeMap<(String, u8), Records> {
    let text = include_str!("../golden/sample_log_small_pyulog.csv");
    let mut out: BTreeMap<_, Vec<_>> = BTreeMap::new();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let v = |i: usize| f[i].parse::<f64>().unwrap();
        out.entry((f[0].to_string(), f[1].parse().unwrap()))
            .or_default()
            .push((f[2].parse().unwrap(), [v(3), v(4), v(5)]));
    }
    out
}

#[test]
fn sample_log_agrees_with_pyulog_value_by_value() {
    let Some(path) = shared::path(shared::PX4_ULOG) else {
        return;
    };
    let gold = golden();
    let fixes = &gold[&("vehicle_gps_position".to_string(), 0)];
    for (topic, instance) in [
        ("sensor_mag", 0),
        ("sensor_mag", 1),
        ("vehicle_magnetometer", 0),
    ] {
        let options = SourceOptions {
            mag_instance: instance,
            mag_topic: Some(topic.to_string()),
            raw_field: false,
        };
        let log = read_ulog(&path, &options).unwrap();
        let rows = log.to_rows();
        let want = &gold[&(topic.to_string(), instance)];
        assert_eq!(rows.rows.len(), want.len(), "{topic} {instance}");
        let t0 = want[0].0;
        for (row, (t, v)) in rows.rows.iter().zip(want) {
            for (got, g) in row.mag_ut.iter().zip(v) {
                assert!(
                    (got - g * 100.0).abs() <= MAG_TOL_UT,
                    "{topic} {instance} t {t}: {got} vs {}",
                    g * 100.0
                );
            }
            let t_s = (t - t0) as f64 * 1e-6;
            assert!((row.t_s - t_s).abs() <= TIME_TOL_S, "{} vs {t_s}", row.t_s);
            // Each filled fix is one of the log's fixes, within 1 s of the row.
            if let Some(fix) = row.fix {
                let (ft, f) = fixes
                    .iter()
                    .find(|(_, f)| f[0] == fix.lat_deg && f[1] == fix.lon_deg)
                    .unwrap_or_else(|| panic!("fix {fix:?} is not in the log"));
                assert_eq!(fix.height_m, Some(f[2]));
                assert!(((ft - t) as f64).abs() <= 1e6, "fix {ft} row {t}");
            }
            assert!(row.accel.is_some() && row.utc_us.is_some());
        }
        assert!(rows.counts.fixes_placed > 0);
        assert_eq!(
            rows.counts.fixes_placed + rows.counts.fixes_shadowed + rows.counts.fixes_far,
            fixes.len() as u64
        );
        // v1.11: sensor_mag is corrected by the driver, in the body frame.
        assert_eq!(log.mag.field, MagField::Corrected);
        assert_eq!(log.mag.frame, MagFrame::Body);
        assert!(
            log.notes.iter().any(|n| n.contains("v1.11.2")),
            "{:?}",
            log.notes
        );
        if topic == "sensor_mag" {
            assert!(log.notes.iter().any(|n| n.contains("SDLOG_PROFILE bit 11")));
        }
    }
}

#[test]
fn sample_log_without_a_raw_field_takes_the_denser_magnetometer_by_default() {
    let Some(path) = shared::path(shared::PX4_ULOG) else {
        return;
    };
    // v1.11: neither topic is raw; sensor_mag is logged at 1 Hz (6 samples).
    let log = read_ulog(&path, &SourceOptions::default()).unwrap();
    assert_eq!(log.mag.topic, "vehicle_magnetometer");
    assert_eq!(log.mag.samples.len(), 319);
    assert!(
        log.notes
            .iter()
            .any(|n| n.contains("--mag-topic sensor_mag to use it")),
        "{:?}",
        log.notes
    );
    // Asked for by name, sensor_mag it is.
    let named = SourceOptions {
        mag_topic: Some("sensor_mag".to_string()),
        ..SourceOptions::default()
    };
    assert_eq!(read_ulog(&path, &named).unwrap().mag.samples.len(), 6);
}

#[test]
fn sample_log_cut_anywhere_reads_to_its_last_record_or_says_the_header_is_cut() {
    let Some(path) = shared::path(shared::PX4_ULOG) else {
        return;
    };
    let bytes = std::fs::read(path).unwrap();
    let full = read_ulog_from("full", &bytes[..], &SourceOptions::default())
        .unwrap()
        .mag
        .samples
        .len();
    let mut last = 0;
    for cut in [10, 100, 3_000, 60_000, 300_000, 600_000, bytes.len() - 7] {
        match read_ulog_from("cut", &bytes[..cut], &SourceOptions::default()) {
            Ok(log) => {
                assert!(log.counts.truncated, "cut at {cut}");
                let n = log.mag.samples.len();
                assert!(n >= last && n <= full);
                last = n;
            }
            Err(SourceError::CutHeader { .. } | SourceError::NoMagnetometer { .. }) => {
                assert_eq!(last, 0, "cut at {cut}");
            }
            Err(e) => panic!("cut at {cut}: {e}"),
        }
    }
    assert_eq!(last, full, "a cut just before the end keeps every sample");
}

use crate::writers::{mags, modern_log};

#[test]
fn modern_layout_raw_field_rotated_into_the_body_frame() {
    let m = mags(50);
    let (bytes, _) = modern_log(&m);
    let log = read_ulog_from("m.ulg", &bytes[..], &SourceOptions::default()).unwrap();
    assert_eq!(log.mag.field, MagField::Raw);
    assert_eq!(log.mag.frame, MagFrame::Sensor);
    assert_eq!(log.mag.samples.len(), 50);
    assert_eq!(log.mag.samples[3].v[0], f64::from(m[3].1[0]));
    assert_eq!(log.fixes.len(), 25);
    let f = log.fixes[1];
    assert_eq!(
        (f.lat_deg, f.lon_deg, f.height_m),
        (45.5, -73.5, Some(102.0))
    );
    assert_eq!(f.speed_mps, Some(3.0));
    assert!((f.course_deg.unwrap() - 270.0).abs() < 1e-5);
    // Accelerometer: board yaw 180 into the body, then the mag's yaw 90 back
    // out: a_mag = Rz(90)^T Rz(180) a = Rz(90) a = (-ay, ax, az)... for a =
    // (0.5, -0.25, -9.8) in the accel's frame: body (-0.5, 0.25, -9.8), then
    // into the mag's frame (0.25, 0.5, -9.8).
    let a = log.accel.as_ref().unwrap().samples[0].v;
    assert!(
        (a[0] - 0.25).abs() < 1e-6 && (a[1] - 0.5).abs() < 1e-6 && (a[2] + 9.8).abs() < 1e-6,
        "{a:?}"
    );
    assert!(
        !log.notes.iter().any(|n| n.contains("SDLOG_PROFILE")),
        "50 Hz is not sparse"
    );

    let raw = SourceOptions {
        raw_field: true,
        ..Default::default()
    };
    let log = read_ulog_from("m.ulg", &bytes[..], &raw).unwrap();
    assert_eq!(log.mag.frame, MagFrame::Body);
    // CAL_MAG0_ROT = 2 (yaw 90): body = (-y, x, z).
    let v = log.mag.samples[0].v;
    let s = m[0].1.map(f64::from);
    assert!(
        (v[0] + s[1]).abs() < 1e-12 && (v[1] - s[0]).abs() < 1e-12 && (v[2] - s[2]).abs() < 1e-12
    );
    let a = log.accel.as_ref().unwrap().samples[0].v;
    assert!(
        (a[0] + 0.5).abs() < 1e-6 && (a[1] - 0.25).abs() < 1e-6,
        "{a:?}"
    );
    assert!(
        log.notes.iter().any(|n| n.contains("CAL_MAG0_ROT = 2")),
        "{:?}",
        log.notes
    );
    let rows = log.to_rows();
    // The GPS clock is 3 us behind the log's at each fix.
    assert_eq!(
        rows.rows[0].utc_us,
        Some(1_700_000_000_000_000 + 2_000_000 - 3)
    );
}

#[test]
fn a_damaged_record_in_the_middle_is_skipped_and_counted() {
    let m = mags(40);
    let (mut bytes, offsets) = modern_log(&m);
    // Unregistered message id in record 10's header: the record is bad but
    // its length is sound.
    bytes[offsets[10] + 3] = 0x55;
    // Record 20's length is garbage: the reader must find the next record.
    bytes[offsets[20]] = 0xff;
    bytes[offsets[20] + 1] = 0x7f;
    let log = read_ulog_from("d.ulg", &bytes[..], &SourceOptions::default()).unwrap();
    assert_eq!(log.counts.damaged_records, 2, "{:?}", log.counts);
    assert!(!log.counts.truncated);
    assert_eq!(log.mag.samples.len(), 38);
    let times: Vec<i64> = log.mag.samples.iter().map(|s| s.t).collect();
    assert!(!times.contains(&(m[10].0 as i64)) && !times.contains(&(m[20].0 as i64)));
    assert!(times.contains(&(m[21].0 as i64)));
}

#[test]
fn cut_definitions_wrong_magic_and_no_magnetometer_are_errors() {
    let (bytes, _) = modern_log(&mags(5));
    let err = read_ulog_from("c.ulg", &bytes[..150], &SourceOptions::default());
    assert!(matches!(err, Err(SourceError::CutHeader { .. })), "{err:?}");
    let mut bad = bytes.clone();
    bad[0] = b'X';
    let err = read_ulog_from("c.ulg", &bad[..], &SourceOptions::default()).unwrap_err();
    assert!(err.to_string().contains("not a PX4 ULog file"), "{err}");
    let other = SourceOptions {
        mag_instance: 2,
        ..Default::default()
    };
    let err = read_ulog_from("c.ulg", &bytes[..], &other).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("no sensor_mag instance 2") && msg.contains("instance 0: 5 samples"),
        "{msg}"
    );
}

/// Found by the fuzz target `ulog_reader`: a fix whose `time_utc_usec` lies
/// near the end of i64 made the UTC offset overflow on the rows after it
/// (a panic in debug builds, a wrapped date in release). A UTC outside
/// 1980-2100 is no GPS time: the fixes' positions stay, and with no other
/// UTC the rows have none.
#[test]
fn a_fix_utc_near_the_end_of_i64_does_not_overflow() {
    use crate::writers::{gps_record, modern_header, sensor_record};
    for utc in [i64::MAX as u64 - 10, 1, 4_200_000_000_000_000] {
        let mut w = modern_header();
        for k in 0..6u64 {
            let t = 2_000_000 + 20_000 * k;
            w.data(0, &sensor_record(t, 77, [0.2, 0.0, 0.4]));
            if k == 0 {
                w.data(2, &gps_record(t + 3, [45.5, -73.5, 100.0], utc, 3.0, 0.0));
            }
        }
        let log = read_ulog_from("utc.ulg", &w.0[..], &SourceOptions::default()).unwrap();
        let rows = log.to_rows();
        assert_eq!(rows.rows.len(), 6, "utc {utc}");
        assert!(rows.rows.iter().all(|r| r.utc_us.is_none()), "utc {utc}");
        assert_eq!(
            rows.rows.iter().filter(|r| r.fix.is_some()).count(),
            1,
            "utc {utc}"
        );
    }
}
