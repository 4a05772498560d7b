//! Issue 11's held-back real logs, simulated: phones on car dashboards as
//! apps export them (1 Hz or 10 Hz rows, a hard iron of 10 to 60 times the
//! Earth's field, optional columns missing). Each log is fitted on its first
//! half by `calibrate --mag-unit uT` (auto) and applied to its second half:
//! auto runs to the end on every one (exit 0 or 1, never 2), its held-out
//! heading is sane against the true vehicle heading, and its held-out
//! heading against GPS course beats every least-squares baseline (bias only,
//! Li & Griffiths, diag and sym fits, each with its best constant offset:
//! the course figure removes the mean).

use std::path::{Path, PathBuf};

mod common;
use common::{magswarm, s};

/// One simulated export.
struct Case {
    name: &'static str,
    seed: u64,
    rate_hz: &'static str,
    /// `--hard-iron`, uT, or the seed's own draw.
    hard_iron: Option<&'static str>,
    /// Columns the export lacks.
    drop: &'static [&'static str],
}

const CASES: [Case; 5] = [
    Case {
        name: "1 Hz",
        seed: 1,
        rate_hz: "1",
        hard_iron: None,
        drop: &[],
    },
    Case {
        name: "10 Hz",
        seed: 2,
        rate_hz: "10",
        hard_iron: None,
        drop: &[],
    },
    Case {
        // |b| = 3080 uT, 57 times the field.
        name: "10 Hz, hard iron 57 F",
        seed: 3,
        rate_hz: "10",
        hard_iron: Some("1800,-1500,2000"),
        drop: &[],
    },
    Case {
        name: "10 Hz, no accelerometer, no height",
        seed: 4,
        rate_hz: "10",
        hard_iron: None,
        drop: &["ax", "ay", "az", "height_m"],
    },
    Case {
        // |b| = 2920 uT, 54 times the field.
        name: "1 Hz, hard iron 54 F, no accelerometer",
        seed: 5,
        rate_hz: "1",
        hard_iron: Some("-2500,900,1200"),
        drop: &["ax", "ay", "az"],
    },
];

/// The baselines: `calibrate` arguments.
const BASELINES: [(&str, &[&str]); 4] = [
    ("bias only", &["--method", "batch", "--model", "bias"]),
    ("Li & Griffiths", &["--method", "ellipsoid"]),
    ("diag", &["--method", "batch", "--model", "diag"]),
    ("sym", &["--method", "batch", "--model", "sym"]),
];

/// Writes the simulated export's two halves; returns their paths.
fn halves(dir: &Path, case: &Case) -> (PathBuf, PathBuf) {
    let full = dir.join("full.csv");
    let seed = case.seed.to_string();
    let mut args = vec![
        "simulate",
        "phone",
        "--seed",
        &seed,
        "--rate-hz",
        case.rate_hz,
        "--output",
        s(&full),
    ];
    if let Some(b) = case.hard_iron {
        args.extend(["--hard-iron", b]);
    }
    common::ok(&magswarm(&args));
    let mut r = csv::Reader::from_path(&full).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !case.drop.contains(&header[i].as_str()))
        .collect();
    let rows: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
    let half = rows.len() / 2;
    let write = |name: &str, part: &[csv::StringRecord]| {
        let path = dir.join(name);
        let mut w = csv::Writer::from_path(&path).unwrap();
        w.write_record(keep.iter().map(|&i| &header[i])).unwrap();
        for row in part {
            w.write_record(keep.iter().map(|&i| &row[i])).unwrap();
        }
        w.flush().unwrap();
        path
    };
    (
        write("first.csv", &rows[..half]),
        write("second.csv", &rows[half..]),
    )
}

/// Fits `first` with `method`, applies to `second`: the exit codes, the
/// held-out heading against course (offset removed; None without a figure)
/// and the calibrated second half.
fn fit_and_apply(
    dir: &Path,
    tag: &str,
    first: &Path,
    second: &Path,
    method: &[&str],
) -> (Option<i32>, Option<i32>, Option<f64>, PathBuf) {
    let (params, out, summary) = (
        dir.join(format!("{tag}_params.json")),
        dir.join(format!("{tag}_second.csv")),
        dir.join(format!("{tag}_summary.json")),
    );
    let mut args = vec![
        "calibrate",
        "--input",
        s(first),
        "--output",
        "/dev/null",
        "--mag-unit",
        "uT",
        "--save-params",
        s(&params),
    ];
    args.extend_from_slice(method);
    let fit = magswarm(&args);
    if !params.exists() {
        return (fit.status.code(), None, None, out);
    }
    let applied = magswarm(&[
        "apply",
        "--params",
        s(&params),
        "--input",
        s(second),
        "--output",
        s(&out),
        "--summary",
        s(&summary),
    ]);
    let rms = std::fs::read_to_string(&summary).ok().and_then(|t| {
        let v: serde_json::Value = serde_json::from_str(&t).unwrap();
        v["heading"]["rms_vs_course_deg"].as_f64()
    });
    (fit.status.code(), applied.status.code(), rms, out)
}

/// RMS of `heading_true_deg` against the true vehicle heading, undisturbed
/// rows above 3 m/s (absolute: no offset removed).
fn heading_vs_truth_deg(path: &Path) -> f64 {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    let (h, truth, v) = (
        col("heading_true_deg"),
        col("true_heading_deg"),
        col("true_speed_mps"),
    );
    let dist = [col("dist_mx"), col("dist_my"), col("dist_mz")];
    let (mut sq, mut n) = (0.0, 0usize);
    for row in r.records().map(Result::unwrap) {
        let x = |k: usize| row[k].parse::<f64>().unwrap();
        if x(v) <= 3.0 || dist.iter().any(|&k| x(k) != 0.0) {
            continue;
        }
        let e = (x(h) - x(truth) + 540.0).rem_euclid(360.0) - 180.0;
        sq += e * e;
        n += 1;
    }
    assert!(n > 100, "{}: {n} rows scored", path.display());
    (sq / n as f64).sqrt()
}

#[test]
fn phone_exports_fitted_on_one_half_beat_the_baselines_on_the_other() {
    const TRUTH_RMS_MAX_DEG: f64 = 5.0;
    std::thread::scope(|scope| {
        let runs: Vec<_> = CASES
            .iter()
            .map(|case| {
                scope.spawn(move || {
                    let dir = tempfile::tempdir().unwrap();
                    let (first, second) = halves(dir.path(), case);
                    let (fit, apply, auto, out) =
                        fit_and_apply(dir.path(), "auto", &first, &second, &[]);
                    assert!(
                        matches!(fit, Some(0 | 1)) && matches!(apply, Some(0 | 1)),
                        "{}: auto exit {fit:?}, apply exit {apply:?}",
                        case.name
                    );
                    let auto = auto.unwrap_or_else(|| panic!("{}: no heading figure", case.name));
                    let truth = heading_vs_truth_deg(&out);
                    let baselines: Vec<(&str, Option<f64>)> = BASELINES
                        .iter()
                        .map(|(name, args)| {
                            let (_, _, rms, _) = fit_and_apply(dir.path(), name, &first, &second, args);
                            (*name, rms)
                        })
                        .collect();
                    eprintln!(
                        "{}: held-out heading vs course {auto:.2} deg (vs truth {truth:.2}); baselines {baselines:?}",
                        case.name
                    );
                    assert!(truth <= TRUTH_RMS_MAX_DEG, "{}: {truth} deg from the truth", case.name);
                    for (name, rms) in &baselines {
                        assert!(
                            rms.is_none_or(|b| auto < b),
                            "{}: auto {auto} deg does not beat {name} {rms:?}",
                            case.name
                        );
                    }
                })
            })
            .collect();
        for r in runs {
            if let Err(e) = r.join() {
                std::panic::resume_unwind(e);
            }
        }
    });
}
