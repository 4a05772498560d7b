//! The live estimator on the simulated route, streamed row by row.

use engine::live::{LiveCalibrator, LiveRow, LiveSample};
use engine::ReferenceSpec;
use logio::MagUnit;

/// The log's unit: the phone's is microtesla.
fn unit(sim: &sim::Simulation) -> MagUnit {
    match sim.truth.test {
        sim::Test::Phone => MagUnit::MicroTesla,
        _ => MagUnit::Gauss,
    }
}

/// The rows as the log has them: the phone's in microtesla, without GPS
/// speed and course (positions only).
fn samples(sim: &sim::Simulation) -> Vec<LiveSample> {
    let phone = sim.truth.test == sim::Test::Phone;
    let k = if phone { 100.0 } else { 1.0 };
    sim.rows
        .iter()
        .map(|r| LiveSample {
            t_s: r.t_s,
            mag: r.mag_gauss.map(|v| k * v),
            accel: Some(r.accel_mps2),
            speed_mps: match r.fix {
                Some(f) if !phone => f.speed_mps,
                _ => f64::NAN,
            },
            course_deg: match r.fix {
                Some(f) if !phone => f.course_deg.unwrap_or(f64::NAN),
                _ => f64::NAN,
            },
            fix: r.fix.map(|f| f.position),
        })
        .collect()
}

fn run<F: live::Real>(sim: &sim::Simulation, config: live::Config<F>) -> Vec<LiveRow> {
    run_with(sim, config).0
}

/// `sim` streamed through the estimator computing in `F` (as `--follow`
/// runs it in `f64`), seeded from a vector fit on the first two minutes.
fn run_with<F: live::Real>(
    sim: &sim::Simulation,
    config: live::Config<F>,
) -> (Vec<LiveRow>, LiveCalibrator<F>) {
    let unix_s0 = sim.rows[0].unix_ms as f64 / 1000.0;
    let mut cal = LiveCalibrator::new(
        "sim",
        &ReferenceSpec::builtin("igrf14").unwrap(),
        unit(sim),
        Some(unix_s0),
        None,
        config,
        &live::Seed::COLD,
    )
    .unwrap()
    .with_warmup(
        120.0,
        engine::Options::new(unit(sim)).with_method(engine::Method::Vector),
    );
    let out = samples(sim).iter().map(|s| cal.push(s).unwrap()).collect();
    (out, cal)
}

fn wrap_180(x: f64) -> f64 {
    (x + 180.0).rem_euclid(360.0) - 180.0
}

/// Heading RMS (deg) against the truth over rows with `keep(t_s)`, outside the sections.
fn heading_rms(sim: &sim::Simulation, out: &[LiveRow], keep: impl Fn(f64) -> bool) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for (r, o) in sim.rows.iter().zip(out) {
        if r.section.is_some() || !keep(r.t_s) || !o.row.heading_true_deg.is_finite() {
            continue;
        }
        let e = wrap_180(o.row.heading_true_deg - r.true_heading_deg);
        s += e * e;
        n += 1;
    }
    (s / n as f64).sqrt()
}

/// The first time from which the true heading stays within 1 degree for
/// `span_s`, with no section and at speed, after `after_s`.
fn straight_stretch(sim: &sim::Simulation, after_s: f64, span_s: f64) -> f64 {
    let rows = &sim.rows;
    let n = (span_s * 50.0) as usize;
    let ok = |k: usize| rows[k].section.is_none() && rows[k].true_speed_mps > 15.0;
    (0..rows.len() - n)
        .find(|&k| {
            rows[k].t_s > after_s
                && (k..k + n).step_by(25).all(|j| {
                    ok(j)
                        && wrap_180(rows[j].true_heading_deg - rows[k].true_heading_deg).abs() < 1.0
                })
        })
        .map(|k| rows[k].t_s)
        .expect("a straight stretch")
}

fn flags(o: &LiveRow) -> u8 {
    o.flags
}

/// Seeds 1-5 of the route, streamed: after the first two minutes the
/// heading outside the distorted sections, and no jump anywhere (the
/// sections included, which are flagged as disturbed instead).
#[test]
fn the_route_streamed_keeps_the_heading_and_flags_no_jump() {
    let mut worst: f64 = 0.0;
    for seed in 1..=5 {
        let sim = sim::route(seed).unwrap();
        let out = run(&sim, vehicle_config());
        assert_eq!(out.len(), sim.rows.len());
        assert!(
            out.iter()
                .all(|o| o.jump.is_none() && o.state != live::State::Jump),
            "seed {seed}"
        );
        let in_sections = sim
            .rows
            .iter()
            .zip(&out)
            .filter(|(r, o)| r.section.is_some() && flags(o) & live::FLAG_DISTURBED != 0)
            .count();
        let sections: usize = sim.truth.sections.iter().map(|s| s.rows).sum();
        assert!(
            in_sections * 4 > sections,
            "seed {seed}: {in_sections} of {sections} section rows flagged"
        );
        let rms = heading_rms(&sim, &out, |t| t >= 120.0);
        eprintln!("seed {seed}: heading {rms:.2} deg RMS after 120 s; {in_sections} of {sections} section rows flagged");
        worst = worst.max(rms);
    }
    // The issue asks for 2 degrees: met. The seeds give 1.71, 1.75, 1.78,
    // 1.69, 1.83 with the mounting's yaw learnt as `--follow` runs a
    // vehicle's log (1.76, 1.78, 1.82, 1.72, 1.86 with the rows' noise
    // correlated over 1 s, not 2; 1.72, 1.75, 1.78, 1.69, 1.86 with the
    // warm-up's mounting held;
    // were 2.12, 3.44, 2.66, 2.17, 2.42: learning from the
    // tunnels' rows under the gate and without a fix bent the soft iron, and
    // the delayed gravity tilted by roll 0.5, pitch 0.55 deg RMS, now 0.37
    // and 0.52). The magnetometer's noise alone costs 1.0 (the true
    // calibration with the true tilt); the true calibration through this
    // estimator's tilt gives 1.65-1.75, its calibration with the true tilt
    // 1.03-1.42.
    assert!(worst <= 2.0, "worst heading {worst:.2} deg RMS");
}

/// A jump of `size` (the log's unit) along x, y and (1,1,1)/sqrt 3 on a
/// straight undisturbed stretch of `test` seed 1: for each, how long after
/// the jump it was declared (s), how far the declared change is from the
/// true one (the log's unit), and the heading RMS over [t+60, t+180] (deg).
/// Exactly one jump must be declared.
fn jumps<F: live::Real>(
    test: sim::Test,
    size: f64,
    config: live::Config<F>,
) -> Vec<(f64, f64, f64)> {
    let base = sim::simulate(test, 1).unwrap();
    let t_jump = straight_stretch(&base, 300.0, 60.0) + 10.0;
    let k = size / 3f64.sqrt();
    [[size, 0.0, 0.0], [0.0, size, 0.0], [k, k, k]]
        .into_iter()
        .map(|delta| {
            let options = sim::Options {
                jump: Some(sim::Jump {
                    at_s: t_jump,
                    delta_bias: delta,
                }),
                ..Default::default()
            };
            let sim = sim::simulate_with(test, 1, &options).unwrap();
            assert_eq!(sim.truth.jump.unwrap().at_s, t_jump);
            let out = run(&sim, config);
            let jumps: Vec<live::Jump> = out.iter().filter_map(|o| o.jump).collect();
            assert_eq!(jumps.len(), 1, "{delta:?}: {jumps:?}");
            let j = jumps[0];
            let late = j.declared_t_s - t_jump;
            let off = (0..3)
                .map(|a| (j.delta_bias[a] - delta[a]).powi(2))
                .sum::<f64>()
                .sqrt();
            let after = heading_rms(&sim, &out, |t| t >= t_jump + 60.0 && t <= t_jump + 180.0);
            eprintln!("{} jump {delta:?} at {t_jump:.1} s: declared after {late:.2} s, change {:?} (off by {off:.4}); heading [t+60, t+180] {after:.2} deg RMS", test.name(), j.delta_bias);
            (late, off, after)
        })
        .collect()
}

/// A 0.1 G jump along x, y and (1,1,1)/sqrt 3 on a straight undisturbed
/// stretch: declared within 5 s, heading re-converged.
#[test]
fn a_hard_iron_jump_is_declared_within_five_seconds() {
    for (late, off, after) in jumps(sim::Test::Route, 0.1, vehicle_config()) {
        // The issue asks for 5 s: met, 2.0 s along x, y and (1,1,1)/sqrt 3
        // (the last was 7.2 s while each axis was gated alone; now the
        // vector's three innovations are gated together and the rows next
        // to a disturbed one are held).
        assert!((0.0..=5.0).contains(&late), "declared {late:.2} s after");
        assert!(off < 0.03, "the change off by {off:.4} G");
        // The issue asks for 2 deg: met, 1.61 deg RMS for all three (1.63
        // with the warm-up's mounting held).
        assert!(after <= 2.0, "heading {after:.2} deg RMS");
    }
}

/// The phone's: the whole mounting learnt, on curves too (its course rate,
/// from 1 Hz positions, is too noisy to see the default's 0.2 deg/s: the
/// mounting would learn on 2,000 rows of 60,000).
fn phone_config() -> live::Config {
    engine::live::follow_config(live::Model::Sym, engine::live::StreamKind::Positions)
}

/// A vehicle's, as `calibrate --follow` runs it: the mounting's yaw learnt.
fn vehicle_config() -> live::Config {
    engine::live::follow_config(live::Model::Sym, engine::live::StreamKind::Vehicle)
}

/// The same jumps on `simulate phone` (10 uT = 0.1 G), the mount learnt online.
#[test]
fn a_phone_hard_iron_jump_is_declared_within_five_seconds() {
    for (late, off, after) in jumps(sim::Test::Phone, 10.0, phone_config()) {
        // The issue asks for 5 s: met, 2.0 s for all three.
        assert!((0.0..=5.0).contains(&late), "declared {late:.2} s after");
        // 0.67-0.69 uT off (0.17 before the fixes' height error was
        // modelled, 1.09 before the gravity filter measured the distances
        // and climbs between fixes): the change is the mean residual of the
        // 2 s before it is declared, and carries the tilt's error there
        // (seed 1's pitch 0.4-1.1 deg low at 310-312 s, where it was +0.5
        // to -0.6 off before; the same moment for all three jumps).
        assert!(off < 0.75, "the change off by {off:.2} uT");
        // The issue asks for 2 deg: NOT met, 3.09 deg RMS for all three
        // (3.52-3.56 before the fixes' height error was modelled, 3.75
        // before the distances and climbs; as without a jump: the phone's
        // causal tilt).
        assert!(after <= 3.2, "heading {after:.2} deg RMS");
    }
}

/// `simulate phone` streamed, seeds 1-5: the mount (pitch -50 to -75
/// degrees) from the warm-up's vector fit on speed and course derived from
/// the 1 Hz positions, then learnt online with the vector reference on the
/// speed and course between consecutive fixes; no jump.
#[test]
fn the_phone_streamed_learns_its_mount_and_keeps_the_heading() {
    let mut worst: f64 = 0.0;
    for seed in 1..=5 {
        let sim = sim::phone(seed).unwrap();
        let (out, cal) = run_with(&sim, phone_config());
        assert_eq!(out.len(), sim.rows.len());
        assert_eq!(cal.warmup_result(), Some(&Ok("vector".to_string())));
        assert!(out.iter().all(|o| o.jump.is_none()), "seed {seed}");
        let mount = out
            .iter()
            .filter(|o| o.flags & live::FLAG_MOUNT != 0)
            .count();
        assert!(
            mount * 4 > out.len(),
            "seed {seed}: the mount learnt on {mount} rows"
        );
        let r = cal.core().sensor_to_vehicle();
        let t = sim.truth.mount.unwrap().sensor_to_vehicle;
        // The angle between the learnt and the true mount: acos((tr(R^T T) - 1) / 2).
        let tr: f64 = (0..3)
            .map(|i| (0..3).map(|k| r[k][i] * t[k][i]).sum::<f64>())
            .sum();
        let angle = ((tr - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees();
        let rms = heading_rms(&sim, &out, |t| t >= 120.0);
        eprintln!(
            "phone seed {seed}: heading {rms:.2} deg RMS after 120 s; mount off by {angle:.2} deg"
        );
        // The learnt mount is 0.97-1.54 deg from the true one (0.3-1.3
        // before the fixes' height error was modelled; its yaw is
        // what turns the heading; roll and pitch turn gravity with it).
        assert!(angle < 3.5, "seed {seed}: mount off by {angle:.2} deg");
        worst = worst.max(rms);
    }
    // The issue asks for 2 degrees: NOT met, 2.87, 2.84, 2.82, 2.92, 2.71
    // with the fixes' height error modelled in the gravity filter (see
    // below; 3.19, 3.18, 3.12, 3.22, 2.97 before; 3.38, 3.25, 3.23, 3.31,
    // 3.03 with the vector reference's course and
    // course rate from the chords, not the lateral filter's; 3.46,
    // 3.26, 3.29, 3.30, 3.05 with the rows' noise correlated over 1 s;
    // 3.50, 3.15, 3.46, 3.23, 3.35 while the gravity filter took a speed
    // differenced from the fixes, not the distance and climb between them;
    // before the warm-up fit derived speed and course from the fixes and
    // the stream derived them between fixes: 31-74 deg, no mount at all).
    // What is left is the tilt: the true calibration and mount levelled
    // with this estimator's causal gravity give 3.3-3.5 deg (its pitch is
    // 1.3-1.5 deg RMS off, slowly: 0.7-1.0 of it in 30 s means, the
    // accelerometer's bias included; its roll 0.75-0.85); given the true
    // speed and course once a second instead of the fixes, 2.0 and 2.6
    // (seeds 1 and 2, before the distances and climbs). Tried and not
    // kept: the tilt as the learnt mount composed with the vehicle's
    // attitude from the road, pitch from the climbs between fixes (their
    // exponential mean over 10-40 s) and roll zero: 3.29-3.58 (the
    // vehicle's roll, its crown, banked curves and the body in turns, is
    // not near zero); that pitch with the lateral filter's roll: 2.98-3.20,
    // 0.1-0.2 better on seeds 1, 2 and 4 and worse on 5 (3.03-3.07, with a
    // false jump where the road's pitch took over); a slow estimate of the
    // accelerometer's forward bias from the climbs (over 120 or 300 s):
    // 0.02-0.08 worse on every seed (the learnt mount takes up a constant
    // tilt already). Where the error is (after 120 s, outside the
    // sections, split by the true yaw rate over +-0.5 s): 69-75% of the
    // squared heading error is on straight road (< 2 deg/s) more than 10 s
    // after a turn, 2.89-3.19 deg RMS there by itself (its 30 s means 1.2-1.6,
    // the rest 2.5-2.9), with the pitch 1.3-1.6 deg off and the roll 0.5-0.7;
    // in turns (12% of the rows) 2.7-4.3, the roll 0.8-1.3 off; within 10 s
    // after one 3.0-3.6, the roll 1.1-1.4. The turns' centripetal term is
    // not what holds the phone above 2 deg. Tried and not kept: the
    // magnetometer's turn rate (the calibrated field between two rows,
    // levelled with the last row's gravity, in the vehicle frame) as a
    // measurement of the lateral filter's rate: 3.14, 3.52, 2.97, 3.11, 2.78
    // (seed 2 worse; the roll no better: the change is the course the
    // vector reference takes); in a twin of the lateral filter whose `g_y`
    // only is the tilt's: 4.20, 3.92, 3.41, 3.94, 3.45 (the roll in turns
    // 2.2-3.2 off: the output heading's rate over 0.5 s is 6-8 deg/s off
    // the truth's, not the 2.8 its 1 deg a row of noise gives; the holder's
    // motion and the tilt's own error in it, not looked into). The TRUE
    // yaw rate in that twin (an oracle): 2.95, 3.03, 2.80, 3.03, 2.73, the
    // roll in and after turns 0.4-0.8: the ceiling of a better turn rate;
    // the straight road's pitch (the forward acceleration from the steps
    // between fixes) is what is left.
    //
    // The fixes' heights (all the figures above before it; measured with a
    // test that streamed each variant, seeds 1-5). Given the true heights
    // in the fixes (the true horizontal position kept noisy): 2.21, 2.16,
    // 2.22, 2.28, 2.11 (the pitch 0.64-0.91 off); the true horizontal
    // position: 2.50-2.65; both: 1.99-2.08. With `sim`'s phone without its
    // slow vertical drift (4 m, 30 s; the white 0.6 m kept): 3.18, 3.18,
    // 3.12, 3.26, 2.92, unchanged; without the white part (the drift
    // kept): 2.35, 2.35, 2.47, 2.46, 2.32. So the drift was not what the
    // climbs put into the pitch: the white part was, taken as white climbs
    // where a climb's is the difference of two fixes' (consecutive climbs'
    // errors cancel over a run of fixes, and the filter added them up), and
    // with a noise learnt over 30 s of rows, 25 minutes of fixes: the first
    // fixes' innovations held the climbs' noise at 5-9 m^2 all drive (seed
    // 2; a fix's white height error is 0.36 m^2). Tried and not kept: the distances
    // without the climbs: 3.64, 3.25, 3.46, 3.48, 3.35; the climbs
    // de-weighted (their noise at least 1, 3, 10 m): 3.10-3.23, 3.20-3.49,
    // 3.25-3.55; summed over 5, 10, 30 fixes: 3.56-3.70, 3.49-3.84,
    // 3.45-3.68. Built up: the last fix's white height error a state
    // (`eta`: a climb is d g_x / G - eta + w, and w becomes eta) alone,
    // 2.89-3.45 (the climbs and the distances then disagree by the
    // accelerometer's bias and the mount's pitch error, and the learnt
    // distance noise grew to 4 m^2); with a slow offset `c` between `g_x`
    // and the climbs' grade, 2.95-3.29 (2.88-3.25 with the fix
    // measurements' noise learnt over 30 s of fixes); with the fixes'
    // height drift rate a Gauss-Markov state (0.15 m/s, 30 s), 2.83-3.18.
    // The rest was mostly the route's 164 s tunnel (670-834 s, no fix, 8 %
    // of the scored rows): the pitch 1.3-2.7 deg off there on every seed
    // (before all this too: the heading 3.7-5.0 deg RMS on its rows, 2.8-3.1
    // on the others). The acceleration a Gauss-Markov process (10 s) on a
    // stream of positions: 2.71-2.94; with the chord's course noise learnt
    // over 30 s of fixes too: 2.87, 2.84, 2.82, 2.92, 2.71, kept (the
    // tunnel's rows 2.6-3.6, the others 2.71-2.90; the pitch 1.05-1.21 deg
    // RMS off, its 30 s means 0.15-0.38 about their mean, which is the
    // accelerometer's bias, -0.66 to +0.43 deg; the roll 0.79-0.91). Not
    // sensitive to the constants (measured with the chord's course noise
    // learnt over rows): the acceleration's 5 or 20 s, 2.72-2.90 and
    // 2.76-2.97; the drift's 0.1 or 0.3 m/s, 15 or 60 s, within 0.03.
    // The same Gauss-Markov acceleration on the route's GPS speed: 1.72,
    // 1.67, 1.87, 1.77, 2.39 (5 s: 1.66-2.55, seed 5's tunnel rows 6.3):
    // not there. The jerk's PSD on a stream of positions 0.3 or 3 times:
    // 2.98-3.56, 2.79-3.01; the pitch's (`Q_PITCH`) 0.3, 3 or 10 times:
    // 3.09-3.21, 2.76-3.17, 3.87-4.71. The climb as the change of a height
    // state integrated row by row (v (g_x - c) / G + u, exact over the
    // step where `d g_x / G` takes the grade at the fix, and no `eta`: the
    // height counts from the last fix as the distance does): 2.88, 2.78,
    // 2.79, 2.90, 2.69, seed 1 0.01 worse, not kept (the jumps' change off
    // by 0.68 uT, the tunnel test 0.74 deg: the same). What is left: each
    // fix's update steps the pitch by up to 1-2 deg (as before), the
    // accelerometer's bias, the roll.
    assert!(worst <= 3.0, "worst heading {worst:.2} deg RMS");
}

/// Without a jump, the final online parameters applied to the whole log
/// (as `apply` applies saved parameters: their mounting, the batch's centred
/// gravity, the same reference) give the batch fit's heading, seeds 1-5 (a
/// batch fit and two passes a seed). The mounting's yaw is learnt online on
/// straight road, as `--follow` runs a vehicle's log ([`vehicle_config`]).
#[test]
fn the_final_online_parameters_give_the_batch_heading() {
    let mut worst: f64 = 0.0;
    for seed in 1..=5 {
        let sim = sim::route(seed).unwrap();
        let (out, cal) = run_with(&sim, vehicle_config());
        let streamed = heading_rms(&sim, &out, |t| t >= 120.0);
        assert!(
            streamed <= 2.0,
            "seed {seed}: streamed heading {streamed:.2} deg RMS"
        );
        let unix_s0 = sim.rows[0].unix_ms as f64 / 1000.0;
        let samples =
            engine::live::samples_of("sim", unit(&sim), Some(unix_s0), &samples(&sim)).unwrap();
        let igrf = ReferenceSpec::builtin("igrf14").unwrap();
        let reference = engine::Reference::build(&samples, &igrf).unwrap();
        let (batch, choice) =
            engine::fit(&samples, &reference, &engine::Options::new(unit(&sim))).unwrap();
        let online = cal.params(unit(&sim), logio::Reference::Igrf14);
        let motion = engine::motion_track(&samples);
        let heading = |mut rows: engine::RowCalibrator| {
            let t = samples.t_s();
            let gravity =
                calib::motion::GravityWindow::new(true, &motion, rows.sensor_to_vehicle())
                    .smooth(t, |r| samples.accel(r));
            gravity
                .enumerate()
                .map(|(r, g)| {
                    let mut s = engine::Sample::new(t[r], samples.mag().get(r));
                    s.gravity = g;
                    rows.push(&s).heading_true_deg
                })
                .collect::<Vec<f64>>()
        };
        let hb = heading(engine::RowCalibrator::from_fitted(
            &batch,
            reference.clone(),
        ));
        let ho = heading(engine::RowCalibrator::from_params(&online, reference));
        let (mut s, mut n) = (0.0, 0usize);
        for ((r, b), o) in sim.rows.iter().zip(&hb).zip(&ho) {
            if r.section.is_none() && b.is_finite() && o.is_finite() {
                s += wrap_180(o - b).powi(2);
                n += 1;
            }
        }
        let rms = (s / n as f64).sqrt();
        eprintln!(
            "seed {seed}: the final online parameters and the batch fit ({}): heading {rms:.2} deg RMS apart",
            choice.method.name()
        );
        worst = worst.max(rms);
    }
    // The issue asks for 0.5 deg: met, seeds 1-5 give 0.27, 0.34, 0.48,
    // 0.26, 0.42 (0.37, 0.48, 0.55, 0.35, 0.43 while the rows' noise was
    // taken as correlated over 1 s, not 2). Part of it is the batch fit's
    // own: its heading is on average 0.29, 0.33, 0.41, 0.31, 0.31 deg
    // above the truth (after 120 s, outside the sections). With the warm-up's mounting
    // held they gave 0.40, 0.58, 0.70, 0.56, 0.42, most of it a constant
    // offset: the warm-up's 120 s put the mounting's yaw 0.2-0.4 deg above
    // the batch's from the whole log on every seed. Learning all three
    // angles, or the yaw on curves too, drifted it away (0.45-1.20 apart).
    assert!(worst <= 0.5, "worst {worst:.2} deg RMS apart");
}

/// The angle between two nearby rotations, degrees: asin of the axial
/// vector of `A^T B` (exact to 1e-6 deg at small angles, where the trace's
/// acos loses half the digits; and blind to a matrix's departure from a
/// rotation, which [`orthogonality`] measures).
fn angle_deg(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> f64 {
    let m = |i: usize, j: usize| (0..3).map(|k| a[k][i] * b[k][j]).sum::<f64>();
    let v = [m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1)];
    (0.5 * v.iter().map(|x| x * x).sum::<f64>().sqrt())
        .min(1.0)
        .asin()
        .to_degrees()
}

/// The largest entry of `R R^T - I`: how far `R` is from a rotation.
fn orthogonality(r: [[f64; 3]; 3]) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            let d: f64 = (0..3).map(|k| r[i][k] * r[j][k]).sum();
            worst = worst.max((d - if i == j { 1.0 } else { 0.0 }).abs());
        }
    }
    worst
}

/// What the single-precision path may differ from the `f64` one by, on
/// the route and on the phone: the heading of the two paths (deg RMS, after
/// 120 s outside the sections), the final hard iron (fraction of F), `W`
/// (largest entry) and mounting (deg).
struct F32Bounds {
    apart_deg: f64,
    bias: f64,
    w: f64,
    mount_deg: f64,
}

/// The single-precision path (`live::Live<f32>`: what a Cortex-M4F's FPU
/// computes in hardware) against the `f64` one on the same stream, the
/// route and the phone seeds 1-5: the heading of the two paths apart, each
/// against the truth, and the final parameters apart; and the jumps of seed
/// 1 (0.1 G along x, y and (1,1,1)/sqrt 3) declared as fast, with the same
/// heading after them. `cargo test --release -p engine --test live --
/// --nocapture the_f32` prints the figures (the crate docs of `live` quote them).
#[test]
fn the_f32_path_follows_the_f64_path() {
    // Measured: the route 0.006-0.024 deg RMS apart (0.99 at most on a
    // row), its hard iron 1.2e-5 to 4.3e-5 of F apart, W 1.2e-5 to 5.1e-5,
    // the mounting 0.002-0.004 deg; the phone 0.003-0.11 deg RMS apart
    // (0.71 at most on a row; 0.005-0.34 and 3.2 before the fixes' height
    // error was modelled, when seed 1's two paths settled differently at
    // 420-550 s), its hard iron 1.7e-5 to 2.1e-3 of F, W 7e-6 to 6.2e-4,
    // the mount 0.003-0.06 deg.
    for (test, config, bound) in [
        (
            sim::Test::Route,
            vehicle_config(),
            F32Bounds {
                apart_deg: 0.05,
                bias: 1e-4,
                w: 1e-4,
                mount_deg: 0.01,
            },
        ),
        (
            sim::Test::Phone,
            phone_config(),
            F32Bounds {
                apart_deg: 0.5,
                bias: 3e-3,
                w: 1.5e-3,
                mount_deg: 0.15,
            },
        ),
    ] {
        let (mut worst_apart, mut worst_b, mut worst_w, mut worst_mount) = (0f64, 0f64, 0f64, 0f64);
        for seed in 1..=5 {
            let sim = sim::simulate(test, seed).unwrap();
            let (o64, c64) = run_with(&sim, config);
            let (o32, c32) = run_with(&sim, config.cast::<f32>());
            assert_eq!(o32.len(), sim.rows.len());
            assert!(
                o32.iter().all(|o| o.jump.is_none()),
                "{} seed {seed}",
                test.name()
            );
            let (mut s, mut n, mut max) = (0.0, 0usize, 0f64);
            for ((r, a), b) in sim.rows.iter().zip(&o32).zip(&o64) {
                let (a, b) = (a.row.heading_true_deg, b.row.heading_true_deg);
                if r.section.is_some() || r.t_s < 120.0 || !(a.is_finite() && b.is_finite()) {
                    continue;
                }
                let d = wrap_180(a - b);
                s += d * d;
                n += 1;
                max = max.max(d.abs());
            }
            let apart = (s / n as f64).sqrt();
            let (h32, h64) = (
                heading_rms(&sim, &o32, |t| t >= 120.0),
                heading_rms(&sim, &o64, |t| t >= 120.0),
            );
            let (a, b) = (c32.core(), c64.core());
            let f = o64.last().unwrap().row.reference.f;
            let db = (0..3)
                .map(|k| (f64::from(a.bias()[k]) - b.bias()[k]).powi(2))
                .sum::<f64>()
                .sqrt()
                / f;
            let (wa, wb) = (a.soft_iron(), b.soft_iron());
            let dw = (0..9)
                .map(|k| (f64::from(wa[k / 3][k % 3]) - wb[k / 3][k % 3]).abs())
                .fold(0.0, f64::max);
            let ra = a.sensor_to_vehicle().map(|r| r.map(f64::from));
            let dm = angle_deg(ra, b.sensor_to_vehicle());
            eprintln!(
                "{} seed {seed}: f32 heading {h32:.3}, f64 {h64:.3} deg RMS after 120 s; apart {apart:.4} RMS, {max:.3} at most; hard iron apart {db:.2e} of F, W {dw:.2e}, mount {dm:.4} deg (f32's R R^T - I {:.1e})",
                test.name(),
                orthogonality(ra)
            );
            // Not worse against the truth (the phone's f32 is 0.00-0.02
            // deg RMS above or below its f64).
            assert!(
                h32 <= h64 + 0.05,
                "{} seed {seed}: f32 {h32:.3} deg RMS",
                test.name()
            );
            worst_apart = worst_apart.max(apart);
            worst_b = worst_b.max(db);
            worst_w = worst_w.max(dw);
            worst_mount = worst_mount.max(dm);
        }
        let name = test.name();
        assert!(
            worst_apart <= bound.apart_deg,
            "{name}: apart {worst_apart:.4} deg RMS"
        );
        assert!(
            worst_b <= bound.bias,
            "{name}: hard iron apart {worst_b:.2e} of F"
        );
        assert!(worst_w <= bound.w, "{name}: W apart {worst_w:.2e}");
        assert!(
            worst_mount <= bound.mount_deg,
            "{name}: mount apart {worst_mount:.4} deg"
        );
    }
    // Measured: every jump declared after 2.00 s, as in f64; the heading
    // over [t+60, t+180] the same on the route (1.61) and on the phone
    // (3.09; the change off by 0.67-0.69 uT, as f64's).
    for (test, size, config, max_off) in [
        (sim::Test::Route, 0.1, vehicle_config(), 0.03),
        (sim::Test::Phone, 10.0, phone_config(), 0.75),
    ] {
        let j64 = jumps(test, size, config);
        for ((late, off, after), (late64, _, after64)) in
            jumps(test, size, config.cast::<f32>()).into_iter().zip(j64)
        {
            eprintln!(
                "{} f32 jump: declared after {late:.2} s (f64 {late64:.2}), heading [t+60, t+180] {after:.2} (f64 {after64:.2}) deg RMS",
                test.name()
            );
            assert!((0.0..=5.0).contains(&late), "declared {late:.2} s after");
            assert!(
                (late - late64).abs() <= 0.1,
                "f32 {late:.2} s, f64 {late64:.2}"
            );
            assert!(after <= after64 + 0.1, "f32 {after:.2}, f64 {after64:.2}");
            assert!(off < max_off, "the change off by {off:.4}");
        }
    }
}
