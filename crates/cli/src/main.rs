//! The `magswarm` binary: argument parsing, progress and exit codes. The work
//! is done by the library crates; each subcommand lives in its own module.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[macro_use]
mod say;

mod apply;
mod calibrate;
mod convert;
mod demo;
mod field;
mod fleet;
mod follow;
mod pipeline;
mod progress;
mod report_data;
mod simulate;
mod stream;

/// Calibrate low-cost three-axis magnetometers against the IGRF field with an
/// improved particle swarm optimizer.
#[derive(Debug, Parser)]
#[command(name = "magswarm", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The geomagnetic field (IGRF-14, WMM2025 or a coefficient file) at one point or a CSV of points.
    Field(field::FieldArgs),
    /// Calibrate a sensor log: write the calibrated log, and optionally a summary, the parameters and a report.
    Calibrate(Box<calibrate::CalibrateArgs>),
    /// Apply saved parameters to a sensor log.
    Apply(apply::ApplyArgs),
    /// Convert a PX4 ULog, an ArduPilot DataFlash log or a Sensor Logger export to the sensor-log CSV.
    Convert(convert::ConvertArgs),
    /// Simulate the paper's route or rotation test, or the route as a phone in a holder records it, with known truth.
    Simulate(simulate::SimulateArgs),
    /// Run the paper's experiments on built-in simulated data: Table III, the method comparison, the report.
    Demo(demo::DemoArgs),
}

/// The binary and its version, as the reports name it.
pub const TOOL_VERSION: &str = concat!("magswarm ", env!("CARGO_PKG_VERSION"));

/// Exit code 1: the job ran but a quality check failed.
pub const EXIT_QUALITY: u8 = 1;
/// Exit code 2: bad usage or bad input.
pub const EXIT_BAD_INPUT: u8 = 2;

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_BAD_INPUT } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Field(args) => field::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Apply(args) => apply::run(&args),
        Command::Convert(args) => convert::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Demo(args) => demo::run(&args),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("magswarm: error: {e:#}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}
