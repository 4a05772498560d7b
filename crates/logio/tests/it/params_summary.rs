//! The params and summary JSON files.

use std::path::Path;

use logio::{ErrorMetrics, JsonFileError, MagUnit, Params, Reference, Summary};
use magtypes::Calibration;

fn load(text: &str) -> Result<Params, JsonFileError> {
    Params::from_json(text, Path::new("p.json"))
}

#[test]
fn params_round_trip_with_extra_keys() {
    let mut params = Params::new(
        Calibration {
            bias: [0.01, -0.02, 0.003],
            soft_iron: [[1.01, 0.002, 0.0], [0.002, 0.99, 0.001], [0.0, 0.001, 1.05]],
        },
        MagUnit::Gauss,
        "batch",
        Reference::Wmm2025,
    );
    params.model = Some(magtypes::Model::Sym);
    params.disturbance_limit = Some(0.012);
    params.mounting = Some(magtypes::Mounting::from_roll_pitch_yaw_deg([
        1.0, -2.0, 30.0,
    ]));
    params.extra.insert("rmse".into(), 0.0021.into());
    let text = params.to_json();
    assert!(text.starts_with("{\n  \"format\": 1,"), "{text}");
    assert!(text.contains("\"unit\": \"gauss\""));
    assert!(text.contains("\"reference\": \"wmm2025\""));
    assert!(!text.contains("radius"));
    assert_eq!(load(&text).unwrap(), params);
}

#[test]
fn params_read_back_to_the_bits_they_were_written_from() {
    // Values of the simulated route's batch fit that serde_json's default
    // (fast, not correctly rounded) float parser reads one ulp off; then
    // `apply` would not reproduce `calibrate`.
    let w = [
        [
            1.1793336963246488,
            0.019614330174136392,
            0.02310737031859845,
        ],
        [
            0.019614330174136392,
            0.9153664555977903,
            -0.026035830617919687,
        ],
        [
            0.02310737031859845,
            -0.026035830617919687,
            1.1330232234023379,
        ],
    ];
    let params = Params::new(
        Calibration {
            bias: [
                0.12890474281781042,
                -0.24200903498403217,
                0.006023517958080926,
            ],
            soft_iron: w,
        },
        MagUnit::Gauss,
        "batch",
        Reference::Igrf14,
    );
    let back = load(&params.to_json()).unwrap();
    for (a, b) in back
        .calibration
        .soft_iron
        .iter()
        .flatten()
        .zip(w.iter().flatten())
    {
        assert_eq!(a.to_bits(), b.to_bits(), "{a} read back from {b}");
    }
}

#[test]
fn sphere_reference_carries_its_radius() {
    let params = Params::new(
        Calibration::IDENTITY,
        MagUnit::MicroTesla,
        "ellipsoid",
        Reference::Sphere { radius: 47.5 },
    );
    let text = params.to_json();
    assert!(text.contains("\"radius\": 47.5"));
    assert_eq!(
        load(&text).unwrap().reference,
        Reference::Sphere { radius: 47.5 }
    );
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut().unwrap().remove("radius");
    let e = load(&v.to_string()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "p.json: \"radius\": is required with \"reference\": \"sphere\""
    );
}

#[test]
fn model_file_reference_is_kept_as_a_path() {
    let params = Params::new(
        Calibration::IDENTITY,
        MagUnit::NanoTesla,
        "batch",
        Reference::ModelFile("models/IGRF14.shc".into()),
    );
    assert_eq!(
        load(&params.to_json()).unwrap().reference,
        Reference::ModelFile("models/IGRF14.shc".into())
    );
}

const GOOD: &str = r#"{"bias":[0,0,0],"soft_iron":[[1,0,0],[0,1,0],[0,0,1]],"unit":"uT","method":"batch","reference":"igrf14"}"#;

#[test]
fn a_wrong_shape_names_line_and_column() {
    let e = load(&GOOD.replace("[0,0,0]", "[0,0]")).unwrap_err();
    assert!(matches!(e, JsonFileError::Json { line: 1, .. }), "{e}");
    assert!(e.to_string().starts_with("p.json:1:"), "{e}");
    assert!(
        e.to_string().contains("expected an array of length 3"),
        "{e}"
    );
}

#[test]
fn a_missing_key_is_named() {
    let e = load(&GOOD.replace(r#","method":"batch""#, "")).unwrap_err();
    assert!(e.to_string().contains("missing field `method`"), "{e}");
}

#[test]
fn an_unknown_unit_lists_the_known_ones() {
    let e = load(&GOOD.replace("\"uT\"", "\"tesla\"")).unwrap_err();
    assert!(
        e.to_string().contains("known units: gauss, mG, uT, nT"),
        "{e}"
    );
}

#[test]
fn a_singular_soft_iron_matrix_is_refused() {
    let e = load(&GOOD.replace("[0,0,1]]", "[0,0,0]]")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "p.json: \"soft_iron\": the matrix is singular (determinant 0)"
    );
}

#[test]
fn a_missing_file_is_named() {
    let e = Params::load(Path::new("/nonexistent/params.json")).unwrap_err();
    assert!(
        e.to_string().starts_with("/nonexistent/params.json: "),
        "{e}"
    );
}

#[test]
fn summary_has_the_interface_keys() {
    let m = |rmse: f64| ErrorMetrics {
        rmse,
        std: rmse / 2.0,
        mean: 0.0,
        samples: 10,
    };
    let mut summary = Summary::new(20, MagUnit::Gauss, m(0.004));
    summary.sections.insert("1".into(), m(0.03));
    summary.sections.insert("2".into(), m(0.02));
    summary.method = Some("per-sample".into());
    summary
        .reasons
        .push("heading not checked: no GPS course".into());
    let text = summary.to_json().unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["samples"], 20);
    assert_eq!(v["unit"], "gauss");
    assert_eq!(v["metrics"]["rmse"], 0.004);
    assert_eq!(v["sections"]["1"]["rmse"], 0.03);
    assert_eq!(v["sections"]["2"]["std"], 0.01);
    assert!(v.get("verdict").is_none());
    let back: Summary = serde_json::from_str(&text).unwrap();
    assert_eq!(back, summary);
}

#[test]
fn summary_refuses_a_nan_metric() {
    let mut summary = Summary::new(
        1,
        MagUnit::Gauss,
        ErrorMetrics {
            rmse: 0.1,
            std: 0.0,
            mean: 0.1,
            samples: 1,
        },
    );
    summary.sections.insert(
        "a".into(),
        ErrorMetrics {
            rmse: f64::NAN,
            std: 0.0,
            mean: 0.0,
            samples: 0,
        },
    );
    assert_eq!(
        summary.to_json().unwrap_err(),
        "sections.a.rmse is NaN, not a finite number"
    );
}

/// A params file as `calibrate --save-params` wrote it before `"format"`:
/// the model, mounting and disturbance limit read into their typed fields,
/// the rest stays in `extra`.
const BEFORE_FORMAT: &str = r#"{
  "bias": [0.1, -0.05, 0.02],
  "soft_iron": [[1.01, 0.0, 0.0], [0.0, 0.99, 0.0], [0.0, 0.0, 1.02]],
  "unit": "gauss",
  "method": "vector",
  "reference": "igrf14",
  "disturbance_limit": 0.0123,
  "model": "sym",
  "mounting": {
    "roll_pitch_yaw_deg": [0.0, 0.0, 90.0],
    "sensor_to_vehicle": [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
  },
  "param_sigma": {"bx": 0.0001, "by": null}
}
"#;

#[test]
fn a_file_from_before_the_format_key_reads_into_the_typed_fields() {
    let p = load(BEFORE_FORMAT).unwrap();
    assert_eq!(p.model, Some(magtypes::Model::Sym));
    assert_eq!(p.disturbance_limit, Some(0.0123));
    let m = p.mounting.unwrap();
    assert_eq!(m.sensor_to_vehicle[1][0], 1.0);
    assert_eq!(m.roll_pitch_yaw_deg, [0.0, 0.0, 90.0]);
    assert_eq!(p.extra.keys().collect::<Vec<_>>(), ["param_sigma"]);
    // Written again, it gains the format and keeps every value.
    let again = p.to_json();
    assert!(again.contains("\"format\": 1"));
    assert_eq!(load(&again).unwrap(), p);
}

#[test]
fn a_newer_format_or_a_bad_typed_key_is_refused() {
    let newer = GOOD.replace("{", "{\"format\":2,");
    let e = load(&newer).unwrap_err();
    assert!(
        e.to_string()
            .contains("\"format\": 2 is not a format this magswarm reads"),
        "{e}"
    );
    let e = load(&GOOD.replace("}", ",\"model\":\"full\"}")).unwrap_err();
    assert!(matches!(e, JsonFileError::Json { .. }), "{e}");
    let e = load(&GOOD.replace("}", ",\"disturbance_limit\":-1}")).unwrap_err();
    assert!(e.to_string().contains("disturbance_limit"), "{e}");
    let skew = r#","mounting":{"sensor_to_vehicle":[[2,0,0],[0,1,0],[0,0,1]],"roll_pitch_yaw_deg":[0,0,0]}}"#;
    let e = load(&GOOD.replace("}", skew)).unwrap_err();
    assert!(e.to_string().contains("not a rotation"), "{e}");
}
