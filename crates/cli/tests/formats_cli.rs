//! `calibrate`, `apply` and `--report` straight from the logs vehicles and
//! phones write: the simulated hand rotation (crates/sim) written as a PX4
//! ULog, as ArduPilot DataFlash in its three schemas, and as Sensor Logger
//! exports of both platforms (the writers of logio's tests, included by
//! path), calibrated as the CSV is, and the truth recovered as well as the
//! CSV path recovers it.

#[path = "../../logio/tests/it/writers.rs"]
mod writers;

mod common;

use std::path::{Path, PathBuf};

use common::{answered, magswarm, ok, s, sample_ulog};
use writers::dataflash::{write_log, Schema};

/// What a calibration recovered, in uT.
#[derive(Debug, Clone, Copy)]
struct Recovered {
    /// |b - b_true|.
    bias_err_ut: f64,
    /// The largest |W - W_true| entry (unitless).
    w_err: f64,
    /// RMSE of `err` over all rows.
    rmse_ut: f64,
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn ut_per(unit: &str) -> f64 {
    match unit {
        "gauss" => 100.0,
        "mG" => 0.1,
        "uT" => 1.0,
        "nT" => 1e-3,
        u => panic!("unit {u}"),
    }
}

/// Calibrates `input` (into `dir/name.*`, with `--report` if asked), checks
/// that apply on the same input gives the same columns, and compares the
/// parameters with the truth (bias in gauss). Returns the figures and
/// calibrate's stderr.
fn calibrate(
    input: &Path,
    dir: &Path,
    name: &str,
    truth: &sim::Truth,
    report: bool,
) -> (Recovered, String) {
    let (cal, params, summary, html) = (
        dir.join(format!("{name}.cal.csv")),
        dir.join(format!("{name}.params.json")),
        dir.join(format!("{name}.summary.json")),
        dir.join(format!("{name}.html")),
    );
    let mut args = vec![
        "calibrate",
        "--input",
        s(input),
        "--output",
        s(&cal),
        "--save-params",
        s(&params),
        "--summary",
        s(&summary),
    ];
    if report {
        args.extend(["--report", s(&html)]);
    }
    let run = magswarm(&args);
    ok(&run);
    let stderr = String::from_utf8_lossy(&run.stderr).into_owned();
    if report {
        let page = std::fs::read_to_string(&html).unwrap();
        assert!(
            page.contains("<svg") || page.contains("<canvas"),
            "{name}: no figures"
        );
    }

    let applied = dir.join(format!("{name}.applied.csv"));
    let run = magswarm(&[
        "apply",
        "--params",
        s(&params),
        "--input",
        s(input),
        "--output",
        s(&applied),
    ]);
    ok(&run);
    let (a, b) = (
        std::fs::read_to_string(&cal).unwrap(),
        std::fs::read_to_string(&applied).unwrap(),
    );
    assert_eq!(
        a.lines().count(),
        truth.samples + 1,
        "{name}: one row per sample"
    );
    assert_eq!(a, b, "{name}: apply differs from calibrate");

    let p = json(&params);
    let f = ut_per(p["unit"].as_str().unwrap());
    let bias: Vec<f64> = (0..3).map(|i| p["bias"][i].as_f64().unwrap() * f).collect();
    let bias_err_ut = (0..3)
        .map(|i| (bias[i] - truth.bias[i] * 100.0).powi(2))
        .sum::<f64>()
        .sqrt();
    let mut w_err = 0.0f64;
    for i in 0..3 {
        for j in 0..3 {
            let w = p["soft_iron"][i][j].as_f64().unwrap();
            w_err = w_err.max((w - truth.soft_iron[i][j]).abs());
        }
    }
    let sm = json(&summary);
    let rmse_ut = sm["metrics"]["rmse"].as_f64().unwrap() * ut_per(sm["unit"].as_str().unwrap());
    let got = Recovered {
        bias_err_ut,
        w_err,
        rmse_ut,
    };
    eprintln!("{name}: {got:?}");
    (got, stderr)
}

fn assert_said(stderr: &str, name: &str, wants: &[&str]) {
    for want in wants {
        assert!(stderr.contains(want), "{name}: {want:?} not in:\n{stderr}");
    }
}

#[test]
fn each_format_calibrates_and_applies_as_well_as_the_csv() {
    let sim = sim::rotation(3).unwrap();
    let truth = &sim.truth;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();

    let csv = d.join("rotation.csv");
    sim.write_csv(std::fs::File::create(&csv).unwrap()).unwrap();
    let (base, _) = calibrate(&csv, d, "csv", truth, false);

    let ulg = d.join("flight.ulg");
    std::fs::write(&ulg, writers::sim_ulog(&sim)).unwrap();
    let mut logs: Vec<(PathBuf, &str, Vec<&str>)> = vec![(
        ulg,
        "ulog",
        vec![
            "PX4 ULog",
            "calibrating sensor_mag instance 0: raw (no calibration applied), in the vehicle body frame",
        ],
    )];
    for (schema, name) in [
        (Schema::TimeMs, "dataflash-timems"),
        (Schema::TimeUs, "dataflash-timeus"),
        (Schema::Instance, "dataflash-instance"),
    ] {
        // Not named .bin: the format is recognised by content.
        let path = d.join(format!("{name}.log"));
        std::fs::write(&path, write_log(&sim, schema).out).unwrap();
        logs.push((
            path,
            name,
            vec!["ArduPilot DataFlash", "calibrating MAG instance 0: raw"],
        ));
    }
    let android = d.join("android");
    std::fs::create_dir(&android).unwrap();
    writers::android(&sim, &android);
    logs.push((
        android,
        "sensor-logger-android",
        vec![
            "Sensor Logger export",
            "calibrating MagnetometerUncalibrated",
        ],
    ));
    let ios = d.join("ios.zip");
    writers::ios_zip(&sim, &ios);
    logs.push((
        ios,
        "sensor-logger-ios",
        vec![
            "Sensor Logger export",
            "calibrating MagnetometerUncalibrated",
        ],
    ));

    for (k, (path, name, wants)) in logs.iter().enumerate() {
        let (got, stderr) = calibrate(path, d, name, truth, k == 0);
        assert_said(&stderr, name, wants);
        // As well as the CSV: DataFlash stores whole milligauss (0.1 uT
        // steps), the others f32; the fit's noise is about 0.3 uT.
        assert!(
            got.bias_err_ut <= base.bias_err_ut + 0.05,
            "{name}: bias off by {} uT, the CSV's by {}",
            got.bias_err_ut,
            base.bias_err_ut
        );
        assert!(
            got.w_err <= base.w_err + 1e-3,
            "{name}: W off by {}, the CSV's by {}",
            got.w_err,
            base.w_err
        );
        assert!(
            got.rmse_ut <= base.rmse_ut * 1.02 + 0.01,
            "{name}: RMSE {} uT, the CSV's {}",
            got.rmse_ut,
            base.rmse_ut
        );
    }
}

#[test]
fn sphere_calibration_runs_straight_from_the_px4_test_log() {
    let Some(input) = sample_ulog() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cal.csv");
    let run = common::calibrate(&input, &out, &["--reference", "sphere"]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_said(
        &stderr,
        "sample_log_small",
        &[
            "PX4 ULog",
            "calibrating vehicle_magnetometer instance 0",
            "the log holds no raw field",
            "verdict",
        ],
    );
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.lines().next().unwrap().contains("mx_cal"));
    assert!(text.lines().count() > 10);
}

/// The `(mx_uT, my_uT, mz_uT)` and `(mx_cal, my_cal, mz_cal)` columns of a log converted from a vehicle's.
fn raw_and_calibrated(path: &Path) -> Vec<([f64; 3], [f64; 3])> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let head = r.headers().unwrap().clone();
    let col = |n: &str| {
        head.iter()
            .position(|h| h == n)
            .unwrap_or_else(|| panic!("no {n} in {head:?}"))
    };
    let raw = [col("mx_uT"), col("my_uT"), col("mz_uT")];
    let cal = [col("mx_cal"), col("my_cal"), col("mz_cal")];
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            let get = |c: [usize; 3]| c.map(|k| rec[k].parse::<f64>().unwrap());
            (get(raw), get(cal))
        })
        .collect()
}

/// An autopilot's parameter file: `NAME,VALUE` (ArduPilot) or QGroundControl's
/// `1 1 NAME VALUE 9` (PX4), `#` comments.
fn parameter_file(path: &Path) -> std::collections::HashMap<String, f64> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let f: Vec<&str> = l.split([',', '\t']).collect();
            let (name, value) = if f.len() == 2 {
                (f[0], f[1])
            } else {
                (f[2], f[3])
            };
            (name.to_string(), value.parse().unwrap())
        })
        .collect()
}

/// `--save-params --params-format ardupilot|px4`: the parameters, applied as
/// the autopilot applies them to the raw field, give the calibrated log's
/// field back (the fit here is symmetric: `--method batch`).
#[test]
fn autopilot_parameters_give_the_calibrated_field_back() {
    let sim = sim::rotation(3).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let bin = d.join("copter.bin");
    std::fs::write(&bin, write_log(&sim, Schema::Instance).out).unwrap();
    let ulg = d.join("flight.ulg");
    std::fs::write(&ulg, writers::sim_ulog(&sim)).unwrap();
    for (input, format) in [(&bin, "ardupilot"), (&ulg, "px4")] {
        let (cal, param) = (
            d.join(format!("{format}.csv")),
            d.join(format!("{format}.param")),
        );
        let run = magswarm(&[
            "calibrate",
            "--input",
            s(input),
            "--output",
            s(&cal),
            "--method",
            "batch",
            "--save-params",
            s(&param),
            "--params-format",
            format,
        ]);
        ok(&run);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(stderr.contains("parameters to"), "{stderr}");
        let p = parameter_file(&param);
        let rows = raw_and_calibrated(&cal);
        assert_eq!(rows.len(), sim.truth.samples);
        let mut worst = 0.0f64;
        for (raw_ut, cal_ut) in rows {
            let got_ut: [f64; 3] = if format == "ardupilot" {
                // AP_Compass_Backend::correct_field, in mG.
                let v = |n: &str| p[&format!("COMPASS_{n}")];
                let ofs = [v("OFS_X"), v("OFS_Y"), v("OFS_Z")];
                let m = [
                    [v("DIA_X"), v("ODI_X"), v("ODI_Y")],
                    [v("ODI_X"), v("DIA_Y"), v("ODI_Z")],
                    [v("ODI_Y"), v("ODI_Z"), v("DIA_Z")],
                ];
                let f: [f64; 3] = std::array::from_fn(|i| (raw_ut[i] * 10.0 + ofs[i]) * v("SCALE"));
                std::array::from_fn(|i| (0..3).map(|j| m[i][j] * f[j]).sum::<f64>() / 10.0)
            } else {
                // sensor_calibration::Magnetometer::Correct, in gauss, on the
                // driver's field: the simulated ULog's compass is mounted
                // yaw 90 (CAL_MAG0_ROT = 2), body = R sensor = (-y, x, z).
                let v = |n: &str| p[&format!("CAL_MAG0_{n}")];
                let sensor_ut = [raw_ut[1], -raw_ut[0], raw_ut[2]];
                let off = [v("XOFF"), v("YOFF"), v("ZOFF")];
                let m = [
                    [v("XSCALE"), v("XODIAG"), v("YODIAG")],
                    [v("XODIAG"), v("YSCALE"), v("ZODIAG")],
                    [v("YODIAG"), v("ZODIAG"), v("ZSCALE")],
                ];
                let f: [f64; 3] = std::array::from_fn(|i| sensor_ut[i] / 100.0 - off[i]);
                let c: [f64; 3] =
                    std::array::from_fn(|i| (0..3).map(|j| m[i][j] * f[j]).sum::<f64>() * 100.0);
                [-c[1], c[0], c[2]]
            };
            for i in 0..3 {
                worst = worst.max((got_ut[i] - cal_ut[i]).abs());
            }
        }
        // The calibrated log prints 6 decimals of uT; the parameter file
        // holds f64 in full.
        assert!(
            worst <= 2e-6,
            "{format}: the autopilot's field is off by {worst} uT"
        );
    }
}

/// `calibrate a b c --output-dir out`: one calibration per file, a table of
/// them, and the exit code of the worst (here 2: one file is not a log).
#[test]
fn a_fleet_calibrates_each_file_and_exits_with_the_worst() {
    let sim = sim::rotation(3).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let bin = d.join("copter.bin");
    std::fs::write(&bin, write_log(&sim, Schema::TimeUs).out).unwrap();
    let ulg = d.join("flight.ulg");
    std::fs::write(&ulg, writers::sim_ulog(&sim)).unwrap();
    let bad = d.join("notes.csv");
    std::fs::write(&bad, "hello,world\n1,2\n").unwrap();
    let out = d.join("out");
    let run = magswarm(&[
        "calibrate",
        s(&bin),
        s(&ulg),
        s(&bad),
        "--output-dir",
        s(&out),
        "--seed",
        "4",
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("notes.csv"), "{stderr}");
    for stem in ["copter", "flight"] {
        for ext in ["csv", "summary.json", "params.json", "html", "log"] {
            let f = out.join(format!("{stem}.{ext}"));
            assert!(f.exists(), "{} missing", f.display());
        }
        let rows = std::fs::read_to_string(out.join(format!("{stem}.csv"))).unwrap();
        assert_eq!(rows.lines().count(), sim.truth.samples + 1, "{stem}");
    }
    assert!(std::fs::read_to_string(out.join("notes.log"))
        .unwrap()
        .contains("error"));
    let mut table = csv::Reader::from_path(out.join("summary.csv")).unwrap();
    let head = table.headers().unwrap().clone();
    let rows: Vec<csv::StringRecord> = table.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 3, "one line per file");
    let exit = head
        .iter()
        .position(|h| h == "exit")
        .expect("an exit column");
    let codes: Vec<&str> = rows.iter().map(|r| &r[exit]).collect();
    assert_eq!(codes.iter().filter(|c| **c == "2").count(), 1, "{codes:?}");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        stdout.contains("copter") && stdout.contains("flight"),
        "{stdout}"
    );

    // The same fleet again gives the same bytes (parallel, but seeded).
    let again = d.join("again");
    let run = magswarm(&[
        "calibrate",
        s(&bin),
        s(&ulg),
        "--output-dir",
        s(&again),
        "--seed",
        "4",
    ]);
    answered(&run);
    for stem in ["copter", "flight"] {
        let f = format!("{stem}.csv");
        assert_eq!(
            std::fs::read(out.join(&f)).unwrap(),
            std::fs::read(again.join(&f)).unwrap(),
            "{f}"
        );
    }
}

/// Issue 12's bad input, from the command line: a cut log is read to its
/// last record with a warning and answered; a damaged start, a cut header
/// and a log without GPS stop with exit 2, each naming what is missing; and
/// the advice of the no-GPS message works when followed, as it is given
/// (a ULog without GPS has no date either, so it asks for --start too).
#[test]
fn bad_logs_say_what_is_missing_and_the_advice_works() {
    let sim = sim::rotation(3).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("cal.csv");
    let run = |input: &Path, extra: &[&str]| {
        let mut args = vec!["calibrate", "--input", s(input), "--output", s(&out)];
        args.extend_from_slice(extra);
        magswarm(&args)
    };
    let stopped = |input: &Path, wants: &[&str]| -> String {
        let o = run(input, &[]);
        let stderr = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(2), "{}: {stderr}", input.display());
        for w in wants {
            assert!(
                stderr.contains(w),
                "{}: {w:?} not in {stderr}",
                input.display()
            );
        }
        stderr
    };

    let full = writers::sim_ulog(&sim);
    let cut = d.join("cut.ulg");
    std::fs::write(&cut, &full[..full.len() - 37]).unwrap();
    let o = run(&cut, &[]);
    answered(&o);
    assert!(String::from_utf8_lossy(&o.stderr)
        .contains("the log is cut short (it ends inside a record after byte"));

    let mut damaged = full.clone();
    damaged[0] = b'X';
    let damaged_path = d.join("damaged.ulg");
    std::fs::write(&damaged_path, &damaged).unwrap();
    stopped(
        &damaged_path,
        &["damaged.ulg:1: not UTF-8 text", "damaged at its start"],
    );
    let header = d.join("header.ulg");
    std::fs::write(&header, &full[..60]).unwrap();
    stopped(
        &header,
        &["header.ulg: the PX4 ULog header or format definitions end at byte 59"],
    );

    let mut no_gps = sim.clone();
    no_gps.rows.iter_mut().for_each(|r| r.fix = None);
    let ulg = d.join("no_gps.ulg");
    std::fs::write(&ulg, writers::sim_ulog(&no_gps)).unwrap();
    stopped(
        &ulg,
        &[
            "no GPS columns and no fixed location",
            "--lat --lon --height-m and --start",
            "--reference sphere",
        ],
    );
    answered(&run(&ulg, &["--reference", "sphere"]));
    let place = ["--lat", "45.5", "--lon", "-73.6", "--height-m", "50"];
    let dated: Vec<&str> = place
        .iter()
        .copied()
        .chain(["--start", "2015-05-25T14:00:00Z"])
        .collect();
    answered(&run(&ulg, &dated));

    // A phone export is dated by its clock: only the place is asked for.
    let phone = d.join("android");
    std::fs::create_dir(&phone).unwrap();
    writers::android(&sim, &phone);
    std::fs::remove_file(phone.join("Location.csv")).unwrap();
    let said = stopped(
        &phone,
        &["no GPS columns and no fixed location", "--reference sphere"],
    );
    assert!(!said.contains("--start"), "{said}");
    answered(&run(&phone, &place));
}
