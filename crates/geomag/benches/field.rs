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

criterion_group!(benches, one_point, peer_world_magnetic_model);
criterion_main!(benches);
