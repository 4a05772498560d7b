//! `magswarm field` through the built binary: one point, batch CSV (golden
//! file), and every kind of bad input exiting 2 with a message that names
//! the file, line and column.

use std::io::Write;
use std::process::{Command, Output, Stdio};

fn magswarm(args: &[&str], stdin: &[u8]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_magswarm"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The binary may exit before reading everything (bad header); ignore EPIPE.
    let _ = child.stdin.take().unwrap().write_all(stdin);
    child.wait_with_output().unwrap()
}

fn batch(stdin: &str) -> Output {
    magswarm(&["field", "--input", "-"], stdin.as_bytes())
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit 2, no panic, and each of `needles` in the message.
fn fails_with(o: &Output, needles: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {e}");
    assert!(!e.contains("panicked"), "{e}");
    for n in needles {
        assert!(e.contains(n), "{n:?} not in {e:?}");
    }
}

const HEADER: &str = "date_decimal_year,lat_deg,lon_deg,height_km\n";

#[test]
fn one_point_table_shows_montreal() {
    let o = magswarm(
        &[
            "field",
            "--lat",
            "45.5",
            "--lon",
            "-73.57",
            "--height-km",
            "0.05",
            "--date",
            "2015-05-25",
        ],
        b"",
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(out.contains("igrf14"), "{out}");
    assert!(
        out.lines()
            .any(|l| l.starts_with('F') && l.contains("54043.444 nT")),
        "{out}"
    );
}

#[test]
fn one_point_json_has_the_csv_names() {
    let o = magswarm(
        &[
            "field",
            "--lat",
            "-90",
            "--lon",
            "180",
            "--height-km",
            "1000",
            "--date",
            "2027-01-01T00:00:00Z",
            "--model",
            "wmm2025",
            "--json",
        ],
        b"",
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["model"], "wmm2025");
    // The batch CSV's columns, and the SV of H, D and I.
    let sv_hdi = ["dH_nT_per_yr", "dD_deg_per_yr", "dI_deg_per_yr"];
    for k in logio::field_table::OUTPUT_COLUMNS.into_iter().chain(sv_hdi) {
        assert!(v[k].as_f64().is_some_and(f64::is_finite), "{k}: {v}");
    }
}

#[test]
fn model_file_path_is_accepted() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../geomag/data/WMM2025.COF");
    let o = magswarm(
        &[
            "field",
            "--lat",
            "0",
            "--lon",
            "0",
            "--height-km",
            "0",
            "--date",
            "2026.5",
            "--model",
            path,
            "--json",
        ],
        b"",
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["model"], "WMM-2025");
}

#[test]
fn batch_output_matches_the_golden_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("field.csv");
    let input = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/field_golden_input.csv"
    );
    let o = magswarm(
        &["field", "--input", input, "--output", out.to_str().unwrap()],
        b"",
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let got = std::fs::read_to_string(&out).unwrap();
    let expected = include_str!("data/field_golden_output.csv");
    assert_eq!(got, expected);
}

#[test]
fn batch_streams_stdin_to_stdout_with_time_utc() {
    let o = batch("time_utc,lat_deg,lon_deg,height_km\n2015-05-25T00:00:00Z,45.5,-73.57,0.05\n2015-05-24T19:00:00-05:00,45.5,-73.57,0.05\n");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 3);
    assert!(lines[0].starts_with("time_utc,lat_deg,lon_deg,height_km,X_nT,"));
    assert_eq!(lines[1].split(',').nth(7), Some("54043.443652"));
    assert_eq!(
        lines[1].split(',').skip(4).collect::<Vec<_>>(),
        lines[2].split(',').skip(4).collect::<Vec<_>>()
    );
}

#[test]
fn latitude_91() {
    fails_with(
        &batch(&format!("{HEADER}2015.5,45,0,0\n2015.5,91,0,0\n")),
        &["<stdin>: line 3, column 2 (lat_deg)", "latitude 91"],
    );
    let o = magswarm(
        &[
            "field",
            "--lat",
            "91",
            "--lon",
            "0",
            "--height-km",
            "0",
            "--date",
            "2015",
        ],
        b"",
    );
    fails_with(&o, &["latitude 91 deg is outside -90 to 90"]);
}

#[test]
fn unparsable_number() {
    fails_with(
        &batch(&format!("{HEADER}2015.5,45,4x5,0\n")),
        &[
            "line 2, column 3 (lon_deg)",
            "cannot read \"4x5\" as a number",
        ],
    );
    fails_with(
        &magswarm(
            &[
                "field",
                "--lat",
                "abc",
                "--lon",
                "0",
                "--height-km",
                "0",
                "--date",
                "2015",
            ],
            b"",
        ),
        &["--lat"],
    );
}

#[test]
fn dates_outside_the_model() {
    fails_with(
        &batch(&format!("{HEADER}1899.5,45,0,0\n")),
        &[
            "line 2, column 1 (date_decimal_year)",
            "1899.5 is outside",
            "1900 to 2030",
        ],
    );
    fails_with(
        &batch(&format!("{HEADER}2031,45,0,0\n")),
        &["line 2, column 1", "2031 is outside"],
    );
    fails_with(
        &magswarm(
            &[
                "field",
                "--lat",
                "0",
                "--lon",
                "0",
                "--height-km",
                "0",
                "--date",
                "2024-12-31",
                "--model",
                "wmm2025",
            ],
            b"",
        ),
        &["2025 to 2030"],
    );
}

#[test]
fn nan_and_infinity() {
    fails_with(
        &batch(&format!("{HEADER}2015.5,NaN,0,0\n")),
        &["line 2, column 2 (lat_deg)", "not a finite number"],
    );
    fails_with(
        &batch(&format!("{HEADER}2015.5,0,0,inf\n")),
        &["line 2, column 4 (height_km)", "not a finite number"],
    );
    fails_with(
        &magswarm(
            &[
                "field",
                "--lat",
                "NaN",
                "--lon",
                "0",
                "--height-km",
                "0",
                "--date",
                "2015",
            ],
            b"",
        ),
        &["latitude is not a finite number"],
    );
}

#[test]
fn empty_file_and_header_only() {
    fails_with(&batch(""), &["<stdin>: the file is empty"]);
    let o = batch(HEADER);
    fails_with(&o, &["no data rows"]);
    assert!(o.stdout.is_empty(), "no output for bad input");
}

#[test]
fn missing_column_and_short_row() {
    fails_with(
        &batch("date_decimal_year,lat_deg,height_km\n2015.5,0,0\n"),
        &["line 1: missing column lon_deg"],
    );
    fails_with(
        &batch("lat_deg,lon_deg,height_km\n0,0,0\n"),
        &["missing column date_decimal_year or time_utc"],
    );
    fails_with(
        &batch(&format!("{HEADER}2015.5,45,0,0\n2015.5,45\n")),
        &["line 3, column 3 (lon_deg)", "the row has 2 fields"],
    );
}

#[test]
fn binary_garbage() {
    let mut garbage = vec![0u8, 159, 146, 150, 255, 254, 10, 200, 1, 2, 3];
    garbage.extend((0..4000u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8));
    fails_with(
        &magswarm(&["field", "--input", "-"], &garbage),
        &["<stdin>"],
    );
    let mut valid_header = HEADER.as_bytes().to_vec();
    valid_header.extend_from_slice(&garbage);
    fails_with(
        &magswarm(&["field", "--input", "-"], &valid_header),
        &["<stdin>: line 2"],
    );
}

#[test]
fn a_failed_batch_leaves_no_output_file() {
    let dir = tempfile::tempdir().unwrap();
    let (input, out) = (dir.path().join("points.csv"), dir.path().join("field.csv"));
    std::fs::write(
        &input,
        format!("{HEADER}2015.5,45,0,0\n2015.5,45,0,0,extra\n2015.5,95,0,0\n"),
    )
    .unwrap();
    let o = magswarm(
        &[
            "field",
            "--input",
            input.to_str().unwrap(),
            "--output",
            out.to_str().unwrap(),
        ],
        b"",
    );
    fails_with(&o, &["points.csv: line 4, column 2 (lat_deg)"]);
    assert!(!out.exists());
}

#[test]
fn usage_errors() {
    fails_with(&magswarm(&["field"], b""), &[]);
    fails_with(&magswarm(&["field", "--lat", "1"], b""), &[]);
    fails_with(
        &magswarm(
            &[
                "field",
                "--lat",
                "0",
                "--lon",
                "0",
                "--height-km",
                "0",
                "--date",
                "soon",
            ],
            b"",
        ),
        &["--date \"soon\""],
    );
    fails_with(
        &magswarm(
            &[
                "field",
                "--lat",
                "0",
                "--lon",
                "0",
                "--height-km",
                "0",
                "--date",
                "2015",
                "--model",
                "igrf13",
            ],
            b"",
        ),
        &["--model \"igrf13\""],
    );
    fails_with(
        &magswarm(&["field", "--input", "/nonexistent/points.csv"], b""),
        &["cannot open input /nonexistent/points.csv"],
    );
}

/// The output is opened without truncation (the old file is emptied by the
/// writing thread's first write): a longer file already there is replaced
/// whole, with nothing of its tail left, as `File::create` would.
#[test]
fn an_existing_longer_output_is_replaced_whole() {
    let dir = tempfile::tempdir().unwrap();
    let (input, out) = (dir.path().join("points.csv"), dir.path().join("field.csv"));
    let points = format!("{HEADER}2015.5,45,0,0\n2020.25,-30,120,1.5\n");
    std::fs::write(&input, &points).unwrap();
    let expected = batch(&points);
    assert!(expected.status.success(), "{}", stderr(&expected));
    std::fs::write(&out, "x".repeat(1 << 20)).unwrap();
    let args = [
        "field",
        "--input",
        input.to_str().unwrap(),
        "--output",
        out.to_str().unwrap(),
    ];
    let o = magswarm(&args, b"");
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&out).unwrap(), expected.stdout);
    // A run that fails leaves no file, the old one included.
    std::fs::write(&input, format!("{HEADER}2015.5,95,0,0\n")).unwrap();
    std::fs::write(&out, "x".repeat(1 << 20)).unwrap();
    fails_with(&magswarm(&args, b""), &["lat_deg"]);
    assert!(!out.exists());
    // A device has nothing to empty; the input itself is refused.
    std::fs::write(&input, &points).unwrap();
    let to_null = [
        "field",
        "--input",
        input.to_str().unwrap(),
        "--output",
        "/dev/null",
    ];
    let o = magswarm(&to_null, b"");
    assert!(o.status.success(), "{}", stderr(&o));
    let onto_input = [
        "field",
        "--input",
        input.to_str().unwrap(),
        "--output",
        input.to_str().unwrap(),
    ];
    fails_with(
        &magswarm(&onto_input, b""),
        &["the output is the input file"],
    );
    assert_eq!(std::fs::read_to_string(&input).unwrap(), points);
}
