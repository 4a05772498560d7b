//! `magswarm convert` on the shared PX4 test log (skipped when absent) and on
//! inputs it must refuse.

mod common;

use common::{magswarm, ok, s, sample_ulog};

#[test]
fn convert_ulog_writes_the_sensor_log_and_says_what_it_did() {
    let Some(input) = sample_ulog() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("log.csv");
    let run = magswarm(&[
        "convert",
        "--input",
        s(&input),
        "--output",
        s(&out),
        "--mag-topic",
        "vehicle_magnetometer",
    ]);
    ok(&run);
    let stderr = String::from_utf8_lossy(&run.stderr);
    for want in [
        "PX4 ULog",
        "vehicle_magnetometer instance 0, 319 samples",
        "body frame",
        "GPS: 32 fixes",
        "sensor_combined",
    ] {
        assert!(stderr.contains(want), "{want:?} not in:\n{stderr}");
    }
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("t_s,utc,mx_uT,my_uT,mz_uT,lat_deg,lon_deg,height_m,speed_mps,course_deg,ax,ay,az,gx,gy,gz")
    );
    assert_eq!(lines.count(), 319);
}

#[test]
fn convert_refuses_text_and_a_folder_that_is_not_an_export() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("log.csv");
    std::fs::write(&csv, "t_s,mx,my,mz\n0,1,2,3\n").unwrap();
    let out = dir.path().join("out.csv");
    for input in [csv.as_path(), dir.path()] {
        let run = magswarm(&["convert", "--input", s(input), "--output", s(&out)]);
        assert_eq!(run.status.code(), Some(2));
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(
            stderr.contains("not a PX4 ULog") || stderr.contains("not a Sensor Logger export"),
            "{stderr}"
        );
    }
}
