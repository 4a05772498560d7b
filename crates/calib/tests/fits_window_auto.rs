//! The window method's disturbance flags, and auto's choices.

mod fits_common;
use calib::auto::{choose, Method};
use calib::batch::{Model, FLAG_MAGNITUDE};
use calib::window::{fit_window, WindowOptions};
use fits_common::*;
use nalgebra::Matrix3;

/// Share of the distorted section the detector must flag.
const RECALL_MIN: f64 = 0.8;
/// Largest share of clean samples it may flag.
const FALSE_FLAGS_MAX: f64 = 0.02;

#[test]
fn window_flags_the_distortion_and_little_else() {
    let sim = car(
        11,
        lsm303_truth(false),
        Matrix3::identity(),
        0.002,
        600.0,
        20.0,
        0.2,
        (300.0, 345.0),
    );
    let fit = fit_window(&sim.inputs(), &WindowOptions::default()).unwrap();
    let track = fit.window.as_ref().unwrap();
    let (mut hit, mut n_dist, mut false_flags) = (0usize, 0usize, 0usize);
    for i in 0..sim.mag.len() {
        let flagged = fit.flags[i] & FLAG_MAGNITUDE != 0;
        if sim.distorted[i] {
            n_dist += 1;
            hit += usize::from(flagged);
        } else {
            false_flags += usize::from(flagged);
        }
    }
    let recall = hit as f64 / n_dist as f64;
    let false_rate = false_flags as f64 / (sim.mag.len() - n_dist) as f64;
    let h = sim.heading_rmse_deg(&|i| fit.calibration_for(i), &Matrix3::identity());
    eprintln!("window: {} windows, recall {recall:.3}, false flags {false_rate:.4}, heading rmse {h:.2} deg", track.calibrations.len());
    assert_eq!(track.index.len(), sim.mag.len());
    assert!(recall >= RECALL_MIN, "recall {recall}");
    assert!(false_rate <= FALSE_FLAGS_MAX, "false flags {false_rate}");
}

#[test]
fn auto_prefers_dip_then_vector_and_a_sphere_without_location() {
    let sim = car(
        5,
        lsm303_truth(false),
        Matrix3::identity(),
        0.002,
        300.0,
        20.0,
        0.0,
        (0.0, 0.0),
    );
    let c = choose(&sim.inputs());
    eprintln!("car: {} {} - {}", c.method.name(), c.model.name(), c.reason);
    assert_eq!(
        (c.method, c.model, c.use_dip),
        (Method::Batch, Model::Sym, true)
    );
    let mut no_accel = sim.inputs();
    no_accel.accel = None;
    let c = choose(&no_accel);
    eprintln!(
        "car without accelerometer: {} {} - {}",
        c.method.name(),
        c.model.name(),
        c.reason
    );
    assert_eq!(c.method, Method::Vector);
    let rot = rotation(2, lsm303_truth(true), 0.002, 2000);
    let mut sphere = rot.inputs();
    sphere.field_ned = None;
    let c = choose(&sphere);
    eprintln!(
        "rotation, no location: {} {} - {}",
        c.method.name(),
        c.model.name(),
        c.reason
    );
    assert_eq!((c.method, c.model), (Method::Batch, Model::Sym));
    assert!(c.reason.contains("sphere"));
}
