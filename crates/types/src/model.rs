//! The soft-iron model a fit estimates.

use serde::{Deserialize, Serialize};

/// A model name that is not known.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown --model {text:?}: use bias, diag or sym")]
pub struct UnknownModel {
    /// The name given.
    pub text: String,
}

/// The soft-iron model fitted. Serialises as its CLI spelling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Model {
    /// Bias only (`W = I`; with a sphere reference, `W = k I`).
    Bias,
    /// Bias and a diagonal `W` (the paper's model): six parameters.
    #[default]
    Diag,
    /// Bias and a symmetric `W`: nine parameters.
    Sym,
}

impl Model {
    /// The CLI spelling: `bias`, `diag` or `sym`.
    ///
    /// ```
    /// use magtypes::Model;
    /// assert_eq!("sym".parse::<Model>()?.name(), "sym");
    /// assert!("full".parse::<Model>().is_err());
    /// # Ok::<(), magtypes::UnknownModel>(())
    /// ```
    pub fn name(self) -> &'static str {
        match self {
            Model::Bias => "bias",
            Model::Diag => "diag",
            Model::Sym => "sym",
        }
    }
}

impl std::str::FromStr for Model {
    type Err = UnknownModel;
    fn from_str(s: &str) -> Result<Self, UnknownModel> {
        match s {
            "bias" => Ok(Model::Bias),
            "diag" => Ok(Model::Diag),
            "sym" => Ok(Model::Sym),
            _ => Err(UnknownModel { text: s.into() }),
        }
    }
}
