//! logio integration tests: one binary (tests/it), one module per concern.

mod accepted;
mod autopilot;
mod bad_input;
mod dataflash;
mod fuzz;
mod params_summary;
mod realdata;
mod sensor_logger;
mod shared;
mod ulog;
mod units;
mod writer;
mod writers;

use logio::{LogError, MagUnit, ReadOptions, SensorLog, SensorLogSource};

/// Reads CSV text under the name `log.csv`.
pub fn read(text: &str, options: &ReadOptions) -> Result<SensorLog, LogError> {
    read_bytes(text.as_bytes(), options)
}

/// Reads bytes under the name `log.csv`.
pub fn read_bytes(bytes: &[u8], options: &ReadOptions) -> Result<SensorLog, LogError> {
    SensorLog::from_source(
        SensorLogSource::from_bytes("log.csv", bytes.to_vec()),
        options,
    )
}

/// Options with the unit given (most tests are not about inference).
pub fn gauss() -> ReadOptions {
    ReadOptions {
        mag_unit: Some(MagUnit::Gauss),
        ..Default::default()
    }
}
