//! The calibrated writer: every input column kept, one row per kept input
//! row, in order; a golden file of its output.

use std::path::Path;

use logio::{CalibratedWriter, LogError, ReadOptions, SensorLog, SensorLogSource};

use crate::gauss;

/// A log with GPS gaps, a fix of 0, 0, a quoted comment, CRLF and a BOM.
const GAPPY_LOG: &str = "\u{feff}t_s,mx,my,mz,lat_deg,lon_deg,height_m,section,comment\r\n\
0.00,0.201,-0.012,0.455,45.5,-73.57,50,,start\r\n\
0.02,0.199,-0.010,0.456,,,,,\r\n\
0.04,0.198,-0.009,0.455,,,,1,\"in, tunnel\"\r\n\
0.06,0.150,0.100,0.470,0,0,0,1,\r\n\
0.08,0.140,0.110,0.471,,,,1,\r\n\
0.10,0.130,0.120,0.469,45.5001,-73.5699,51,,\"said \"\"ok\"\"\"\r\n";

fn write_through(log: &SensorLog, out: &Path) -> u64 {
    let mut w =
        CalibratedWriter::create(&log.source, out, &["mx_cal", "err", "heading_deg"]).unwrap();
    for row in 0..log.len() {
        let m = log.mag.get(row);
        let norm = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
        let heading = if row == 3 {
            f64::NAN
        } else {
            (row as f64) * 10.0
        };
        w.write_row(row, &[m[0] * 2.0, norm - 0.5, heading])
            .unwrap();
    }
    w.finish().unwrap()
}

#[test]
fn rows_and_order_survive_gps_gaps_and_match_the_golden_file() {
    let source = SensorLogSource::from_bytes("gappy.csv", GAPPY_LOG.into());
    let log = SensorLog::from_source(source, &gauss()).unwrap();
    assert_eq!(log.len(), 6);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    assert_eq!(write_through(&log, &out), 6);
    let written = std::fs::read_to_string(&out).unwrap();

    let golden_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/calibrated.csv");
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::write(&golden_path, &written).unwrap();
    }
    let golden = std::fs::read_to_string(&golden_path).unwrap();
    assert_eq!(
        written, golden,
        "set UPDATE_GOLDEN=1 to regenerate after a deliberate change"
    );

    // Independently of the golden file: read the output back with the log reader.
    let back = SensorLog::from_source(
        SensorLogSource::from_bytes("out.csv", written.into()),
        &gauss(),
    )
    .unwrap();
    assert_eq!(back.t_s, log.t_s);
    assert_eq!(back.mag.to_vec(), log.mag.to_vec());
    assert_eq!(back.headers[..9], log.headers[..]);
    assert_eq!(back.headers[9..], ["mx_cal", "err", "heading_deg"]);
    assert_eq!(back.counts.no_fix_zero_rows, 1);
}

#[test]
fn rejected_rows_are_left_out_and_the_rest_kept_in_order() {
    let text = "t_s,mx,my,mz,id\n0,1,2,3,a\n1,1,bad,3,b\n2,1,2,3,c\n2,1,2,3,d\n3,1,2,3,e\n";
    let dir = tempfile::tempdir().unwrap();
    let options = ReadOptions {
        skip_bad_rows: Some(dir.path().join("rej.csv")),
        ..gauss()
    };
    let log = SensorLog::from_source(SensorLogSource::from_bytes("in.csv", text.into()), &options)
        .unwrap();
    assert_eq!(log.counts.rejected_rows, 2);
    let out = dir.path().join("out.csv");
    let mut w = CalibratedWriter::create(&log.source, &out, &["k"]).unwrap();
    for row in 0..log.len() {
        w.write_row(row, &[row as f64]).unwrap();
    }
    assert_eq!(w.finish().unwrap(), 3);
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        "t_s,mx,my,mz,id,k\n0,1,2,3,a,0\n2,1,2,3,c,1\n3,1,2,3,e,2\n"
    );
}

#[test]
fn many_rows_with_gaps_keep_count_and_order() {
    let mut text = String::from("t_s,mx,my,mz,lat_deg,lon_deg,height_m,row\n");
    for i in 0..3000 {
        let fix = if i % 97 == 0 {
            format!("45.{i:04},-73,10")
        } else {
            ",,".into()
        };
        text.push_str(&format!(
            "{},{},0.1,0.4,{fix},{i}\n",
            i as f64 * 0.02,
            0.2 + i as f64 * 1e-6
        ));
    }
    let log = SensorLog::from_source(
        SensorLogSource::from_bytes("big.csv", text.into()),
        &gauss(),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    let mut w = CalibratedWriter::create(&log.source, &out, &["echo"]).unwrap();
    for row in 0..log.len() {
        w.write_row(row, &[row as f64]).unwrap();
    }
    w.finish().unwrap();
    let mut reader = csv::Reader::from_path(&out).unwrap();
    let mut n = 0;
    for (i, rec) in reader.records().enumerate() {
        let rec = rec.unwrap();
        assert_eq!(rec[7].parse::<usize>().unwrap(), i);
        assert_eq!(rec[8].parse::<usize>().unwrap(), i);
        n += 1;
    }
    assert_eq!(n, 3000);
}

#[test]
fn misuse_is_reported() {
    let log = SensorLog::from_source(
        SensorLogSource::from_bytes("in.csv", b"t_s,mx,my,mz\n0,1,2,3\n1,1,2,3\n".to_vec()),
        &gauss(),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.csv");
    let mut w = CalibratedWriter::create(&log.source, &out, &["a"]).unwrap();
    assert!(matches!(
        w.write_row(1, &[0.0]),
        Err(LogError::WriterMisuse { .. })
    ));
    assert!(matches!(
        w.write_row(0, &[0.0, 1.0]),
        Err(LogError::WriterMisuse { .. })
    ));
    w.write_row(0, &[0.0]).unwrap();
    let e = w.finish().unwrap_err();
    assert_eq!(e.to_string(), "calibrated writer: 1 of 2 rows written");
}

#[test]
fn an_existing_output_column_is_refused() {
    let log = SensorLog::from_source(
        SensorLogSource::from_bytes("in.csv", b"t_s,mx,my,mz,err\n0,1,2,3,0\n".to_vec()),
        &gauss(),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let e = CalibratedWriter::create(&log.source, &dir.path().join("o.csv"), &["err"])
        .err()
        .unwrap();
    assert_eq!(
        e.to_string(),
        "in.csv:1: the input already has a column \"err\"; rename or drop it before writing calibrated columns"
    );
}

#[test]
fn a_file_that_shrinks_between_passes_is_detected() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.csv");
    std::fs::write(&input, "t_s,mx,my,mz\n0,1,2,3\n1,1,2,3\n").unwrap();
    let log = SensorLog::read(&input, &gauss()).unwrap();
    std::fs::write(&input, "t_s,mx,my,mz\n0,1,2,3\n").unwrap();
    let mut w = CalibratedWriter::create(&log.source, &dir.path().join("o.csv"), &["a"]).unwrap();
    w.write_row(0, &[1.0]).unwrap();
    let e = w.write_row(1, &[1.0]).unwrap_err();
    assert!(matches!(e, LogError::InputChanged { .. }), "{e}");
}

#[test]
fn writing_over_the_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.csv");
    std::fs::write(&input, "t_s,mx,my,mz\n0,1,2,3\n").unwrap();
    let log = SensorLog::read(&input, &gauss()).unwrap();
    let same = dir.path().join(".").join("in.csv");
    let e = CalibratedWriter::create(&log.source, &same, &["a"])
        .err()
        .unwrap();
    assert!(matches!(e, LogError::OutputIsInput { .. }), "{e}");
    assert_eq!(
        std::fs::read_to_string(&input).unwrap(),
        "t_s,mx,my,mz\n0,1,2,3\n"
    );
}
