//! Arbitrary bytes as a sensor log: the reader must return a value or an
//! error, never panic; a log it accepts must go through the writer.
#![no_main]

use libfuzzer_sys::fuzz_target;
use logio::{CalibratedWriter, MagUnit, ReadOptions, SensorLog, SensorLogSource};

fuzz_target!(|data: &[u8]| {
    let inferred = ReadOptions::default();
    let given = ReadOptions {
        mag_unit: Some(MagUnit::Gauss),
        start_unix_s: Some(1.4e9),
        ..Default::default()
    };
    for options in [&inferred, &given] {
        let source = SensorLogSource::from_bytes("fuzz.csv", data.to_vec());
        let Ok(log) = SensorLog::from_source(source, options) else {
            continue;
        };
        for row in 0..log.len() {
            let _ = log.position(row);
            let _ = log.unix_s(row);
        }
        let mut writer = CalibratedWriter::create(&log.source, "/dev/null".as_ref(), &["err"])
            .expect("a log that was read can be re-read");
        for (row, m) in log.mag.iter().enumerate() {
            writer.write_row(row, &[m[0]]).expect("every kept row is written");
        }
        writer.finish().expect("the second pass sees the same rows");
    }
});
