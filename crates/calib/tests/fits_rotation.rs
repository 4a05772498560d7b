//! The rotation test (full orientation coverage) and fit(simulate(truth)).

mod fits_common;
use calib::batch::{fit_batch, BatchOptions, Model};
use fits_common::*;
use proptest::prelude::*;

/// The bound: magnitude RMSE within 1.2 x the noise.
const NOISE_RATIO_MAX: f64 = 1.2;
const NOISE_G: f64 = 0.002;

#[test]
fn rotation_magnitude_rmse_at_the_noise_and_parameters_within_3_sigma() {
    let sim = rotation(3, lsm303_truth(true), NOISE_G);
    let fit = fit_batch(
        &sim.inputs(),
        &BatchOptions {
            model: Model::Sym,
            ..Default::default()
        },
    )
    .unwrap();
    let rmse = sim.magnitude_rmse(&fit.calibration);
    let (z, name) = worst_sigma(&fit, &sim.truth);
    eprintln!("rotation sym: magnitude rmse {rmse:.5} G (noise {NOISE_G}), worst param {name} at {z:.2} sigma");
    assert!(rmse <= NOISE_RATIO_MAX * NOISE_G, "rmse {rmse}");
    assert!(z <= 3.0, "{name} at {z} sigma");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]
    #[test]
    fn fit_of_simulate_recovers_a_plausible_truth(
        b in prop::array::uniform3(-0.3f64..0.3),
        s in prop::array::uniform3(0.8f64..1.25),
        c in -0.05f64..0.05,
        seed in 0u64..1000,
    ) {
        let scale = [[s[0], c, 0.0], [c, s[1], -c], [0.0, -c, s[2]]];
        let truth = calib::Calibration::from_forward(scale, b).unwrap();
        let sim = rotation(seed, truth, NOISE_G);
        let fit = fit_batch(&sim.inputs(), &BatchOptions { model: Model::Sym, seed, ..Default::default() }).unwrap();
        let (z, name) = worst_sigma(&fit, &truth);
        prop_assert!(z <= 4.0, "{} at {} sigma", name, z);
    }
}
