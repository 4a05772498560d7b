//! Inputs that real logs have and that must be accepted.

use approx::assert_relative_eq;
use logio::{Position, ReadOptions};

use crate::{gauss, read, read_bytes};

/// Time arithmetic on Unix seconds near 2015 is exact to this, s.
const TIME_TOLERANCE_S: f64 = 1e-6;

#[test]
fn crlf_bom_quotes_extra_columns_and_padded_names_are_accepted() {
    let text = "\u{feff}t_s, mx ,\"my\",mz,comment,speed_mps\r\n\
                0,0.1,0.2,0.3,\"hello, world\",\r\n\
                \r\n\
                0.02,\"0.11\", 0.21 ,0.31,\"say \"\"hi\"\"\",12.5\r\n";
    let log = read(text, &gauss()).unwrap();
    assert_eq!(
        log.headers,
        ["t_s", "mx", "my", "mz", "comment", "speed_mps"]
    );
    assert_eq!(log.mag.to_vec(), vec![[0.1, 0.2, 0.3], [0.11, 0.21, 0.31]]);
    let speed = log.speed_mps.as_ref().unwrap();
    assert!(speed.get(0).is_nan());
    assert_eq!(speed.get(1), 12.5);
}

#[test]
fn line_numbers_count_blank_lines_and_quoted_newlines() {
    let text = "t_s,mx,my,mz,note\n0,1,2,3,\"two\nlines\"\n\n1,1,oops,3,x\n";
    let e = read(text, &gauss()).unwrap_err();
    assert!(e.to_string().starts_with("log.csv:5: column \"my\""), "{e}");
}

#[test]
fn utc_column_gives_time_and_date() {
    let text = "utc,mx,my,mz\n2015-05-25T14:00:00Z,1,2,3\n2015-05-25T14:00:00.5Z,1,2,3\n2015-05-25T14:00:01Z,1,2,3\n";
    let log = read(text, &gauss()).unwrap();
    let s0 = log.require_date().unwrap();
    assert_relative_eq!(s0, 1_432_562_400.0, epsilon = TIME_TOLERANCE_S);
    assert_eq!(log.time.column, "utc");
    assert_relative_eq!(log.t_s[1], 0.5, epsilon = TIME_TOLERANCE_S);
    assert_relative_eq!(log.unix_s(2).unwrap(), s0 + 1.0, epsilon = TIME_TOLERANCE_S);
}

#[test]
fn utc_not_increasing_names_the_cells() {
    let text = "utc,mx,my,mz\n2015-05-25T14:00:01Z,1,2,3\n2015-05-25T14:00:00Z,1,2,3\n";
    let e = read(text, &gauss()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "log.csv:3: column \"utc\": time 2015-05-25T14:00:00Z is not after 2015-05-25T14:00:01Z on line 2; rows must be in strictly increasing time (a repeated time is an error too)"
    );
}

#[test]
fn bad_utc_cell_is_unparsable() {
    let e = read("utc,mx,my,mz\nyesterday,1,2,3\n", &gauss()).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("log.csv:2: column \"utc\": cannot read \"yesterday\" as an RFC 3339"),
        "{e}"
    );
}

#[test]
fn start_gives_the_date_of_t_s_zero() {
    let options = ReadOptions {
        start_unix_s: Some(1_432_562_400.0),
        ..gauss()
    };
    let log = read("t_s,mx,my,mz\n10,1,2,3\n", &options).unwrap();
    assert_eq!(log.t_s[0], 10.0);
    assert_relative_eq!(
        log.unix_s(0).unwrap(),
        1_432_562_410.0,
        epsilon = TIME_TOLERANCE_S
    );
}

#[test]
fn t_s_with_utc_takes_the_date_from_the_first_row() {
    let text = "t_s,utc,mx,my,mz\n5,2015-05-25T14:00:05Z,1,2,3\n6,,1,2,3\n";
    let log = read(text, &gauss()).unwrap();
    assert_relative_eq!(
        log.require_date().unwrap(),
        1_432_562_400.0,
        epsilon = TIME_TOLERANCE_S
    );
}

#[test]
fn gps_gaps_are_interpolated_in_time_and_held_at_the_ends() {
    let text = "t_s,mx,my,mz,lat_deg,lon_deg,height_m\n\
                0,1,2,3,,,\n\
                1,1,2,3,45,179,100\n\
                2,1,2,3,,,\n\
                3,1,2,3,,,\n\
                5,1,2,3,46,-179,200\n\
                6,1,2,3,,,\n";
    let log = read(text, &gauss()).unwrap();
    assert_eq!(log.fixes.len(), 2);
    assert_eq!(log.position(0).unwrap().lat_deg, 45.0);
    let p = log.position(3).unwrap();
    assert_relative_eq!(p.lat_deg, 45.5, epsilon = 1e-12);
    // The short way across the antimeridian: 179 -> 181 = -179.
    assert_relative_eq!(p.lon_deg, 180.0, epsilon = 1e-12);
    assert_relative_eq!(p.height_m, 150.0, epsilon = 1e-4);
    let q = log.position(2).unwrap();
    assert_relative_eq!(q.lon_deg, 179.5, epsilon = 1e-12);
    assert_eq!(log.position(5).unwrap().lat_deg, 46.0);
    let b = log.fix_bracket(2).unwrap();
    assert_eq!((b.before, b.after), (0, 1));
    assert_relative_eq!(b.weight_after, 0.25, epsilon = 1e-12);
}

#[test]
fn repeated_fixes_keep_the_ends_of_each_run() {
    let mut text = String::from("t_s,mx,my,mz,lat_deg,lon_deg,height_m\n");
    for i in 0..10 {
        let lat = if i < 6 { 45.0 } else { 45.001 };
        text.push_str(&format!("{i},1,2,3,{lat},-73,10\n"));
    }
    let log = read(&text, &gauss()).unwrap();
    let rows: Vec<u32> = log.fixes.iter().map(|f| f.row).collect();
    assert_eq!(rows, [0, 5, 6, 9]);
    assert_eq!(log.counts.fix_rows, 10);
    // Standing still from row 0 to 5, then moving.
    assert_eq!(log.position(3).unwrap().lat_deg, 45.0);
}

#[test]
fn fixed_location_is_used_without_gps() {
    let here = Position {
        lat_deg: 45.5,
        lon_deg: -73.57,
        height_m: 50.0,
    };
    let options = ReadOptions {
        fixed_location: Some(here),
        ..gauss()
    };
    let log = read("t_s,mx,my,mz\n0,1,2,3\n", &options).unwrap();
    assert_eq!(log.position(0), Some(here));
    assert!(log.has_location());
    let none = read("t_s,mx,my,mz\n0,1,2,3\n", &gauss()).unwrap();
    assert_eq!(none.position(0), None);
}

#[test]
fn gps_without_height_is_at_zero_and_noted() {
    let log = read("t_s,mx,my,mz,lat_deg,lon_deg\n0,1,2,3,45,-73\n", &gauss()).unwrap();
    assert_eq!(log.position(0).unwrap().height_m, 0.0);
    assert!(log.notes.iter().any(|n| n.contains("no height_m column")));
}

#[test]
fn accelerometer_sections_speed_and_course_are_stored() {
    let text = "t_s,mx,my,mz,ax,ay,az,section,course_deg\n\
                0,1,2,3,0,0,9.81,,90\n\
                1,1,2,3,,,,tunnel,\n\
                2,1,2,3,0.1,0,9.8,1,nan\n\
                3,1,2,3,0.1,0,9.8,tunnel,45\n";
    let log = read(text, &gauss()).unwrap();
    assert_eq!(log.accel_f64(0), Some([0.0, 0.0, f64::from(9.81f32)]));
    assert_eq!(log.accel_f64(1), None);
    assert_eq!(log.counts.accel_missing_rows, 1);
    assert_eq!(log.section_labels, ["", "tunnel", "1"]);
    let section = log.section.as_ref().unwrap();
    assert_eq!(
        (0..4).map(|r| section.get(r)).collect::<Vec<_>>(),
        [0u16, 1, 2, 1]
    );
    assert_eq!(log.section_label(3), "tunnel");
    let course = log.course_deg.as_ref().unwrap();
    assert!(course.get(1).is_nan() && course.get(2).is_nan());
    assert_eq!(course.get(3), 45.0);
}

#[test]
fn infinity_in_an_optional_column_is_refused() {
    let e = read("t_s,mx,my,mz,speed_mps\n0,1,2,3,inf\n", &gauss()).unwrap_err();
    assert!(
        e.to_string().starts_with("log.csv:2: column \"speed_mps\""),
        "{e}"
    );
}

#[test]
fn column_storage_is_sized_to_the_rows() {
    let mut text = String::from("t_s,mx,my,mz\n");
    for i in 0..5000 {
        text.push_str(&format!("{i},0.2,0.01,0.45\n"));
    }
    let log = read_bytes(text.as_bytes(), &gauss()).unwrap();
    assert_eq!(log.len(), 5000);
    // 8 + 12 bytes a row (the field as decimal mantissas); capacity exactly
    // the rows after shrinking.
    assert_eq!(log.heap_bytes(), 5000 * 20);
}

/// The memory budget of `calibrate` on 10,000,000 rows (issue 14: under
/// 600 MB peak) rests on what the log holds a row; a route log as `magswarm
/// simulate route` writes it (50 Hz, a GPS fix with speed and course on
/// every tenth row, an accelerometer, a labelled stretch) holds at most
/// 38 B a row, fixes included (it held 54 B a row plus the fixes).
#[test]
fn a_route_log_holds_at_most_38_bytes_a_row() {
    let mut text = String::from(
        "t_s,mx,my,mz,lat_deg,lon_deg,height_m,ax,ay,az,speed_mps,course_deg,section\n",
    );
    let rows = 20_000;
    for i in 0..rows {
        let t = i as f64 * 0.02;
        let a = t * 0.1;
        let gps = if i % 10 == 0 {
            format!(
                "{:.8},{:.8},{:.3}",
                45.5 + t * 1e-5,
                -73.57 + t * 1e-5,
                50.0 + a.sin()
            )
        } else {
            ",,".to_string()
        };
        let motion = if i % 10 == 0 {
            format!("{:.3},{:.3}", 15.0 + a.sin(), (a.to_degrees()) % 360.0)
        } else {
            ",".to_string()
        };
        let section = if (5000..6000).contains(&i) { "1" } else { "" };
        text.push_str(&format!(
            "{t:.2},{:.7},{:.7},{:.7},{gps},{:.5},{:.5},{:.5},{motion},{section}\n",
            0.18 * a.cos() + 0.03,
            0.18 * a.sin() - 0.01,
            0.52 + 0.001 * a.sin(),
            0.1 * a.sin(),
            -0.1 * a.cos(),
            -9.806,
        ));
    }
    let log = read_bytes(text.as_bytes(), &gauss()).unwrap();
    assert_eq!((log.len(), log.fixes.len()), (rows, rows / 10));
    let per_row = log.heap_bytes() as f64 / rows as f64;
    // t_s 8, field 12, accelerometer 12, speed and course 1.6, fixes 4.
    assert!(per_row <= 38.0, "{per_row} B a row");
    assert_eq!(log.mag.bytes_per_row(), 12);
}

/// A FIFO given as the input (as `--input <(zcat log.csv.gz)` gives one) is
/// read once, from its first byte, and spooled: the format check does not
/// eat its header, and the calibrated writer's second pass reads it again.
#[test]
fn a_fifo_is_read_whole_once_and_twice_from_its_spool() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("log.csv");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("skipped: mkfifo is not available here");
        return;
    }
    let text = "t_s,mx,my,mz\n0,0.1,0.2,0.3\n0.5,0.1,0.2,0.4\n1,0.2,0.2,0.4\n";
    let writer = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::write(fifo, text).unwrap())
    };
    let input = logio::formats::open_input(&fifo, &Default::default()).unwrap();
    assert_eq!(input.format, logio::formats::SourceFormat::Csv);
    let log = logio::SensorLog::from_source(input.source, &gauss()).unwrap();
    writer.join().unwrap();
    assert_eq!(log.len(), 3);
    assert_eq!(log.source.name(), fifo.display().to_string());
    let out = dir.path().join("out.csv");
    let mut w = logio::CalibratedWriter::create(&log.source, &out, &["e"]).unwrap();
    for row in 0..log.len() {
        w.write_row(row, &[row as f64]).unwrap();
    }
    assert_eq!(w.finish().unwrap(), 3);
    let written = std::fs::read_to_string(&out).unwrap();
    assert_eq!(
        written,
        "t_s,mx,my,mz,e\n0,0.1,0.2,0.3,0\n0.5,0.1,0.2,0.4,1\n1,0.2,0.2,0.4,2\n"
    );
}
