//! The parameters file (`calibrate --save-params`, read by `apply`).

use std::path::{Path, PathBuf};

use magtypes::{Calibration, Model, Mounting};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::error::JsonFileError;
use crate::unit::MagUnit;

/// What `F_ref` is measured against.
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// The built-in IGRF-14 (`"igrf14"`).
    Igrf14,
    /// The built-in WMM2025 (`"wmm2025"`).
    Wmm2025,
    /// A `.shc` or `.COF` coefficient file, the path as given on the command line.
    ModelFile(PathBuf),
    /// A fitted constant radius, in the params' unit (`"sphere"` with `"radius"`).
    Sphere {
        /// The radius, in the params' unit.
        radius: f64,
    },
}

impl Reference {
    /// The `"reference"` string of the file.
    pub fn name(&self) -> String {
        match self {
            Reference::Igrf14 => "igrf14".into(),
            Reference::Wmm2025 => "wmm2025".into(),
            Reference::ModelFile(p) => p.display().to_string(),
            Reference::Sphere { .. } => "sphere".into(),
        }
    }
}

/// The params file format this crate writes (`"format": 1`). Files without
/// the key, written before it, read the same.
pub const PARAMS_FORMAT: u32 = 1;

/// Saved calibration parameters:
/// `{"format":1,"bias":[..],"soft_iron":[[..],[..],[..]],"unit":"gauss","method":"batch","reference":"igrf14", ...}`
/// with `"radius"` for the sphere reference, the typed optional keys
/// (`"disturbance_limit"`, `"model"`, `"mounting"`), and any further keys in
/// `extra` (fit metrics), kept through a load and save.
///
/// ```
/// use logio::{Params, Reference, MagUnit};
/// let params = Params::new(magtypes::Calibration::IDENTITY, MagUnit::Gauss, "batch", Reference::Igrf14);
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("params.json");
/// params.save(&path).unwrap();
/// assert_eq!(Params::load(&path).unwrap(), params);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// Bias and soft-iron matrix, in `unit`: `m_cal = W (m - bias)`.
    pub calibration: Calibration,
    /// The magnetometer unit the parameters are in.
    pub unit: MagUnit,
    /// The method that produced them (`batch`, `window`, ...).
    pub method: String,
    /// The reference field.
    pub reference: Reference,
    /// Beyond this `|err|` (in `unit`) a row is an external disturbance,
    /// scored apart (the fit's outlier limit).
    pub disturbance_limit: Option<f64>,
    /// The soft-iron model fitted.
    pub model: Option<Model>,
    /// The mounting the vector method found (sensor to vehicle).
    pub mounting: Option<Mounting>,
    /// Further keys, written after the others.
    pub extra: Map<String, Value>,
}

/// The file's shape, for serde.
#[derive(Serialize, Deserialize)]
struct ParamsFile {
    #[serde(default)]
    format: Option<u32>,
    bias: [f64; 3],
    soft_iron: [[f64; 3]; 3],
    unit: MagUnit,
    method: String,
    reference: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    radius: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    disturbance_limit: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    model: Option<Model>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mounting: Option<Mounting>,
    #[serde(flatten)]
    extra: Map<String, Value>,
}

impl Params {
    /// Parameters with no optional keys.
    pub fn new(
        calibration: Calibration,
        unit: MagUnit,
        method: &str,
        reference: Reference,
    ) -> Params {
        Params {
            calibration,
            unit,
            method: method.to_string(),
            reference,
            disturbance_limit: None,
            model: None,
            mounting: None,
            extra: Map::new(),
        }
    }

    /// Reads and validates a params file: a format this crate reads (1, or
    /// none), finite bias and W, W invertible, a known unit, a positive finite
    /// `radius` for `"sphere"` and `disturbance_limit`, a rotation for
    /// `mounting`.
    pub fn load(path: &Path) -> Result<Params, JsonFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| JsonFileError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Params::from_json(&text, path)
    }

    /// Parses params JSON; `path` names the source in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Params, JsonFileError> {
        let raw: ParamsFile = serde_json::from_str(text).map_err(|e| JsonFileError::Json {
            file: path.to_path_buf(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        let invalid = |key: &'static str, what: String| JsonFileError::Invalid {
            file: path.to_path_buf(),
            key,
            what,
        };
        match raw.format {
            None | Some(PARAMS_FORMAT) => {}
            Some(n) => {
                return Err(invalid(
                    "format",
                    format!(
                        "{n} is not a format this magswarm reads (it reads {PARAMS_FORMAT}); \
                         use the magswarm that wrote it, or calibrate again with this one"
                    ),
                ))
            }
        }
        if let Some(v) = raw.bias.iter().find(|v| !v.is_finite()) {
            return Err(invalid("bias", format!("{v} is not a finite number")));
        }
        if raw.soft_iron.iter().flatten().any(|v| !v.is_finite()) {
            return Err(invalid(
                "soft_iron",
                "holds a value that is not finite".into(),
            ));
        }
        let det = magtypes::mat3::det(&raw.soft_iron);
        if !(det.is_finite() && det.abs() > f64::MIN_POSITIVE) {
            return Err(invalid(
                "soft_iron",
                format!("the matrix is singular (determinant {det})"),
            ));
        }
        if let Some(d) = raw
            .disturbance_limit
            .filter(|d| !(d.is_finite() && *d > 0.0))
        {
            return Err(invalid(
                "disturbance_limit",
                format!(
                    "{d} is not a positive finite number (the |err| beyond which a row \
                     is disturbed); remove the key to score every row together"
                ),
            ));
        }
        if let Some(m) = &raw.mounting {
            if !m.is_rotation() {
                return Err(invalid(
                    "mounting",
                    "sensor_to_vehicle is not a rotation matrix (orthonormal, determinant +1); \
                     calibrate again with --save-params to write it"
                        .into(),
                ));
            }
        }
        if raw.method.trim().is_empty() {
            return Err(invalid("method", "is empty".into()));
        }
        let reference = match raw.reference.as_str() {
            "igrf14" => Reference::Igrf14,
            "wmm2025" => Reference::Wmm2025,
            "sphere" => match raw.radius {
                Some(r) if r.is_finite() && r > 0.0 => Reference::Sphere { radius: r },
                Some(r) => {
                    return Err(invalid(
                        "radius",
                        format!("{r} is not a positive finite number"),
                    ))
                }
                None => {
                    return Err(invalid(
                        "radius",
                        "is required with \"reference\": \"sphere\"".into(),
                    ))
                }
            },
            "" => return Err(invalid("reference", "is empty".into())),
            path => Reference::ModelFile(PathBuf::from(path)),
        };
        Ok(Params {
            calibration: Calibration {
                bias: raw.bias,
                soft_iron: raw.soft_iron,
            },
            unit: raw.unit,
            method: raw.method,
            reference,
            disturbance_limit: raw.disturbance_limit,
            model: raw.model,
            mounting: raw.mounting,
            extra: raw.extra,
        })
    }

    /// The JSON text, pretty-printed.
    pub fn to_json(&self) -> String {
        let raw = ParamsFile {
            format: Some(PARAMS_FORMAT),
            bias: self.calibration.bias,
            soft_iron: self.calibration.soft_iron,
            unit: self.unit,
            method: self.method.clone(),
            reference: self.reference.name(),
            radius: match self.reference {
                Reference::Sphere { radius } => Some(radius),
                _ => None,
            },
            disturbance_limit: self.disturbance_limit,
            model: self.model,
            mounting: self.mounting,
            extra: self.extra.clone(),
        };
        let mut text = serde_json::to_string_pretty(&raw).expect("params serialise");
        text.push('\n');
        text
    }

    /// Writes the file (`-` for stdout).
    pub fn save(&self, path: &Path) -> Result<(), JsonFileError> {
        write_text(path, &self.to_json())
    }
}

pub(crate) fn write_text(path: &Path, text: &str) -> Result<(), JsonFileError> {
    let result = if path == Path::new("-") {
        use std::io::Write;
        std::io::stdout().lock().write_all(text.as_bytes())
    } else {
        std::fs::write(path, text)
    };
    result.map_err(|source| JsonFileError::Io {
        file: path.to_path_buf(),
        source,
    })
}
