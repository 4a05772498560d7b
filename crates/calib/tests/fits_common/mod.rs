//! A small synthetic generator for the fit tests (the real simulator crate
//! depends on calib, so it cannot be used here): a level car driving turns
//! that cover all headings, and a sensor rotated through all orientations.
#![allow(dead_code, clippy::too_many_arguments)]

use calib::Calibration;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// Montreal, May 2015 (gauss, NED): F about 0.543 G, D about -14 deg.
pub const FIELD_NED_G: [f64; 3] = [0.1800, -0.0460, 0.5100];
pub const G: f64 = 9.80665;

/// SplitMix64 with Box-Muller, enough for reproducible test noise.
pub struct Rng(u64);
impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
    pub fn vec3(&mut self, sigma: f64) -> Vector3<f64> {
        Vector3::new(self.normal(), self.normal(), self.normal()) * sigma
    }
}

/// The truth and the log.
pub struct Sim {
    pub truth: Calibration,
    /// Sensor -> vehicle.
    pub mounting: Matrix3<f64>,
    pub noise_g: f64,
    pub t: Vec<f64>,
    pub mag: Vec<[f64; 3]>,
    pub f_ref: Vec<f64>,
    pub ned: Vec<[f64; 3]>,
    pub accel: Vec<[f64; 3]>,
    pub course: Vec<f64>,
    pub speed: Vec<f64>,
    /// Vehicle (or sensor, for rotation) attitude: roll, pitch, yaw, radians.
    pub attitude: Vec<[f64; 3]>,
    pub distorted: Vec<bool>,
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
    /// frame (sensor frame through `to_vehicle`), tilt-compensated with the
    /// true attitude, so the figure measures the calibration only.
    pub fn heading_rmse_deg(
        &self,
        cal: &dyn Fn(usize) -> Calibration,
        to_vehicle: &Matrix3<f64>,
    ) -> f64 {
        let decl = FIELD_NED_G[1].atan2(FIELD_NED_G[0]);
        let mut s = 0.0;
        let mut n = 0;
        for i in 0..self.mag.len() {
            if self.distorted[i] {
                continue;
            }
            let mv = to_vehicle * Vector3::from(cal(i).apply(self.mag[i]));
            let [roll, pitch, yaw] = self.attitude[i];
            let h = Rotation3::from_euler_angles(roll, pitch, 0.0) * mv;
            let est = decl - h.y.atan2(h.x);
            let e = (est - yaw).to_degrees();
            let e = (e + 180.0).rem_euclid(360.0) - 180.0;
            s += e * e;
            n += 1;
        }
        (s / n as f64).sqrt()
    }

    /// RMSE of |m_cal| - F outside the distorted sections.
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

    fn push(
        &mut self,
        rng: &mut Rng,
        t: f64,
        c_nv: Rotation3<f64>,
        accel_v: Vector3<f64>,
        extra_ned: Vector3<f64>,
        att: [f64; 3],
        course: f64,
        speed: f64,
    ) {
        let r_vs = self.mounting.transpose();
        let field = Vector3::from(FIELD_NED_G);
        let me_s = r_vs * (c_nv.inverse() * (field + extra_ned));
        let s = Matrix3::from_fn(|i, j| self.truth.forward_matrix().unwrap()[i][j]);
        let m = s * me_s + Vector3::from(self.truth.bias) + rng.vec3(self.noise_g);
        let g_v = c_nv.inverse() * Vector3::new(0.0, 0.0, G);
        let f_s = r_vs * (accel_v - g_v) + rng.vec3(0.03);
        self.t.push(t);
        self.mag.push([m.x, m.y, m.z]);
        self.f_ref.push(field.norm());
        self.ned.push(FIELD_NED_G);
        self.accel.push([f_s.x, f_s.y, f_s.z]);
        self.course.push(course);
        self.speed.push(speed);
        self.attitude.push(att);
        self.distorted.push(extra_ned.norm() > 0.0);
    }

    fn empty(truth: Calibration, mounting: Matrix3<f64>, noise_g: f64) -> Sim {
        Sim {
            truth,
            mounting,
            noise_g,
            t: vec![],
            mag: vec![],
            f_ref: vec![],
            ned: vec![],
            accel: vec![],
            course: vec![],
            speed: vec![],
            attitude: vec![],
            distorted: vec![],
        }
    }
}

/// A car: `duration_s` at `rate_hz`, straight stretches and turns of
/// 45 to 270 degrees covering all headings, a few degrees of roll and pitch,
/// and an additive distortion of `distortion_g` (NED, constant) between
/// `dist_span_s`.
pub fn car(
    seed: u64,
    truth: Calibration,
    mounting: Matrix3<f64>,
    noise_g: f64,
    duration_s: f64,
    rate_hz: f64,
    distortion_g: f64,
    dist_span_s: (f64, f64),
) -> Sim {
    let mut rng = Rng::new(seed);
    let mut sim = Sim::empty(truth, mounting, noise_g);
    let dt = 1.0 / rate_hz;
    let turns = [
        90.0, -90.0, 135.0, 45.0, -135.0, 270.0, -45.0, 90.0, 180.0, -90.0,
    ];
    let mut yaw: f64 = rng.uniform() * 360.0;
    let mut seg_left = 8.0;
    let mut turning = 0.0f64; // degrees left to turn
    let mut k = 0;
    let extra = Vector3::new(0.6, 0.5, -0.62).normalize() * distortion_g;
    let mut t = 0.0;
    while t < duration_s {
        let rate_dps = if turning.abs() > 0.0 {
            let r = 12.0f64.copysign(turning);
            let step = r * dt;
            if step.abs() >= turning.abs() {
                let s = turning / dt;
                turning = 0.0;
                s
            } else {
                turning -= step;
                r
            }
        } else {
            seg_left -= dt;
            if seg_left <= 0.0 {
                turning = turns[k % turns.len()];
                k += 1;
                seg_left = 8.0 + rng.uniform() * 14.0;
            }
            0.0
        };
        yaw = (yaw + rate_dps * dt).rem_euclid(360.0);
        let speed = 13.0 + 4.0 * (std::f64::consts::TAU * t / 97.0).sin()
            - if rate_dps != 0.0 { 4.0 } else { 0.0 };
        let dv = 4.0 * std::f64::consts::TAU / 97.0 * (std::f64::consts::TAU * t / 97.0).cos();
        let pitch = 2.0f64.to_radians() * (std::f64::consts::TAU * t / 61.0).sin();
        let roll = 1.5f64.to_radians() * (std::f64::consts::TAU * t / 43.0).sin();
        let c_nv = Rotation3::from_euler_angles(roll, pitch, yaw.to_radians());
        let accel_v = Vector3::new(dv, speed * rate_dps.to_radians(), 0.0);
        let d = if t >= dist_span_s.0 && t < dist_span_s.1 {
            extra
        } else {
            Vector3::zeros()
        };
        let course = (yaw + 0.2 * rng.normal()).rem_euclid(360.0);
        sim.push(
            &mut rng,
            t,
            c_nv,
            accel_v,
            d,
            [roll, pitch, yaw.to_radians()],
            course,
            speed,
        );
        t += dt;
    }
    sim
}

/// The rotation test: a sensor at rest-ish, turned through all orientations
/// (a flat 360 turn, then tumbling), at a fixed place; no GPS motion.
pub fn rotation(seed: u64, truth: Calibration, noise_g: f64, n: usize) -> Sim {
    let mut rng = Rng::new(seed);
    let mut sim = Sim::empty(truth, Matrix3::identity(), noise_g);
    for i in 0..n {
        let u = i as f64 / n as f64;
        let (roll, pitch, yaw) = if u < 0.25 {
            (0.0, 0.0, u * 4.0 * std::f64::consts::TAU)
        } else {
            let s = (u - 0.25) * 4.0 / 3.0;
            (
                s * 17.3 + 0.3 * (s * 40.0).sin(),
                (s * 23.1).sin() * 1.4,
                s * 11.7,
            )
        };
        let c_nv = Rotation3::from_euler_angles(roll, pitch, yaw);
        sim.push(
            &mut rng,
            i as f64 * 0.05,
            c_nv,
            Vector3::zeros(),
            Vector3::zeros(),
            [roll, pitch, yaw],
            f64::NAN,
            0.0,
        );
    }
    sim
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

pub fn mounting(roll_deg: f64, pitch_deg: f64, yaw_deg: f64) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(
        roll_deg.to_radians(),
        pitch_deg.to_radians(),
        yaw_deg.to_radians(),
    )
    .matrix()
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
