//! Held-out check on a real recording (skipped when the file is absent):
//! x-io IMU turned by hand, no location, so the reference is a sphere.
//! Fit on the first half, score the magnitude RMSE on the second half.

use calib::batch::{fit_batch, BatchOptions, Model};
use nalgebra::Vector3;

#[path = "../../logio/tests/it/shared.rs"]
mod shared;

/// The target: the best baseline measured (a bounded symmetric fit), uT.
const HELD_OUT_RMSE_MAX_UT: f64 = 2.25;

/// Times, magnetometer (uT), accelerometer (m/s^2).
type Log = (Vec<f64>, Vec<[f64; 3]>, Vec<[f64; 3]>);

fn load() -> Option<Log> {
    let text = std::fs::read_to_string(shared::path(shared::ROT_XIO)?).unwrap();
    let (mut t, mut m, mut a) = (vec![], vec![], vec![]);
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.trim().parse().unwrap_or(f64::NAN))
            .collect();
        let mag = [v[1], v[2], v[3]];
        // The magnetometer updates at ~20 Hz in 100 Hz rows: keep new values only.
        if m.last() == Some(&mag) {
            continue;
        }
        t.push(v[0]);
        m.push(mag);
        a.push([v[4], v[5], v[6]]);
    }
    Some((t, m, a))
}

#[test]
fn rot_xio_fusion_held_out_magnitude() {
    let Some((t, m, a)) = load() else {
        return;
    };
    let half = m.len() / 2;
    // Sphere reference: a constant radius, the median raw magnitude (the
    // source values look partly calibrated already); the fit's scale absorbs
    // the rest.
    let radius = {
        let mut r: Vec<f64> = m[..half].iter().map(|v| Vector3::from(*v).norm()).collect();
        r.sort_by(f64::total_cmp);
        r[r.len() / 2]
    };
    let f = vec![radius; half];
    let mut best = f64::INFINITY;
    for (model, use_dip) in [
        (Model::Bias, false),
        (Model::Diag, false),
        (Model::Sym, false),
        (Model::Sym, true),
    ] {
        let inputs = calib::Inputs {
            mag: &m[..half],
            f_ref: &f,
            field_ned: None,
            accel: Some(&a[..half]),
            course_deg: None,
            speed_mps: None,
            t_s: &t[..half],
        };
        let fit = fit_batch(
            &inputs,
            &BatchOptions {
                model,
                use_dip,
                ..Default::default()
            },
        );
        let fit = match fit {
            Ok(fit) => fit,
            Err(e) if model != Model::Sym => {
                eprintln!("{} dip {use_dip}: {e}", model.name());
                continue;
            }
            Err(e) => panic!("sym fit failed: {e}"),
        };
        // Held out: the fitted radius is the mean calibrated magnitude on the
        // first half (what `--reference sphere` writes as its radius).
        let r_fit = m[..half]
            .iter()
            .map(|v| Vector3::from(fit.calibration.apply(*v)).norm())
            .sum::<f64>()
            / half as f64;
        let e: Vec<f64> = m[half..]
            .iter()
            .map(|v| Vector3::from(fit.calibration.apply(*v)).norm() - r_fit)
            .collect();
        let rmse = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
        eprintln!("{} dip {use_dip}: held-out magnitude rmse {rmse:.3} uT (radius {r_fit:.2} uT, cond {:.2})", model.name(), fit.calibration.condition_number());
        best = best.min(rmse);
    }
    assert!(best <= HELD_OUT_RMSE_MAX_UT, "best held-out rmse {best} uT");
}
