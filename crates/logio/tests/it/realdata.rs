//! The real recording in shared/realdata (skipped when absent: users have no shared/).

use logio::{MagUnit, ReadOptions, SensorLog};

use crate::shared;

#[test]
fn rot_xio_fusion_parses_and_infers_microtesla() {
    let Some(path) = shared::path(shared::ROT_XIO) else {
        return;
    };
    let log = SensorLog::read(&path, &ReadOptions::default()).unwrap();
    assert_eq!(log.len(), 13_514);
    assert_eq!(log.unit, MagUnit::MicroTesla, "{}", log.unit_note);
    assert!(log.fixes.is_empty() && !log.has_location());
    assert!(log.require_date().is_err());
    // Accelerometer in m/s^2: about 1 g at rest on the first row.
    let a = log.accel_f64(0).unwrap();
    let g = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    assert!((9.0..10.5).contains(&g), "|a| = {g}");
    assert_eq!(log.headers.len(), 10);
    eprintln!("{}", log.unit_note);
}
