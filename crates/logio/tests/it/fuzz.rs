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
