//! The rotation test at a fixed place: the sensor on a table, turned once
//! clockwise (z down) in 20 s, then rotated freely by hand about all three
//! axes for two minutes so that the field's direction in the sensor frame
//! sweeps the whole sphere.
//!
//! Free rotation: roll makes one slow full turn with a +-170-degree swing on
//! top, pitch swings +-80 degrees, at incommensurate periods (17-23 s and
//! 11-15 s, drawn from the seed), while the yaw makes three full turns with
//! a wobble; the swings fade in and out over 4 s. Over seeds 0-15 every
//! sensor axis sees at least 92 % of F both ways. The table is tilted by at most 0.3 degree (drawn). The hand's
//! translation is neglected: the accelerometer reads gravity only (plus noise).

use core::f64::consts::PI;

use crate::rng::{Rng, Stream};
use crate::route::ORIGIN;
use crate::sensor::LSM303DLHC;
use crate::{
    assemble, time, Device, Fix, Options, Scenario, SimError, Simulation, State, Test,
    STANDARD_GRAVITY_MPS2,
};

const REST_START_S: f64 = 3.0;
const TURN_S: f64 = 20.0;
const REST_MIDDLE_S: f64 = 3.0;
const TUMBLE_S: f64 = 120.0;
const REST_END_S: f64 = 4.0;
const FADE_S: f64 = 4.0;
const TABLE_TILT_MAX_DEG: f64 = 0.3;
const ROLL_SWING_DEG: f64 = 170.0;
const ROLL_TURNS: f64 = 1.0;
const PITCH_SWING_DEG: f64 = 80.0;
const YAW_WOBBLE_DEG: f64 = 30.0;
const YAW_TURNS: f64 = 3.0;
const FLAT_LABEL: &str = "flat";
const TUMBLE_LABEL: &str = "tumble";

/// 0 to 1 with zero slope at both ends.
fn smoothstep(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

/// Roll, pitch, yaw (radians) at time `t`.
struct Motion {
    tilt: [f64; 2],
    yaw0: f64,
    periods_s: [f64; 3],
    phases: [f64; 3],
}

impl Motion {
    fn draw(rng: &mut Rng) -> Motion {
        let tilt_max = TABLE_TILT_MAX_DEG.to_radians();
        Motion {
            tilt: [
                rng.range(-tilt_max, tilt_max),
                rng.range(-tilt_max, tilt_max),
            ],
            yaw0: rng.range(0.0, 2.0 * PI),
            periods_s: [
                rng.range(17.0, 23.0),
                rng.range(11.0, 15.0),
                rng.range(7.0, 10.0),
            ],
            phases: [0; 3].map(|_| rng.range(0.0, 2.0 * PI)),
        }
    }

    fn attitude(&self, t: f64) -> [f64; 3] {
        let [roll0, pitch0] = self.tilt;
        let turn_start = REST_START_S;
        let tumble_start = turn_start + TURN_S + REST_MIDDLE_S;
        if t < tumble_start {
            let turned = 2.0 * PI * smoothstep((t - turn_start) / TURN_S);
            return [roll0, pitch0, self.yaw0 + turned];
        }
        let tau = (t - tumble_start).min(TUMBLE_S);
        let fade = smoothstep(tau / FADE_S) * smoothstep((TUMBLE_S - tau) / FADE_S);
        let swing = |k: usize, amp_deg: f64| {
            fade * amp_deg.to_radians()
                * libm::sin(2.0 * PI * tau / self.periods_s[k] + self.phases[k])
        };
        [
            roll0 + 2.0 * PI * ROLL_TURNS * smoothstep(tau / TUMBLE_S) + swing(0, ROLL_SWING_DEG),
            pitch0 + swing(1, PITCH_SWING_DEG),
            self.yaw0
                + 2.0 * PI * (1.0 + YAW_TURNS * smoothstep(tau / TUMBLE_S))
                + swing(2, YAW_WOBBLE_DEG),
        ]
    }
}

pub(crate) fn simulate(seed: u64, options: &Options) -> Result<Simulation, SimError> {
    let spec = LSM303DLHC;
    let motion = Motion::draw(&mut Rng::new(seed, Stream::Motion));
    let total_s = REST_START_S + TURN_S + REST_MIDDLE_S + TUMBLE_S + REST_END_S;
    let n_rows = (total_s * spec.rate_hz).round() as usize;
    let flat_end_s = REST_START_S + TURN_S + REST_MIDDLE_S;
    let fix = Fix {
        position: ORIGIN,
        speed_mps: 0.0,
        course_deg: None,
    };
    let states = (0..n_rows)
        .map(|i| {
            let t = i as f64 / spec.rate_hz;
            State {
                position: ORIGIN,
                attitude: motion.attitude(t),
                speed_mps: 0.0,
                specific_force_ned: [0.0, 0.0, -STANDARD_GRAVITY_MPS2],
                accel_noise_std_mps2: spec.accel_noise_std_mps2,
                disturbance_ned: [0.0; 3],
                section: Some(if t < flat_end_s {
                    FLAT_LABEL
                } else {
                    TUMBLE_LABEL
                }),
                fix: Some(fix),
            }
        })
        .collect();
    assemble(
        Scenario {
            test: Test::Rotation,
            seed,
            start_unix_ms: time::unix_ms(2015, 5, 25, 13, 30, 0),
            states,
            gps_rate_hz: spec.rate_hz,
            distance_m: 0.0,
            location: ORIGIN,
            labels: vec![FLAT_LABEL, TUMBLE_LABEL],
            device: Device::lsm303dlhc(seed),
        },
        options,
    )
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops over the three axes
mod tests {
    use super::*;

    #[test]
    fn the_flat_turn_is_one_full_clockwise_turn_and_level() {
        let m = Motion::draw(&mut Rng::new(5, Stream::Motion));
        let before = m.attitude(0.0);
        let after = m.attitude(REST_START_S + TURN_S + 0.5);
        assert!((after[2] - before[2] - 2.0 * PI).abs() < 1e-12);
        assert!(before[0].abs() <= TABLE_TILT_MAX_DEG.to_radians());
        // the yaw only increases during the turn
        let mut last = before[2];
        for k in 0..=1000 {
            let y = m.attitude(REST_START_S + TURN_S * k as f64 / 1000.0)[2];
            assert!(y >= last - 1e-12);
            last = y;
        }
    }

    #[test]
    fn the_motion_is_continuous() {
        let m = Motion::draw(&mut Rng::new(9, Stream::Motion));
        let dt = 1.0 / LSM303DLHC.rate_hz;
        let mut prev = m.attitude(0.0);
        for i in 1..7500 {
            let a = m.attitude(i as f64 * dt);
            for j in 0..3 {
                // under 3 degrees per 20 ms (150 deg/s): a hand, not a jump
                assert!(
                    (a[j] - prev[j]).abs() < 3f64.to_radians(),
                    "row {i} axis {j}"
                );
            }
            prev = a;
        }
    }
}
