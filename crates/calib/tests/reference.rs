//! The reference track against direct evaluations of the field model.

use calib::reference::{FixTime, ReferenceTrack};
use calib::CalibError;
use geomag::{DecimalYear, Geodetic, Model};

/// 2015-05-25T14:00:00Z.
const T0_UNIX_S: f64 = 1_432_562_400.0;
/// Linear interpolation over one second and 25 m of a car's route: the
/// field's curvature there is far below a micro-nanotesla.
const INTERP_TOL_NT: f64 = 1e-3;

fn direct(model: &Model, lat: f64, lon: f64, unix_s: f64) -> geomag::MagneticField {
    let p = Geodetic::new(lat, lon, 0.05).unwrap();
    model
        .field(&p, DecimalYear::from_unix_seconds(unix_s).unwrap())
        .unwrap()
}

#[test]
fn moving_fixes_interpolate_to_the_model_between_them() {
    let model = Model::igrf14();
    // Driving east along 45.5 N at about 25 m/s, one fix per second.
    let fixes: Vec<FixTime> = (0..60)
        .map(|k| FixTime {
            t_s: k as f64,
            unix_s: T0_UNIX_S + k as f64,
            position: Geodetic::new(45.5, -73.60 + 3.2e-4 * k as f64, 0.05).unwrap(),
        })
        .collect();
    let track = ReferenceTrack::from_fixes(&model, &fixes).unwrap();
    let mut cursor = track.interpolator();
    for s in 0..(59 * 50) {
        let t = s as f64 / 50.0;
        let got = cursor.at(t);
        let want = direct(&model, 45.5, -73.60 + 3.2e-4 * t, T0_UNIX_S + t);
        assert!(
            (got.f_nt - want.f_nt).abs() < INTERP_TOL_NT,
            "t {t}: {} vs {}",
            got.f_nt,
            want.f_nt
        );
        let dn = (0..3)
            .map(|j| (got.ned_nt[j] - [want.x_nt, want.y_nt, want.z_nt][j]).abs())
            .fold(0.0, f64::max);
        assert!(dn < INTERP_TOL_NT, "t {t}: ned off by {dn} nT");
        assert!((got.d_deg - want.d_deg).abs() < 1e-6 && (got.i_deg - want.i_deg).abs() < 1e-6);
    }
}

#[test]
fn fixed_location_uses_two_evaluations_and_matches_the_model() {
    let model = Model::igrf14();
    let here = Geodetic::new(45.5, -73.57, 0.05).unwrap();
    let track = ReferenceTrack::fixed_location(
        &model,
        here,
        (0.0, T0_UNIX_S),
        (1200.0, T0_UNIX_S + 1200.0),
    )
    .unwrap();
    assert_eq!(track.len(), 2);
    let want = direct(&model, 45.5, -73.57, T0_UNIX_S + 600.0);
    assert!((track.at(600.0).f_nt - want.f_nt).abs() < INTERP_TOL_NT);
}

#[test]
fn date_outside_the_model_is_a_typed_error() {
    let here = Geodetic::new(45.5, -73.57, 0.05).unwrap();
    let year_1850 = -3_786_825_600.0;
    let fixes = [FixTime {
        t_s: 0.0,
        unix_s: year_1850,
        position: here,
    }];
    let err = ReferenceTrack::from_fixes(&Model::igrf14(), &fixes).unwrap_err();
    assert!(
        matches!(
            err,
            CalibError::Model(geomag::GeomagError::DateOutsideModel { .. })
        ),
        "{err}"
    );
    let nan = [FixTime {
        t_s: f64::NAN,
        unix_s: T0_UNIX_S,
        position: here,
    }];
    assert!(matches!(
        ReferenceTrack::from_fixes(&Model::igrf14(), &nan),
        Err(CalibError::NotFinite { .. })
    ));
}

/// The fixes go through the model's batch synthesis in parallel chunks: at
/// each fix the track holds what `Model::field` gives, to the bit, across
/// several chunks, and the first date outside the model is the error.
#[test]
fn the_track_at_each_fix_is_the_model_to_the_bit() {
    let model = Model::igrf14();
    let fixes: Vec<FixTime> = (0..5000)
        .map(|k| FixTime {
            t_s: k as f64 * 0.25,
            unix_s: T0_UNIX_S + k as f64 * 86_400.0,
            position: Geodetic::new(-80.0 + 0.032 * k as f64, 179.0 - 0.07 * k as f64, 0.05)
                .unwrap(),
        })
        .collect();
    let track = ReferenceTrack::from_fixes(&model, &fixes).unwrap();
    for fix in &fixes {
        let want = model
            .field(
                &fix.position,
                DecimalYear::from_unix_seconds(fix.unix_s).unwrap(),
            )
            .unwrap();
        let got = track.at(fix.t_s);
        assert_eq!(got.f_nt.to_bits(), want.f_nt.to_bits(), "t {}", fix.t_s);
        assert_eq!(got.ned_nt, want.ned_nt(), "t {}", fix.t_s);
    }
    // 2031 is past IGRF-14's end; the second such fix is not the one named.
    let mut late = fixes.clone();
    late[3000].unix_s = 1_925_000_000.0;
    late[4000].unix_s = 1_990_000_000.0;
    let direct = CalibError::from(
        model
            .field(
                &late[3000].position,
                DecimalYear::from_unix_seconds(late[3000].unix_s).unwrap(),
            )
            .unwrap_err(),
    )
    .to_string();
    let got = ReferenceTrack::from_fixes(&model, &late).unwrap_err();
    assert!(matches!(got, CalibError::Model(_)), "{got:?}");
    assert_eq!(got.to_string(), direct);
}
