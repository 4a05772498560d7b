//! `magswarm convert`: a vehicle or phone log (PX4 ULog, ArduPilot
//! DataFlash, Sensor Logger) to the sensor-log CSV.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use logio::formats::{self, SensorRows, SourceFormat, SourceOptions};

/// Arguments of `magswarm convert`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// The log: a PX4 .ulg, an ArduPilot .bin, or a Sensor Logger export (folder or .zip); recognised by content.
    #[arg(long)]
    pub input: PathBuf,
    /// The sensor-log CSV to write (`-` for stdout).
    #[arg(long)]
    pub output: PathBuf,
    /// Write the raw field: the ULog `sensor_mag` rotated into the body frame with the log's
    /// CAL_MAGn_ROT/SENS_BOARD_ROT (the accelerometer likewise); the DataFlash `MAG` with the
    /// logged calibration undone from the PARM records.
    #[arg(long)]
    pub raw_field: bool,
    #[command(flatten)]
    pub source: SourceArgs,
}

/// Which magnetometer of a vehicle or phone log (shared with `calibrate` and `apply`).
#[derive(Debug, Args, Clone, Default)]
pub struct SourceArgs {
    /// Which magnetometer where the log holds several (ULog multi-instance id).
    #[arg(long, default_value_t = 0)]
    pub mag_instance: u8,
    /// The magnetometer topic (ULog: `sensor_mag`, the raw default, or `vehicle_magnetometer`;
    /// Sensor Logger: `MagnetometerUncalibrated` or `Magnetometer`).
    #[arg(long)]
    pub mag_topic: Option<String>,
}

impl SourceArgs {
    /// The reader's options, the raw field or the field as logged.
    pub fn options(&self, raw_field: bool) -> SourceOptions {
        SourceOptions {
            mag_instance: self.mag_instance,
            mag_topic: self.mag_topic.clone(),
            raw_field,
        }
    }
}

/// Run `convert`; the exit code.
pub fn run(args: &ConvertArgs) -> Result<u8> {
    let format = SourceFormat::detect(&args.input)?;
    if format == SourceFormat::Csv {
        bail!(
            "{}: this is text, not a PX4 ULog, ArduPilot DataFlash or Sensor Logger log: if it is a sensor-log CSV, give it to calibrate or apply as it is",
            args.input.display()
        );
    }
    let log = formats::read_source(&args.input, &args.source.options(args.raw_field))?;
    let rows = log.to_rows();
    for line in log.describe(&rows) {
        eprintln!("{line}");
    }
    write_csv(&rows, &args.output)?;
    eprintln!(
        "wrote {} rows to {}",
        rows.rows.len(),
        args.output.display()
    );
    Ok(0)
}

fn write_csv(rows: &SensorRows, output: &Path) -> Result<()> {
    let gps = rows.counts.fixes_placed > 0;
    if output == Path::new("-") {
        let mut out = std::io::BufWriter::new(std::io::stdout().lock());
        formats::write_rows_csv(rows, gps, &mut out).context("-")?;
        out.flush().context("-")?;
    } else {
        let file = std::fs::File::create(output).with_context(|| output.display().to_string())?;
        let mut out = std::io::BufWriter::new(file);
        formats::write_rows_csv(rows, gps, &mut out)
            .and_then(|()| out.flush())
            .with_context(|| output.display().to_string())?;
    }
    Ok(())
}
