//! One test per bad-input case: the error variant and its message (file,
//! line, column).

use logio::{LogError, MagUnit, Position, ReadOptions};

use crate::{gauss, read, read_bytes};

fn err(text: &str) -> LogError {
    read(text, &gauss()).expect_err("the read must fail")
}

#[test]
fn missing_magnetometer_column_is_named() {
    let e = err("t_s,mx,my\n0,1,2\n");
    assert!(matches!(&e, LogError::MissingColumn { column, .. } if column == "mz"));
    assert_eq!(
        e.to_string(),
        "log.csv: missing required column \"mz\" (the magnetometer; a unit suffix such as mx_uT is also accepted); the header has: t_s, mx, my"
    );
}

#[test]
fn missing_time_column_is_named() {
    let e = err("mx,my,mz\n1,2,3\n");
    assert!(matches!(&e, LogError::MissingColumn { column, .. } if column == "t_s"));
    assert!(e.to_string().contains("or give a \"utc\" column"), "{e}");
}

#[test]
fn partial_accelerometer_names_the_missing_axis() {
    let e = err("t_s,mx,my,mz,ax,ay\n0,1,2,3,0,0\n");
    assert!(
        matches!(&e, LogError::MissingColumn { column, .. } if column == "az"),
        "{e}"
    );
}

#[test]
fn duplicate_magnetometer_columns_are_refused() {
    let e = err("t_s,mx,mx_uT,my,mz\n0,1,1,2,3\n");
    assert_eq!(
        e.to_string(),
        "log.csv:1: columns \"mx\" and \"mx_uT\" both give mx; keep one"
    );
}

#[test]
fn unparsable_cell_names_line_and_column() {
    let e = err("t_s,mx,my,mz\n0,1,2,3\n1,1,abc,3\n");
    assert!(matches!(&e, LogError::Unparsable { line: 3, column, .. } if column == "my"));
    assert_eq!(
        e.to_string(),
        "log.csv:3: column \"my\": cannot read \"abc\" as a number"
    );
}

#[test]
fn empty_magnetometer_cell_is_unparsable() {
    let e = err("t_s,mx,my,mz\n0,1,,3\n");
    assert!(matches!(&e, LogError::Unparsable { line: 2, column, .. } if column == "my"));
}

#[test]
fn nan_and_infinity_in_the_magnetometer_are_refused() {
    for (cell, text) in [
        ("NaN", "\"NaN\""),
        ("inf", "\"inf\""),
        ("-Infinity", "\"-Infinity\""),
    ] {
        let e = err(&format!("t_s,mx,my,mz\n0,1,2,3\n1,1,2,{cell}\n"));
        assert!(
            matches!(&e, LogError::NotFinite { line: 3, column, .. } if column == "mz"),
            "{e}"
        );
        assert_eq!(
            e.to_string(),
            format!("log.csv:3: column \"mz\": {text} is not a finite number")
        );
    }
}

#[test]
fn decreasing_time_names_the_line() {
    let e = err("t_s,mx,my,mz\n0,1,2,3\n1,1,2,3\n0.5,1,2,3\n");
    assert!(matches!(
        &e,
        LogError::TimeNotIncreasing {
            line: 4,
            previous_line: 3,
            ..
        }
    ));
    assert_eq!(
        e.to_string(),
        "log.csv:4: column \"t_s\": time 0.5 is not after 1 on line 3; rows must be in strictly increasing time (a repeated time is an error too)"
    );
}

#[test]
fn repeated_time_is_an_error() {
    let e = err("t_s,mx,my,mz\n0,1,2,3\n0,1,2,3\n");
    assert!(
        matches!(&e, LogError::TimeNotIncreasing { line: 3, .. }),
        "{e}"
    );
}

#[test]
fn latitude_outside_90_is_refused() {
    let e = err("t_s,mx,my,mz,lat_deg,lon_deg,height_m\n0,1,2,3,45,-73,0\n1,1,2,3,91.5,-73,0\n");
    assert!(matches!(&e, LogError::LatitudeOutOfRange { line: 3, .. }));
    assert_eq!(
        e.to_string(),
        "log.csv:3: column \"lat_deg\": latitude 91.5 deg is outside -90 to 90"
    );
}

#[test]
fn longitude_outside_180_is_refused() {
    let e = err("t_s,mx,my,mz,lat_deg,lon_deg,height_m\n0,1,2,3,45,-181,0\n");
    assert!(matches!(&e, LogError::LongitudeOutOfRange { line: 2, .. }));
    assert_eq!(
        e.to_string(),
        "log.csv:2: column \"lon_deg\": longitude -181 deg is outside -180 to 180"
    );
}

#[test]
fn partly_filled_gps_is_refused() {
    let e = err("t_s,mx,my,mz,lat_deg,lon_deg,height_m\n0,1,2,3,45,,10\n");
    assert_eq!(
        e.to_string(),
        "log.csv:2: column \"lon_deg\": empty while other GPS cells of the row are filled; give lat_deg, lon_deg and height_m together or leave all empty"
    );
}

#[test]
fn gps_zero_zero_is_counted_not_used() {
    let log = read(
        "t_s,mx,my,mz,lat_deg,lon_deg,height_m\n0,1,2,3,0,0,0\n1,1,2,3,45,-73,10\n2,1,2,3,0,0,5\n",
        &gauss(),
    )
    .unwrap();
    assert_eq!(log.counts.no_fix_zero_rows, 2);
    assert_eq!(log.counts.fix_rows, 1);
    assert_eq!(log.fixes.len(), 1);
    assert_eq!(log.fixes[0].row, 1);
    assert!(log.notes.iter().any(|n| n.contains("2 rows have GPS 0, 0")));
}

#[test]
fn empty_file_is_refused() {
    for text in ["", "\n", "\r\n\r\n"] {
        let e = err(text);
        assert!(matches!(e, LogError::Empty { .. }), "{text:?}: {e}");
        assert!(e.to_string().starts_with("log.csv: the file is empty"));
    }
}

#[test]
fn header_only_is_refused() {
    let e = err("t_s,mx,my,mz\n");
    assert_eq!(
        e.to_string(),
        "log.csv: the file has a header but no data rows"
    );
}

#[test]
fn one_row_is_a_valid_log() {
    let log = read("t_s,mx,my,mz\n0,0.2,0.01,0.45\n", &gauss()).unwrap();
    assert_eq!(log.len(), 1);
    assert_eq!(log.mag.get(0), [0.2, 0.01, 0.45]);
}

#[test]
fn unknown_unit_lists_the_known_ones() {
    let e: LogError = "tesla".parse::<MagUnit>().unwrap_err().into();
    assert!(matches!(e, LogError::UnknownUnit { .. }));
    assert_eq!(
        e.to_string(),
        "unknown magnetometer unit \"tesla\"; known units: gauss, mG, uT, nT"
    );
}

#[test]
fn binary_garbage_is_not_text() {
    let bytes = b"\x7fELF\x02\x01\x01\x00\x00\xff\xfe,\x00\x00\n\x01\x02";
    let e = read_bytes(bytes, &gauss()).unwrap_err();
    assert!(matches!(e, LogError::NotText { line: 1, .. }), "{e}");
    assert_eq!(
        e.to_string(),
        "log.csv:1: not UTF-8 text, and its first bytes are not those of a PX4 ULog, an ArduPilot \
         DataFlash log or a Sensor Logger zip: a log of those kinds is damaged at its start (copy \
         it again from the vehicle or phone); a CSV must be saved as UTF-8"
    );
}

#[test]
fn invalid_utf8_in_a_cell_names_it() {
    let e = read_bytes(b"t_s,mx,my,mz,section\n0,1,2,3,\xff\xfe\n", &gauss()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "log.csv:2: column \"section\": the cell is not UTF-8 text"
    );
}

#[test]
fn wrong_field_count_names_the_line() {
    let e = err("t_s,mx,my,mz\n0,1,2,3\n1,1,2\n");
    assert_eq!(
        e.to_string(),
        "log.csv:3: the row has 3 fields, the header has 4"
    );
}

#[test]
fn no_date_asks_for_start() {
    let log = read("t_s,mx,my,mz\n0,1,2,3\n", &gauss()).unwrap();
    let e = log.require_date().unwrap_err();
    assert!(matches!(e, LogError::NoDate { .. }));
    assert!(e.to_string().contains("give --start"), "{e}");
    assert!(log.unix_s(0).is_err());
}

#[test]
fn unit_that_cannot_be_inferred_asks_for_the_flag() {
    let e = read("t_s,mx,my,mz\n0,1,2,3\n1,1,2,3\n", &ReadOptions::default()).unwrap_err();
    assert!(matches!(e, LogError::UnitNotInferred { .. }));
    assert!(
        e.to_string().ends_with("give --mag-unit gauss|mG|uT|nT"),
        "{e}"
    );
}

#[test]
fn fixed_location_with_gps_fixes_is_refused() {
    let options = ReadOptions {
        fixed_location: Some(Position {
            lat_deg: 45.0,
            lon_deg: -73.0,
            height_m: 0.0,
        }),
        ..gauss()
    };
    let e = read("t_s,mx,my,mz,lat_deg,lon_deg\n0,1,2,3,45,-73\n", &options).unwrap_err();
    assert!(matches!(e, LogError::FixedLocationWithGps { .. }), "{e}");
}

#[test]
fn bad_rows_stop_the_read_without_the_flag_and_are_set_aside_with_it() {
    let text = "t_s,mx,my,mz\n0,1,2,3\n1,1,x,3\n2,1,2,NaN\n1.5,1,2,3\n3,1,2,3\n";
    assert!(read(text, &gauss()).is_err());
    let dir = tempfile::tempdir().unwrap();
    let rejects = dir.path().join("rejected.csv");
    let options = ReadOptions {
        skip_bad_rows: Some(rejects.clone()),
        ..gauss()
    };
    let log = read(text, &options).unwrap();
    assert_eq!(log.t_s, vec![0.0, 1.5, 3.0]);
    assert_eq!(log.counts.rejected_rows, 2);
    assert_eq!(log.counts.rows, 3);
    let written = std::fs::read_to_string(&rejects).unwrap();
    let lines: Vec<&str> = written.lines().collect();
    assert_eq!(lines[0], "line,column,reason,t_s,mx,my,mz");
    assert_eq!(lines.len(), 3);
    assert!(lines[1].starts_with("3,my,"), "{}", lines[1]);
    assert!(lines[1].ends_with(",1,1,x,3"), "{}", lines[1]);
    assert!(lines[2].starts_with("4,mz,"), "{}", lines[2]);
    assert!(log.notes.iter().any(|n| n.starts_with("2 rows rejected")));
}

#[test]
fn all_rows_rejected_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let options = ReadOptions {
        skip_bad_rows: Some(dir.path().join("r.csv")),
        ..gauss()
    };
    let e = read("t_s,mx,my,mz\n0,a,2,3\n", &options).unwrap_err();
    assert!(matches!(e, LogError::NoRowsKept { rejected: 1, .. }), "{e}");
}
