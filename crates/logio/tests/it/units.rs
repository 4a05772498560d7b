//! Unit names, conversions and inference.

use logio::{infer_unit, LogError, MagUnit, ReadOptions};

use crate::read;

/// A sensor turned through many orientations in a field of `f_nt`, with a
/// hard-iron bias of `bias_nt` on x, expressed in `unit`.
fn tumbled(unit: MagUnit, f_nt: f64, bias_nt: f64) -> Vec<[f64; 3]> {
    (0..2000)
        .map(|i| {
            let az = (i as f64 * 7.3).to_radians();
            let el = ((i as f64 * 0.37).sin() * 80.0).to_radians();
            let v = [
                f_nt * el.cos() * az.cos() + bias_nt,
                f_nt * el.cos() * az.sin(),
                f_nt * el.sin(),
            ];
            v.map(|x| unit.from_nt(x))
        })
        .collect()
}

fn log_text(mag: &[[f64; 3]], mag_header: &str) -> String {
    let mut text = format!("t_s,{mag_header}\n");
    for (i, m) in mag.iter().enumerate() {
        text.push_str(&format!("{},{},{},{}\n", i as f64 * 0.02, m[0], m[1], m[2]));
    }
    text
}

#[test]
fn each_unit_is_inferred_from_a_tumbled_sensor() {
    for unit in MagUnit::ALL {
        for f_nt in [23_000.0, 54_000.0, 66_000.0] {
            let (got, note) = infer_unit(&tumbled(unit, f_nt, 20_000.0), "log.csv").unwrap();
            assert_eq!(got, unit, "F {f_nt} nT");
            assert!(
                note.starts_with(&format!("unit {} inferred from the data", unit.name())),
                "{note}"
            );
        }
    }
}

#[test]
fn a_level_turn_is_enough_to_infer() {
    // Montreal: H about 18,000 nT; z barely changes on a level car.
    let mag: Vec<[f64; 3]> = (0..720)
        .map(|d| {
            let a = (d as f64 * 0.5).to_radians();
            [0.18 * a.cos(), 0.18 * a.sin(), 0.52 + 0.002 * a.sin()]
        })
        .collect();
    assert_eq!(infer_unit(&mag, "x").unwrap().0, MagUnit::Gauss);
}

#[test]
fn a_barely_moving_sensor_in_ut_is_not_taken_for_gauss() {
    // Spread 0.5 uT looks like 0.5 G, but |m| = 50 would be 50 G: refused.
    let mag: Vec<[f64; 3]> = (0..500)
        .map(|i| {
            let a = (i as f64).to_radians();
            [20.0 + 0.5 * a.cos(), 0.5 * a.sin(), 45.0 + 0.5 * a.sin()]
        })
        .collect();
    let e = infer_unit(&mag, "log.csv").unwrap_err();
    assert!(matches!(e, LogError::UnitNotInferred { .. }));
    assert!(e.to_string().contains("median |m|"), "{e}");
}

#[test]
fn the_reader_infers_and_records_how() {
    let log = read(
        &log_text(&tumbled(MagUnit::NanoTesla, 50_000.0, 0.0), "mx,my,mz"),
        &ReadOptions::default(),
    )
    .unwrap();
    assert_eq!(log.unit, MagUnit::NanoTesla);
    assert!(log.unit_note.contains("inferred"), "{}", log.unit_note);
}

#[test]
fn a_header_suffix_gives_the_unit() {
    let log = read("t_s,mx_mG,my_mG,mz_mG\n0,1,2,3\n", &ReadOptions::default()).unwrap();
    assert_eq!(log.unit, MagUnit::MilliGauss);
    assert_eq!(log.unit_note, "unit mG from the header's column names");
}

#[test]
fn the_flag_overrides_the_header_and_says_so() {
    let options = ReadOptions {
        mag_unit: Some(MagUnit::MicroTesla),
        ..Default::default()
    };
    let log = read("t_s,mx (nT),my (nT),mz (nT)\n0,1,2,3\n", &options).unwrap();
    assert_eq!(log.unit, MagUnit::MicroTesla);
    assert_eq!(
        log.unit_note,
        "unit uT from --mag-unit, overriding the header's nT"
    );
}

#[test]
fn disagreeing_header_units_are_refused() {
    let e = read("t_s,mx_uT,my_nT,mz_uT\n0,1,2,3\n", &ReadOptions::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "log.csv:1: the magnetometer columns name different units (uT, nT); use one unit"
    );
}

#[test]
fn names_and_factors() {
    for (text, unit, factor) in [
        ("gauss", MagUnit::Gauss, 1e5),
        ("G", MagUnit::Gauss, 1e5),
        ("mG", MagUnit::MilliGauss, 100.0),
        ("uT", MagUnit::MicroTesla, 1e3),
        ("µT", MagUnit::MicroTesla, 1e3),
        ("nT", MagUnit::NanoTesla, 1.0),
    ] {
        let u: MagUnit = text.parse().unwrap();
        assert_eq!(u, unit);
        assert_eq!(u.nt_per_unit(), factor);
        assert_eq!(u.name().parse::<MagUnit>().unwrap(), u);
    }
}
