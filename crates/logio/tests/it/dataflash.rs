//! ArduPilot DataFlash: a simulated drive (crates/sim) written by a small
//! DataFlash writer in the three MAG schemas (`TimeMS` with `MAG2`, `TimeUS`
//! with `MAG2`/`MAG3`, `TimeUS` with the instance field `I`), each compass
//! with its own offsets, scale and DIA/ODI matrix in PARM and a motor
//! compensation in its records; read back value for value, the raw field
//! recovered, damaged and cut files.

use std::sync::OnceLock;

use logio::formats::dataflash::{gps_to_unix_us, read_dataflash_from};
use logio::formats::{read_source, MagField, SourceError, SourceFormat, SourceLog, SourceOptions};

use crate::writers::dataflash::{cal, motor, raw_mg, t_us, write_log, Schema, Writer, V};

fn sim_route() -> &'static sim::Simulation {
    static SIM: OnceLock<sim::Simulation> = OnceLock::new();
    SIM.get_or_init(|| {
        let mut s = sim::route(7).unwrap();
        // Three minutes are plenty for a reader.
        s.rows.truncate(9_000);
        s
    })
}

fn opts(instance: u8, raw: bool) -> SourceOptions {
    SourceOptions {
        mag_instance: instance,
        raw_field: raw,
        ..SourceOptions::default()
    }
}

fn read(bytes: &[u8], o: &SourceOptions) -> Result<SourceLog, SourceError> {
    read_dataflash_from("sim.bin", bytes, o)
}

/// The logged MagX..Z of compass `k`, mG, as the writer stored them.
fn logged(sim: &sim::Simulation, i: usize, k: u8, schema: Schema) -> [f64; 3] {
    let c = cal(k);
    let m = c.corrected(raw_mg(sim, i, k), motor(i, k).map(|x| x as f64));
    if schema == Schema::InstanceF64 {
        m
    } else {
        m.map(f64::round)
    }
}

const SCHEMAS: [Schema; 4] = [
    Schema::TimeMs,
    Schema::TimeUs,
    Schema::Instance,
    Schema::InstanceF64,
];

#[test]
fn each_schema_reads_back_value_for_value() {
    let sim = sim_route();
    for schema in SCHEMAS {
        let w = write_log(sim, schema);
        for k in 0..schema.instances() {
            let log = read(&w.out, &opts(k, false)).unwrap();
            assert_eq!(log.format, SourceFormat::DataFlash);
            assert_eq!(log.mag.field, MagField::Corrected);
            assert_eq!(log.mag.samples.len(), sim.rows.len(), "{schema:?} {k}");
            assert_eq!(log.counts.damaged_records, 0);
            assert!(!log.counts.truncated);
            let rows = log.to_rows();
            assert_eq!(rows.rows.len(), sim.rows.len());
            for (i, row) in rows.rows.iter().enumerate() {
                let want = logged(sim, i, k, schema).map(|x| x * 0.1);
                for (got, want) in row.mag_ut.iter().zip(want) {
                    assert!(
                        (got - want).abs() < 1e-6,
                        "{schema:?} instance {k} row {i}: {got} vs {want}"
                    );
                }
                // t_s: the log's time from the first sample.
                let dt = (t_us(sim, i) - t_us(sim, 0)) as f64 * 1e-6;
                assert!(
                    (row.t_s - dt).abs() < 10e-6,
                    "{schema:?} row {i}: {} vs {dt}",
                    row.t_s
                );
                let acc = row.accel.unwrap();
                for (got, want) in acc.iter().zip(sim.rows[i].accel_mps2) {
                    assert!((got - f64::from(want as f32)).abs() < 1e-12);
                }
            }
            // Every fix on the row of its own record, position as logged.
            let fixes: Vec<(usize, &sim::Fix)> = sim
                .rows
                .iter()
                .enumerate()
                .filter_map(|(i, r)| r.fix.as_ref().map(|f| (i, f)))
                .collect();
            assert_eq!(rows.counts.fixes_placed as usize, fixes.len());
            for (i, f) in fixes {
                let got = rows.rows[i].fix.unwrap();
                assert!((got.lat_deg - f.position.lat_deg).abs() < 0.6e-7);
                assert!((got.lon_deg - f.position.lon_deg).abs() < 0.6e-7);
                // TimeMS and TimeUS-without-Und logs hold MSL only (here the
                // simulated height was written as Alt).
                assert!((got.height_m.unwrap() - f.position.height_m).abs() < 0.0051);
                assert!((got.speed_mps.unwrap() - f.speed_mps).abs() < 0.006);
                assert_eq!(got.utc_us, Some(sim.rows[i].unix_ms * 1000));
            }
            // UTC of the first row from the fixes.
            assert_eq!(rows.utc0_us, Some(sim.rows[0].unix_ms * 1000));
            let ms = schema == Schema::TimeMs;
            assert!(log
                .notes
                .iter()
                .any(|n| n.contains(if ms { "TimeMS" } else { "TimeUS" })));
            let und = matches!(schema, Schema::Instance | Schema::InstanceF64);
            assert!(
                log.notes.iter().any(|n| n.contains(if und {
                    "Alt - GPA.Und"
                } else {
                    "mean sea level"
                })),
                "{:?}",
                log.notes
            );
        }
    }
}

#[test]
fn raw_field_undoes_the_logged_calibration() {
    let sim = sim_route();
    for schema in SCHEMAS {
        let w = write_log(sim, schema);
        for k in 0..schema.instances() {
            let log = read(&w.out, &opts(k, true)).unwrap();
            assert_eq!(log.mag.field, MagField::Raw, "{:?}", log.notes);
            // Doubles: exact to 1e-6 uT. Whole milligauss: within the
            // rounding carried through M^-1 / scale.
            let tol_ut = if schema == Schema::InstanceF64 {
                1e-6
            } else {
                0.05 * cal(k).gain() + 1e-9
            };
            let mut worst = 0.0f64;
            for (i, s) in log.mag.samples.iter().enumerate() {
                let want = raw_mg(sim, i, k);
                for (got, want) in s.v.iter().zip(want) {
                    worst = worst.max((got * 0.1 - want * 0.1).abs());
                }
            }
            assert!(
                worst < tol_ut,
                "{schema:?} instance {k}: worst {worst} uT, tolerance {tol_ut}"
            );
        }
    }
}

#[test]
fn read_source_recognises_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("00000001.BIN");
    std::fs::write(&path, write_log(sim_route(), Schema::Instance).out).unwrap();
    let log = read_source(&path, &opts(2, false)).unwrap();
    assert_eq!(log.mag.instance, 2);
    assert_eq!(
        log.counts.other_instance_samples as usize,
        2 * sim_route().rows.len()
    );
    assert!(log.params.contains_key("COMPASS_OFS3_X"));
}

#[test]
fn damaged_records_are_skipped_and_counted() {
    let sim = sim_route();
    let w = write_log(sim, Schema::Instance);
    let mags = w.offsets("MAG");
    let mut bytes = w.out.clone();
    // Instance 0's records are every third MAG record.
    let (a, b) = (mags[3 * 1000], mags[3 * 5000]);
    bytes[a] = 0x00; // a bad head
    bytes[b + 2] = 250; // a type without FMT
    let log = read(&bytes, &opts(0, false)).unwrap();
    assert_eq!(log.counts.damaged_records, 2);
    assert!(!log.counts.truncated);
    assert_eq!(log.mag.samples.len(), sim.rows.len() - 2);
    assert!(log.notes.iter().any(|n| n.contains("2 damaged records")));
    // The others are untouched.
    let t0 = t_us(sim, 0);
    let mut i = 0;
    for s in &log.mag.samples {
        while t_us(sim, i) != s.t {
            i += 1;
        }
        assert_eq!(s.v, logged(sim, i, 0, Schema::Instance));
        assert!(i != 1000 && i != 5000);
    }
    assert!(log.mag.samples[0].t == t0);
    // A stretch of noise in the middle: one damaged stretch.
    let mut noisy = w.out.clone();
    let at = mags[3 * 2000] + 5;
    for (j, x) in noisy[at..at + 700].iter_mut().enumerate() {
        *x = (j * 37 % 251) as u8;
    }
    let log = read(&noisy, &opts(0, false)).unwrap();
    assert!(log.counts.damaged_records >= 1);
    assert!(log.mag.samples.len() >= sim.rows.len() - 10);
}

#[test]
fn a_cut_log_is_read_to_its_last_complete_record() {
    let sim = sim_route();
    let w = write_log(sim, Schema::TimeUs);
    let mags = w.offsets("MAG");
    // Cut inside instance 0's record (named MAG) of row 4000.
    let cut = mags[4000] + 7;
    let log = read(&w.out[..cut], &opts(0, false)).unwrap();
    assert!(log.counts.truncated);
    assert_eq!(log.mag.samples.len(), 4000);
    assert!(log
        .notes
        .iter()
        .any(|n| n.starts_with("warning: the log is cut short")));
}

#[test]
fn bad_files_name_what_is_missing() {
    let sim = sim_route();
    let w = write_log(sim, Schema::TimeMs);
    // Cut inside the FMT records.
    let e = read(&w.out[..200], &opts(0, false)).unwrap_err();
    assert!(matches!(e, SourceError::CutHeader { .. }), "{e}");
    assert!(e.to_string().contains("FMT"), "{e}");
    // Not a DataFlash log.
    let e = read(b"\xA3\x95\x81 nope", &opts(0, false)).unwrap_err();
    assert!(matches!(e, SourceError::WrongMagic { .. }), "{e}");
    let e = read(b"", &opts(0, false)).unwrap_err();
    assert!(e.to_string().contains("empty"), "{e}");
    // An instance the log does not have.
    let e = read(&w.out, &opts(2, false)).unwrap_err();
    assert!(matches!(e, SourceError::NoMagnetometer { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("MAG2 (instance 1") && msg.contains("--mag-instance"),
        "{msg}"
    );
    // No MAG at all.
    let mut w = Writer::new();
    w.define("PARM", "QNf", "TimeUS,Name,Value");
    w.put(
        "PARM",
        &[
            ("TimeUS", V::I(1)),
            ("Name", V::S("COMPASS_OFS_X")),
            ("Value", V::F(1.0)),
        ],
    );
    let e = read(&w.out, &opts(0, false)).unwrap_err();
    assert!(e.to_string().contains("no FMT definition of MAG"), "{e}");
}

#[test]
fn raw_field_needs_the_compass_parameters() {
    let sim = sim_route();
    let w = write_log(sim, Schema::Instance);
    // Drop every PARM record.
    let mut bytes = Vec::new();
    let mut ends: Vec<usize> = w.records.iter().map(|(o, _)| *o).skip(1).collect();
    ends.push(w.out.len());
    for ((o, n), end) in w.records.iter().zip(ends) {
        if n != "PARM" {
            bytes.extend_from_slice(&w.out[*o..end]);
        }
    }
    let log = read(&bytes, &opts(0, true)).unwrap();
    assert_eq!(log.mag.field, MagField::Corrected);
    assert!(
        log.notes.iter().any(|n| n.contains("no COMPASS_OFS_X/Y/Z")),
        "{:?}",
        log.notes
    );
}

#[test]
fn leap_seconds_follow_the_table() {
    // 2015-05-25T14:00:00Z, GPS - UTC = 16 s; 2025-01-01, 18 s.
    let gps = |unix_s: i64, leap: i64| {
        let g = unix_s + leap - 315_964_800;
        gps_to_unix_us(g / 604_800, g % 604_800 * 1000)
    };
    assert_eq!(gps(1_432_562_400, 16), 1_432_562_400_000_000);
    assert_eq!(gps(1_735_689_600, 18), 1_735_689_600_000_000);
}

/// A small log of each schema, for the arbitrary-damage property.
fn small_logs() -> &'static [Vec<u8>] {
    static LOGS: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    LOGS.get_or_init(|| {
        let mut sim = sim_route().clone();
        sim.rows.truncate(120);
        SCHEMAS.iter().map(|&s| write_log(&sim, s).out).collect()
    })
}

proptest::proptest! {
    /// Arbitrary damage (bytes overwritten, the file cut anywhere): a log
    /// or an error, never a panic; what is read is never more than what was
    /// written, and a cut alone keeps a prefix of the samples.
    #[test]
    fn arbitrary_damage_never_panics(
        schema in 0usize..4,
        hits in proptest::collection::vec((0usize..1 << 20, proptest::num::u8::ANY), 0..12),
        cut in 0usize..1 << 20,
        raw in proptest::bool::ANY,
    ) {
        let clean = &small_logs()[schema];
        let whole = read(clean, &opts(0, raw)).unwrap();
        let mut bytes = clean.clone();
        for (at, b) in &hits {
            let n = bytes.len();
            bytes[at % n] = *b;
        }
        let cut = cut % (bytes.len() + 1);
        if let Ok(log) = read(&bytes[..cut], &opts(0, raw)) {
            let rows = log.to_rows();
            proptest::prop_assert!(rows.rows.len() <= whole.mag.samples.len() + 3 * hits.len());
            if hits.is_empty() {
                proptest::prop_assert!(whole.mag.samples.starts_with(&log.mag.samples));
            }
        }
    }
}
