//! The simulated LSM303DLHC-like sensor: magnetometer errors drawn from the
//! seed, white noise, quantisation and clipping; an accelerometer with noise
//! and 1 mg steps.

use serde::{Deserialize, Serialize};

use crate::linalg::{self, Mat3, Vec3};
use crate::rng::Rng;
use crate::STANDARD_GRAVITY_MPS2;

/// The sensor's fixed characteristics (the same for every seed).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensorSpec {
    /// Magnetometer full scale, gauss: readings clip at +-this value.
    pub range_gauss: f64,
    /// Magnetometer resolution, LSB per gauss, per sensor axis.
    pub lsb_per_gauss: [f64; 3],
    /// Magnetometer white-noise standard deviation per axis, gauss.
    pub noise_std_gauss: f64,
    /// Magnetometer (and accelerometer) output rate, Hz.
    pub rate_hz: f64,
    /// Accelerometer full scale, m/s^2 (+-2 g).
    pub accel_range_mps2: f64,
    /// Accelerometer step, m/s^2 (1 mg).
    pub accel_lsb_mps2: f64,
    /// Accelerometer white-noise standard deviation per axis, m/s^2, at rest
    /// (the route adds vehicle vibration on top).
    pub accel_noise_std_mps2: f64,
}

/// The LSM303DLHC at its +-1.3 G gain (1100 LSB/G on x and y, 980 on z),
/// with 3 mG of noise, 50 Hz; the accelerometer at +-2 g, 1 mg/LSB.
pub const LSM303DLHC: SensorSpec = SensorSpec {
    range_gauss: 1.3,
    lsb_per_gauss: [1100.0, 1100.0, 980.0],
    noise_std_gauss: 0.003,
    rate_hz: 50.0,
    accel_range_mps2: 2.0 * STANDARD_GRAVITY_MPS2,
    accel_lsb_mps2: 0.001 * STANDARD_GRAVITY_MPS2,
    accel_noise_std_mps2: 0.02,
};

/// A phone's raw magnetometer (an AK09918-like part: +-4912 uT, 0.15 uT
/// steps, 0.3 uT of noise) at 50 Hz, and its accelerometer (+-8 g, 16 bits).
pub const PHONE: SensorSpec = SensorSpec {
    range_gauss: 49.12,
    lsb_per_gauss: [1.0 / 0.0015; 3],
    noise_std_gauss: 0.003,
    rate_hz: 50.0,
    accel_range_mps2: 8.0 * STANDARD_GRAVITY_MPS2,
    accel_lsb_mps2: 16.0 * STANDARD_GRAVITY_MPS2 / 65536.0,
    accel_noise_std_mps2: 0.02,
};

/// A phone's hard iron per axis, gauss (log-uniform in size, either sign).
const PHONE_BIAS_GAUSS: (f64, f64) = (0.5, 20.0);
const PHONE_SCALE: (f64, f64) = (0.93, 1.07);
const PHONE_CROSS_MAX: f64 = 0.03;

/// Ranges the per-seed errors are drawn from (uniformly).
const BIAS_MAX_GAUSS: f64 = 0.3;
const SCALE_MIN: f64 = 0.8;
const SCALE_MAX: f64 = 1.2;
const CROSS_MAX: f64 = 0.05;
const MISALIGNMENT_MAX_DEG: f64 = 0.5;

/// The magnetometer's errors for one seed: `m = S (me + d) + b + n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SensorErrors {
    pub bias: Vec3,
    /// Forward matrix S = R(misalignment) * (symmetric soft iron and scale).
    pub s: Mat3,
    /// W = S^-1, so that `m_cal = W (m - b)`.
    pub w: Mat3,
    /// Small rotations about x, y, z, degrees, folded into S.
    pub misalignment_deg: Vec3,
}

impl SensorErrors {
    /// The errors a calibration undoes: `S = W^-1`, no misalignment of its
    /// own; `None` when `W` is singular or not finite.
    pub(crate) fn given(c: &magtypes::Calibration) -> Option<SensorErrors> {
        Some(SensorErrors {
            bias: c.bias,
            s: c.forward_matrix()?,
            w: c.soft_iron,
            misalignment_deg: [0.0; 3],
        })
    }

    /// Draws the hard iron (each component in +-0.3 G), a symmetric soft-iron
    /// and scale matrix (diagonal 0.8..1.2, off-diagonal +-0.05) and a
    /// misalignment of up to 0.5 degree about each axis.
    pub(crate) fn draw(rng: &mut Rng) -> SensorErrors {
        let bias = [0; 3].map(|_| rng.range(-BIAS_MAX_GAUSS, BIAS_MAX_GAUSS));
        Self::with_soft_iron(rng, bias, (SCALE_MIN, SCALE_MAX), CROSS_MAX)
    }

    /// A raw phone magnetometer's errors: hard iron of 0.5 to 20 G on each
    /// axis (log-uniform in size, either sign: the phone's own magnets and
    /// speaker), a milder soft iron (diagonal 0.93..1.07, off-diagonal
    /// +-0.03) and the same misalignment.
    pub(crate) fn draw_phone(rng: &mut Rng) -> SensorErrors {
        let (lo, hi) = PHONE_BIAS_GAUSS;
        let bias = [0; 3].map(|_| {
            let size = lo * libm::exp(rng.uniform() * libm::log(hi / lo));
            if rng.uniform() < 0.5 {
                -size
            } else {
                size
            }
        });
        Self::with_soft_iron(rng, bias, PHONE_SCALE, PHONE_CROSS_MAX)
    }

    fn with_soft_iron(
        rng: &mut Rng,
        bias: Vec3,
        scale: (f64, f64),
        cross_max: f64,
    ) -> SensorErrors {
        let diag = [0; 3].map(|_| rng.range(scale.0, scale.1));
        let [xy, xz, yz] = [0; 3].map(|_| rng.range(-cross_max, cross_max));
        let sym = [[diag[0], xy, xz], [xy, diag[1], yz], [xz, yz, diag[2]]];
        let misalignment_deg =
            [0; 3].map(|_| rng.range(-MISALIGNMENT_MAX_DEG, MISALIGNMENT_MAX_DEG));
        let [rx, ry, rz] = misalignment_deg.map(f64::to_radians);
        let r = linalg::body_to_ned(rx, ry, rz);
        let s = linalg::mul_mm(&r, &sym);
        // Diagonally dominant by construction (0.8 - 2 * 0.05 * 1.01 > 0).
        let w = linalg::inverse(&s).unwrap_or(linalg::IDENTITY);
        SensorErrors {
            bias,
            s,
            w,
            misalignment_deg,
        }
    }
}

impl SensorSpec {
    /// One magnetometer reading of the external field `field_sensor`
    /// (gauss, sensor frame, Earth plus disturbance): errors, noise, then the
    /// ADC (round to the step, clip to the range). Returns the reading and
    /// whether any axis clipped.
    pub(crate) fn magnetometer(
        &self,
        errors: &SensorErrors,
        field_sensor: Vec3,
        rng: &mut Rng,
    ) -> (Vec3, bool) {
        let analog = linalg::add(linalg::mul_mv(&errors.s, field_sensor), errors.bias);
        let mut clipped = false;
        let mut out = [0.0; 3];
        for j in 0..3 {
            let noisy = analog[j] + self.noise_std_gauss * rng.normal();
            let (v, c) = adc(noisy, 1.0 / self.lsb_per_gauss[j], self.range_gauss);
            out[j] = v;
            clipped |= c;
        }
        (out, clipped)
    }

    /// One accelerometer reading of the specific force `f_sensor` (m/s^2,
    /// sensor frame) with white noise of `noise_std_mps2`.
    pub(crate) fn accelerometer(&self, f_sensor: Vec3, noise_std_mps2: f64, rng: &mut Rng) -> Vec3 {
        f_sensor.map(|f| {
            adc(
                f + noise_std_mps2 * rng.normal(),
                self.accel_lsb_mps2,
                self.accel_range_mps2,
            )
            .0
        })
    }
}

/// Rounds `x` to a whole number of `step`s and clips to the largest count
/// within `range`; says whether it clipped.
fn adc(x: f64, step: f64, range: f64) -> (f64, bool) {
    let max_count = libm::floor(range / step + 1e-9);
    let count = libm::round(x / step);
    if count > max_count {
        (max_count * step, true)
    } else if count < -max_count {
        (-max_count * step, true)
    } else {
        (count * step, false)
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops over the three axes
mod tests {
    use super::*;
    use crate::rng::Stream;
    use approx::assert_relative_eq;

    const TOL: f64 = 1e-12;

    #[test]
    fn adc_rounds_to_the_step() {
        let step = 1.0 / 1100.0;
        let (v, c) = adc(0.5004, step, 1.3);
        assert!(!c);
        assert_relative_eq!(v, 550.0 / 1100.0, epsilon = TOL);
        let (v, _) = adc(-0.00046, step, 1.3);
        assert_relative_eq!(v, -1.0 / 1100.0, epsilon = TOL);
    }

    #[test]
    fn adc_clips_at_the_range() {
        let step = 1.0 / 980.0;
        let (v, c) = adc(1.7, step, 1.3);
        assert!(c);
        assert_relative_eq!(v, 1274.0 / 980.0, epsilon = TOL);
        assert!(v <= 1.3);
        let (v, c) = adc(-9.0, step, 1.3);
        assert!(c);
        assert_relative_eq!(v, -1274.0 / 980.0, epsilon = TOL);
    }

    #[test]
    fn drawn_errors_stay_in_their_ranges_and_invert() {
        for seed in 0..200 {
            let e = SensorErrors::draw(&mut Rng::new(seed, Stream::Sensor));
            assert!(e.bias.iter().all(|b| b.abs() <= BIAS_MAX_GAUSS));
            assert!(e
                .misalignment_deg
                .iter()
                .all(|a| a.abs() <= MISALIGNMENT_MAX_DEG));
            for j in 0..3 {
                // misalignment of 0.5 degree changes a diagonal by < 0.1 %
                assert!(e.s[j][j] > SCALE_MIN * 0.99 && e.s[j][j] < SCALE_MAX * 1.01);
            }
            let p = linalg::mul_mm(&e.w, &e.s);
            for i in 0..3 {
                for j in 0..3 {
                    assert_relative_eq!(p[i][j], linalg::IDENTITY[i][j], epsilon = 1e-12);
                }
            }
        }
    }

    #[test]
    fn magnetometer_without_noise_is_s_me_plus_b_quantised() {
        let quiet = SensorSpec {
            noise_std_gauss: 0.0,
            ..LSM303DLHC
        };
        let e = SensorErrors::draw(&mut Rng::new(3, Stream::Sensor));
        let me = [0.18, -0.05, 0.51];
        let (m, clipped) = quiet.magnetometer(&e, me, &mut Rng::new(3, Stream::MagNoise));
        assert!(!clipped);
        let expect = linalg::add(linalg::mul_mv(&e.s, me), e.bias);
        for j in 0..3 {
            let half_step = 0.5 / quiet.lsb_per_gauss[j];
            assert!((m[j] - expect[j]).abs() <= half_step + TOL);
        }
    }

    #[test]
    fn accelerometer_at_rest_level_reads_minus_g_on_z() {
        let quiet = SensorSpec { ..LSM303DLHC };
        let a = quiet.accelerometer(
            [0.0, 0.0, -STANDARD_GRAVITY_MPS2],
            0.0,
            &mut Rng::new(1, Stream::AccelNoise),
        );
        assert_relative_eq!(a[2], -STANDARD_GRAVITY_MPS2, epsilon = 1e-9);
        assert_eq!(a[0], 0.0);
    }
}
