//! The engine's embedder example gives the CLI's calibrated field to the bit.

mod common;
#[path = "../../engine/examples/embed.rs"]
mod embed;
use common::{calibrate, simulate};

#[test]
fn the_embedder_example_equals_magswarm_calibrate_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let (log, out) = (dir.path().join("route.csv"), dir.path().join("cal.csv"));
    simulate("route", 2, &log, &[]);
    calibrate(&log, &out, &["--seed", "2"]);

    // The log's columns as arrays, parsed as the reader parses them.
    let mut r = csv::Reader::from_path(&log).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
    let col = |name: &str| -> Vec<f64> {
        let i = header.iter().position(|h| h == name).unwrap();
        rows.iter()
            .map(|row| row[i].parse().unwrap_or(f64::NAN))
            .collect()
    };
    let xyz = |names: [&str; 3]| -> Vec<[f64; 3]> {
        let [x, y, z] = names.map(col);
        (0..x.len()).map(|k| [x[k], y[k], z[k]]).collect()
    };
    let t_s = col("t_s");
    let utc0 = geomag::parse_rfc3339_unix_seconds(
        &rows[0][header.iter().position(|h| h == "utc").unwrap()],
    )
    .unwrap();
    let arrays = embed::Arrays {
        start_unix_s: utc0 - t_s[0],
        t_s,
        mag_gauss: xyz(["mx", "my", "mz"]),
        lat_deg: col("lat_deg"),
        lon_deg: col("lon_deg"),
        height_m: col("height_m"),
        accel_mps2: xyz(["ax", "ay", "az"]),
        speed_mps: col("speed_mps"),
        course_deg: col("course_deg"),
    };
    let got = embed::calibrate_then_apply(&arrays, 2).unwrap();

    let mut r = csv::Reader::from_path(&out).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let at = |name: &str| header.iter().position(|h| h == name).unwrap();
    let cols = ["mx_cal", "my_cal", "mz_cal", "F_ref", "err"].map(at);
    let mut n = 0;
    for (k, rec) in r.records().enumerate() {
        let rec = rec.unwrap();
        let row = &got[k];
        let mine = [
            row.m_cal[0],
            row.m_cal[1],
            row.m_cal[2],
            row.reference.f,
            row.err,
        ];
        for (c, v) in cols.iter().zip(mine) {
            // The CSV writes the shortest text that reads back to the same f64.
            assert_eq!(
                rec[*c].parse::<f64>().unwrap().to_bits(),
                v.to_bits(),
                "row {k}, {}",
                header[*c]
            );
        }
        n += 1;
    }
    assert_eq!(n, got.len());
}
