//! `magswarm demo`: the paper's experiments ([`experiments::run`]) into a
//! folder, with their progress on stderr and Table III on stdout.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use experiments::Step;

use crate::pipeline::print_choice;
use crate::progress::Progress;
use crate::report_data;

/// Arguments of `magswarm demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Output folder for the simulated and calibrated logs, the tables and the report.
    #[arg(long, default_value = "magswarm-demo")]
    pub out: PathBuf,
    /// Seed of the simulations and the PSO.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Runs `magswarm demo`.
pub fn run(args: &DemoArgs) -> Result<u8> {
    let out_dir = &args.out;
    let mut bar: Option<Progress> = None;
    let demo = experiments::run(out_dir, args.seed, crate::TOOL_VERSION, |step| match step {
        Step::Calibrating { test, label } => {
            if let Some(bar) = bar.take() {
                bar.finish();
            }
            eprintln!("magswarm demo: {test} with {label}");
        }
        Step::Chose(choice) => print_choice(choice),
        Step::Rows { done, total } => bar
            .get_or_insert_with(|| Progress::new(total as u64, "calibrating"))
            .set(done as u64),
        Step::Failed(error) => eprintln!("magswarm demo: {:#}", anyhow::Error::from(error)),
    });
    if let Some(bar) = bar {
        bar.finish();
    }
    let demo = demo?;
    print!("{}", demo.tables);
    write(&out_dir.join("tables.md"), &demo.tables)?;
    let json = serde_json::to_string_pretty(&demo.results)? + "\n";
    write(&out_dir.join("demo.json"), &json)?;
    let report_path = out_dir.join("report.html");
    report_data::write(&demo.report, &report_path)?;
    eprintln!(
        "magswarm demo: logs, tables.md, demo.json and {} written",
        report_path.display()
    );
    Ok(0)
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}
