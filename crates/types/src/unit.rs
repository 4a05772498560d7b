//! The magnetometer unit. Data stay in it throughout; only the field model
//! works in nT.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// A unit name that is not known.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown magnetometer unit {text:?}; known units: gauss, mG, uT, nT")]
pub struct UnknownUnit {
    /// The name given.
    pub text: String,
}

/// The unit of the magnetometer columns. Data stay in this unit throughout
/// (calibrated columns, `F_ref`, metrics); convert only at the field model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum MagUnit {
    /// Gauss (1 G = 100,000 nT).
    Gauss,
    /// Milligauss (1 mG = 100 nT).
    MilliGauss,
    /// Microtesla (1 uT = 1,000 nT).
    MicroTesla,
    /// Nanotesla.
    NanoTesla,
}

impl MagUnit {
    /// All units, in the order they are listed to users.
    pub const ALL: [MagUnit; 4] = [
        MagUnit::Gauss,
        MagUnit::MilliGauss,
        MagUnit::MicroTesla,
        MagUnit::NanoTesla,
    ];

    /// Nanotesla per one of this unit.
    ///
    /// ```
    /// assert_eq!(magtypes::MagUnit::Gauss.nt_per_unit(), 1e5);
    /// ```
    pub fn nt_per_unit(self) -> f64 {
        match self {
            MagUnit::Gauss => 1e5,
            MagUnit::MilliGauss => 1e2,
            MagUnit::MicroTesla => 1e3,
            MagUnit::NanoTesla => 1.0,
        }
    }

    /// The name used on the command line and in files: `gauss`, `mG`, `uT`, `nT`.
    pub fn name(self) -> &'static str {
        match self {
            MagUnit::Gauss => "gauss",
            MagUnit::MilliGauss => "mG",
            MagUnit::MicroTesla => "uT",
            MagUnit::NanoTesla => "nT",
        }
    }

    /// Converts a value in this unit to nT.
    pub fn to_nt(self, value: f64) -> f64 {
        value * self.nt_per_unit()
    }

    /// Converts a value in nT to this unit.
    pub fn from_nt(self, value_nt: f64) -> f64 {
        value_nt / self.nt_per_unit()
    }
}

impl fmt::Display for MagUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for MagUnit {
    type Err = UnknownUnit;

    /// Reads `gauss|mG|uT|nT` and common spellings (`G`, `mgauss`, `µT`,
    /// `microtesla`, `nanotesla`), ignoring case.
    ///
    /// ```
    /// use magtypes::MagUnit;
    /// assert_eq!("uT".parse::<MagUnit>().unwrap(), MagUnit::MicroTesla);
    /// assert!("tesla".parse::<MagUnit>().unwrap_err().to_string().contains("gauss, mG, uT, nT"));
    /// ```
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let lower = text.trim().to_lowercase();
        Ok(match lower.as_str() {
            "gauss" | "g" | "gs" => MagUnit::Gauss,
            "mg" | "mgauss" | "milligauss" => MagUnit::MilliGauss,
            "ut" | "µt" | "μt" | "microtesla" => MagUnit::MicroTesla,
            "nt" | "nanotesla" => MagUnit::NanoTesla,
            _ => {
                return Err(UnknownUnit {
                    text: text.to_string(),
                })
            }
        })
    }
}

impl TryFrom<String> for MagUnit {
    type Error = UnknownUnit;
    fn try_from(text: String) -> Result<Self, Self::Error> {
        text.parse()
    }
}

impl From<MagUnit> for String {
    fn from(unit: MagUnit) -> String {
        unit.name().to_string()
    }
}
