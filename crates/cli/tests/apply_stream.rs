//! `apply` streams the log: its output must be the bytes `calibrate` writes
//! for the same parameters, every kept row once, in input order.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

mod common;
use common::{calibrate, magswarm, ok, s, simulate};

/// `calibrate --save-params` (with `method` and `extra`) then `apply` (with
/// `apply_extra`) on the same log: the two outputs and the two summaries.
fn calibrate_then_apply(
    dir: &Path,
    log: &Path,
    method: &[&str],
    extra: &[&str],
    apply_extra: &[&str],
) -> [PathBuf; 4] {
    let [cal, applied, sc, sa] =
        ["cal.csv", "applied.csv", "sc.json", "sa.json"].map(|f| dir.join(f));
    let params = dir.join("params.json");
    let mut args = vec!["--save-params", s(&params), "--summary", s(&sc)];
    args.extend_from_slice(method);
    args.extend_from_slice(extra);
    calibrate(log, &cal, &args);
    let mut args = vec![
        "apply",
        "--params",
        s(&params),
        "--input",
        s(log),
        "--output",
        s(&applied),
        "--summary",
        s(&sa),
    ];
    args.extend_from_slice(apply_extra);
    ok(&magswarm(&args));
    [cal, applied, sc, sa]
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The summaries agree on everything but the method's name and reason and
/// the limits a fit was judged by (apply fits nothing: null).
fn same_summary(calibrate: &Path, apply: &Path) {
    let (mut a, mut b) = (json(calibrate), json(apply));
    assert!(a["thresholds"]["fit_limits"].is_object());
    assert!(b["thresholds"]["fit_limits"].is_null());
    for v in [&mut a, &mut b] {
        let o = v.as_object_mut().unwrap();
        o.remove("method");
        o.remove("method_reason");
        o["thresholds"]
            .as_object_mut()
            .unwrap()
            .remove("fit_limits");
    }
    assert_eq!(a, b);
}

#[test]
fn apply_writes_the_bytes_calibrate_writes_on_the_rotation_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("rotation.csv");
    simulate("rotation", 3, &log, &[]);
    let [cal, applied, sc, sa] =
        calibrate_then_apply(dir.path(), &log, &["--method", "batch"], &[], &[]);
    assert_eq!(
        std::fs::read(&cal).unwrap(),
        std::fs::read(&applied).unwrap()
    );
    same_summary(&sc, &sa);

    // stdin is spooled and read twice: the same bytes again.
    let params = dir.path().join("params.json");
    let piped = Command::new(env!("CARGO_BIN_EXE_magswarm"))
        .args([
            "apply",
            "--params",
            s(&params),
            "--input",
            "-",
            "--output",
            "-",
        ])
        .stdin(std::fs::File::open(&log).unwrap())
        .stdout(Stdio::piped())
        .output()
        .unwrap();
    ok(&piped);
    assert_eq!(piped.stdout, std::fs::read(&cal).unwrap());
}

/// Issue 11: a phone log has positions only; `apply` derives speed and
/// course from the smoothed fixes as `calibrate` does, so the two write the
/// same bytes and agree on the verdict (it passes: the streaming apply
/// without the derivation failed on a 4.3 deg dip spread).
#[test]
fn apply_derives_motion_from_the_fixes_as_calibrate_does() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("phone.csv");
    ok(&magswarm(&[
        "simulate",
        "phone",
        "--seed",
        "1",
        "--output",
        s(&log),
    ]));
    let [cal, applied, sc, sa] =
        calibrate_then_apply(dir.path(), &log, &["--mag-unit", "uT"], &[], &[]);
    assert_eq!(
        std::fs::read(&cal).unwrap(),
        std::fs::read(&applied).unwrap()
    );
    same_summary(&sc, &sa);
    assert_eq!(json(&sa)["verdict"], "pass");
}

/// The first `rows` rows of the simulated route with a 20 s GPS outage
/// (position, speed and course empty), three rows of "no fix" 0, 0, and one
/// unparsable magnetometer cell.
fn route_with_gaps(dir: &Path, rows: usize) -> (PathBuf, Vec<String>) {
    let full = dir.join("route_full.csv");
    simulate("route", 2, &full, &[]);
    let text = std::fs::read_to_string(&full).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let names: Vec<&str> = header.split(',').collect();
    let col = |n: &str| names.iter().position(|h| *h == n).unwrap();
    let gps = ["lat_deg", "lon_deg", "height_m", "speed_mps", "course_deg"].map(col);
    let [lat, lon, height, mx] = ["lat_deg", "lon_deg", "height_m", "mx"].map(col);
    let mut out = vec![header];
    for (k, line) in lines.take(rows).enumerate() {
        let mut cells: Vec<String> = line.split(',').map(String::from).collect();
        if (2000..3000).contains(&k) {
            gps.iter().for_each(|&c| cells[c].clear());
        }
        if [3500, 3505, 3510].contains(&k) {
            [lat, lon, height]
                .iter()
                .for_each(|&c| cells[c] = "0".into());
        }
        if k == 4000 {
            cells[mx] = "n/a".into();
        }
        out.push(cells.join(","));
    }
    let path = dir.join("route_gaps.csv");
    std::fs::write(&path, out.join("\n") + "\n").unwrap();
    (path, out)
}

#[test]
fn rows_with_gps_gaps_and_bad_rows_keep_count_order_and_columns() {
    let dir = tempfile::tempdir().unwrap();
    const ROWS: usize = 6000;
    let (log, input) = route_with_gaps(dir.path(), ROWS);
    let (rc, ra) = (
        dir.path().join("rejects_c.csv"),
        dir.path().join("rejects_a.csv"),
    );
    let [cal, applied, sc, sa] = calibrate_then_apply(
        dir.path(),
        &log,
        &["--method", "batch", "--model", "bias"],
        &["--mag-unit", "gauss", "--skip-bad-rows", s(&rc)],
        // A bias-only fit of 2 minutes fails the heading verdict (8.7 deg,
        // as calibrate's: the summaries agree); warn keeps apply's exit 0.
        &[
            "--mag-unit",
            "gauss",
            "--skip-bad-rows",
            s(&ra),
            "--verdict",
            "warn",
        ],
    );
    // Both write the same rejected-rows file: the header and the bad row.
    let rejected = std::fs::read_to_string(&ra).unwrap();
    assert_eq!(rejected, std::fs::read_to_string(&rc).unwrap());
    assert_eq!(rejected.lines().count(), 2, "{rejected}");
    assert!(rejected.contains("n/a"), "{rejected}");
    let (cal, applied) = (
        std::fs::read_to_string(&cal).unwrap(),
        std::fs::read_to_string(&applied).unwrap(),
    );
    assert_eq!(cal, applied);
    same_summary(&sc, &sa);
    // One output row per kept input row, in order, every input cell kept.
    let out: Vec<&str> = applied.lines().collect();
    assert_eq!(out.len(), ROWS);
    let kept: Vec<&String> = input.iter().filter(|l| !l.contains("n/a")).collect();
    assert_eq!(kept.len(), out.len());
    for (k, (i, o)) in kept.iter().zip(&out).enumerate() {
        assert!(o.starts_with(i.as_str()), "row {k}: {o} does not keep {i}");
    }
    let sm = json(&sa);
    assert_eq!(sm["input"]["no_fix_zero_rows"], 3);
    assert_eq!(sm["input"]["rejected_rows"], 1);
    assert_eq!(sm["samples"], ROWS as u64 - 1);
}
