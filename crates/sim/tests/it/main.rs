//! Integration tests of the simulated experiments (one test binary).

// Index loops over the three axes read as the maths does.
#![allow(clippy::needless_range_loop)]

mod files;
mod phone;
mod rotation;
mod route;

use std::sync::OnceLock;

use sim::Simulation;

/// The route and rotation of seed 1, made once for all tests.
pub(crate) fn route_1() -> &'static Simulation {
    static SIM: OnceLock<Simulation> = OnceLock::new();
    SIM.get_or_init(|| sim::route(1).expect("route simulates"))
}

pub(crate) fn rotation_1() -> &'static Simulation {
    static SIM: OnceLock<Simulation> = OnceLock::new();
    SIM.get_or_init(|| sim::rotation(1).expect("rotation simulates"))
}

pub(crate) fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The model field F at a row's true place and time, gauss, computed here
/// directly (not through the simulation's one-second interpolation).
pub(crate) fn model_f_gauss(row: &sim::Row) -> f64 {
    let p = geomag::Geodetic::new(
        row.position.lat_deg,
        row.position.lon_deg,
        row.position.height_m / 1000.0,
    )
    .unwrap();
    let t = geomag::DecimalYear::from_unix_seconds(row.unix_ms as f64 / 1000.0).unwrap();
    geomag::Model::igrf14().field(&p, t).unwrap().f_nt / 1e5
}

/// Raw minus the error model `S (true + d) + b`: what is left is noise and
/// the ADC (and clipping).
pub(crate) fn residual(sim: &Simulation, row: &sim::Row) -> [f64; 3] {
    let ext = [0, 1, 2].map(|j| row.true_mag_gauss[j] + row.disturbance_gauss[j]);
    let model = magtypes::mat3::mul_mv(&sim.truth.s_matrix, ext);
    [0, 1, 2].map(|j| row.mag_gauss[j] - model[j] - sim.truth.bias[j])
}
