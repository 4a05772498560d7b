//! Reader throughput: PX4 ULog, ArduPilot DataFlash and a Sensor Logger
//! folder beside the sensor-log CSV reader, each read whole (file to rows),
//! in MB/s of input and magnetometer rows/s. The inputs are made in memory
//! or a temporary folder: a 60,000-sample ULog (sensor_mag, sensor_accel,
//! sensor_gps), the simulated route's first 30,000 rows as a DataFlash log
//! (the `I`-instance schema, three compasses, GPS, IMU and PARM records;
//! compass 0 read), and the simulated phone drive as a Sensor Logger export
//! and as the CSV.
//!
//! `cargo bench -p logio --bench readers -- --warm-up-time 1 --measurement-time 3`
//!
//! Measured 2026-12-15 on the shared 2-core machine at a load of 5.5 (one
//! run, criterion's central estimates): CSV 177 MiB/s, 1.32 M rows/s; ULog
//! 233 MiB/s, 3.92 M rows/s; DataFlash 557 MiB/s, 3.91 M rows/s (both 0.34
//! of the CSV's time per row); Sensor Logger folder 274 MiB/s, 0.94 M rows/s
//! (1.4x the CSV's time per row: it also reads the calibrated
//! Magnetometer.csv for the sign check). docs/BENCHMARKS.md keeps the table.

#[path = "../tests/it/writers.rs"]
mod writers;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use logio::formats::dataflash::read_dataflash_from;
use logio::formats::sensor_logger::read_sensor_logger;
use logio::formats::ulog::read_ulog_from;
use logio::formats::SourceOptions;
use logio::{ReadOptions, SensorLog, SensorLogSource};

fn readers(c: &mut Criterion) {
    let options = SourceOptions::default();
    // The phone's hard iron is too large for the unit inference: say uT.
    let csv_options = ReadOptions {
        mag_unit: Some(logio::MagUnit::MicroTesla),
        ..ReadOptions::default()
    };
    let (ulog, _) = writers::modern_log(&writers::mags(60_000));
    let ulog_rows = 60_000u64;

    let mut route = sim::route(7).unwrap();
    route.rows.truncate(30_000);
    let dataflash = writers::dataflash::write_log(&route, writers::dataflash::Schema::Instance).out;
    let dataflash_rows = read_dataflash_from("bench.bin", &dataflash[..], &options)
        .unwrap()
        .to_rows()
        .rows
        .len() as u64;

    let sim = sim::phone(1).unwrap();
    let mut csv = Vec::new();
    sim.write_csv(&mut csv).unwrap();
    let dir = tempfile::tempdir().unwrap();
    writers::android(&sim, dir.path());
    let sl_bytes: u64 = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().metadata().unwrap().len())
        .sum();
    let phone_rows = sim.rows.len() as u64;

    for (unit, ulog_t, df_t, csv_t, sl_t) in [
        (
            "MB/s",
            Throughput::Bytes(ulog.len() as u64),
            Throughput::Bytes(dataflash.len() as u64),
            Throughput::Bytes(csv.len() as u64),
            Throughput::Bytes(sl_bytes),
        ),
        (
            "rows/s",
            Throughput::Elements(ulog_rows),
            Throughput::Elements(dataflash_rows),
            Throughput::Elements(phone_rows),
            Throughput::Elements(phone_rows),
        ),
    ] {
        let mut g = c.benchmark_group(format!("read ({unit})"));
        g.sample_size(10);
        g.throughput(csv_t);
        g.bench_function("sensor-log CSV (phone drive)", |b| {
            b.iter(|| {
                let source = SensorLogSource::from_bytes("phone.csv", csv.clone());
                SensorLog::from_source(source, &csv_options).unwrap().len()
            })
        });
        g.throughput(ulog_t);
        g.bench_function("PX4 ULog to rows", |b| {
            b.iter(|| {
                read_ulog_from("bench.ulg", black_box(&ulog[..]), &options)
                    .unwrap()
                    .to_rows()
                    .rows
                    .len()
            })
        });
        g.throughput(df_t);
        g.bench_function("ArduPilot DataFlash to rows (route)", |b| {
            b.iter(|| {
                read_dataflash_from("bench.bin", black_box(&dataflash[..]), &options)
                    .unwrap()
                    .to_rows()
                    .rows
                    .len()
            })
        });
        g.throughput(sl_t);
        g.bench_function("Sensor Logger folder to rows (phone drive)", |b| {
            b.iter(|| {
                read_sensor_logger(dir.path(), &options)
                    .unwrap()
                    .to_rows()
                    .rows
                    .len()
            })
        });
        g.finish();
    }
}

criterion_group!(benches, readers);
criterion_main!(benches);
