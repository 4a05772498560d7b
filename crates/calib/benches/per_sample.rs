//! Per-sample calibration throughput at the paper's settings (18 particles x
//! 45 iterations, [-2, 2]^6), against the PSO library's own per-sample rate
//! measured in the same run on the same samples:
//!
//! - `raw_swarm`: a bare loop of `Swarm::reinitialize` + `Swarm::minimize`
//!   on eq. 9 (what the swarm crate's own bench measures);
//! - `calib_1_thread`: `PerSampleRunner::run_chunk`, sequential (seeding,
//!   input checks, result structs included);
//! - `calib_rayon`: the same on rayon's default pool (all cores).
//!
//! `cargo bench -p calib --bench per_sample -- --warm-up-time 1 --measurement-time 5`

use std::hint::black_box;

use calib::per_sample::{sample_seed, PerSampleOptions, PerSampleRunner};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use swarm::{Batch, Bounds, Objective, Settings, Swarm};

/// Samples per iteration (a 100,000-sample log scaled down by 10; the rate
/// per sample is what is compared).
const N: usize = 10_000;

/// Eq. 9 exactly as the swarm crate's own bench writes it.
struct Raw {
    m: [f64; 3],
    f: f64,
}

impl Objective<6> for Raw {
    fn eval(&self, x: &[f64; 6]) -> f64 {
        let e = [
            (self.m[0] - x[0]) / x[3],
            (self.m[1] - x[1]) / x[4],
            (self.m[2] - x[2]) / x[5],
        ];
        ((e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt() - self.f).abs()
    }
    #[inline]
    fn eval_batch(&self, batch: Batch<'_, 6>, out: &mut [f64]) {
        let n = out.len();
        let [bx, by, bz, sx, sy, sz] = batch.coords();
        let (bx, by, bz, sx, sy, sz) = (&bx[..n], &by[..n], &bz[..n], &sx[..n], &sy[..n], &sz[..n]);
        for i in 0..n {
            let ex = (self.m[0] - bx[i]) / sx[i];
            let ey = (self.m[1] - by[i]) / sy[i];
            let ez = (self.m[2] - bz[i]) / sz[i];
            out[i] = ((ex * ex + ey * ey + ez * ez).sqrt() - self.f).abs();
        }
    }
}

/// A turning, tilting sensor with bias, in gauss.
fn log() -> (Vec<[f64; 3]>, Vec<f64>) {
    let mag = (0..N)
        .map(|i| {
            let (a, b) = (i as f64 * 0.013, i as f64 * 0.0031);
            [
                0.2 * a.cos() * b.cos() + 0.08,
                0.2 * a.sin() * b.cos() - 0.05,
                0.5 * b.sin().abs() + 0.3,
            ]
        })
        .collect();
    (mag, vec![0.5418; N])
}

fn bench(c: &mut Criterion) {
    let (mag, f_ref) = log();
    let settings = Settings::paper_improved();
    let mut group = c.benchmark_group("per_sample_paper_improved");
    group.throughput(Throughput::Elements(N as u64));
    group.sample_size(10);

    let bounds = Bounds::new([-2.0; 6], [2.0; 6]).unwrap();
    let mut swarm = Swarm::new(settings.clone(), bounds, 0).unwrap();
    group.bench_function("raw_swarm", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for (i, (m, f)) in mag.iter().zip(&f_ref).enumerate() {
                swarm.reinitialize(sample_seed(0, i as u64));
                acc += swarm.minimize(&Raw { m: *m, f: *f }).best_fitness;
            }
            black_box(acc)
        })
    });

    let sequential = PerSampleOptions {
        parallel: false,
        ..PerSampleOptions::paper(1.0, settings.clone())
    };
    let mut runner = PerSampleRunner::new(sequential).unwrap();
    group.bench_function("calib_1_thread", |b| {
        b.iter(|| black_box(runner.run_chunk(black_box(&mag), &f_ref, 0).unwrap()))
    });

    let mut runner = PerSampleRunner::new(PerSampleOptions::paper(1.0, settings)).unwrap();
    group.bench_function("calib_rayon", |b| {
        b.iter(|| black_box(runner.run_chunk(black_box(&mag), &f_ref, 0).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
