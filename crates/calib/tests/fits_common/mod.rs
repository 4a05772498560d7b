//! The fit tests' logs: the `sim` crate's route (a level drive with two
//! disturbed tunnel sections) and rotation (a flat turn, then all
//! orientations), with the sensor each test chooses (its errors, noise and
//! mounting), seen as `calib::Inputs`, and the figures the tests check.
#![allow(dead_code)]

use calib::Calibration;
use nalgebra::{Rotation3, Vector3};

/// A simulated log as the fits see it, and its truth.
pub struct Sim {
    pub truth: Calibration,
    pub t: Vec<f64>,
    pub mag: Vec<[f64; 3]>,
    pub f_ref: Vec<f64>,
    pub ned: Vec<[f64; 3]>,
    pub accel: Vec<[f64; 3]>,
    /// GPS course (degrees) and speed (m/s); NaN without a recent fix.
    pub course: Vec<f64>,
    pub speed: Vec<f64>,
    /// Vehicle (or sensor, for rotation) roll, pitch, yaw, radians.
    pub attitude: Vec<[f64; 3]>,
    /// Magnetic declination per row, radians.
    pub declination: Vec<f64>,
    /// Inside a disturbed section.
    pub distorted: Vec<bool>,
    /// What the disturbance does to the field's magnitude, gauss: all a
    /// magnitude check can see of it (none, when it is across the field).
    pub magnitude_change_g: Vec<f64>,
}

fn simulate(
    test: sim::Test,
    seed: u64,
    truth: Calibration,
    mount: Option<sim::Mount>,
    noise_g: f64,
) -> Sim {
    let options = sim::Options {
        errors: Some(truth),
        noise_std_gauss: Some(noise_g),
        mount,
        jump: None,
        ..Default::default()
    };
    let s = sim::simulate_with(test, seed, &options).unwrap();
    let rows = &s.rows;
    // GPS speed and course on every row: the last fix's, up to half a
    // second old (the route's fixes come at 5 Hz, none in the tunnel).
    let mut last: Option<(f64, sim::Fix)> = None;
    let gps: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| {
            if let Some(f) = r.fix {
                last = Some((r.t_s, f));
            }
            match last {
                Some((t, f)) if r.t_s - t <= 0.5 => (f.speed_mps, f.course_deg.unwrap_or(f64::NAN)),
                _ => (f64::NAN, f64::NAN),
            }
        })
        .collect();
    Sim {
        truth,
        t: rows.iter().map(|r| r.t_s).collect(),
        mag: rows.iter().map(|r| r.mag_gauss).collect(),
        f_ref: rows.iter().map(|r| r.true_f_gauss).collect(),
        ned: rows.iter().map(|r| r.true_field_ned_gauss).collect(),
        accel: rows.iter().map(|r| r.accel_mps2).collect(),
        speed: gps.iter().map(|g| g.0).collect(),
        course: gps.iter().map(|g| g.1).collect(),
        attitude: rows
            .iter()
            .map(|r| [r.true_roll_deg, r.true_pitch_deg, r.true_heading_deg].map(f64::to_radians))
            .collect(),
        declination: rows
            .iter()
            .map(|r| (r.true_heading_deg - r.true_mag_heading_deg).to_radians())
            .collect(),
        distorted: rows
            .iter()
            .map(|r| r.disturbance_gauss.iter().any(|d| *d != 0.0))
            .collect(),
        magnitude_change_g: rows
            .iter()
            .map(|r| {
                let t = Vector3::from(r.true_mag_gauss);
                (t + Vector3::from(r.disturbance_gauss)).norm() - t.norm()
            })
            .collect(),
    }
}

/// The route, 50 Hz for 20 minutes, the sensor at `mount` (None: aligned
/// with the vehicle).
pub fn route(seed: u64, truth: Calibration, mount: Option<sim::Mount>, noise_g: f64) -> Sim {
    simulate(sim::Test::Route, seed, truth, mount, noise_g)
}

/// The rotation test, 7500 rows, no GPS motion.
pub fn rotation(seed: u64, truth: Calibration, noise_g: f64) -> Sim {
    simulate(sim::Test::Rotation, seed, truth, None, noise_g)
}

impl Sim {
    pub fn inputs(&self) -> calib::Inputs<'_> {
        calib::Inputs {
            mag: &self.mag,
            f_ref: &self.f_ref,
            field_ned: Some(&self.ned),
            accel: Some(&self.accel),
            course_deg: Some(&self.course),
            speed_mps: Some(&self.speed),
            t_s: &self.t,
        }
    }

    /// True heading (deg) from a calibration whose output is in the vehicle
    /// frame, tilt-compensated with the true attitude, so the figure
    /// measures the calibration only; RMS outside the disturbed sections.
    pub fn heading_rmse_deg(&self, cal: &dyn Fn(usize) -> Calibration) -> f64 {
        let mut s = 0.0;
        let mut n = 0;
        for i in 0..self.mag.len() {
            if self.distorted[i] {
                continue;
            }
            let mv = Vector3::from(cal(i).apply(self.mag[i]));
            let [roll, pitch, yaw] = self.attitude[i];
            let h = Rotation3::from_euler_angles(roll, pitch, 0.0) * mv;
            let est = self.declination[i] - h.y.atan2(h.x);
            let e = (est - yaw).to_degrees();
            let e = (e + 180.0).rem_euclid(360.0) - 180.0;
            s += e * e;
            n += 1;
        }
        (s / n as f64).sqrt()
    }

    /// RMSE of |m_cal| - F outside the disturbed sections.
    pub fn magnitude_rmse(&self, cal: &Calibration) -> f64 {
        let mut s = 0.0;
        let mut n = 0;
        for i in 0..self.mag.len() {
            if self.distorted[i] {
                continue;
            }
            let e = Vector3::from(cal.apply(self.mag[i])).norm() - self.f_ref[i];
            s += e * e;
            n += 1;
        }
        (s / n as f64).sqrt()
    }
}

/// An LSM303DLHC-like truth: z gain 980/1100 of x and y, offsets of a
/// tenth of a gauss, optional symmetric cross terms.
pub fn lsm303_truth(sym: bool) -> Calibration {
    let c = if sym { 0.03 } else { 0.0 };
    let s = [
        [1.02, c, -c / 2.0],
        [c, 0.97, c / 3.0],
        [-c / 2.0, c / 3.0, 0.89],
    ];
    // W = S^-1 is symmetric when S is.
    Calibration::from_forward(s, [0.12, -0.08, 0.15]).unwrap()
}

pub fn mounting(roll_deg: f64, pitch_deg: f64, yaw_deg: f64) -> sim::Mount {
    sim::Mount::from_roll_pitch_yaw_deg([roll_deg, pitch_deg, yaw_deg])
}

/// Largest |fitted - truth| / sigma over the W and b parameters of a fit.
pub fn worst_sigma(fit: &calib::batch::Fit, truth: &Calibration) -> (f64, &'static str) {
    worst_sigma_of(
        fit,
        truth,
        &["bx", "by", "bz", "w11", "w22", "w33", "w12", "w13", "w23"],
    )
}

/// As `worst_sigma`, over the named parameters only.
pub fn worst_sigma_of(
    fit: &calib::batch::Fit,
    truth: &Calibration,
    names: &[&str],
) -> (f64, &'static str) {
    let w = &truth.soft_iron;
    let mut worst = (0.0, "");
    for (j, name) in fit.param_names.iter().enumerate() {
        if !names.contains(name) {
            continue;
        }
        let t = match *name {
            "bx" => truth.bias[0],
            "by" => truth.bias[1],
            "bz" => truth.bias[2],
            "w11" => w[0][0],
            "w22" => w[1][1],
            "w33" => w[2][2],
            "w12" => w[0][1],
            "w13" => w[0][2],
            "w23" => w[1][2],
            _ => continue,
        };
        let z = (fit.params[j] - t).abs() / fit.param_sigma[j];
        if z > worst.0 {
            worst = (z, name);
        }
    }
    worst
}
