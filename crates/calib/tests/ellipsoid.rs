//! Li & Griffiths ellipsoid fit: recovers a known symmetric soft iron and bias.

use calib::ellipsoid::{self, fit_quadric};
use calib::reference::SphereReference;
use calib::{CalibError, Calibration, Inputs};
use proptest::prelude::*;

const F_G: f64 = 0.54;
/// With 3 mG of noise on 0.54 G and 2000 points, W and b come back to a few 1e-3.
const NOISY_TOL_W: f64 = 5e-3;
const NOISY_TOL_B_G: f64 = 2e-3;
/// Without noise the fit is exact up to rounding.
const EXACT_TOL: f64 = 1e-8;

/// Points spread evenly over the sphere (Fibonacci lattice), radius `F_G`.
fn sphere(n: usize) -> Vec<[f64; 3]> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let (s, c) = (golden * i as f64).sin_cos();
            [F_G * r * c, F_G * r * s, F_G * z]
        })
        .collect()
}

fn inputs<'a>(mag: &'a [[f64; 3]], f_ref: &'a [f64], t_s: &'a [f64]) -> Inputs<'a> {
    Inputs {
        mag,
        f_ref,
        field_ned: None,
        accel: None,
        course_deg: None,
        speed_mps: None,
        t_s,
    }
}

fn fit_and_compare(truth: &Calibration, noise: f64, tol_w: f64, tol_b: f64) {
    let mut state = 99u64;
    let mag: Vec<[f64; 3]> = sphere(2000)
        .into_iter()
        .map(|me| {
            let m = truth.simulate(me).unwrap();
            std::array::from_fn(|j| {
                state = calib::per_sample::sample_seed(state, j as u64);
                m[j] + noise * ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 12f64.sqrt()
            })
        })
        .collect();
    let f_ref = vec![F_G; mag.len()];
    let t_s: Vec<f64> = (0..mag.len()).map(|i| i as f64 * 0.02).collect();
    let got = ellipsoid::calibrate(&inputs(&mag, &f_ref, &t_s)).unwrap();
    for r in 0..3 {
        assert!(
            (got.bias[r] - truth.bias[r]).abs() < tol_b,
            "bias {:?} vs {:?}",
            got.bias,
            truth.bias
        );
        for c in 0..3 {
            let d = (got.soft_iron[r][c] - truth.soft_iron[r][c]).abs();
            assert!(
                d < tol_w,
                "W[{r}][{c}]: {:?} vs {:?}",
                got.soft_iron,
                truth.soft_iron
            );
        }
    }
}

fn symmetric(d: [f64; 3], off: [f64; 3], bias: [f64; 3]) -> Calibration {
    Calibration {
        bias,
        soft_iron: [
            [d[0], off[0], off[1]],
            [off[0], d[1], off[2]],
            [off[1], off[2], d[2]],
        ],
    }
}

#[test]
fn recovers_symmetric_soft_iron_and_bias_with_noise() {
    let truth = symmetric([1.1, 0.9, 1.05], [0.04, -0.03, 0.06], [0.12, -0.2, 0.05]);
    fit_and_compare(&truth, 0.003, NOISY_TOL_W, NOISY_TOL_B_G);
}

#[test]
fn same_fit_in_nanotesla() {
    // Scaling the data must not change the answer (the fit normalises).
    let truth = symmetric([1.1, 0.9, 1.05], [0.04, -0.03, 0.06], [0.12, -0.2, 0.05]);
    let mag: Vec<[f64; 3]> = sphere(500)
        .into_iter()
        .map(|me| truth.simulate(me).unwrap().map(|v| v * 1e5))
        .collect();
    let e = fit_quadric(&mag).unwrap();
    for j in 0..3 {
        assert!((e.center[j] / 1e5 - truth.bias[j]).abs() < EXACT_TOL);
    }
    let r = SphereReference::fit(&mag).unwrap().radius;
    // Volume-preserving radius: F / det(W)^(1/3).
    let det = magtypes::mat3::det(&truth.soft_iron);
    assert!((r / 1e5 - F_G / det.cbrt()).abs() < EXACT_TOL, "{r}");
}

#[test]
fn level_turning_only_is_a_clear_failure() {
    // A flat circle: the quadric is undetermined.
    let mag: Vec<[f64; 3]> = (0..360)
        .map(|d| {
            let (s, c) = (d as f64).to_radians().sin_cos();
            [0.2 * c + 0.1, 0.2 * s, 0.5]
        })
        .collect();
    let err = fit_quadric(&mag).unwrap_err();
    eprintln!("{err}");
    assert!(matches!(err, CalibError::FitFailed { .. }), "{err}");
    assert!(matches!(
        fit_quadric(&mag[..5]),
        Err(CalibError::TooFewSamples { .. })
    ));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn fit_of_simulated_truth_recovers_truth(
        d in proptest::array::uniform3(0.8f64..1.25),
        off in proptest::array::uniform3(-0.08f64..0.08),
        bias in proptest::array::uniform3(-0.5f64..0.5),
    ) {
        let truth = symmetric(d, off, bias);
        fit_and_compare(&truth, 0.0, EXACT_TOL, EXACT_TOL);
    }
}
