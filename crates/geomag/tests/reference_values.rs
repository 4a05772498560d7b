//! The field model against the developer test sets in `tests/data/`
//! (made with pyIGRF14 on the exact WGS84 ellipsoid and pygeomag, see
//! `data/README.md`), poles and epoch boundaries included.

use geomag::{DecimalYear, Geodetic, MagneticField, Model};

/// Field components and intensities, nT.
const FIELD_TOL_NT: f64 = 0.01;
/// Secular variation, nT/yr.
const SV_TOL_NT_PER_YR: f64 = 0.001;
/// D and I, degrees: 0.01 nT across a horizontal intensity of at least
/// ~1000 nT is below 1e-3 degrees; the files print 9 decimals.
const ANGLE_TOL_DEG: f64 = 1e-3;

struct Row {
    t: f64,
    lat: f64,
    lon: f64,
    h: f64,
    /// X, Y, Z, F, H, D, I, dX, dY, dZ, dF
    expected: [f64; 11],
}

fn read(path: &str) -> Vec<Row> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "date_decimal_year,lat_deg,lon_deg,height_km,X_nT,Y_nT,Z_nT,F_nT,H_nT,D_deg,I_deg,dX_nT_per_yr,dY_nT_per_yr,dZ_nT_per_yr,dF_nT_per_yr"
    );
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|c| c.trim().parse().unwrap()).collect();
            assert_eq!(v.len(), 15);
            Row {
                t: v[0],
                lat: v[1],
                lon: v[2],
                h: v[3],
                expected: v[4..].try_into().unwrap(),
            }
        })
        .collect()
}

fn got(b: &MagneticField) -> [f64; 11] {
    [
        b.x_nt,
        b.y_nt,
        b.z_nt,
        b.f_nt,
        b.h_nt,
        b.d_deg,
        b.i_deg,
        b.dx_nt_per_yr,
        b.dy_nt_per_yr,
        b.dz_nt_per_yr,
        b.df_nt_per_yr,
    ]
}

const NAMES: [&str; 11] = ["X", "Y", "Z", "F", "H", "D", "I", "dX", "dY", "dZ", "dF"];

/// Checks every row; returns the largest field and SV errors seen.
fn check(model: &Model, path: &str) -> (f64, f64) {
    let rows = read(path);
    assert!(rows.len() >= 20, "{path}: too few rows");
    let (mut worst_field, mut worst_sv) = (0.0f64, 0.0f64);
    let mut failures = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        let p = Geodetic::new(r.lat, r.lon, r.h).unwrap();
        let b = model.field(&p, DecimalYear::new(r.t).unwrap()).unwrap();
        let g = got(&b);
        for k in 0..11 {
            let err = (g[k] - r.expected[k]).abs();
            let (tol, worst) = match k {
                0..=4 => (FIELD_TOL_NT, &mut worst_field),
                5 | 6 => (ANGLE_TOL_DEG, &mut 0.0),
                _ => (SV_TOL_NT_PER_YR, &mut worst_sv),
            };
            *worst = worst.max(err);
            if err > tol || err.is_nan() {
                failures.push(format!(
                    "row {} (t={} lat={} lon={} h={}): {} = {} expected {} (err {:.3e})",
                    i + 2,
                    r.t,
                    r.lat,
                    r.lon,
                    r.h,
                    NAMES[k],
                    g[k],
                    r.expected[k],
                    err
                ));
            }
        }
        // D/I consistent: their SV matches a difference quotient of D and I
        // taken inside the same segment (forward, or backward at the end).
        let step = 2e-3;
        let (t0, t1) = if r.t + step <= model.validity().1 {
            (r.t, r.t + step)
        } else {
            (r.t - step, r.t)
        };
        let at = |t: f64| model.field(&p, DecimalYear::new(t).unwrap()).unwrap();
        let (b0, b1) = (at(t0), at(t1));
        let dd = (b1.d_deg - b0.d_deg) / step;
        let di = (b1.i_deg - b0.i_deg) / step;
        if b.h_nt > 1000.0 {
            assert!(
                (dd - b.dd_deg_per_yr).abs() < 1e-4,
                "row {}: dD {} vs {dd}",
                i + 2,
                b.dd_deg_per_yr
            );
        }
        assert!(
            (di - b.di_deg_per_yr).abs() < 1e-4,
            "row {}: dI {} vs {di}",
            i + 2,
            b.di_deg_per_yr
        );
        let d_expected = r.expected[1].atan2(r.expected[0]).to_degrees();
        assert!(
            (d_expected - r.expected[5]).abs() < 1e-6,
            "row {}: the file's D is not atan2(Y, X)",
            i + 2
        );
    }
    assert!(failures.is_empty(), "{path}:\n{}", failures.join("\n"));
    eprintln!("{path}: max |err| field {worst_field:.2e} nT, SV {worst_sv:.2e} nT/yr");
    (worst_field, worst_sv)
}

#[test]
fn igrf14_matches_the_developer_test_values() {
    check(&Model::igrf14(), "tests/data/igrf14_testvalues.csv");
}

#[test]
fn wmm2025_matches_the_developer_test_values() {
    check(&Model::wmm2025(), "tests/data/wmm2025_testvalues.csv");
}
