//! Microseconds per row of the online calibrator on one core, beside the
//! fixed calibration's `W (m - b)` (`magtypes::Calibration::apply`, what
//! `apply` does per row before scoring) in the same run: a car driving a circle at 15 m/s in a 0.54 G field, GPS at
//! 5 Hz, so that every row takes the vector reference (three updates).
//!
//! `cargo bench -p live --bench push`

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use live::{Config, Input, Live, Model, Reference};

const ROWS: usize = 5_000;

fn inputs() -> Vec<Input> {
    let ned = [0.18, -0.05, 0.5];
    (0..ROWS)
        .map(|k| {
            let t = k as f64 * 0.02;
            let yaw = (t * 2.0f64).to_radians(); // 2 deg/s: straight enough for the vector
            let (s, c) = yaw.sin_cos();
            let body = [c * ned[0] + s * ned[1], -s * ned[0] + c * ned[1], ned[2]];
            let mag = [1.1 * body[0] + 0.1, 0.9 * body[1] - 0.05, body[2] + 0.02];
            let gps = k % 10 == 0;
            Input {
                t_s: t,
                mag,
                accel: Some([0.0, 15.0 * 2f64.to_radians(), -9.80665]),
                speed_mps: if gps { 15.0 } else { f64::NAN },
                course_deg: if gps { yaw.to_degrees() } else { f64::NAN },
                fix_step: None,
                reference: Reference::Vector(ned),
                reference_age_s: 0.0,
            }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let rows = inputs();
    let mut g = c.benchmark_group("per row");
    g.throughput(criterion::Throughput::Elements(ROWS as u64));
    for (name, model) in [("online sym", Model::Sym), ("online bias", Model::Bias)] {
        g.bench_function(name, |b| {
            b.iter_batched(
                || Live::new(Config::new(model)),
                |mut cal| {
                    for r in &rows {
                        std::hint::black_box(cal.push(r));
                    }
                    cal
                },
                BatchSize::LargeInput,
            )
        });
    }
    // The single-precision path: on the host both are hardware; on a
    // Cortex-M4F only f32 is (see the crate docs).
    let rows32: Vec<Input<f32>> = rows.iter().map(Input::cast).collect();
    g.bench_function("online sym f32", |b| {
        b.iter_batched(
            || Live::<f32>::new(Config::new(Model::Sym).cast()),
            |mut cal| {
                for r in &rows32 {
                    std::hint::black_box(cal.push(r));
                }
                cal
            },
            BatchSize::LargeInput,
        )
    });
    let fixed = magtypes::Calibration::from_bias_scale([0.1, -0.05, 0.02], [1.1, 0.9, 1.0]);
    g.bench_function("fixed W (m - b)", |b| {
        b.iter(|| {
            for r in &rows {
                std::hint::black_box(fixed.apply(std::hint::black_box(r.mag)));
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
