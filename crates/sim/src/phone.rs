//! The route's drive as a phone in a dashboard holder records it.
//!
//! The vehicle drives the route exactly as in [`crate::route`] (the same
//! path, speed, attitude and disturbed tunnel sections for a seed). The
//! phone sits in a holder at a fixed mount: yaw 20 to 70 degrees either way,
//! pitch -50 to -75 degrees (nearly upright: close to the gimbal lock of
//! Euler angles), roll within +-10 degrees. Its raw magnetometer carries the
//! hard iron of a phone (0.5 to 20 G per axis) and is written in microtesla
//! (0.15 uT steps, 0.3 uT noise, 50 Hz); its accelerometer has a bias of up
//! to 0.1 m/s^2 per axis. Its GPS gives position only (no speed or course)
//! once a second, with the error of a phone's GNSS filter: a slow, smooth
//! drift of a few metres (30 s correlation) plus a little white noise.

use crate::linalg::Vec3;
use crate::rng::{Rng, Stream};
use crate::route::{self, GpsModel, SECTION_LABELS};
use crate::sensor::{SensorErrors, PHONE};
use crate::{assemble, Device, Mount, Options, Scenario, SimError, Simulation, Test, Unit};

/// The phone's receiver: 1 Hz; 2.5 m horizontal and 4 m vertical of slow,
/// smooth error with 30 s correlation (the chipset's filter: it drifts by
/// about 0.1 m/s, it does not jump from fix to fix); 0.3 m and 0.6 m of
/// white noise.
const PHONE_GPS: GpsModel = GpsModel {
    every_rows: 50,
    slow_std_m: (2.5, 4.0),
    correlation_s: 30.0,
    white_std_m: (0.3, 0.6),
    smooth: true,
};

/// Mount ranges, degrees: |yaw|, pitch, |roll|.
const MOUNT_YAW_DEG: (f64, f64) = (20.0, 70.0);
const MOUNT_PITCH_DEG: (f64, f64) = (-75.0, -50.0);
const MOUNT_ROLL_MAX_DEG: f64 = 10.0;
/// Accelerometer bias per axis at most this, m/s^2.
const ACCEL_BIAS_MAX_MPS2: f64 = 0.1;

/// The mount and the accelerometer bias of a seed.
fn draw_mount(rng: &mut Rng) -> (Mount, Vec3) {
    let yaw = rng.range(MOUNT_YAW_DEG.0, MOUNT_YAW_DEG.1);
    let yaw = if rng.uniform() < 0.5 { -yaw } else { yaw };
    let pitch = rng.range(MOUNT_PITCH_DEG.0, MOUNT_PITCH_DEG.1);
    let roll = rng.range(-MOUNT_ROLL_MAX_DEG, MOUNT_ROLL_MAX_DEG);
    let bias = [0; 3].map(|_| rng.range(-ACCEL_BIAS_MAX_MPS2, ACCEL_BIAS_MAX_MPS2));
    (Mount::from_roll_pitch_yaw_deg([roll, pitch, yaw]), bias)
}

pub(crate) fn simulate(seed: u64, options: &Options) -> Result<Simulation, SimError> {
    let drive = route::drive(seed, PHONE_GPS);
    let (mount, accel_bias_mps2) = draw_mount(&mut Rng::new(seed, Stream::Mount));
    assemble(
        Scenario {
            test: Test::Phone,
            seed,
            start_unix_ms: route::start_unix_ms(),
            states: drive.states,
            gps_rate_hz: PHONE.rate_hz / PHONE_GPS.every_rows as f64,
            distance_m: drive.length_m,
            location: drive.start,
            labels: SECTION_LABELS.to_vec(),
            device: Device {
                spec: PHONE,
                errors: SensorErrors::draw_phone(&mut Rng::new(seed, Stream::Sensor)),
                accel_bias_mps2,
                mount: Some(mount),
                unit: Unit::Microtesla,
            },
        },
        options,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mounts_stay_in_their_ranges_and_seeds_differ() {
        let mut seen = Vec::new();
        for seed in 0..200 {
            let (m, bias) = draw_mount(&mut Rng::new(seed, Stream::Mount));
            let [roll, pitch, yaw] = m.roll_pitch_yaw_deg;
            assert!((MOUNT_YAW_DEG.0..=MOUNT_YAW_DEG.1).contains(&yaw.abs()));
            assert!((MOUNT_PITCH_DEG.0..=MOUNT_PITCH_DEG.1).contains(&pitch));
            assert!(roll.abs() <= MOUNT_ROLL_MAX_DEG);
            assert!(bias.iter().all(|b| b.abs() <= ACCEL_BIAS_MAX_MPS2));
            seen.push(yaw);
        }
        assert!(seen.iter().any(|y| *y < 0.0) && seen.iter().any(|y| *y > 0.0));
    }

    #[test]
    fn phone_hard_iron_is_half_a_gauss_to_twenty() {
        for seed in 0..200 {
            let e = SensorErrors::draw_phone(&mut Rng::new(seed, Stream::Sensor));
            assert!(e.bias.iter().all(|b| (0.5..=20.0).contains(&b.abs())));
        }
    }
}
