//! One point, field and secular variation, for each built-in model.
//! `cargo bench -p geomag --bench field`

use criterion::{criterion_group, criterion_main, Criterion};
use geomag::{DecimalYear, Geodetic, Model};
use std::hint::black_box;

fn one_point(c: &mut Criterion) {
    let montreal = Geodetic::new(45.50, -73.57, 0.05).unwrap();
    let cases = [
        ("igrf14 2015.39 field+sv", Model::igrf14(), 2015.39452),
        ("igrf14 2027.5 field+sv", Model::igrf14(), 2027.5),
        ("wmm2025 2027.5 field+sv", Model::wmm2025(), 2027.5),
    ];
    for (name, model, t) in &cases {
        let t = DecimalYear::new(*t).unwrap();
        c.bench_function(name, |b| {
            b.iter(|| model.field(black_box(&montreal), black_box(t)).unwrap())
        });
    }
    let model = Model::igrf14();
    let t = DecimalYear::new(2015.39452).unwrap();
    c.bench_function("igrf14 2015.39 field_ned (vector+sv only)", |b| {
        b.iter(|| model.field_ned(black_box(&montreal), black_box(t)).unwrap())
    });
}

criterion_group!(benches, one_point);
criterion_main!(benches);
