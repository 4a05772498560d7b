//! An embedder's calibration: columns in memory (no files), one
//! calibration, then the saved parameters applied row by row as a device
//! would apply them to each new sample.
//!
//!     cargo run --release -p engine --example embed
//!
//! The arrays here come from the simulated drive (`sim`); a program would
//! take them from its own sensors. The calibrated field equals
//! `magswarm calibrate` on the same log to the bit (a test in the binary's
//! crate checks it), since both call the same library.

use engine::{calibrate, EngineError, Options, Reference, ReferenceSpec, RowCalibrator, RowOut};
use engine::{Sample, Samples};

/// The columns an embedder holds, units in the names; NaN where a row has no
/// GPS fix, speed or course.
pub struct Arrays {
    /// Seconds, increasing.
    pub t_s: Vec<f64>,
    /// UTC of `t_s = 0`, Unix seconds.
    pub start_unix_s: f64,
    /// Raw magnetometer, sensor frame, gauss.
    pub mag_gauss: Vec<[f64; 3]>,
    /// GPS latitude, longitude (degrees) and height above the ellipsoid (m).
    pub lat_deg: Vec<f64>,
    /// Longitude, degrees.
    pub lon_deg: Vec<f64>,
    /// Height, metres.
    pub height_m: Vec<f64>,
    /// Accelerometer, sensor frame, m/s^2 (specific force).
    pub accel_mps2: Vec<[f64; 3]>,
    /// GPS ground speed, m/s.
    pub speed_mps: Vec<f64>,
    /// GPS course, degrees from true north.
    pub course_deg: Vec<f64>,
}

/// Calibrates `a` (method `auto` against IGRF-14, `seed`), then applies the
/// resulting parameters to every row, one at a time.
pub fn calibrate_then_apply(a: &Arrays, seed: u64) -> Result<Vec<RowOut>, EngineError> {
    let samples = Samples::new(
        "arrays",
        logio::MagUnit::Gauss,
        a.t_s.clone(),
        a.mag_gauss.clone(),
    )?
    .with_start_unix_s(a.start_unix_s)
    .with_positions(&a.lat_deg, &a.lon_deg, &a.height_m)?
    .with_accel(&a.accel_mps2)?
    .with_speed_mps(&a.speed_mps)?
    .with_course_deg(&a.course_deg)?;
    let igrf = ReferenceSpec::builtin("igrf14").expect("a built-in model");
    let options = Options::new(samples.unit()).with_seed(seed);
    let params = calibrate(&samples, &igrf, &options, |_, _| true)?.params(samples.unit())?;

    // Row by row: the saved parameters, the model field along the track.
    let mut rows = RowCalibrator::from_params(&params, Reference::build(&samples, &igrf)?);
    let mut out = Vec::with_capacity(a.t_s.len());
    for i in 0..a.t_s.len() {
        out.push(rows.push(&Sample {
            t_s: a.t_s[i],
            mag: a.mag_gauss[i],
            gravity: Some(a.accel_mps2[i]), // the raw reading: no smoothing here
            speed_mps: a.speed_mps[i],
            course_deg: a.course_deg[i],
            section: 0,
        }));
    }
    Ok(out)
}

#[allow(dead_code)] // the binary's test includes this file for `calibrate_then_apply`
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sim = sim::simulate(sim::Test::Route, 1)?;
    let gps = |f: fn(&sim::Fix) -> f64| -> Vec<f64> {
        sim.rows
            .iter()
            .map(|r| r.fix.as_ref().map_or(f64::NAN, f))
            .collect()
    };
    let arrays = Arrays {
        t_s: sim.rows.iter().map(|r| r.t_s).collect(),
        start_unix_s: sim.rows[0].unix_ms as f64 / 1000.0 - sim.rows[0].t_s,
        mag_gauss: sim.rows.iter().map(|r| r.mag_gauss).collect(),
        lat_deg: gps(|f| f.position.lat_deg),
        lon_deg: gps(|f| f.position.lon_deg),
        height_m: gps(|f| f.position.height_m),
        accel_mps2: sim.rows.iter().map(|r| r.accel_mps2).collect(),
        speed_mps: gps(|f| f.speed_mps),
        course_deg: gps(|f| f.course_deg.unwrap_or(f64::NAN)),
    };
    let rows = calibrate_then_apply(&arrays, 1)?;
    let d: Vec<f64> = rows
        .iter()
        .zip(&sim.rows)
        .filter(|(r, s)| r.heading_true_deg.is_finite() && s.disturbance_gauss == [0.0; 3])
        .map(|(r, s)| calib::heading::wrap_180(r.heading_true_deg - s.true_heading_deg))
        .collect();
    let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
    println!(
        "{} rows calibrated; heading against the truth outside the distorted sections: {rms:.2} deg RMS",
        rows.len()
    );
    Ok(())
}
