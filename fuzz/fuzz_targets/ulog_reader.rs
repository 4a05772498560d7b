//! Arbitrary bytes as a PX4 ULog: the reader returns a log or an error,
//! never panics; a log it returns goes through the row step and the CSV.
#![no_main]

use libfuzzer_sys::fuzz_target;
use logio::formats::{ulog::read_ulog_from, write_rows_csv, SourceOptions};

fuzz_target!(|data: &[u8]| {
    let raw = SourceOptions {
        raw_field: true,
        ..Default::default()
    };
    let combined = SourceOptions {
        mag_topic: Some("sensor_combined".to_string()),
        ..Default::default()
    };
    for options in [SourceOptions::default(), raw, combined] {
        let Ok(log) = read_ulog_from("fuzz.ulg", data, &options) else {
            continue;
        };
        let rows = log.to_rows();
        assert_eq!(
            rows.rows.len() as u64 + rows.counts.repeated_time,
            log.mag.samples.len() as u64
        );
        write_rows_csv(&rows, true, &mut std::io::sink()).expect("a sink takes every row");
    }
});
