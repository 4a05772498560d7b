//! Memory check for the 10,000,000-row budget of `calibrate`:
//!
//!     cargo run --release -p logio --example memory -- gen big.csv 10000000
//!     /usr/bin/time -v cargo run --release -p logio --example memory -- read big.csv
//!
//! `gen` writes a log with every column (GPS at 10 Hz on a 50 Hz log);
//! `read` reads it into columns, prints the column storage, then writes the
//! calibrated output (six extra columns) to /dev/null, as `calibrate` does.

use std::io::{BufWriter, Write};
use std::path::Path;

use logio::{CalibratedWriter, MagUnit, ReadOptions, SensorLog};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    match args.get(1).map(String::as_str) {
        Some("gen") => {
            let rows: u64 = args[3].parse()?;
            let mut out = BufWriter::new(std::fs::File::create(&args[2])?);
            writeln!(
                out,
                "t_s,mx,my,mz,lat_deg,lon_deg,height_m,ax,ay,az,speed_mps,course_deg,section"
            )?;
            for i in 0..rows {
                let t = i as f64 * 0.02;
                let a = t * 0.1;
                let gps = if i % 5 == 0 {
                    format!(
                        "{:.7},{:.7},{:.2}",
                        45.5 + t * 1e-6,
                        -73.57 + t * 1e-6,
                        50.0 + (t * 0.01).sin()
                    )
                } else {
                    ",,".to_string()
                };
                let section = if (i / 100_000) % 10 == 3 { "1" } else { "" };
                writeln!(
                    out,
                    "{t:.2},{:.5},{:.5},{:.5},{gps},{:.4},{:.4},{:.4},{:.2},{:.1},{section}",
                    0.18 * a.cos() + 0.03,
                    0.18 * a.sin() - 0.01,
                    0.52,
                    0.1 * a.sin(),
                    -0.1 * a.cos(),
                    9.806,
                    15.0 + a.sin(),
                    (a.to_degrees()) % 360.0,
                )?;
            }
            out.flush()?;
        }
        Some("read") => {
            let options = ReadOptions {
                mag_unit: Some(MagUnit::Gauss),
                start_unix_s: Some(1_432_562_400.0),
                ..Default::default()
            };
            let started = std::time::Instant::now();
            let log = SensorLog::read(Path::new(&args[2]), &options)?;
            eprintln!(
                "{} rows, {} fixes kept, column storage {:.1} MB, read in {:.1} s",
                log.len(),
                log.fixes.len(),
                log.heap_bytes() as f64 / 1e6,
                started.elapsed().as_secs_f64()
            );
            let started = std::time::Instant::now();
            let extra = ["mx_cal", "my_cal", "mz_cal", "F_ref", "err", "heading_deg"];
            let mut w = CalibratedWriter::create(&log.source, Path::new("/dev/null"), &extra)?;
            for (row, m) in log.mag.iter().enumerate() {
                w.write_row(row, &[m[0], m[1], m[2], 0.55, 0.001, 123.4])?;
            }
            let rows = w.finish()?;
            eprintln!(
                "{rows} rows written in {:.1} s",
                started.elapsed().as_secs_f64()
            );
        }
        _ => return Err("usage: memory gen PATH ROWS | memory read PATH".into()),
    }
    Ok(())
}
