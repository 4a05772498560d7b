//! `magswarm field --input` on inputs of many parallel chunks: the output is
//! in input order and the same as for the rows given in pieces, faults far
//! into the file name their true line, and CRLF, blank lines and quotes
//! read as in a small file.

use std::process::Output;

mod common;

/// `magswarm field` on `input` as a file, the result on stdout.
fn batch(input: &[u8]) -> Output {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("points.csv");
    std::fs::write(&path, input).unwrap();
    common::magswarm(&["field", "--input", common::s(&path)])
}

fn ok_stdout(o: &Output) -> String {
    common::ok(o);
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn fails_with(o: &Output, needle: &str) {
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {e}");
    assert!(e.contains(needle), "{needle:?} not in {e:?}");
}

const HEADER: &str = "date_decimal_year,lat_deg,lon_deg,height_km\n";

/// `n` rows (megabytes for tens of thousands) spread over IGRF-14's dates
/// and the globe by Weyl sequences.
fn rows(n: usize) -> Vec<String> {
    let weyl = |k: usize, a: f64| (k as f64 * a).fract();
    (0..n)
        .map(|k| {
            format!(
                "{:.6},{:.8},{:.8},{:.6}\n",
                1900.0 + 130.0 * weyl(k, 0.618_033_988_749_895),
                180.0 * weyl(k, 0.414_213_562_373_095) - 90.0,
                360.0 * weyl(k, 0.732_050_807_568_877) - 180.0,
                10.0 * weyl(k, 0.236_067_977_499_790)
            )
        })
        .collect()
}

#[test]
fn many_chunks_keep_the_order_of_the_rows() {
    let rows = rows(40_000);
    let whole = ok_stdout(&batch(format!("{HEADER}{}", rows.concat()).as_bytes()));
    let mut pieces = String::new();
    for (k, piece) in rows.chunks(7_000).enumerate() {
        let out = ok_stdout(&batch(format!("{HEADER}{}", piece.concat()).as_bytes()));
        let body = if k == 0 {
            &out[..]
        } else {
            &out[out.find('\n').unwrap() + 1..]
        };
        pieces.push_str(body);
    }
    assert_eq!(whole.lines().count(), rows.len() + 1);
    assert_eq!(whole, pieces);
    // Each output row starts with its input row's cells.
    for (row, line) in rows.iter().zip(whole.lines().skip(1)) {
        assert!(line.starts_with(row.trim_end()), "{row} -> {line}");
    }
}

#[test]
fn a_fault_far_into_the_file_names_its_line() {
    let mut rows = rows(30_000);
    rows[25_000] = "2015.5,45,0,0,extra\n".into();
    rows[27_000] = "2015.5,95,0,0\n".into();
    rows[28_000] = "2031.0,45,0,0\n".into();
    let o = batch(format!("{HEADER}{}", rows.concat()).as_bytes());
    fails_with(
        &o,
        "points.csv: line 27002, column 2 (lat_deg): latitude 95",
    );
    // The rows before the fault were written, in order.
    let out = String::from_utf8(o.stdout).unwrap();
    assert_eq!(out.lines().count(), 1 + 27_000);

    rows[27_000] = "2015.5,45,0,0\n".into();
    let o = batch(format!("{HEADER}{}", rows.concat()).as_bytes());
    fails_with(
        &o,
        "points.csv: line 28002, column 1 (date_decimal_year): date 2031",
    );
}

#[test]
fn crlf_blank_lines_and_quotes_read_as_usual() {
    let plain = ok_stdout(&batch(
        format!("{HEADER}2015.5,45,0,0\n2020.25,-30,100,1\n").as_bytes(),
    ));
    let odd = "\r\ndate_decimal_year,lat_deg,lon_deg,height_km\r\n\r\n\"2015.5\",45,0,0\r\n  ,  \n2020.25,\"-30\",100,1";
    assert_eq!(ok_stdout(&batch(odd.as_bytes())), plain);
    fails_with(
        &batch(format!("{HEADER}2015.5,45,0,0\r\n\r\n\r\n2015.5,95,0,0\r\n").as_bytes()),
        "line 5, column 2",
    );
    fails_with(
        &batch(format!("{HEADER}\"2015.5\n\",45,0,0\n2015.5,95,0,0\n").as_bytes()),
        "line 4, column 2",
    );
}
