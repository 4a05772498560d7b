//! The paper's experiments reproduced on simulated data with known truth
//! (`magswarm demo`), and the report's data of any calibrated log.
//!
//! [`run`] simulates the paper's route and rotation tests ([`sim`]),
//! calibrates each with the per-sample PSO under both update rules and with
//! the well-posed methods ([`engine`]), and scores every calibration against
//! the truth: Table III beside the paper's figures ([`TableRow`]), the
//! improvement of the improved rule, and the magnitude, heading, vector and
//! parameter errors that the magnitude alone does not show ([`TruthScore`]).
//! [`report_data`] turns the engine's results into the report's plain data
//! ([`report::ReportData`]), for the demo and for `calibrate --report`.

mod demo;
pub mod report_data;

pub use demo::{run, Demo, DemoResults, ExperimentError, Step, TableRow, TruthScore};
