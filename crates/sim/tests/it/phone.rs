//! The route as a phone in a dashboard holder records it.

use magtypes::mat3::{mul_mv as mat_vec, transpose};
use sim::{Simulation, PHONE};

use crate::{norm, route_1};

/// Noise 0.3 uT and 0.15 uT steps (std 0.043 uT) together, gauss.
const NOISE_STD_GAUSS: (f64, f64) = (0.0028, 0.0033);
/// Rotations are exact: only rounding is left.
const ROTATION_TOL: f64 = 1e-9;
/// The accelerometer at rest: noise 0.02 m/s^2, 2.4 mm/s^2 steps.
const AT_REST_TOL_MPS2: f64 = 0.1;
/// "A few metres" of slow GPS error.
const GPS_RMS_M: (f64, f64) = (1.0, 8.0);
/// Slow: from one fix to the next (1 s) the error changes by a fraction.
const GPS_STEP_OVER_RMS_MAX: f64 = 0.3;

fn phone_1() -> &'static Simulation {
    static SIM: std::sync::OnceLock<Simulation> = std::sync::OnceLock::new();
    SIM.get_or_init(|| sim::phone(1).expect("phone simulates"))
}

/// Body-to-NED for roll, pitch, yaw in degrees (`Rz Ry Rx`).
fn body_to_ned_deg(roll: f64, pitch: f64, yaw: f64) -> [[f64; 3]; 3] {
    sim::Mount::from_roll_pitch_yaw_deg([roll, pitch, yaw]).sensor_to_vehicle
}

#[test]
fn the_phone_drives_the_route_of_the_same_seed() {
    let (p, r) = (phone_1(), route_1());
    assert_eq!(p.rows.len(), r.rows.len());
    for (a, b) in p.truth.sections.iter().zip(&r.truth.sections) {
        assert_eq!(
            (&a.label, a.start_s, a.end_s),
            (&b.label, b.start_s, b.end_s)
        );
    }
    for (a, b) in p.rows.iter().zip(&r.rows).step_by(997) {
        assert_eq!(a.position, b.position);
        assert_eq!(a.true_heading_deg, b.true_heading_deg);
        assert_eq!(a.true_pitch_deg, b.true_pitch_deg);
    }
}

#[test]
fn the_sensor_sees_the_field_through_the_mount_and_the_vehicle_attitude() {
    let sim = phone_1();
    let mount = sim.truth.mount.expect("the phone has a mount");
    let c_vs = mount.sensor_to_vehicle;
    let mut sq = [0.0; 3];
    let mut n = 0usize;
    for row in sim.rows.iter().step_by(7) {
        // true_m is the field in the sensor frame; the mount and the
        // vehicle's attitude take it to NED, where its declination is the
        // difference of the true and magnetic headings.
        let c_nv = body_to_ned_deg(row.true_roll_deg, row.true_pitch_deg, row.true_heading_deg);
        let ned = mat_vec(&c_nv, mat_vec(&c_vs, row.true_mag_gauss));
        let decl = ned[1].atan2(ned[0]).to_degrees();
        let want = (row.true_heading_deg - row.true_mag_heading_deg + 540.0) % 360.0 - 180.0;
        assert!((decl - want).abs() < 1e-6, "declination {decl} vs {want}");
        assert!((norm(row.true_mag_gauss) - row.true_f_gauss).abs() < ROTATION_TOL);
        if row.clipped {
            continue;
        }
        // raw = S (true + d) + b + noise, b in the truth's unit (uT)
        let ext = [0, 1, 2].map(|j| row.true_mag_gauss[j] + row.disturbance_gauss[j]);
        let model = mat_vec(&sim.truth.s_matrix, ext);
        for j in 0..3 {
            let e = row.mag_gauss[j] - model[j] - sim.truth.bias[j] / 100.0;
            sq[j] += e * e;
        }
        n += 1;
    }
    for s in sq {
        let std = (s / n as f64).sqrt();
        assert!(
            std > NOISE_STD_GAUSS.0 && std < NOISE_STD_GAUSS.1,
            "noise {std} G"
        );
    }
    assert_eq!(sim.truth.clipped_samples, 0, "a phone's range is +-49 G");
}

#[test]
fn the_accelerometer_at_rest_reads_gravity_through_the_mount_plus_its_bias() {
    let sim = phone_1();
    let mount = sim.truth.mount.unwrap();
    let bias = sim.truth.accel_bias_mps2.unwrap();
    let c_sv = transpose(&mount.sensor_to_vehicle);
    // The drive starts with 5 s at rest (the last of those rows already
    // accelerates).
    let rest: Vec<_> = sim.rows.iter().take_while(|r| r.t_s < 4.5).collect();
    assert!(rest.iter().all(|r| r.true_speed_mps == 0.0));
    for row in rest {
        let c_nv = body_to_ned_deg(row.true_roll_deg, row.true_pitch_deg, row.true_heading_deg);
        let f_vehicle = mat_vec(&transpose(&c_nv), [0.0, 0.0, -sim::STANDARD_GRAVITY_MPS2]);
        let want = mat_vec(&c_sv, f_vehicle);
        for j in 0..3 {
            let got = row.accel_mps2[j] - bias[j];
            assert!(
                (got - want[j]).abs() < AT_REST_TOL_MPS2,
                "{got} vs {}",
                want[j]
            );
        }
    }
}

#[test]
fn the_log_is_in_microtesla_with_position_only_fixes_once_a_second() {
    let sim = phone_1();
    let mut out = Vec::new();
    sim.write_csv(&mut out).unwrap();
    let mut reader = csv::Reader::from_reader(out.as_slice());
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header, sim::PHONE_COLUMNS);
    assert!(!header.iter().any(|h| h == "speed_mps" || h == "course_deg"));
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (mx, lat, speed) = (col("mx"), col("lat_deg"), col("true_speed_mps"));
    let mut fixes = Vec::new();
    for (i, rec) in reader.records().enumerate() {
        let rec = rec.unwrap();
        let m: f64 = rec[mx].parse().unwrap();
        assert!((m - 100.0 * sim.rows[i].mag_gauss[0]).abs() < 1e-3);
        let steps = m / 0.15;
        assert!(
            (steps - steps.round()).abs() < 1e-3,
            "{m} uT is not on a 0.15 uT step"
        );
        let v: f64 = rec[speed].parse().unwrap();
        assert!((v - sim.rows[i].true_speed_mps).abs() < 1e-3);
        if !rec[lat].is_empty() {
            fixes.push(i);
        }
    }
    assert!(fixes.windows(2).all(|w| (w[1] - w[0]) % 50 == 0), "1 Hz");
    let seconds = sim.truth.duration_s;
    // once a second, but none in the tunnel (about two minutes)
    assert!(fixes.len() as f64 > 0.8 * seconds && (fixes.len() as f64) < seconds + 1.0);
    assert_eq!(sim.truth.unit, "uT");
    assert_eq!(sim.truth.gps_rate_hz, 1.0);
    assert_eq!(sim.truth.sensor, PHONE);
}

#[test]
fn the_gps_error_is_a_slow_drift_of_a_few_metres() {
    let sim = phone_1();
    let lat0 = sim.rows[0].position.lat_deg.to_radians();
    let m_per_deg_lat = 111_132.0;
    let m_per_deg_lon = 111_320.0 * lat0.cos();
    let err: Vec<[f64; 2]> = sim
        .rows
        .iter()
        .filter_map(|r| {
            r.fix.map(|f| {
                [
                    (f.position.lat_deg - r.position.lat_deg) * m_per_deg_lat,
                    (f.position.lon_deg - r.position.lon_deg) * m_per_deg_lon,
                ]
            })
        })
        .collect();
    let rms = |v: &mut dyn Iterator<Item = f64>| {
        let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
        (s / n as f64).sqrt()
    };
    let total = rms(&mut err.iter().map(|e| e[0].hypot(e[1])));
    let step = rms(&mut err
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])));
    assert!(total > GPS_RMS_M.0 && total < GPS_RMS_M.1, "{total} m");
    assert!(
        step < GPS_STEP_OVER_RMS_MAX * total,
        "step {step} m of {total} m"
    );
}

#[test]
fn seeds_give_other_mounts_and_hard_iron_of_phone_size() {
    let sims: Vec<Simulation> = (1..=5).map(|s| sim::phone(s).unwrap()).collect();
    for (k, a) in sims.iter().enumerate() {
        let m = a.truth.mount.unwrap().roll_pitch_yaw_deg;
        assert!((20.0..=70.0).contains(&m[2].abs()) && (-75.0..=-50.0).contains(&m[1]));
        assert!(m[0].abs() <= 10.0);
        assert!(
            a.truth
                .bias
                .iter()
                .all(|b| (50.0..=2000.0).contains(&b.abs())),
            "{:?}",
            a.truth.bias
        );
        for b in &sims[k + 1..] {
            assert_ne!(a.truth.mount, b.truth.mount);
            assert_ne!(a.truth.bias, b.truth.bias);
        }
    }
}

#[test]
fn the_truth_json_carries_the_mount_and_round_trips() {
    let sim = phone_1();
    let mut out = Vec::new();
    sim.write_truth(&mut out).unwrap();
    let value: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert!(value["mount"]["roll_pitch_yaw_deg"].is_array());
    assert!(value["accel_bias_mps2"].is_array());
    let back: sim::Truth = serde_json::from_slice(&out).unwrap();
    assert_eq!(&back, &sim.truth);
    // the route's truth has neither key
    let mut route = Vec::new();
    route_1().write_truth(&mut route).unwrap();
    let value: serde_json::Value = serde_json::from_slice(&route).unwrap();
    assert!(value.get("mount").is_none() && value.get("accel_bias_mps2").is_none());
}
