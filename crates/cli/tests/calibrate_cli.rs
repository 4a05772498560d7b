//! End-to-end tests of `simulate`, `calibrate`, `apply` and `demo` through the binary.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{answered, calibrate, magswarm, ok, s, simulate};

fn rotation_log(dir: &Path) -> PathBuf {
    let log = dir.join("rotation.csv");
    simulate(
        "rotation",
        3,
        &log,
        &["--truth", s(&dir.join("truth.json"))],
    );
    log
}

/// Reads a CSV into its header and rows of cells.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| rec.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn simulate_is_deterministic_for_a_seed() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
    simulate("rotation", 7, &a, &[]);
    simulate("rotation", 7, &b, &[]);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn simulate_phone_writes_microtesla_position_only_fixes_and_the_mount() {
    let dir = tempfile::tempdir().unwrap();
    let (log, truth) = (dir.path().join("phone.csv"), dir.path().join("truth.json"));
    simulate("phone", 2, &log, &["--truth", s(&truth)]);
    let (header, rows) = read_csv(&log);
    assert_eq!(header, sim::PHONE_COLUMNS);
    assert_eq!(rows.len(), sim::phone(2).unwrap().rows.len());
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(&truth).unwrap()).unwrap();
    assert_eq!(
        (t["test"].as_str(), t["unit"].as_str()),
        (Some("phone"), Some("uT"))
    );
    assert!(t["mount"]["sensor_to_vehicle"].is_array());
}

/// The simulated route's sensor columns driven `laps` times, its times
/// continued (no `utc`: give `--start`).
fn route_laps(dir: &Path, laps: usize) -> PathBuf {
    let full = dir.join("route_full.csv");
    ok(&magswarm(&["simulate", "route", "--output", s(&full)]));
    let (header, rows) = read_csv(&full);
    // t_s to course_deg: the sensor columns after utc, before section and the truth.
    let names = &sim::COLUMNS[1..13];
    assert_eq!((names[0], names[11]), ("t_s", "course_deg"));
    let cols: Vec<usize> = names.iter().map(|n| column(&header, n)).collect();
    let lap_s: f64 = rows.last().unwrap()[cols[0]].parse::<f64>().unwrap() + 0.02;
    let mut text = names.join(",") + "\n";
    for lap in 0..laps {
        for row in &rows {
            let t: f64 = row[cols[0]].parse().unwrap();
            text += &format!("{:.2}", t + lap as f64 * lap_s);
            for &c in &cols[1..] {
                text += ",";
                text += &row[c];
            }
            text += "\n";
        }
    }
    let path = dir.join("route_laps.csv");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn defaults_on_a_log_above_the_fit_subset_size_are_thread_count_independent() {
    let dir = tempfile::tempdir().unwrap();
    let log = route_laps(dir.path(), 2);
    let (_, rows) = read_csv(&log);
    assert!(rows.len() > engine::FIT_MAX_ROWS, "{} rows", rows.len());
    let run = |threads: &str| {
        let out = dir.path().join(format!("out_{threads}.csv"));
        let o = Command::new(env!("CARGO_BIN_EXE_magswarm"))
            .args([
                "calibrate",
                "--input",
                s(&log),
                "--output",
                s(&out),
                "--start",
                "2015-05-25T14:00:00Z",
            ])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        ok(&o);
        std::fs::read(&out).unwrap()
    };
    let one = run("1");
    assert!(one == run("2"), "thread count changed the output");
    assert_eq!(read_csv(&dir.path().join("out_1.csv")).1.len(), rows.len());
}

#[test]
fn per_sample_output_keeps_every_row_and_column_and_is_thread_count_independent() {
    let dir = tempfile::tempdir().unwrap();
    let log = rotation_log(dir.path());
    let one = dir.path().join("one.csv");
    let all = dir.path().join("all.csv");
    let run = |out: &Path, threads: &str| {
        Command::new(env!("CARGO_BIN_EXE_magswarm"))
            .args([
                "calibrate",
                "--input",
                s(&log),
                "--output",
                s(out),
                "--method",
                "per-sample",
                "--seed",
                "5",
            ])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap()
    };
    let a = run(&one, "1");
    let b = run(&all, "2");
    // The per-sample method fails the heading/coverage verdict honestly: exit 0 or 1, never 2.
    for o in [&a, &b] {
        answered(o);
    }
    assert_eq!(
        std::fs::read(&one).unwrap(),
        std::fs::read(&all).unwrap(),
        "thread count changed the output"
    );
    let (in_header, in_rows) = read_csv(&log);
    let (out_header, out_rows) = read_csv(&one);
    assert_eq!(in_rows.len(), out_rows.len());
    assert_eq!(&out_header[..in_header.len()], &in_header[..]);
    for name in [
        "mx_cal",
        "my_cal",
        "mz_cal",
        "F_ref",
        "err",
        "heading_deg",
        "bx",
        "sx",
        "fitness",
    ] {
        column(&out_header, name);
    }
    for (i, o) in in_rows.iter().zip(&out_rows) {
        assert_eq!(&o[..i.len()], &i[..]);
    }
    // The paper's method drives the magnitude error to nearly zero.
    let err = column(&out_header, "err");
    let rms = (out_rows
        .iter()
        .map(|r| r[err].parse::<f64>().unwrap().powi(2))
        .sum::<f64>()
        / out_rows.len() as f64)
        .sqrt();
    assert!(rms < 1e-3, "per-sample improved RMSE {rms} G");
}

#[test]
fn save_params_then_apply_reproduces_the_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let log = rotation_log(dir.path());
    let cal = dir.path().join("cal.csv");
    let params = dir.path().join("params.json");
    let summary = dir.path().join("summary.json");
    calibrate(
        &log,
        &cal,
        &[
            "--method",
            "ellipsoid",
            "--save-params",
            s(&params),
            "--summary",
            s(&summary),
        ],
    );
    let p: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&params).unwrap()).unwrap();
    for key in ["bias", "soft_iron", "unit", "method", "reference"] {
        assert!(p.get(key).is_some(), "params lack {key}");
    }
    let sm: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(sm["samples"], 7500);
    for key in ["rmse", "std", "mean"] {
        assert!(sm["metrics"][key].is_number());
    }
    assert!(sm["sections"]["flat"]["rmse"].is_number());

    let applied = dir.path().join("applied.csv");
    ok(&magswarm(&[
        "apply",
        "--params",
        s(&params),
        "--input",
        s(&log),
        "--output",
        s(&applied),
    ]));
    let (h1, r1) = read_csv(&cal);
    let (h2, r2) = read_csv(&applied);
    assert_eq!(r1.len(), r2.len());
    for name in ["mx_cal", "my_cal", "mz_cal", "F_ref", "err"] {
        let (c1, c2) = (column(&h1, name), column(&h2, name));
        for (a, b) in r1.iter().zip(&r2) {
            assert_eq!(a[c1], b[c2], "{name} differs between calibrate and apply");
        }
    }
}

/// Calibrating `csv` (as file `name`) with `args` exits 2 with a message
/// holding every one of `needles`.
fn calibrate_fails(name: &str, csv: &str, args: &[&str], needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join(name);
    std::fs::write(&log, csv).unwrap();
    let output = dir.path().join("o.csv");
    let mut all = vec!["calibrate", "--input", s(&log), "--output", s(&output)];
    all.extend_from_slice(args);
    let out = magswarm(&all);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    for needle in needles {
        assert!(err.contains(needle), "no {needle:?} in: {err}");
    }
}

#[test]
fn a_log_without_a_date_asks_for_start() {
    calibrate_fails(
        "nodate.csv",
        "t_s,mx,my,mz,lat_deg,lon_deg,height_m\n0,0.2,0.1,0.45,45.5,-73.5,30\n0.02,0.21,0.1,0.45,,,\n",
        &["--mag-unit", "gauss"],
        &["--start"],
    );
}

#[test]
fn a_missing_magnetometer_column_is_named() {
    calibrate_fails(
        "nomz.csv",
        "t_s,mx,my\n0,0.2,0.1\n",
        &[],
        &["mz", "nomz.csv"],
    );
}

#[test]
fn a_location_free_log_needs_a_location_or_the_sphere() {
    calibrate_fails(
        "noloc.csv",
        "utc,mx,my,mz\n2020-01-01T00:00:00Z,0.2,0.1,0.45\n2020-01-01T00:00:01Z,0.21,0.1,0.45\n",
        &["--mag-unit", "gauss"],
        &["--reference sphere"],
    );
}

#[test]
fn demo_reproduces_the_papers_improvement_and_reports_the_heading_honestly() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("demo");
    let out = magswarm(&["demo", "--out", s(&out_dir)]);
    ok(&out);
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("demo.json")).unwrap()).unwrap();
    let improvement = results["improvement"].as_array().unwrap();
    assert_eq!(improvement.len(), 3, "Section 1, Section 2, rotation");
    for pair in improvement {
        let ratio = pair[1].as_f64().unwrap();
        assert!(
            ratio >= 10.0,
            "{}: improved only {ratio:.1}x better than standard",
            pair[0]
        );
    }
    // Honesty: the per-sample method's heading is no better than chance.
    for score in results["truth_scores"].as_array().unwrap() {
        if score["method"].as_str().unwrap().starts_with("per-sample") {
            assert!(
                score["heading_rmse_deg"].as_f64().unwrap() > 45.0,
                "{score}"
            );
        }
    }
    for file in [
        "route.csv",
        "rotation.csv",
        "report.html",
        "tables.md",
        "route_per-sample_improved.csv",
    ] {
        assert!(out_dir.join(file).exists(), "demo did not write {file}");
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("Table III") && stdout.contains("paper RMSE"),
        "{stdout}"
    );
}

/// The real hand rotation (x-io IMU, no location), fitted on its first half
/// with `--reference sphere`, scored held out on the second half by `apply`.
#[test]
fn real_rotation_held_out_magnitude_error_beats_the_best_baseline() {
    const BEST_BASELINE_RMSE_UT: f64 = 2.25;
    let Some(data) = common::shared::path(common::shared::ROT_XIO) else {
        return;
    };
    let text = std::fs::read_to_string(&data).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let half = (lines.len() - 1) / 2;
    let (first, second) = (dir.path().join("first.csv"), dir.path().join("second.csv"));
    std::fs::write(&first, [&lines[..1], &lines[1..=half]].concat().join("\n")).unwrap();
    std::fs::write(
        &second,
        [&lines[..1], &lines[half + 1..]].concat().join("\n"),
    )
    .unwrap();
    let params = dir.path().join("params.json");
    calibrate(
        &first,
        &dir.path().join("c1.csv"),
        &["--reference", "sphere", "--save-params", s(&params)],
    );
    let summary = dir.path().join("held_out.json");
    // The held-out half fails apply's verdict (its magnitude RMSE is 3% of
    // the field, and it turns through 1 of 26 direction bins): warn keeps
    // exit 0, since this test scores the magnitude.
    ok(&magswarm(&[
        "apply",
        "--params",
        s(&params),
        "--input",
        s(&second),
        "--output",
        s(&dir.path().join("c2.csv")),
        "--summary",
        s(&summary),
        "--verdict",
        "warn",
    ]));
    let sm: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(sm["unit"], "uT");
    let rmse = sm["metrics"]["rmse"].as_f64().unwrap();
    eprintln!("held-out magnitude RMSE {rmse:.3} uT");
    assert!(rmse <= BEST_BASELINE_RMSE_UT, "held-out RMSE {rmse} uT");
}

/// Issue 11: a phone in a dashboard holder (mount pitch -50 to -75 deg,
/// hard iron of up to 20 G, position-only fixes once a second) gets the
/// vehicle's heading from `calibrate --mag-unit uT` and otherwise defaults:
/// an answer (never exit 2), every row, and `heading_true_deg` within
/// 2 deg RMS of the true vehicle heading on undisturbed rows above 3 m/s,
/// absolute (no offset removed). Measured: seeds 1-5 give 1.54-1.57 deg.
#[test]
fn a_phone_in_a_holder_gets_the_vehicle_heading() {
    const HEADING_RMS_MAX_DEG: f64 = 2.0;
    let dir = tempfile::tempdir().unwrap();
    let (log, cal) = (dir.path().join("phone.csv"), dir.path().join("cal.csv"));
    let (summary, report) = (dir.path().join("summary.json"), dir.path().join("r.html"));
    simulate("phone", 3, &log, &[]);
    calibrate(
        &log,
        &cal,
        &[
            "--mag-unit",
            "uT",
            "--summary",
            s(&summary),
            "--report",
            s(&report),
        ],
    );
    let (header, rows) = read_csv(&cal);
    assert_eq!(rows.len(), sim::phone(3).unwrap().rows.len());
    let c = |name: &str| column(&header, name);
    let (h, truth, v) = (
        c("heading_true_deg"),
        c("true_heading_deg"),
        c("true_speed_mps"),
    );
    let dist = [c("dist_mx"), c("dist_my"), c("dist_mz")];
    let num = |row: &Vec<String>, k: usize| row[k].parse::<f64>().unwrap();
    let (mut sq, mut n) = (0.0, 0usize);
    for row in &rows {
        if num(row, v) <= 3.0 || dist.iter().any(|&k| num(row, k) != 0.0) {
            continue;
        }
        let e = (num(row, h) - num(row, truth) + 540.0).rem_euclid(360.0) - 180.0;
        sq += e * e;
        n += 1;
    }
    let rms = (sq / n as f64).sqrt();
    eprintln!(
        "heading_true_deg against the vehicle's true heading: {rms:.2} deg RMS over {n} rows"
    );
    assert!(
        n > 40_000 && rms <= HEADING_RMS_MAX_DEG,
        "{rms} deg over {n} rows"
    );
    phone_report_is_levelled_and_scores_the_verdicts_heading(&report, &summary);
}

/// Issue 13 on the phone's report: the levelled horizontal figure puts the
/// calibrated points on the H circle (median |radius - H| and the fitted
/// circle's centre both within 2% of H), and the heading panel shows the
/// offset it removed, with the verdict's RMS as its own.
fn phone_report_is_levelled_and_scores_the_verdicts_heading(report: &Path, summary: &Path) {
    const LEVEL_MAX_PERCENT: f64 = 2.0;
    let html = std::fs::read_to_string(report).unwrap();
    // The number that follows `before` in the page, up to `until`.
    let after = |before: &str, until: char| -> f64 {
        let at = html
            .find(before)
            .unwrap_or_else(|| panic!("{before:?} in the report"))
            + before.len();
        let text = &html[at..];
        text[..text.find(until).unwrap()].trim().parse().unwrap()
    };
    let median = after("median |radius − H| = ", '%');
    let centre = after("its centre (grey cross) lies ", '%');
    eprintln!("levelled figure: median |radius - H| {median}% of H, centre {centre}% of H");
    assert!(median < LEVEL_MAX_PERCENT, "median {median}% of H");
    assert!(centre < LEVEL_MAX_PERCENT, "centre {centre}% of H");
    let sm: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(summary).unwrap()).unwrap();
    let verdict_rms = sm["heading"]["rms_vs_course_deg"].as_f64().unwrap();
    assert!(
        html.contains("removed offset "),
        "no removed offset on the panel"
    );
    assert!(
        html.contains(&format!("(verdict {verdict_rms:.2}°)")),
        "the verdict's {verdict_rms:.2} deg is not on the panel"
    );
    // The panel's "RMS a° (verdict b°)": its own RMS is the verdict's.
    let at = html.find("° (verdict ").unwrap();
    let own = &html[html[..at].rfind("RMS ").unwrap() + 4..at];
    assert_eq!(own, format!("{verdict_rms:.2}"), "the panel's RMS");
}

/// The summary file's heading-vs-course RMS and verdict.
fn heading_and_verdict(summary: &Path) -> (f64, String) {
    let sm: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(summary).unwrap()).unwrap();
    (
        sm["heading"]["rms_vs_course_deg"].as_f64().unwrap(),
        sm["verdict"].as_str().unwrap().to_string(),
    )
}

/// Issue 11, no false alarm: where the heading against GPS course is within
/// the verdict's 5 deg, the verdict passes (exit 0) on the simulated route
/// and on `simulate phone` seeds 1-5; the per-sample method, whose magnitude
/// is perfect and whose heading is not, still fails (exit 1) and says why.
/// Measured: phone seeds 1-5 1.5-1.6 deg, route 1.27 deg, per-sample on the
/// route's first 6000 rows 101.7 deg.
#[test]
fn the_verdict_passes_good_fits_and_fails_the_per_sample_heading() {
    const HEADING_LIMIT_DEG: f64 = 5.0;
    let dir = tempfile::tempdir().unwrap();
    let summary = dir.path().join("summary.json");
    let mut logs: Vec<(String, PathBuf, &[&str])> = (1..=5)
        .map(|seed| {
            let log = dir.path().join(format!("phone{seed}.csv"));
            simulate("phone", seed, &log, &[]);
            (format!("phone seed {seed}"), log, &["--mag-unit", "uT"][..])
        })
        .collect();
    let route = dir.path().join("route.csv");
    ok(&magswarm(&["simulate", "route", "--output", s(&route)]));
    logs.push(("route seed 1".into(), route.clone(), &[]));
    for (name, log, extra) in &logs {
        let mut args = vec![
            "calibrate",
            "--input",
            s(log),
            "--output",
            "/dev/null",
            "--summary",
            s(&summary),
        ];
        args.extend_from_slice(extra);
        let out = magswarm(&args);
        let (rms, verdict) = heading_and_verdict(&summary);
        eprintln!("{name}: heading vs course {rms:.2} deg, verdict {verdict}");
        assert!(rms <= HEADING_LIMIT_DEG, "{name}: {rms} deg");
        assert_eq!(
            (out.status.code(), verdict.as_str()),
            (Some(0), "pass"),
            "{name}: a false alarm\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }

    // The per-sample method on the route's first 6000 rows (2 minutes).
    let (header, rows) = read_csv(&route);
    let short = dir.path().join("short.csv");
    let mut w = csv::Writer::from_path(&short).unwrap();
    w.write_record(&header).unwrap();
    for row in &rows[..6000] {
        w.write_record(row).unwrap();
    }
    w.flush().unwrap();
    let out = magswarm(&[
        "calibrate",
        "--input",
        s(&short),
        "--output",
        "/dev/null",
        "--summary",
        s(&summary),
        "--mag-unit",
        "gauss",
        "--method",
        "per-sample",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let (rms, verdict) = heading_and_verdict(&summary);
    eprintln!("per-sample: heading vs course {rms:.2} deg, verdict {verdict}");
    assert_eq!(
        (out.status.code(), verdict.as_str()),
        (Some(1), "fail"),
        "{stderr}"
    );
    assert!(rms > HEADING_LIMIT_DEG, "{rms}");
    assert!(
        stderr.contains("heading differs from gps course by"),
        "the verdict does not say why: {stderr}"
    );
}
