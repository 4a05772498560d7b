//! Property tests: arbitrary input never panics the reader, and valid logs
//! survive the writer unchanged.

use logio::{CalibratedWriter, ReadOptions, SensorLog, SensorLogSource};
use proptest::prelude::*;

use crate::{gauss, read_bytes};

/// Header fragments that steer random input towards the reader's paths.
const HEADERS: &[&str] = &[
    "t_s,mx,my,mz\n",
    "utc,mx_uT,my_uT,mz_uT,lat_deg,lon_deg,height_m\n",
    "t_s,mx,my,mz,ax,ay,az,speed_mps,course_deg,section\n",
    "\u{feff}t_s,mx,my,mz,lat_deg,lon_deg\r\n",
];

fn read_any(bytes: &[u8], options: &ReadOptions) {
    if let Ok(log) = read_bytes(bytes, options) {
        for row in 0..log.len() {
            let _ = log.position(row);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        read_any(&bytes, &ReadOptions::default());
    }

    #[test]
    fn arbitrary_rows_under_a_real_header_never_panic(
        header in 0..HEADERS.len(),
        body in "([0-9eE.,+\\-: TZnaif\"\r\n]|2015-05-25T14:00:0[0-9]Z|0,0){0,200}",
    ) {
        let text = format!("{}{}", HEADERS[header], body);
        read_any(text.as_bytes(), &ReadOptions::default());
        read_any(text.as_bytes(), &gauss());
    }

    #[test]
    fn valid_logs_come_back_unchanged_through_the_writer(
        rows in proptest::collection::vec((0.001f64..10.0, -1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, proptest::option::of((-90.0f64..90.0, -180.0f64..180.0))), 1..60)
    ) {
        let mut text = String::from("t_s,mx,my,mz,lat_deg,lon_deg,height_m\n");
        let mut t = 0.0;
        for (dt, x, y, z, fix) in &rows {
            t += dt;
            let gps = fix.map_or(",,".to_string(), |(la, lo)| format!("{la},{lo},12.5"));
            text.push_str(&format!("{t},{x},{y},{z},{gps}\n"));
        }
        let log = SensorLog::from_source(SensorLogSource::from_bytes("p.csv", text.clone().into()), &gauss()).unwrap();
        prop_assert_eq!(log.len(), rows.len());
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("o.csv");
        let mut w = CalibratedWriter::create(&log.source, &out, &["e"]).unwrap();
        for (row, m) in log.mag.iter().enumerate() {
            w.write_row(row, &[m[0] + m[1]]).unwrap();
        }
        w.finish().unwrap();
        let written = std::fs::read_to_string(&out).unwrap();
        for (input, output) in text.lines().zip(written.lines()).skip(1) {
            let (head, tail) = output.rsplit_once(',').unwrap();
            prop_assert_eq!(head, input);
            prop_assert!(tail.parse::<f64>().is_ok());
        }
        prop_assert_eq!(written.lines().count(), text.lines().count());
    }
}

/// One data line of a kind `kind` picks (good rows, bad cells, time going
/// back, fixes, sections), at time step `k`.
fn line_of_kind(kind: u8, k: usize) -> String {
    let t = k as f64 * 0.02;
    match kind % 12 {
        0 => format!("{t},0.1,0.2,0.3,45.5,-73.5,20,0.1,0.2,9.8,12.5,90,"),
        1 => format!("{t},0.1,x,0.3,,,,0.1,0.2,9.8,,,"),
        2 => format!("{},0.1,0.2,0.3,,,,,,,,,", t - 1.0),
        3 => format!("{t},0.1,0.2,0.3,95,-73.5,20,,,,,,tunnel"),
        4 => format!("{t},0.1,0.2,0.3,45.5,,20,,,,,,"),
        5 => format!("{t},0.1,0.2"),
        6 => format!("{t},inf,0.2,0.3,,,,,,,,,truck"),
        7 => format!("{t},0.1,0.2,0.3,0,0,0,,,,NaN,,\"quoted, section\""),
        8 => String::new(),
        9 => "nan,0.1,0.2,0.3,,,,,,,,,".to_string(),
        _ => format!("{t},-0.1,0.25,0.35,,,,1,2,9,3,45,tunnel"),
    }
}

/// Every call's answer of a reader: the row or the error's message, with
/// the record, its index and the byte offset.
fn answers(mut reader: logio::LogReader<'_>) -> Vec<String> {
    let mut out = Vec::new();
    loop {
        let answer = match reader.next_row() {
            Ok(None) => break,
            Ok(Some(row)) => format!("{row:?}"),
            Err(e) if e.is_row_error() => format!("error {e}"),
            Err(e) => {
                out.push(format!("failed {e}"));
                break;
            }
        };
        out.push(format!(
            "{answer} | {:?} #{} @{}",
            reader.record(),
            reader.current_record_index(),
            reader.byte_offset()
        ));
    }
    out.push(format!(
        "{:?} {:?}",
        reader.section_labels(),
        reader.unix_s0()
    ));
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// The reader on a source reads and parses batches ahead on a thread of
    /// its own; its rows and errors, in order, are those of the reader that
    /// reads one row at a time, across its batches' boundaries.
    #[test]
    fn reading_ahead_answers_as_reading_row_by_row(
        kinds in proptest::collection::vec(0u8..40, 0..2600),
        utc in any::<bool>(),
    ) {
        let mut text = String::from("t_s,mx,my,mz,lat_deg,lon_deg,height_m,ax,ay,az,speed_mps,course_deg,section");
        text.push_str(if utc { ",utc\n" } else { "\n" });
        for (k, &kind) in kinds.iter().enumerate() {
            // Mostly good rows, as real logs are.
            let mut line = line_of_kind(if kind >= 12 { 0 } else { kind }, k);
            if utc && !line.is_empty() {
                line.push_str(if k % 7 == 3 { ",yesterday" } else { ",2015-05-25T14:00:00Z" });
            }
            text.push_str(&line);
            text.push_str(if k % 5 == 0 { "\r\n" } else { "\n" });
        }
        let source = SensorLogSource::from_bytes("log.csv", text.clone().into_bytes());
        let ahead = answers(logio::LogReader::new(&source, None).unwrap());
        let inline = answers(logio::LogReader::from_reader("log.csv", Box::new(text.as_bytes()), None).unwrap());
        prop_assert_eq!(ahead, inline);
    }
}
