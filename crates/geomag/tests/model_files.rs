//! Coefficient files: the built-in tables equal a run-time parse of the
//! pristine files, and malformed files fail with the line at fault.

use geomag::{DecimalYear, Geodetic, Model, ParseErrorKind};

fn same_field(a: &Model, b: &Model, t: f64) {
    for (lat, lon, h) in [
        (90.0, 0.0, 0.0),
        (45.5, -73.57, 0.05),
        (-33.0, 151.0, 400.0),
        (-90.0, 180.0, 1000.0),
    ] {
        let p = Geodetic::new(lat, lon, h).unwrap();
        let t = DecimalYear::new(t).unwrap();
        assert_eq!(a.field(&p, t).unwrap(), b.field(&p, t).unwrap());
    }
}

#[test]
fn built_in_models_are_the_files_in_data() {
    let igrf = Model::from_path("data/IGRF14.shc").unwrap();
    assert_eq!(
        (igrf.name(), igrf.validity(), igrf.degree()),
        ("IGRF14", (1900.0, 2030.0), 13)
    );
    for t in [1900.0, 1933.3, 1995.0, 1997.5, 2020.0, 2027.25, 2030.0] {
        same_field(&igrf, &Model::igrf14(), t);
    }
    let wmm = Model::from_path("data/WMM2025.COF").unwrap();
    assert_eq!(
        (wmm.name(), wmm.validity(), wmm.degree()),
        ("WMM-2025", (2025.0, 2030.0), 12)
    );
    same_field(&wmm, &Model::wmm2025(), 2027.5);
    // Format told by the header when the extension says nothing.
    let text = std::fs::read_to_string("data/WMM2025.COF").unwrap();
    assert_eq!(Model::parse(&text).unwrap().name(), "WMM-2025");
    let text = std::fs::read_to_string("data/IGRF14.shc").unwrap();
    assert_eq!(Model::parse(&text).unwrap().validity(), (1900.0, 2030.0));
}

#[test]
fn malformed_files_name_the_line() {
    let cof = std::fs::read_to_string("data/WMM2025.COF").unwrap();
    let broken = cof.replacen("-29351.8", "-29351.x", 1);
    let e = Model::parse_cof(&broken).unwrap_err();
    assert_eq!(e.line, 2);
    assert_eq!(
        e.kind,
        ParseErrorKind::BadNumber {
            column: 3,
            text: "-29351.x".into()
        }
    );
    assert_eq!(
        e.to_string(),
        "line 2: column 3: cannot read \"-29351.x\" as a finite number"
    );

    let short: String = cof
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 3 {
                "2 0 1.0\n".to_string()
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let e = Model::parse_cof(&short).unwrap_err();
    assert_eq!(
        (e.line, e.kind),
        (
            4,
            ParseErrorKind::ColumnCount {
                expected: 6,
                found: 3
            }
        )
    );

    let missing: String = cof
        .lines()
        .filter(|l| !l.starts_with("  3  2"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert!(matches!(
        Model::parse_cof(&missing).unwrap_err().kind,
        ParseErrorKind::Missing { n: 3, m: 2, .. }
    ));

    let shc = std::fs::read_to_string("data/IGRF14.shc").unwrap();
    let dup = shc.replacen(" 1   1  -2298", " 1   0  -2298", 1);
    assert!(matches!(
        Model::parse_shc(&dup).unwrap_err().kind,
        ParseErrorKind::Duplicate { n: 1, m: 0 }
    ));
    let e = Model::parse_shc("# nothing\n").unwrap_err();
    assert_eq!(e.kind, ParseErrorKind::NoHeader);
    assert!(Model::parse_shc("1 13 27 1 1\n").is_err());
    assert!(Model::parse_cof("").is_err());
    assert!(Model::from_path("data/does-not-exist.shc")
        .unwrap_err()
        .to_string()
        .contains("does-not-exist.shc"));
}

#[test]
fn arbitrary_bytes_never_panic_the_parsers() {
    use proptest::prelude::*;
    proptest!(|(text in "[0-9 .\\-\\n#a-z]{0,200}")| {
        let _ = Model::parse(&text);
        let _ = Model::parse_shc(&text);
        let _ = Model::parse_cof(&text);
    });
}
