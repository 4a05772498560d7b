//! One swarm run per magnetometer sample, the paper's per-sample objective
//! `f(b, s) = | ||(m - b) / s|| - F |` over [-2, 2]^6 with 18 particles x 45
//! iterations: samples per second for both rules, and argmin's
//! `ParticleSwarm` (with `Vec<f64>`) on the same objective and budget.
//!
//! `cargo bench -p swarm --bench per_sample -- --warm-up-time 1 --measurement-time 3`
//!
//! Measured on a shared 2-core Xeon with AVX-512 (one core, same run): improved
//! 74,000/s, standard 91,000/s, argmin 5,700/s (13x). CPU time per sample
//! (`perf stat -e task-clock`, medians of 5): improved 77,500/s on the AVX-512
//! path, 57,600/s on the AVX2 path, 28,400/s portable. What it costs on the
//! AVX-512 path: random numbers ~32%, velocity/position update ~20%, the
//! objective's 3 divisions and square root ~20%, best updates and loop ~25%.

use std::hint::black_box;

use argmin::core::{CostFunction, Error, Executor};
use argmin::solver::particleswarm::ParticleSwarm;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use swarm::{Batch, Bounds, Objective, Settings, Swarm};

/// One magnetometer sample (gauss) and the reference field magnitude.
const M: [f64; 3] = [0.3, -0.1, 0.45];
const F: f64 = 0.54;

/// The per-sample fitness, scalar and batched (structure of arrays).
struct PerSample {
    m: [f64; 3],
    f: f64,
}

impl Objective<6> for PerSample {
    #[inline]
    fn eval(&self, x: &[f64; 6]) -> f64 {
        let ex = (self.m[0] - x[0]) / x[3];
        let ey = (self.m[1] - x[1]) / x[4];
        let ez = (self.m[2] - x[2]) / x[5];
        ((ex * ex + ey * ey + ez * ez).sqrt() - self.f).abs()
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

impl CostFunction for PerSample {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Self::Param) -> Result<f64, Error> {
        let x: [f64; 6] = x.as_slice().try_into()?;
        Ok(self.eval(&x))
    }
}

fn bench(c: &mut Criterion) {
    let objective = PerSample { m: M, f: F };
    let bounds = Bounds::new([-2.0; 6], [2.0; 6]).unwrap();
    let mut group = c.benchmark_group("per_sample_18x45");
    group.throughput(Throughput::Elements(1));
    for (name, settings) in [
        ("improved", Settings::paper_improved()),
        ("standard", Settings::paper_standard()),
    ] {
        let mut swarm = Swarm::new(settings, bounds, 0).unwrap();
        let mut seed = 0u64;
        group.bench_function(name, |b| {
            b.iter(|| {
                seed += 1;
                swarm.reinitialize(seed);
                black_box(swarm.minimize(black_box(&objective)))
            })
        });
    }
    let closure = |x: &[f64; 6]| objective.eval(x);
    let mut swarm = Swarm::new(Settings::paper_improved(), bounds, 0).unwrap();
    let mut seed = 0u64;
    group.bench_function("improved_closure", |b| {
        b.iter(|| {
            seed += 1;
            swarm.reinitialize(seed);
            black_box(swarm.minimize(black_box(&closure)))
        })
    });
    group.bench_function("argmin_vec", |b| {
        b.iter(|| {
            let solver = ParticleSwarm::new((vec![-2.0; 6], vec![2.0; 6]), 18)
                .with_inertia_factor(0.9)
                .and_then(|s| s.with_cognitive_factor(2.0))
                .and_then(|s| s.with_social_factor(2.0))
                .unwrap();
            let problem = PerSample { m: M, f: F };
            let res = Executor::new(problem, solver)
                .configure(|state| state.max_iters(45))
                .run()
                .unwrap();
            black_box(res.state().best_individual.as_ref().map(|p| p.cost))
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
