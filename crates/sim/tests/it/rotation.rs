use crate::{norm, residual, rotation_1};

/// Each octant of the sensor-frame field direction holds at least 2 % of
/// the tumble; each axis reaches 80 % of F both ways.
const OCTANT_MIN_SHARE: f64 = 0.02;
const AXIS_REACH: f64 = 0.8;
const NOISE_STD_MAX_GAUSS: f64 = 0.0033;

#[test]
fn a_fixed_place_with_a_fix_on_every_row() {
    let sim = rotation_1();
    assert_eq!(sim.rows.len(), 7500);
    let place = sim.truth.location;
    for r in &sim.rows {
        let f = r.fix.expect("every row carries the place");
        assert_eq!(f.position, place);
        assert_eq!(f.speed_mps, 0.0);
        assert_eq!(f.course_deg, None);
        assert!(r.section == Some("flat") || r.section == Some("tumble"));
    }
    assert_eq!(sim.truth.start_utc, "2015-05-25T13:30:00.000Z");
}

#[test]
fn the_flat_turn_sweeps_every_heading_level() {
    let sim = rotation_1();
    let mut octants = [0usize; 8];
    for r in sim.rows.iter().filter(|r| r.section == Some("flat")) {
        octants[(r.true_mag_heading_deg / 45.0) as usize] += 1;
        assert!(r.true_roll_deg.abs() < 0.31 && r.true_pitch_deg.abs() < 0.31);
        // z down: the accelerometer reads about -g on z
        assert!((r.accel_mps2[2] + sim::STANDARD_GRAVITY_MPS2).abs() < 0.15);
        // and the field's down part stays the dip component
        assert!(r.true_mag_gauss[2] > 0.45);
    }
    assert!(octants.iter().all(|&n| n > 50), "{octants:?}");
}

#[test]
fn the_tumble_covers_the_sphere() {
    let sim = rotation_1();
    let tumble: Vec<&sim::Row> = sim
        .rows
        .iter()
        .filter(|r| r.section == Some("tumble"))
        .collect();
    let mut octants = [0usize; 8];
    let mut lo = [0.0f64; 3];
    let mut hi = [0.0f64; 3];
    for r in &tumble {
        let m = r.true_mag_gauss;
        let k = (m[0] > 0.0) as usize | ((m[1] > 0.0) as usize) << 1 | ((m[2] > 0.0) as usize) << 2;
        octants[k] += 1;
        for j in 0..3 {
            lo[j] = lo[j].min(m[j] / r.true_f_gauss);
            hi[j] = hi[j].max(m[j] / r.true_f_gauss);
        }
    }
    let min_rows = (OCTANT_MIN_SHARE * tumble.len() as f64) as usize;
    assert!(octants.iter().all(|&n| n >= min_rows), "{octants:?}");
    for j in 0..3 {
        assert!(
            lo[j] < -AXIS_REACH && hi[j] > AXIS_REACH,
            "axis {j}: {} .. {}",
            lo[j],
            hi[j]
        );
    }
}

#[test]
fn gravity_follows_the_attitude() {
    // no hand acceleration: |f| = g and its direction gives roll and pitch
    for r in rotation_1().rows.iter().step_by(13) {
        let a = r.accel_mps2;
        assert!((norm(a) - sim::STANDARD_GRAVITY_MPS2).abs() < 0.1);
        let pitch = a[0].atan2((a[1] * a[1] + a[2] * a[2]).sqrt()).to_degrees();
        assert!(
            (pitch - r.true_pitch_deg).abs() < 1.5,
            "{pitch} vs {}",
            r.true_pitch_deg
        );
    }
}

#[test]
fn the_rotation_readings_follow_the_error_model() {
    let sim = rotation_1();
    let mut sum2 = 0.0;
    for r in &sim.rows {
        assert_eq!(r.disturbance_gauss, [0.0; 3]);
        let e = residual(sim, r);
        sum2 += e.iter().map(|x| x * x).sum::<f64>();
    }
    let std = (sum2 / (3.0 * sim.rows.len() as f64)).sqrt();
    assert!(std < NOISE_STD_MAX_GAUSS && std > 0.0025, "{std}");
    // one place, two and a half minutes: F does not change
    let t = &sim.truth.field;
    assert!(t.f_max_gauss - t.f_min_gauss < 1e-7);
}
