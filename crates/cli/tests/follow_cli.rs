//! `calibrate --follow` through a pipe and on a growing file: every row out,
//! in order, written before the rest of the input exists.

use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

fn route_csv() -> Vec<u8> {
    let sim = sim::route(1).unwrap();
    let mut csv = Vec::new();
    sim.write_csv(&mut csv).unwrap();
    csv
}

fn lines(bytes: &[u8]) -> Vec<&[u8]> {
    bytes
        .split(|&b| b == b'\n')
        .filter(|l| !l.is_empty())
        .collect()
}

/// The first cell (the `utc` of the simulated log) of every data line.
fn keys(text: &[u8]) -> Vec<Vec<u8>> {
    lines(text)
        .iter()
        .skip(1)
        .map(|l| l.split(|&b| b == b',').next().unwrap().to_vec())
        .collect()
}

#[test]
fn half_the_log_through_a_pipe_is_calibrated_before_the_rest_is_sent() {
    let csv = route_csv();
    let all = lines(&csv);
    let half = all.len() / 2;
    let mut child = Command::new(env!("CARGO_BIN_EXE_magswarm"))
        .args([
            "calibrate",
            "--follow",
            "--input",
            "-",
            "--output",
            "-",
            "--mag-unit",
            "gauss",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = mpsc::channel();
    let reader = std::thread::spawn(move || {
        for line in BufReader::new(stdout).split(b'\n') {
            if tx.send(line.unwrap()).is_err() {
                break;
            }
        }
    });
    for l in &all[..half] {
        stdin.write_all(l).unwrap();
        stdin.write_all(b"\n").unwrap();
    }
    stdin.flush().unwrap();
    // Header and every row of the first half, before anything else is sent.
    let mut got = Vec::new();
    while got.len() < half {
        let line = rx
            .recv_timeout(Duration::from_secs(60))
            .unwrap_or_else(|_| {
                panic!(
                    "only {} of {half} lines out before the rest was sent",
                    got.len()
                )
            });
        got.push(line);
    }
    assert!(rx.try_recv().is_err(), "a row out that was not sent yet");
    for l in &all[half..] {
        stdin.write_all(l).unwrap();
        stdin.write_all(b"\n").unwrap();
    }
    drop(stdin);
    reader.join().unwrap();
    got.extend(rx.try_iter());
    let status = child.wait().unwrap();
    assert!(status.success());
    let out: Vec<u8> = got.join(&b'\n');
    let header = String::from_utf8(got[0].clone()).unwrap();
    for c in [
        "mx_cal",
        "heading_true_deg",
        "cal_state",
        "cal_flags",
        "bx",
        "sigma_bx",
        "sigma_w23",
        // A vehicle's log: the mounting's yaw is learnt.
        "sigma_rot_z",
    ] {
        assert!(header.split(',').any(|h| h == c), "{c} in {header}");
    }
    assert_eq!(keys(&out), keys(&csv), "every row out, in order");
}

#[test]
fn a_growing_file_is_followed_and_the_latest_calibration_saved() {
    let csv = route_csv();
    let all = lines(&csv);
    let dir = tempfile::tempdir().unwrap();
    let (input, output, params) = (
        dir.path().join("log.csv"),
        dir.path().join("cal.csv"),
        dir.path().join("p.json"),
    );
    let third = all.len() / 3;
    let write = |part: &[&[u8]], append: bool| {
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(append)
            .write(true)
            .truncate(!append)
            .open(&input)
            .unwrap();
        for l in part {
            f.write_all(l).unwrap();
            f.write_all(b"\n").unwrap();
        }
    };
    write(&all[..third], false);
    let child = Command::new(env!("CARGO_BIN_EXE_magswarm"))
        .args([
            "calibrate",
            "--follow",
            "--idle-timeout-s",
            "3",
            "--mag-unit",
            "gauss",
            "--input",
        ])
        .arg(&input)
        .arg("--output")
        .arg(&output)
        .arg("--save-params")
        .arg(&params)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    write(&all[third..], true);
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(keys(&std::fs::read(&output).unwrap()), keys(&csv));
    let p: serde_json::Value = serde_json::from_slice(&std::fs::read(&params).unwrap()).unwrap();
    assert_eq!(p["method"], "online");
    assert!(p["param_sigma"]["bx"].as_f64().unwrap() > 0.0);
    // A vehicle's log (GPS speed and course): the mounting's yaw learnt on
    // straight road, its roll and pitch held at the seed's (the warm-up fit's).
    let yaw_sigma = p["param_sigma"]["rot_z"].as_f64().unwrap();
    assert!(
        yaw_sigma > 0.0 && yaw_sigma < 3f64.to_radians(),
        "the yaw's sigma {yaw_sigma} rad: learnt from the cold start's 3 deg"
    );
    assert_eq!(p["param_sigma"]["rot_x"].as_f64(), Some(0.0));
    assert!(p["mounting"]["roll_pitch_yaw_deg"].is_array(), "{p}");
}
