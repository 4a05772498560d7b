//! Field and secular variation: one point for each built-in model, and
//! `Model::field_many` per point on one thread, beside the
//! `world_magnetic_model` crate measured in the same run.
//!
//! `cargo bench -p geomag --bench field -- --warm-up-time 1 --measurement-time 3`
//!
//! `field_many` figures are per call of 4096 points; criterion's throughput
//! line gives points per second. See docs/BENCHMARKS.md for the figures
//! measured on the project's machine.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use geomag::{DecimalYear, Geodetic, MagneticField, Model};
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

/// 4096 points uniform on the sphere, heights 0-10 km, dates over all of
/// IGRF-14 (every segment, the worst case for grouping) or in time order
/// (a log: whole blocks in one segment).
fn many_points(c: &mut Criterion) {
    const N: usize = 4096;
    let frac = |k: usize, a: f64| (k as f64 * a).fract();
    let positions: Vec<Geodetic> = (0..N)
        .map(|k| {
            let lat = (2.0 * frac(k, 0.4142135623730951) - 1.0)
                .asin()
                .to_degrees();
            Geodetic::new(
                lat,
                360.0 * frac(k, 0.7320508075688772) - 180.0,
                10.0 * frac(k, 0.2360679774997898),
            )
            .unwrap()
        })
        .collect();
    let spread: Vec<DecimalYear> = (0..N)
        .map(|k| DecimalYear::new(1900.0 + 130.0 * frac(k, 0.6180339887498949)).unwrap())
        .collect();
    let mut in_order = spread.clone();
    in_order.sort_by(|a, b| a.value().total_cmp(&b.value()));
    let model = Model::igrf14();
    let mut out = vec![MagneticField::default(); N];
    let mut g = c.benchmark_group("igrf14 field_many 4096 points, 1 thread");
    g.throughput(Throughput::Elements(N as u64));
    for (name, times) in [("dates 1900-2030", &spread), ("dates in order", &in_order)] {
        g.bench_function(name, |b| {
            b.iter(|| {
                model
                    .field_many(black_box(&positions), black_box(times), &mut out)
                    .unwrap()
            })
        });
    }
    g.bench_function("one by one with field (same points)", |b| {
        b.iter(|| {
            for ((p, &t), o) in positions.iter().zip(&spread).zip(&mut out) {
                *o = model.field(black_box(p), t).unwrap();
            }
        })
    });
    g.finish();
}

/// The `world_magnetic_model` crate (WMM2025 in f32, field only, uom units)
/// at the same point, as a peer measured in the same run.
fn peer_world_magnetic_model(c: &mut Criterion) {
    use world_magnetic_model::uom::si::angle::degree;
    use world_magnetic_model::uom::si::f32::{Angle, Length};
    use world_magnetic_model::uom::si::length::meter;
    use world_magnetic_model::GeomagneticField;
    let date = time::Date::from_ordinal_date(2027, 182).unwrap();
    c.bench_function(
        "peer world_magnetic_model 0.4 wmm2025 2027.5 field only (f32)",
        |b| {
            b.iter(|| {
                GeomagneticField::new(
                    Length::new::<meter>(black_box(50.0)),
                    Angle::new::<degree>(black_box(45.50)),
                    Angle::new::<degree>(black_box(-73.57)),
                    black_box(date),
                )
                .unwrap()
            })
        },
    );
}

criterion_group!(benches, one_point, many_points, peer_world_magnetic_model);
criterion_main!(benches);
