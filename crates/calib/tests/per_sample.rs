//! The paper's per-sample method on a small synthetic log (level, turning,
//! two distorted sections) generated here with known truth.

use calib::heading::{level_heading_deg, wrap_180, Attitude};
use calib::metrics::{signed_error, stats_by_section};
use calib::per_sample::{self, Init, PerSampleFit, PerSampleOptions, PerSampleRunner};
use calib::Calibration;
use swarm::Settings;

/// The paper's Table III shows 22x to 128x; the issue asks for at least 10x.
const MIN_IMPROVEMENT: f64 = 10.0;
/// A random heading has an RMS error of 104 degrees; a calibration that
/// knew the direction would be near 1 degree. Anything above this is "large".
const MIN_PER_SAMPLE_HEADING_RMS_DEG: f64 = 45.0;
/// Montreal, May 2015, gauss, NED (D about -14 deg, I about 70 deg).
const FIELD_NED_G: [f64; 3] = [0.1755, -0.0436, 0.5110];
const NOISE_G: f64 = 0.003;
const SAMPLES: usize = 2000;

struct Log {
    mag: Vec<[f64; 3]>,
    f_ref: Vec<f64>,
    section: Vec<u16>,
    true_magnetic_heading_deg: Vec<f64>,
}

/// SplitMix64 uniforms and Box-Muller normals: enough for a test generator.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(1);
        (per_sample::sample_seed(self.0, 0) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A level car at 50 Hz turning a full circle every 16 s, with hard and soft
/// iron, noise, and two sections with an extra additive field.
fn level_turning_distorted_log() -> Log {
    synthetic_log(
        |t| Attitude {
            roll_deg: 0.0,
            pitch_deg: 0.0,
            yaw_deg: (22.5 * t) % 360.0,
        },
        true,
    )
}

/// The paper's rotation test: a flat turn, then rotation about all axes.
fn rotation_log() -> Log {
    synthetic_log(
        |t| {
            if t < 10.0 {
                Attitude {
                    roll_deg: 0.0,
                    pitch_deg: 0.0,
                    yaw_deg: 36.0 * t,
                }
            } else {
                Attitude {
                    roll_deg: 47.0 * t,
                    pitch_deg: 80.0 * (0.9 * t).sin(),
                    yaw_deg: 29.0 * t,
                }
            }
        },
        false,
    )
}

fn synthetic_log(attitude: impl Fn(f64) -> Attitude, distorted: bool) -> Log {
    let truth = Calibration::from_forward(
        [[1.05, 0.0, 0.0], [0.0, 0.93, 0.0], [0.0, 0.0, 1.08]],
        [0.08, -0.05, 0.12],
    )
    .unwrap();
    let f = FIELD_NED_G.iter().map(|v| v * v).sum::<f64>().sqrt();
    let declination = FIELD_NED_G[1].atan2(FIELD_NED_G[0]).to_degrees();
    let mut rng = Rng(2015);
    let mut log = Log {
        mag: vec![],
        f_ref: vec![],
        section: vec![],
        true_magnetic_heading_deg: vec![],
    };
    for i in 0..SAMPLES {
        let t = i as f64 / 50.0;
        let att = attitude(t);
        let me = att.ned_to_body(FIELD_NED_G);
        let (label, extra) = match i {
            500..=799 if distorted => (1, [0.10, 0.05, -0.08]),
            1300..=1599 if distorted => (2, [-0.15, 0.10, 0.05]),
            _ => (0, [0.0; 3]),
        };
        let m = truth.simulate(me).unwrap();
        log.mag.push(std::array::from_fn(|j| {
            m[j] + extra[j] + NOISE_G * rng.normal()
        }));
        log.f_ref.push(f);
        log.section.push(label);
        log.true_magnetic_heading_deg
            .push(calib::heading::wrap_360(att.yaw_deg - declination));
    }
    log
}

fn run(log: &Log, settings: Settings) -> Vec<PerSampleFit> {
    let opts = PerSampleOptions {
        seed: 7,
        ..PerSampleOptions::paper(1.0, settings)
    };
    per_sample::run(&log.mag, &log.f_ref, opts, |_| {}).unwrap()
}

fn errors(log: &Log, fits: &[PerSampleFit]) -> Vec<f64> {
    fits.iter()
        .zip(&log.mag)
        .zip(&log.f_ref)
        .map(|((p, m), f)| signed_error(p.apply(*m), *f))
        .collect()
}

#[test]
fn improved_pso_is_at_least_ten_times_better_overall_and_per_section() {
    let log = level_turning_distorted_log();
    let (std_all, std_sec) = stats_by_section(
        &errors(&log, &run(&log, Settings::paper_standard())),
        &log.section,
    );
    let (imp_all, imp_sec) = stats_by_section(
        &errors(&log, &run(&log, Settings::paper_improved())),
        &log.section,
    );
    let (std_all, imp_all) = (std_all.unwrap(), imp_all.unwrap());
    eprintln!(
        "rmse standard {:.3e} improved {:.3e}",
        std_all.rmse, imp_all.rmse
    );
    assert!(
        std_all.rmse > MIN_IMPROVEMENT * imp_all.rmse,
        "overall: {std_all:?} vs {imp_all:?}"
    );
    for label in [1, 2] {
        let (s, i) = (std_sec[&label], imp_sec[&label]);
        eprintln!(
            "section {label}: standard {:.3e} improved {:.3e}",
            s.rmse, i.rmse
        );
        assert!(
            s.rmse > MIN_IMPROVEMENT * i.rmse,
            "section {label}: {s:?} vs {i:?}"
        );
    }
}

#[test]
fn improved_pso_is_at_least_ten_times_better_on_the_rotation_test() {
    let log = rotation_log();
    let rmse = |settings| {
        let e = errors(&log, &run(&log, settings));
        stats_by_section(&e, &[]).0.unwrap().rmse
    };
    let (standard, improved) = (
        rmse(Settings::paper_standard()),
        rmse(Settings::paper_improved()),
    );
    eprintln!("rotation rmse standard {standard:.3e} improved {improved:.3e}");
    assert!(
        standard > MIN_IMPROVEMENT * improved,
        "{standard} vs {improved}"
    );
}

#[test]
fn per_sample_heading_is_no_better_than_random() {
    // One scalar equation per sample, six unknowns: the magnitude matches,
    // the direction does not.
    let log = level_turning_distorted_log();
    for settings in [Settings::paper_standard(), Settings::paper_improved()] {
        let fits = run(&log, settings);
        let sq: Vec<f64> = fits
            .iter()
            .zip(&log.mag)
            .zip(&log.true_magnetic_heading_deg)
            .filter_map(|((p, m), truth)| {
                Some(wrap_180(level_heading_deg(p.apply(*m))? - truth).powi(2))
            })
            .collect();
        let rms = (sq.iter().sum::<f64>() / sq.len() as f64).sqrt();
        eprintln!(
            "per-sample heading rms {rms:.1} deg over {} samples",
            sq.len()
        );
        assert!(
            rms > MIN_PER_SAMPLE_HEADING_RMS_DEG,
            "heading rms {rms} deg"
        );
    }
}

#[test]
fn same_seed_same_result_for_any_thread_count_and_chunking() {
    let log = level_turning_distorted_log();
    let (mag, f_ref) = (&log.mag[..600], &log.f_ref[..600]);
    let opts = PerSampleOptions {
        seed: 11,
        ..PerSampleOptions::paper(1.0, Settings::default())
    };
    let in_pool = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| per_sample::run(mag, f_ref, opts.clone(), |_| {}).unwrap())
    };
    let one = in_pool(1);
    assert_eq!(one, in_pool(4));
    let default_pool = per_sample::run(mag, f_ref, opts.clone(), |_| {}).unwrap();
    assert_eq!(one, default_pool);
    // Sequential, in uneven chunks.
    let mut runner = PerSampleRunner::new(PerSampleOptions {
        parallel: false,
        ..opts
    })
    .unwrap();
    let mut chunked = runner.run_chunk(&mag[..137], &f_ref[..137], 0).unwrap();
    chunked.extend(runner.run_chunk(&mag[137..], &f_ref[137..], 137).unwrap());
    assert_eq!(one, chunked);
}

#[test]
fn carry_over_is_deterministic_and_fits_the_magnitude() {
    let log = level_turning_distorted_log();
    let opts = PerSampleOptions {
        init: Init::CarryOver,
        seed: 3,
        ..PerSampleOptions::paper(1.0, Settings::default())
    };
    let (mag, f_ref) = (&log.mag[..400], &log.f_ref[..400]);
    let a = per_sample::run(mag, f_ref, opts.clone(), |_| {}).unwrap();
    let b = per_sample::run(mag, f_ref, opts, |_| {}).unwrap();
    assert_eq!(a, b);
    let (all, _) = stats_by_section(&errors(&log, &a), &[]);
    assert!(all.unwrap().rmse < 0.01 * log.f_ref[0], "{all:?}");
}

#[test]
fn bad_inputs_are_typed_errors() {
    let opts = PerSampleOptions::paper(1.0, Settings::default());
    let err = per_sample::run(&[[0.1, 0.2, f64::NAN]], &[0.5], opts.clone(), |_| {}).unwrap_err();
    assert!(
        matches!(err, calib::CalibError::NotFinite { index: 0, .. }),
        "{err}"
    );
    let err = per_sample::run(&[[0.1, 0.2, 0.3]], &[], opts.clone(), |_| {}).unwrap_err();
    assert!(
        matches!(err, calib::CalibError::LengthMismatch { .. }),
        "{err}"
    );
    let bad = PerSampleOptions {
        bias_half_width: -1.0,
        ..opts
    };
    assert!(PerSampleRunner::new(bad).is_err());
}

#[test]
fn the_verdict_catches_the_per_sample_heading() {
    use calib::quality::{verdict, QualityAccumulator, QualitySample, Thresholds};
    let log = level_turning_distorted_log();
    let fits = run(&log, Settings::paper_improved());
    let declination = FIELD_NED_G[1].atan2(FIELD_NED_G[0]).to_degrees();
    let mut acc = QualityAccumulator::default();
    for ((p, m), magnetic) in fits
        .iter()
        .zip(&log.mag)
        .zip(&log.true_magnetic_heading_deg)
    {
        let m_cal = p.apply(*m);
        acc.push(&QualitySample {
            m_cal,
            f_ref: log.f_ref[0],
            heading_deg: level_heading_deg(m_cal)
                .map(|h| calib::heading::true_heading_deg(h, declination)),
            course_deg: Some(magnetic + declination),
            speed_mps: Some(15.0),
            ..Default::default()
        });
    }
    let q = acc.finish(None);
    assert!(q.magnitude.unwrap().rmse < 1e-3 * log.f_ref[0], "{q:?}");
    assert!(
        q.heading.unwrap().rms_deg > MIN_PER_SAMPLE_HEADING_RMS_DEG,
        "{q:?}"
    );
    let v = verdict(
        &q,
        &Thresholds {
            min_coverage: None,
            ..Thresholds::default()
        },
    );
    assert!(
        !v.pass && v.reasons.iter().any(|r| r.contains("gps course")),
        "{v:?}"
    );
}
