//! The ellipsoid baseline on a real hand rotation (x-io IMU, upper
//! hemisphere only, location unknown so the reference is a fitted sphere):
//! fitted on the first half, scored on the second. Skipped when the shared
//! recordings are absent (users do not have them).

use std::path::Path;

use calib::ellipsoid::fit_quadric;
use calib::metrics::{error_stats, signed_error};
use calib::reference::SphereReference;

#[path = "../../logio/tests/it/shared.rs"]
mod shared;

/// Measured here: 3.29 uT held out (in-sample well below), mostly a mean
/// offset: the upper hemisphere alone leaves the fit to extrapolate. The
/// issue's best baseline on this recording (a bounded symmetric fit) is 2.25
/// uT; this is a regression bound on the classic fit, not a target.
const MAX_HELD_OUT_RMSE_UT: f64 = 3.5;
/// Fitted on the first half itself.
const MAX_IN_SAMPLE_RMSE_UT: f64 = 1.0;

/// Distinct magnetometer samples (the 100 Hz rows repeat the ~20 Hz sensor).
fn read_distinct(path: &Path) -> Vec<[f64; 3]> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (x, y, z) = (col("mx"), col("my"), col("mz"));
    let mut out: Vec<[f64; 3]> = Vec::new();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let m = [
            f[x].parse().unwrap(),
            f[y].parse().unwrap(),
            f[z].parse().unwrap(),
        ];
        if out.last() != Some(&m) {
            out.push(m);
        }
    }
    out
}

#[test]
fn ellipsoid_fit_held_out_on_a_real_rotation() {
    let Some(path) = shared::path(shared::ROT_XIO) else {
        return;
    };
    let mag = read_distinct(&path);
    let (fit_half, held_out) = mag.split_at(mag.len() / 2);
    let radius = SphereReference::fit(fit_half).unwrap().radius;
    let cal = fit_quadric(fit_half).unwrap().to_calibration(radius);
    let score = |data: &[[f64; 3]]| {
        let e: Vec<f64> = data
            .iter()
            .map(|m| signed_error(cal.apply(*m), radius))
            .collect();
        error_stats(&e).unwrap()
    };
    let (inside, s) = (score(fit_half), score(held_out));
    eprintln!(
        "{} distinct samples, radius {radius:.2} uT, in-sample rmse {:.3} uT, held-out rmse {:.3} uT, cond(W) {:.3}, |b| {:.2} uT",
        mag.len(),
        inside.rmse,
        s.rmse,
        cal.condition_number(),
        cal.bias_norm()
    );
    assert!(inside.rmse < MAX_IN_SAMPLE_RMSE_UT, "{inside:?}");
    assert!(s.rmse < MAX_HELD_OUT_RMSE_UT, "{s:?}");
}
