use std::path::PathBuf;

use crate::{rotation_1, route_1};

/// Lines of the CSV kept as the golden head (the header and 50 rows: a
/// second of data, with the first GPS fixes).
const GOLDEN_LINES: usize = 51;

fn csv_bytes(sim: &sim::Simulation) -> Vec<u8> {
    let mut out = Vec::new();
    sim.write_csv(&mut out).unwrap();
    out
}

/// Compares the head of a file with `tests/golden/<name>`; with
/// `SIM_BLESS=1` in the environment, rewrites it instead.
fn golden(name: &str, bytes: &[u8]) {
    let text = String::from_utf8(bytes.to_vec()).unwrap();
    let head: String = text
        .lines()
        .take(GOLDEN_LINES)
        .map(|l| format!("{l}\n"))
        .collect();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name);
    if std::env::var_os("SIM_BLESS").is_some() {
        std::fs::write(&path, &head).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (run with SIM_BLESS=1 to create it)",
            path.display()
        )
    });
    assert_eq!(
        head,
        want,
        "{} changed (SIM_BLESS=1 to accept)",
        path.display()
    );
}

#[test]
fn same_seed_same_bytes() {
    let a = csv_bytes(route_1());
    let b = csv_bytes(&sim::route(1).unwrap());
    assert!(a == b, "route CSV differs between two runs of seed 1");
    let c = csv_bytes(rotation_1());
    let d = csv_bytes(&sim::rotation(1).unwrap());
    assert!(c == d, "rotation CSV differs between two runs of seed 1");
    let mut ta = Vec::new();
    let mut tb = Vec::new();
    route_1().write_truth(&mut ta).unwrap();
    sim::route(1).unwrap().write_truth(&mut tb).unwrap();
    assert_eq!(ta, tb);
}

#[test]
fn another_seed_another_sensor() {
    let a = sim::rotation(2).unwrap();
    assert_ne!(a.truth.bias, rotation_1().truth.bias);
    assert_ne!(csv_bytes(&a), csv_bytes(rotation_1()));
    // the same seed is the same sensor in both tests
    assert_eq!(route_1().truth.bias, rotation_1().truth.bias);
    assert_eq!(route_1().truth.soft_iron, rotation_1().truth.soft_iron);
}

#[test]
fn golden_heads() {
    golden("route_seed1_head.csv", &csv_bytes(route_1()));
    golden("rotation_seed1_head.csv", &csv_bytes(rotation_1()));
}

#[test]
fn the_csv_has_the_interface_columns_and_empty_cells_between_fixes() {
    let bytes = csv_bytes(route_1());
    let mut reader = csv::Reader::from_reader(bytes.as_slice());
    let header: Vec<String> = reader
        .headers()
        .unwrap()
        .iter()
        .map(str::to_string)
        .collect();
    assert_eq!(header, sim::COLUMNS);
    for required in [
        "utc",
        "t_s",
        "mx",
        "my",
        "mz",
        "lat_deg",
        "lon_deg",
        "height_m",
        "ax",
        "ay",
        "az",
        "speed_mps",
        "course_deg",
        "section",
        "true_mx",
        "true_my",
        "true_mz",
        "true_heading_deg",
    ] {
        assert!(header.iter().any(|h| h == required), "{required}");
    }
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (lat, sec, mx, utc) = (col("lat_deg"), col("section"), col("mx"), col("utc"));
    let mut rows = 0;
    for (i, rec) in reader.records().enumerate() {
        let rec = rec.unwrap();
        assert_eq!(rec.len(), header.len());
        let fix_row = route_1().rows[i].fix.is_some();
        assert_eq!(!rec[lat].is_empty(), fix_row, "row {i}");
        assert!(["", "1", "2"].contains(&&rec[sec]));
        let m: f64 = rec[mx].parse().unwrap();
        assert!((m - route_1().rows[i].mag_gauss[0]).abs() < 1e-7);
        assert!(rec[utc].ends_with('Z') && rec[utc].len() == 24);
        rows += 1;
    }
    assert_eq!(rows, route_1().rows.len());
}

#[test]
fn truth_json_round_trips_with_the_interface_keys() {
    let sim = route_1();
    let mut out = Vec::new();
    sim.write_truth(&mut out).unwrap();
    let value: serde_json::Value = serde_json::from_slice(&out).unwrap();
    for key in [
        "bias",
        "soft_iron",
        "s_matrix",
        "unit",
        "sections",
        "seed",
        "test",
    ] {
        assert!(value.get(key).is_some(), "{key}");
    }
    assert_eq!(value["unit"], "gauss");
    assert_eq!(value["test"], "route");
    let back: sim::Truth = serde_json::from_slice(&out).unwrap();
    assert_eq!(&back, &sim.truth);
    // W S = I
    let ws = magtypes::mat3::mul_mm(&back.soft_iron, &back.s_matrix);
    for (i, row) in ws.iter().enumerate() {
        for (j, p) in row.iter().enumerate() {
            assert!((p - f64::from(u8::from(i == j))).abs() < 1e-12);
        }
    }
}
