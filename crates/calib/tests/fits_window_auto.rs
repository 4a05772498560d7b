//! The window method's disturbance flags, and auto's choices.

mod fits_common;
use calib::auto::{choose, Method};
use calib::batch::{Model, FLAG_MAGNITUDE};
use calib::window::{fit_window, WindowOptions};
use fits_common::*;

/// Share of the distorted samples the detector must flag, of those whose
/// magnitude the disturbance changes by more than `VISIBLE_NOISES` noise
/// sigmas (a magnitude check cannot see a disturbance across the field).
const RECALL_MIN: f64 = 0.8;
const VISIBLE_NOISES: f64 = 10.0;
/// Largest share of clean samples it may flag.
const FALSE_FLAGS_MAX: f64 = 0.02;
const NOISE_G: f64 = 0.002;

#[test]
fn window_flags_the_distortion_and_little_else() {
    let sim = route(11, lsm303_truth(false), None, NOISE_G);
    let fit = fit_window(&sim.inputs(), &WindowOptions::default()).unwrap();
    let track = fit.window.as_ref().unwrap();
    let (mut hit, mut n_visible, mut n_clean, mut false_flags) = (0usize, 0usize, 0usize, 0usize);
    for i in 0..sim.mag.len() {
        let flagged = fit.flags[i] & FLAG_MAGNITUDE != 0;
        if !sim.distorted[i] {
            n_clean += 1;
            false_flags += usize::from(flagged);
        } else if sim.magnitude_change_g[i].abs() > VISIBLE_NOISES * NOISE_G {
            n_visible += 1;
            hit += usize::from(flagged);
        }
    }
    let recall = hit as f64 / n_visible as f64;
    let false_rate = false_flags as f64 / n_clean as f64;
    let n_dist = sim.distorted.iter().filter(|d| **d).count();
    eprintln!("window: {n_visible} of {n_dist} distorted samples visible in the magnitude");
    let h = sim.heading_rmse_deg(&|i| fit.calibration_for(i));
    eprintln!("window: {} windows, recall {recall:.3}, false flags {false_rate:.4}, heading rmse {h:.2} deg", track.calibrations.len());
    assert_eq!(track.index.len(), sim.mag.len());
    assert!(recall >= RECALL_MIN, "recall {recall}");
    assert!(false_rate <= FALSE_FLAGS_MAX, "false flags {false_rate}");
}

#[test]
fn auto_prefers_vector_with_dip_for_a_moving_vehicle_and_a_sphere_without_location() {
    let sim = route(5, lsm303_truth(false), None, NOISE_G);
    let c = choose(&sim.inputs());
    eprintln!("car: {} {} - {}", c.method.name(), c.model.name(), c.reason);
    // A moving vehicle: the vector method (which finds the mount), with the
    // dip of the quasi-static samples.
    assert_eq!(
        (c.method, c.model, c.use_dip),
        (Method::Vector, Model::Sym, true)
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
    let rot = rotation(2, lsm303_truth(true), NOISE_G);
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
