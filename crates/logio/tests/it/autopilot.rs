//! Autopilot parameters out: the written file, read back and applied as
//! ArduPilot and PX4 apply their compass parameters, gives the calibrated
//! field back.

use std::collections::BTreeMap;

use logio::autopilot::{AutopilotFormat, AutopilotParams};
use logio::MagUnit;
use magtypes::mat3::{mul_mm, mul_mv as mul, transpose};
use magtypes::Calibration;

/// Parse the file as the ground station would: `NAME,VALUE` (ArduPilot)
/// or `vehicle TAB component TAB NAME TAB VALUE TAB type` (QGroundControl).
fn load(text: &str) -> BTreeMap<String, f64> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split([',', '\t']).collect();
            let (n, v) = if f.len() == 2 {
                (f[0], f[1])
            } else {
                (f[2], f[3])
            };
            (n.to_string(), v.parse().unwrap())
        })
        .collect()
}

/// `M (scale (raw + Ofs))`, raw in mG, as AP_Compass_Backend::correct_field.
fn ardupilot(p: &BTreeMap<String, f64>, s: &str, raw_mg: [f64; 3]) -> [f64; 3] {
    let g = |k: String| p[&k];
    let ax = ["X", "Y", "Z"];
    let ofs = ax.map(|a| g(format!("COMPASS_OFS{s}_{a}")));
    let d = ax.map(|a| g(format!("COMPASS_DIA{s}_{a}")));
    let o = ax.map(|a| g(format!("COMPASS_ODI{s}_{a}")));
    let scale = g(format!("COMPASS_SCALE{s}"));
    let m = [[d[0], o[0], o[1]], [o[0], d[1], o[2]], [o[1], o[2], d[2]]];
    mul(&m, [0, 1, 2].map(|i| (raw_mg[i] + ofs[i]) * scale))
}

/// `R (S (raw - offset))`, raw in gauss in the sensor frame, as PX4's
/// Magnetometer::Correct.
fn px4(p: &BTreeMap<String, f64>, n: u8, r: &[[f64; 3]; 3], raw_g: [f64; 3]) -> [f64; 3] {
    let g = |k: String| p[&k];
    let ax = ["X", "Y", "Z"];
    let off = ax.map(|a| g(format!("CAL_MAG{n}_{a}OFF")));
    let d = ax.map(|a| g(format!("CAL_MAG{n}_{a}SCALE")));
    let o = ax.map(|a| g(format!("CAL_MAG{n}_{a}ODIAG")));
    let s = [[d[0], o[0], o[1]], [o[0], d[1], o[2]], [o[1], o[2], d[2]]];
    mul(r, mul(&s, [0, 1, 2].map(|i| raw_g[i] - off[i])))
}

fn norm(v: [f64; 3]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// A symmetric soft iron and a hard iron, in gauss.
fn symmetric() -> Calibration {
    Calibration {
        bias: [0.123, -0.0456, 0.0789],
        soft_iron: [
            [1.04, 0.02, -0.015],
            [0.02, 0.97, 0.01],
            [-0.015, 0.01, 1.01],
        ],
    }
}

fn samples() -> Vec<[f64; 3]> {
    (0..50)
        .map(|k| {
            let a = f64::from(k) * 0.37;
            [
                0.4 * a.cos() + 0.1,
                0.4 * a.sin() - 0.05,
                0.3 * (1.7 * a).cos(),
            ]
        })
        .collect()
}

#[test]
fn ardupilot_parameters_give_the_calibrated_field_back() {
    for (instance, s) in [(0u8, ""), (1, "2"), (2, "3")] {
        let cal = symmetric();
        let p = AutopilotParams::new(
            &cal,
            MagUnit::Gauss,
            AutopilotFormat::ArduPilot,
            instance,
            None,
        )
        .unwrap();
        let file = load(&p.to_text());
        assert_eq!(file.len(), 10);
        // Ofs is the negative of the hard iron, in mG.
        assert!((file[&format!("COMPASS_OFS{s}_X")] + 123.0).abs() < 1e-9);
        for m in samples() {
            let want = cal.apply(m).map(|x| x * 1000.0);
            let got = ardupilot(&file, s, m.map(|x| x * 1000.0));
            for a in 0..3 {
                assert!((got[a] - want[a]).abs() < 1e-9, "{got:?} vs {want:?}");
            }
        }
    }
    let e = AutopilotParams::new(
        &symmetric(),
        MagUnit::Gauss,
        AutopilotFormat::ArduPilot,
        3,
        None,
    );
    assert!(e.unwrap_err().to_string().contains("instances 0 to 2"));
}

#[test]
fn px4_parameters_give_the_calibrated_field_back_through_the_mounting() {
    // The fit is on the raw field rotated into the body frame by R (yaw 90).
    let r = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    let cal = symmetric();
    // In microtesla, to check the unit: PX4 wants gauss.
    let cal_ut = Calibration {
        bias: cal.bias.map(|x| x * 100.0),
        soft_iron: cal.soft_iron,
    };
    let p = AutopilotParams::new(
        &cal_ut,
        MagUnit::MicroTesla,
        AutopilotFormat::Px4,
        1,
        Some(r),
    )
    .unwrap();
    let text = p.to_text();
    assert!(text.contains("1\t1\tCAL_MAG1_XOFF\t"));
    let file = load(&text);
    for m_sensor in samples() {
        let want = cal.apply(mul(&r, m_sensor));
        let got = px4(&file, 1, &r, m_sensor);
        for a in 0..3 {
            assert!((got[a] - want[a]).abs() < 1e-12, "{got:?} vs {want:?}");
        }
    }
    // Without R the parameters are the body-frame ones.
    let p = AutopilotParams::new(&cal, MagUnit::Gauss, AutopilotFormat::Px4, 0, None).unwrap();
    let file = load(&p.to_text());
    assert!((file["CAL_MAG0_XOFF"] - 0.123).abs() < 1e-15);
    let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    assert!((px4(&file, 0, &id, [0.5, 0.0, 0.0])[0] - cal.apply([0.5, 0.0, 0.0])[0]).abs() < 1e-12);
}

#[test]
fn a_rotation_in_w_is_dropped_and_said() {
    // W = Q P with Q a 5-degree turn about z: the parameters hold P.
    let (sn, cs) = 5f64.to_radians().sin_cos();
    let q = [[cs, -sn, 0.0], [sn, cs, 0.0], [0.0, 0.0, 1.0]];
    let pm = symmetric().soft_iron;
    let w = mul_mm(&q, &pm);
    let cal = Calibration {
        bias: symmetric().bias,
        soft_iron: w,
    };
    let p =
        AutopilotParams::new(&cal, MagUnit::Gauss, AutopilotFormat::ArduPilot, 0, None).unwrap();
    assert!(
        p.notes.iter().any(|n| n.contains("5.000 deg")),
        "{:?}",
        p.notes
    );
    let file = load(&p.to_text());
    for m in samples() {
        let want = cal.apply(m).map(|x| x * 1000.0);
        let got = ardupilot(&file, "", m.map(|x| x * 1000.0));
        // Same magnitude; the autopilot's field is the calibrated one turned by Q^T.
        assert!((norm(got) - norm(want)).abs() < 1e-9);
        let back = mul(&transpose(&q), want);
        for a in 0..3 {
            assert!((got[a] - back[a]).abs() < 1e-9);
        }
    }
}

#[test]
fn what_cannot_be_written_is_refused() {
    let flip = Calibration {
        bias: [0.0; 3],
        soft_iron: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]],
    };
    let e = AutopilotParams::new(&flip, MagUnit::Gauss, AutopilotFormat::Px4, 0, None).unwrap_err();
    assert!(e.to_string().contains("reflection"), "{e}");
    let nan = Calibration {
        bias: [f64::NAN, 0.0, 0.0],
        ..symmetric()
    };
    let e = AutopilotParams::new(&nan, MagUnit::Gauss, AutopilotFormat::ArduPilot, 0, None)
        .unwrap_err();
    assert!(e.to_string().contains("not finite"), "{e}");
    let e = "qgc".parse::<AutopilotFormat>().unwrap_err();
    assert!(e.to_string().contains("ardupilot or px4"), "{e}");
}
