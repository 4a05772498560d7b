//! Time to render the report of a long log (issue 6 asks under 2 s for
//! 100,000 samples, issue 13 under 1 s for a 1,000,000-row drive, whose
//! page must stay under about 3 MB), beside a 10,000-sample peer to show
//! how it scales.
//!
//! `cargo bench -p report --bench render -- --warm-up-time 1 --measurement-time 5`
//!
//! Measured 2026-12-15 on the shared 2-core machine at a load of about 3,
//! criterion's central estimates: 10,000 + 10,000 samples 30.2 ms (2.07 MB
//! of HTML), 100,000 + 100,000 173 ms (2.30 MB), the 1,000,000-row drive
//! 775 ms (1.31 MB): under issue 13's 1 s.

use criterion::{criterion_group, criterion_main, Criterion};
use report::{render_html, sample::sample_data};

fn render(c: &mut Criterion) {
    let mut g = c.benchmark_group("render_html");
    g.sample_size(10);
    for n in [10_000, 100_000] {
        let data = sample_data(n, n);
        let bytes = render_html(&data).expect("render").len();
        eprintln!("{n} route + {n} rotation samples: {bytes} bytes of HTML");
        g.bench_function(format!("route+rotation {n}"), |b| {
            b.iter(|| render_html(&data).expect("render"))
        });
    }
    // One long drive (the route run alone: a drive has no rotation test).
    let data = sample_data(1_000_000, 0);
    let bytes = render_html(&data).expect("render").len();
    eprintln!("1,000,000-row drive: {bytes} bytes of HTML");
    g.bench_function("drive 1000000", |b| {
        b.iter(|| render_html(&data).expect("render"))
    });
    g.finish();
}

criterion_group!(benches, render);
criterion_main!(benches);
