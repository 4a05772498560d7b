//! Arbitrary bytes as an ArduPilot DataFlash log: the reader returns a log
//! or an error, never panics; a log it returns goes through the row step and
//! the CSV, and the raw-field read keeps the same samples.
#![no_main]

use libfuzzer_sys::fuzz_target;
use logio::formats::{dataflash::read_dataflash_from, write_rows_csv, SourceOptions};

fuzz_target!(|data: &[u8]| {
    let mut samples = None;
    for (instance, raw_field) in [(0, false), (0, true), (1, false)] {
        let options = SourceOptions {
            mag_instance: instance,
            raw_field,
            ..Default::default()
        };
        let Ok(log) = read_dataflash_from("fuzz.bin", data, &options) else {
            continue;
        };
        if instance == 0 {
            let n = log.mag.samples.len();
            assert_eq!(*samples.get_or_insert(n), n, "raw or not, the same samples");
        }
        let rows = log.to_rows();
        assert_eq!(
            rows.rows.len() as u64 + rows.counts.repeated_time,
            log.mag.samples.len() as u64
        );
        write_rows_csv(&rows, true, &mut std::io::sink()).expect("a sink takes every row");
    }
});
