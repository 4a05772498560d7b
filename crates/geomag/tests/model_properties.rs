//! Invariants of the synthesis: |(X,Y,Z)| = F, finite everywhere including
//! the poles, continuous towards the poles and across epochs, SV equal to the
//! time derivative; plus the documented limits and errors.

use geomag::{DecimalYear, Geodetic, GeomagError, Model, MAX_HEIGHT_KM, MIN_HEIGHT_KM};
use proptest::prelude::*;

/// Relative agreement of |(X,Y,Z)| and F (rounding only).
const NORM_REL_TOL: f64 = 1e-12;
/// Field change allowed between a pole and a point 1e-9 degrees (0.1 mm) from it.
const POLE_CONTINUITY_TOL_NT: f64 = 1e-3;
/// Field change allowed across an epoch boundary over 1e-9 yr.
const EPOCH_CONTINUITY_TOL_NT: f64 = 1e-4;
/// SV against a difference quotient over 0.01 yr (the model is linear in t
/// inside a segment, so only rounding remains).
const SV_TOL_NT_PER_YR: f64 = 1e-5;
/// Montreal, 2015-05-25 00:00 UT (the paper's "about 0.54 G").
const MONTREAL_F_NT: f64 = 54043.44;
const MONTREAL_TOL_NT: f64 = 0.01;

fn at(model: &Model, lat: f64, lon: f64, h: f64, t: f64) -> geomag::MagneticField {
    model
        .field(
            &Geodetic::new(lat, lon, h).unwrap(),
            DecimalYear::new(t).unwrap(),
        )
        .unwrap()
}

fn models() -> [Model; 2] {
    [Model::igrf14(), Model::wmm2025()]
}

fn date_in(model: &Model, u: f64) -> f64 {
    let (a, b) = model.validity();
    a + u * (b - a)
}

#[test]
fn montreal_total_intensity() {
    let p = Geodetic::new(45.50, -73.57, 0.05).unwrap();
    for t in [
        DecimalYear::from_utc(2015, 5, 25, 0, 0, 0.0).unwrap(),
        DecimalYear::parse("2015-05-25T00:00:00Z").unwrap(),
        DecimalYear::parse("2015-05-25").unwrap(),
    ] {
        assert_eq!(t.value(), 2015.0 + 144.0 / 365.0);
        let b = Model::igrf14().field(&p, t).unwrap();
        assert!(
            (b.f_nt - MONTREAL_F_NT).abs() <= MONTREAL_TOL_NT,
            "F = {}",
            b.f_nt
        );
    }
}

proptest! {
    #[test]
    fn norm_of_xyz_is_f_and_all_finite(
        which in 0usize..2, u in 0.0f64..=1.0,
        lat in prop_oneof![Just(90.0), Just(-90.0), -90.0f64..=90.0],
        lon in -360.0f64..360.0, h in MIN_HEIGHT_KM..=MAX_HEIGHT_KM,
    ) {
        let model = &models()[which];
        let b = at(model, lat, lon, h, date_in(model, u));
        let all = [b.x_nt, b.y_nt, b.z_nt, b.h_nt, b.f_nt, b.d_deg, b.i_deg, b.dx_nt_per_yr,
            b.dy_nt_per_yr, b.dz_nt_per_yr, b.dh_nt_per_yr, b.df_nt_per_yr, b.dd_deg_per_yr, b.di_deg_per_yr];
        prop_assert!(all.iter().all(|v| v.is_finite()), "{b:?}");
        let norm = (b.x_nt * b.x_nt + b.y_nt * b.y_nt + b.z_nt * b.z_nt).sqrt();
        prop_assert!((norm - b.f_nt).abs() <= NORM_REL_TOL * b.f_nt);
        prop_assert!(b.f_nt > 0.0);
    }

    #[test]
    fn continuous_towards_the_poles_along_the_meridian(
        which in 0usize..2, u in 0.0f64..=1.0, lon in -180.0f64..=180.0,
        h in -1.0f64..1000.0, north in any::<bool>(),
    ) {
        let model = &models()[which];
        let t = date_in(model, u);
        let pole: f64 = if north { 90.0 } else { -90.0 };
        let near = pole - pole.signum() * 1e-9;
        let (a, b) = (at(model, pole, lon, h, t), at(model, near, lon, h, t));
        for (p, q) in [(a.x_nt, b.x_nt), (a.y_nt, b.y_nt), (a.z_nt, b.z_nt)] {
            prop_assert!((p - q).abs() < POLE_CONTINUITY_TOL_NT, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn sv_is_the_time_derivative(
        which in 0usize..2, u in 0.0f64..=1.0, lat in -90.0f64..=90.0,
        lon in -180.0f64..=180.0, h in -1.0f64..1000.0,
    ) {
        let model = &models()[which];
        let (from, to) = model.validity();
        // Inside one segment: IGRF segments are the 5-year intervals.
        let t0 = date_in(model, u).min(to - 0.02);
        let seg_end = if which == 0 { ((t0 - 1900.0) / 5.0).floor() * 5.0 + 1905.0 } else { to };
        let t0 = t0.min(seg_end - 0.011).max(from);
        let dt = 0.01;
        let (a, b) = (at(model, lat, lon, h, t0), at(model, lat, lon, h, t0 + dt));
        for (p, q, sv) in [(a.x_nt, b.x_nt, a.dx_nt_per_yr), (a.y_nt, b.y_nt, a.dy_nt_per_yr), (a.z_nt, b.z_nt, a.dz_nt_per_yr)] {
            prop_assert!(((q - p) / dt - sv).abs() < SV_TOL_NT_PER_YR, "t0 {t0}: {sv} vs {}", (q - p) / dt);
        }
    }
}

#[test]
fn continuous_across_igrf_epochs() {
    let model = Model::igrf14();
    for epoch in (1905..=2025).step_by(5) {
        let e = f64::from(epoch);
        let (a, b) = (
            at(&model, 30.0, 20.0, 0.0, e - 1e-9),
            at(&model, 30.0, 20.0, 0.0, e),
        );
        assert!((a.x_nt - b.x_nt).abs() < EPOCH_CONTINUITY_TOL_NT, "{epoch}");
        assert!((a.z_nt - b.z_nt).abs() < EPOCH_CONTINUITY_TOL_NT, "{epoch}");
        // The SV at an exact epoch is that of the interval starting there.
        let c = at(&model, 30.0, 20.0, 0.0, e + 1.0);
        assert!((b.dz_nt_per_yr - c.dz_nt_per_yr).abs() < 1e-9, "{epoch}");
    }
}

#[test]
fn validity_limits_are_inclusive_and_carried_in_errors() {
    let p = Geodetic::new(10.0, 10.0, 0.0).unwrap();
    let igrf = Model::igrf14();
    let wmm = Model::wmm2025();
    for t in [1900.0, 2030.0] {
        assert!(igrf.field(&p, DecimalYear::new(t).unwrap()).is_ok());
    }
    for t in [2025.0, 2030.0] {
        assert!(wmm.field(&p, DecimalYear::new(t).unwrap()).is_ok());
    }
    for (model, t, from, to) in [
        (&igrf, 1899.5, 1900.0, 2030.0),
        (&igrf, 2031.0, 1900.0, 2030.0),
        (&wmm, 2024.99, 2025.0, 2030.0),
        (&wmm, 2030.01, 2025.0, 2030.0),
    ] {
        assert_eq!(
            model.field(&p, DecimalYear::new(t).unwrap()).unwrap_err(),
            GeomagError::DateOutsideModel {
                year: t,
                valid_from: from,
                valid_to: to
            }
        );
    }
}

#[test]
fn bad_positions_are_rejected_with_their_limits() {
    assert_eq!(
        Geodetic::new(91.0, 0.0, 0.0),
        Err(GeomagError::LatitudeOutOfRange { lat_deg: 91.0 })
    );
    assert_eq!(
        Geodetic::new(-90.5, 0.0, 0.0),
        Err(GeomagError::LatitudeOutOfRange { lat_deg: -90.5 })
    );
    assert_eq!(
        Geodetic::new(f64::NAN, 0.0, 0.0),
        Err(GeomagError::NotFinite { what: "latitude" })
    );
    assert_eq!(
        Geodetic::new(0.0, f64::INFINITY, 0.0),
        Err(GeomagError::NotFinite { what: "longitude" })
    );
    assert_eq!(
        Geodetic::new(0.0, 0.0, f64::NAN),
        Err(GeomagError::NotFinite { what: "height" })
    );
    assert_eq!(
        Geodetic::new(0.0, 0.0, 7000.0),
        Err(GeomagError::HeightOutOfRange {
            height_km: 7000.0,
            min_km: MIN_HEIGHT_KM,
            max_km: MAX_HEIGHT_KM
        })
    );
    assert!(Geodetic::new(0.0, 0.0, MIN_HEIGHT_KM).is_ok());
    assert_eq!(
        DecimalYear::new(f64::NAN),
        Err(GeomagError::NotFinite { what: "date" })
    );
}

#[test]
fn the_1995_model_grows_degrees_11_to_13_from_zero() {
    // From the .shc: g(11,0) is 0 at 1995.0 and 2.7 nT at 2000.0; on the
    // ramp the field must differ from a degree-10 synthesis by the ramped
    // terms only, which vanish at 1995.0 exactly.
    let text = std::fs::read_to_string("data/IGRF14.shc").unwrap();
    let truncated: String = text
        .lines()
        .map(|l| {
            let t: Vec<&str> = l.split_whitespace().collect();
            match t.first().and_then(|n| n.parse::<u32>().ok()) {
                Some(n) if t.len() > 7 && n > 10 => {
                    let zeros = vec!["0"; t.len() - 2].join(" ");
                    format!("{} {} {zeros}", t[0], t[1])
                }
                _ => l.to_string(),
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let deg10 = Model::parse_shc(&truncated).unwrap();
    let full = Model::igrf14();
    let f = |m: &Model, t| at(m, -20.0, 130.0, 0.0, t);
    assert_eq!(f(&deg10, 1995.0).x_nt, f(&full, 1995.0).x_nt);
    let mid = (f(&full, 1997.5).z_nt - f(&deg10, 1997.5).z_nt).abs();
    let end = (f(&full, 2000.0).z_nt - f(&deg10, 2000.0).z_nt).abs();
    assert!(
        mid > 0.1 && (mid - end / 2.0).abs() < 1e-6 * end.max(1.0),
        "mid {mid}, end {end}"
    );
}
