use sim::LSM303DLHC;

use crate::{model_f_gauss, norm, residual, route_1};

/// The paper: 22.1 km in about 20 minutes; the brief allows +-2 of each.
const DISTANCE_M: (f64, f64) = (20_000.0, 24_000.0);
const DURATION_S: (f64, f64) = (18.0 * 60.0, 22.0 * 60.0);
/// Each 45-degree octant of true heading held for at least 20 s.
const OCTANT_MIN_ROWS: usize = 20 * 50;
/// Sections: 30 to 60 s; disturbance 0.05 to 0.3 G.
const SECTION_S: (f64, f64) = (30.0, 60.0);
const DISTURBANCE_GAUSS: (f64, f64) = (0.05, 0.3);
/// One-second linear interpolation of IGRF against a direct evaluation:
/// the field changes by under 1 nT per second of driving.
const INTERPOLATION_TOL_GAUSS: f64 = 1e-5;
/// Noise (3 mG) and quantisation (step 1/980 G: std 0.29 mG) together.
const NOISE_STD_GAUSS: (f64, f64) = (0.0027, 0.0033);
const NOISE_MEAN_TOL_GAUSS: f64 = 1e-4;
/// "A few degrees" of roll and pitch.
const ATTITUDE_MAX_DEG: f64 = 6.0;
const ATTITUDE_MIN_PEAK_DEG: f64 = 1.5;
/// The GPS error is 1.5 m (3 m vertical) Gauss-Markov.
const GPS_POSITION_TOL_M: f64 = 15.0;
const GPS_COURSE_TOL_DEG: f64 = 2.0;

fn haversine_m(a: &sim::Position, b: &sim::Position) -> f64 {
    let r = 6_371_000.0;
    let (p1, p2) = (a.lat_deg.to_radians(), b.lat_deg.to_radians());
    let dp = p2 - p1;
    let dl = (b.lon_deg - a.lon_deg).to_radians();
    let h = (dp / 2.0).sin().powi(2) + p1.cos() * p2.cos() * (dl / 2.0).sin().powi(2);
    2.0 * r * h.sqrt().asin()
}

#[test]
fn the_drive_is_about_22_km_in_about_20_minutes() {
    let sim = route_1();
    let t = &sim.truth;
    assert!(
        t.distance_m > DISTANCE_M.0 && t.distance_m < DISTANCE_M.1,
        "{} m",
        t.distance_m
    );
    assert!(
        t.duration_s > DURATION_S.0 && t.duration_s < DURATION_S.1,
        "{} s",
        t.duration_s
    );
    // the positions agree with the stated distance (within 1 %)
    let travelled: f64 = sim
        .rows
        .windows(2)
        .map(|w| haversine_m(&w[0].position, &w[1].position))
        .sum();
    assert!(
        (travelled - t.distance_m).abs() < 0.01 * t.distance_m,
        "{travelled} m"
    );
    assert_eq!(t.samples, sim.rows.len());
    assert_eq!(t.start_utc, "2015-05-25T14:00:00.000Z");
    assert!((t.duration_s - sim.rows.len() as f64 / 50.0).abs() < 1e-9);
}

#[test]
fn headings_cover_all_eight_octants() {
    let mut octants = [0usize; 8];
    for r in &route_1().rows {
        assert!((0.0..360.0).contains(&r.true_heading_deg));
        assert!((0.0..360.0).contains(&r.true_mag_heading_deg));
        octants[(r.true_heading_deg / 45.0) as usize] += 1;
    }
    assert!(octants.iter().all(|&n| n >= OCTANT_MIN_ROWS), "{octants:?}");
}

#[test]
fn speed_accelerations_and_attitude_are_those_of_a_car() {
    let sim = route_1();
    let speeds: Vec<f64> = sim
        .rows
        .iter()
        .filter_map(|r| r.fix.map(|f| f.speed_mps))
        .collect();
    let top = speeds.iter().cloned().fold(0.0, f64::max);
    assert!(top > 20.0 && top < 26.0, "top speed {top}");
    assert!(
        speeds.iter().filter(|&&v| v < 0.3).count() > 5 * 5,
        "it stops at lights"
    );
    let peak_roll = sim
        .rows
        .iter()
        .map(|r| r.true_roll_deg.abs())
        .fold(0.0, f64::max);
    let peak_pitch = sim
        .rows
        .iter()
        .map(|r| r.true_pitch_deg.abs())
        .fold(0.0, f64::max);
    for p in [peak_roll, peak_pitch] {
        assert!(
            p > ATTITUDE_MIN_PEAK_DEG && p < ATTITUDE_MAX_DEG,
            "roll {peak_roll} pitch {peak_pitch}"
        );
    }
    // specific force: gravity plus at most a few m/s^2 of driving
    for r in &sim.rows {
        let a = norm(r.accel_mps2);
        assert!(a > 8.0 && a < 12.5, "|a| = {a} at {}", r.t_s);
    }
}

#[test]
fn at_rest_the_accelerometer_gives_the_true_tilt() {
    let sim = route_1();
    let rest = &sim.rows[..4 * 50];
    let mean =
        [0, 1, 2].map(|j| rest.iter().map(|r| r.accel_mps2[j]).sum::<f64>() / rest.len() as f64);
    // x forward, y right, z down: level reads (0, 0, -g)
    let pitch = mean[0]
        .atan2((mean[1] * mean[1] + mean[2] * mean[2]).sqrt())
        .to_degrees();
    let roll = (-mean[1]).atan2(-mean[2]).to_degrees();
    assert!(
        (pitch - rest[0].true_pitch_deg).abs() < 0.1,
        "{pitch} vs {}",
        rest[0].true_pitch_deg
    );
    assert!(
        (roll - rest[0].true_roll_deg).abs() < 0.1,
        "{roll} vs {}",
        rest[0].true_roll_deg
    );
    assert!((norm(mean) - sim::STANDARD_GRAVITY_MPS2).abs() < 0.01);
}

#[test]
fn two_sections_in_the_tunnel_with_the_stated_disturbance() {
    let sim = route_1();
    let labels: Vec<&str> = sim
        .truth
        .sections
        .iter()
        .map(|s| s.label.as_str())
        .collect();
    assert_eq!(labels, ["1", "2"]);
    for sec in &sim.truth.sections {
        let idx: Vec<usize> = (0..sim.rows.len())
            .filter(|&i| sim.rows[i].section == Some(sec.label.as_str()))
            .collect();
        assert_eq!(idx.len(), sec.rows);
        assert_eq!(
            idx.last().unwrap() - idx[0] + 1,
            idx.len(),
            "section {} is contiguous",
            sec.label
        );
        let length = sec.end_s - sec.start_s;
        assert!(
            length >= SECTION_S.0 && length <= SECTION_S.1,
            "section {} lasts {length} s",
            sec.label
        );
        for &i in &idx {
            let d = norm(sim.rows[i].disturbance_gauss);
            assert!(
                d >= DISTURBANCE_GAUSS.0 - 1e-12 && d <= DISTURBANCE_GAUSS.1,
                "|d| = {d}"
            );
            assert!(sim.rows[i].fix.is_none(), "no GPS in the tunnel");
        }
        assert!(sec.disturbance_max_gauss > 0.15, "a strong disturbance");
    }
    for r in sim.rows.iter().filter(|r| r.section.is_none()) {
        assert_eq!(r.disturbance_gauss, [0.0; 3]);
    }
}

#[test]
fn fixes_at_5_hz_outside_the_tunnel_near_the_true_track() {
    let sim = route_1();
    assert_eq!(sim.truth.gps_rate_hz, 5.0);
    let mut gap = 0usize;
    let mut longest_gap = 0usize;
    for (i, r) in sim.rows.iter().enumerate() {
        match r.fix {
            Some(f) => {
                assert_eq!(i % 10, 0);
                gap = 0;
                let east_north = haversine_m(&f.position, &r.position);
                assert!(
                    east_north < GPS_POSITION_TOL_M,
                    "fix {east_north} m off at {}",
                    r.t_s
                );
                assert!(
                    (f.position.height_m - r.position.height_m).abs() < 2.0 * GPS_POSITION_TOL_M
                );
                if let Some(c) = f.course_deg {
                    let d = (c - r.true_heading_deg + 540.0).rem_euclid(360.0) - 180.0;
                    assert!(
                        d.abs() < GPS_COURSE_TOL_DEG,
                        "course {c} heading {}",
                        r.true_heading_deg
                    );
                } else {
                    assert!(f.speed_mps < 1.5);
                }
            }
            None => {
                gap += 1;
                longest_gap = longest_gap.max(gap);
            }
        }
    }
    // the tunnel: over 100 s without a fix
    assert!(longest_gap > 100 * 50, "{longest_gap}");
}

#[test]
fn the_true_field_has_the_igrf_magnitude() {
    let sim = route_1();
    for r in &sim.rows {
        assert!((norm(r.true_mag_gauss) - r.true_f_gauss).abs() < 1e-12);
    }
    for r in sim.rows.iter().step_by(487) {
        let f = model_f_gauss(r);
        assert!(
            (r.true_f_gauss - f).abs() < INTERPOLATION_TOL_GAUSS,
            "{} vs {f} at {}",
            r.true_f_gauss,
            r.t_s
        );
    }
    // the paper: F varied by at most 3e-4 G along the route
    let spread = sim.truth.field.f_max_gauss - sim.truth.field.f_min_gauss;
    assert!(spread > 0.0 && spread < 5e-4, "{spread}");
}

#[test]
fn raw_is_s_times_field_plus_bias_plus_noise_quantised() {
    let sim = route_1();
    let lsb = LSM303DLHC.lsb_per_gauss;
    let mut sum = [0.0; 3];
    let mut sum2 = [0.0; 3];
    let mut n = 0.0;
    for r in sim.rows.iter().filter(|r| !r.clipped) {
        let e = residual(sim, r);
        for j in 0..3 {
            // quantised: a whole number of ADC steps, within the range
            let counts = r.mag_gauss[j] * lsb[j];
            assert!((counts - counts.round()).abs() < 1e-6);
            assert!(r.mag_gauss[j].abs() <= LSM303DLHC.range_gauss);
            assert!(
                e[j].abs() < 7.0 * LSM303DLHC.noise_std_gauss,
                "residual {e:?} at {}",
                r.t_s
            );
            sum[j] += e[j];
            sum2[j] += e[j] * e[j];
        }
        n += 1.0;
    }
    for j in 0..3 {
        let mean = sum[j] / n;
        let std = (sum2[j] / n - mean * mean).sqrt();
        assert!(mean.abs() < NOISE_MEAN_TOL_GAUSS, "axis {j} mean {mean}");
        assert!(
            std > NOISE_STD_GAUSS.0 && std < NOISE_STD_GAUSS.1,
            "axis {j} std {std}"
        );
    }
}

#[test]
fn the_true_calibration_recovers_the_external_field() {
    let sim = route_1();
    let cal = sim.truth.calibration();
    for r in sim.rows.iter().step_by(97) {
        let c = cal.apply(r.mag_gauss);
        for j in 0..3 {
            let ext = r.true_mag_gauss[j] + r.disturbance_gauss[j];
            // noise through W (diagonal up to 1/0.8)
            assert!((c[j] - ext).abs() < 9.0 * LSM303DLHC.noise_std_gauss);
        }
    }
}
