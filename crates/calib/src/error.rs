//! The crate's one error type, shared by every calibration method.

/// Why a calibration, a metric or a reference field could not be computed.
/// Messages are lower-case and name what to fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibError {
    /// The field model refused a date or position (e.g. a date outside its validity).
    #[error("field model: {0}")]
    Model(#[from] geomag::GeomagError),
    /// The PSO refused its settings or box.
    #[error("particle swarm: {0}")]
    Swarm(#[from] swarm::SwarmError),
    /// Two per-sample inputs of different lengths.
    #[error("{what} has {got} entries, expected {expected} (one per sample)")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Entries expected.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// Too few samples (or GPS fixes) for the method.
    #[error("{what}: {got} given, at least {needed} needed")]
    TooFewSamples {
        /// What is counted.
        what: &'static str,
        /// Minimum needed.
        needed: usize,
        /// Number given.
        got: usize,
    },
    /// NaN or infinity in an input.
    #[error("{what} at sample {index} is not a finite number")]
    NotFinite {
        /// Which input.
        what: &'static str,
        /// Index of the offending sample (or fix).
        index: usize,
    },
    /// Times that go backwards.
    #[error("{what}: time at index {index} ({t_s} s) is not after the previous one")]
    TimeNotIncreasing {
        /// Which input.
        what: &'static str,
        /// Index of the offending entry.
        index: usize,
        /// Its time, seconds.
        t_s: f64,
    },
    /// A fit whose result is not physically meaningful (e.g. a quadric that is
    /// not an ellipsoid, a singular matrix).
    #[error("{method} fit failed: {why}")]
    FitFailed {
        /// The method.
        method: &'static str,
        /// What went wrong, and what data would fix it.
        why: String,
    },
    /// An option outside its allowed range.
    #[error("option {name} = {value} is invalid: {why}")]
    BadOption {
        /// Option name, as the CLI flag would say it.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range.
        why: &'static str,
    },
}
