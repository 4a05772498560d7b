//! The engine's errors: each names the samples (the file, or the name given
//! to in-memory samples) and the step that failed; the cause is the source.

use calib::CalibError;
use geomag::GeomagError;

/// Why a calibration job could not run. `Display` gives this step's
/// message; the cause, where there is one, is [`std::error::Error::source`]
/// (the binary prints the chain as `step: cause`).
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// Samples rejected at construction: `what` names the column and row.
    #[error("{name}: {what}")]
    BadSamples {
        /// The samples' name.
        name: String,
        /// What is wrong, naming the column and the row.
        what: String,
    },
    /// A model reference without any location (and perhaps without a date:
    /// then the message asks for both, so that its advice works at once).
    #[error(
        "{name}: no GPS columns and no fixed location: give --lat --lon --height-m{}, \
         or calibrate to a fitted radius with --reference sphere",
        if *dated { "" } else { " and --start (the UTC time of t_s = 0, e.g. --start 2015-05-25T14:00:00Z: the log has no date either)" }
    )]
    NoLocation {
        /// The samples' name.
        name: String,
        /// Whether the samples have a date.
        dated: bool,
    },
    /// A GPS fix the field model does not take (a height out of its range).
    #[error("{name}: {place}: GPS fix")]
    BadFix {
        /// The samples' name.
        name: String,
        /// `line N` of the file, or `row N` of in-memory samples.
        place: String,
        /// The model's objection.
        source: GeomagError,
    },
    /// The fixed location is not a valid geodetic position.
    #[error("the fixed location (--lat --lon --height-m)")]
    BadFixedLocation {
        /// The model's objection.
        source: GeomagError,
    },
    /// The model could not be evaluated along the track.
    #[error("{name}: the reference field ({model})")]
    Reference {
        /// The samples' name.
        name: String,
        /// The model's name.
        model: String,
        /// Why.
        source: CalibError,
    },
    /// `--reference sphere` could not fit a radius.
    #[error("{name}: cannot fit a sphere radius to the magnetometer data")]
    Sphere {
        /// The samples' name.
        name: String,
        /// Why.
        source: CalibError,
    },
    /// A PSO setting of [`crate::CalibrateSettings`] is out of range.
    #[error("the PSO settings")]
    PsoSettings {
        /// Which setting, and why.
        source: swarm::SwarmError,
    },
    /// Another setting of [`crate::CalibrateSettings`] is out of range: the
    /// flag, its value and the range.
    #[error("{0}")]
    Setting(String),
    /// The per-sample PSO settings are invalid.
    #[error("the per-sample PSO settings")]
    PerSampleSettings {
        /// Why.
        source: CalibError,
    },
    /// A fit failed.
    #[error("{name}: the {method} fit")]
    Fit {
        /// The samples' name.
        name: String,
        /// `batch`, `vector`, `window`, `ellipsoid` or `automatic`.
        method: &'static str,
        /// Why.
        source: CalibError,
    },
    /// The per-sample PSO failed on a chunk of rows.
    #[error("{name}: the per-sample PSO")]
    PerSample {
        /// The samples' name.
        name: String,
        /// Why.
        source: CalibError,
    },
    /// The method gave no single parameter set to save.
    #[error("{0}")]
    NoParameterSet(&'static str),
    /// An error of the log layer (e.g. a model reference without a date).
    #[error(transparent)]
    Log(#[from] logio::LogError),
}
