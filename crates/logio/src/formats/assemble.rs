//! From a [`SourceLog`] to the rows of the sensor-log CSV: one row per
//! magnetometer sample, the accelerometer nearest in time on every row, each
//! GPS fix on the row nearest to it.

use std::io::Write;

use super::{ClockEpoch, GpsFix, ImuSeries, SourceLog, TimedVec3};
use crate::MagUnit;

/// The farthest, in seconds, that an accelerometer or gyro sample or a GPS
/// fix may be from a magnetometer row and still be put on it. Farther ones
/// (a gap in one sensor's stream) leave the cells empty and are counted.
pub const NEAREST_LIMIT_S: f64 = 1.0;

/// One row of the sensor-log CSV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorRow {
    /// Seconds since the first magnetometer sample.
    pub t_s: f64,
    /// UTC, microseconds since the Unix epoch, where the log gives it.
    pub utc_us: Option<i64>,
    /// The magnetometer, microtesla.
    pub mag_ut: [f64; 3],
    /// The accelerometer nearest in time, m/s^2.
    pub accel: Option<[f64; 3]>,
    /// The gyro nearest in time, rad/s.
    pub gyro: Option<[f64; 3]>,
    /// The GPS fix nearest to this row, if this row is the nearest to it.
    pub fix: Option<GpsFix>,
}

/// What [`SourceLog::to_rows`] did, for stderr.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RowCounts {
    /// Magnetometer samples read.
    pub mag_samples: u64,
    /// Samples with the same time as the one before, not written (the CSV's
    /// time must strictly increase).
    pub repeated_time: u64,
    /// The samples were not in time order in the file (they were sorted).
    pub reordered: bool,
    /// GPS fixes in the log.
    pub fixes: u64,
    /// Fixes written on a row.
    pub fixes_placed: u64,
    /// Fixes whose nearest row took another fix nearer to it in time.
    pub fixes_shadowed: u64,
    /// Fixes more than [`NEAREST_LIMIT_S`] from every row.
    pub fixes_far: u64,
    /// Rows with no accelerometer sample within [`NEAREST_LIMIT_S`] (only
    /// counted when the log has an accelerometer).
    pub accel_far_rows: u64,
    /// Rows with no gyro sample within [`NEAREST_LIMIT_S`].
    pub gyro_far_rows: u64,
}

/// The rows and what went into them.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorRows {
    /// One per magnetometer sample kept, in time order.
    pub rows: Vec<SensorRow>,
    /// Counts for stderr.
    pub counts: RowCounts,
    /// UTC of the first row, microseconds since the Unix epoch.
    pub utc0_us: Option<i64>,
    /// Seconds from the first row to the last.
    pub span_s: f64,
    /// Whether the log has an accelerometer.
    pub has_accel: bool,
    /// Whether the log has a gyro.
    pub has_gyro: bool,
    /// Whether every placed fix has an ellipsoidal height.
    pub has_height: bool,
    /// Whether any placed fix has a speed.
    pub has_speed: bool,
    /// Whether any placed fix has a course.
    pub has_course: bool,
}

impl SourceLog {
    /// The sensor-log rows: one per magnetometer sample, in time order,
    /// `t_s` from 0 at the first; UTC from the log's clock or, for a clock
    /// counted from boot, from the median offset of the fixes' UTC to their
    /// log time; the accelerometer and gyro nearest in time on every row; each
    /// fix on the row nearest to it, the nearest fix winning where several
    /// fall nearest to one row (the others counted).
    ///
    /// ```
    /// use logio::formats::*;
    /// let log = SourceLog {
    ///     file: "mem".into(),
    ///     format: SourceFormat::Ulog,
    ///     clock: SourceClock::BOOT_US,
    ///     mag: MagSeries {
    ///         topic: "sensor_mag".into(), instance: 0, frame: MagFrame::Sensor,
    ///         field: MagField::Raw, unit: logio::MagUnit::Gauss,
    ///         samples: vec![TimedVec3 { t: 2_000_000, v: [0.2, 0.0, 0.4] },
    ///                       TimedVec3 { t: 1_000_000, v: [0.1, 0.0, 0.4] }],
    ///     sensor_to_body: None,
    ///     },
    ///     accel: None, gyro: None,
    ///     fixes: vec![GpsFix { t: 1_900_000, lat_deg: 45.0, lon_deg: -73.0, height_m: Some(30.0),
    ///                          speed_mps: None, course_deg: None, utc_us: Some(1_432_562_400_000_000) }],
    ///     params: Default::default(), notes: vec![], counts: Default::default(),
    /// };
    /// let rows = log.to_rows();
    /// assert_eq!(rows.rows.len(), 2);
    /// assert_eq!(rows.rows[1].t_s, 1.0);
    /// assert_eq!(rows.rows[0].mag_ut, [10.0, 0.0, 40.0]);
    /// assert!(rows.rows[1].fix.is_some() && rows.rows[0].fix.is_none());
    /// assert_eq!(rows.utc0_us, Some(1_432_562_399_100_000));
    /// ```
    pub fn to_rows(&self) -> SensorRows {
        let mut counts = RowCounts {
            mag_samples: self.mag.samples.len() as u64,
            fixes: self.fixes.len() as u64,
            ..RowCounts::default()
        };
        let mut mag = self.mag.samples.clone();
        if !mag.windows(2).all(|w| w[0].t <= w[1].t) {
            counts.reordered = true;
            mag.sort_by_key(|s| s.t);
        }
        let before = mag.len();
        mag.dedup_by_key(|s| s.t);
        counts.repeated_time = (before - mag.len()) as u64;

        let clock = self.clock;
        let limit = (NEAREST_LIMIT_S * clock.ticks_per_s as f64) as i64;
        let to_ut = self.mag.unit.nt_per_unit() / MagUnit::MicroTesla.nt_per_unit();
        let offset_us = utc_offset_us(self);
        let t0 = mag.first().map_or(0, |s| s.t);

        let accel = self.accel.as_ref().map(sorted);
        let gyro = self.gyro.as_ref().map(sorted);
        let mut accel_at = accel.as_deref().map(Nearest::new);
        let mut gyro_at = gyro.as_deref().map(Nearest::new);

        let mut rows: Vec<SensorRow> = mag
            .iter()
            .map(|s| {
                let near = |n: &mut Option<Nearest>, far: &mut u64| {
                    let n = n.as_mut()?;
                    let v = n.at(s.t, limit);
                    if v.is_none() {
                        *far += 1;
                    }
                    v
                };
                SensorRow {
                    t_s: clock.seconds_between(t0, s.t),
                    utc_us: offset_us.and_then(|o| clock.to_us(s.t).checked_add(o)),
                    mag_ut: s.v.map(|x| x * to_ut),
                    accel: near(&mut accel_at, &mut counts.accel_far_rows),
                    gyro: near(&mut gyro_at, &mut counts.gyro_far_rows),
                    fix: None,
                }
            })
            .collect();

        // Each fix to its nearest row; the nearest fix keeps the row.
        let mut best: Vec<Option<(i64, usize)>> = vec![None; rows.len()];
        for (k, fix) in self.fixes.iter().enumerate() {
            let Some(row) = nearest_index(&mag, fix.t) else {
                counts.fixes_far += 1;
                continue;
            };
            let d = (mag[row].t - fix.t).abs();
            if d > limit {
                counts.fixes_far += 1;
                continue;
            }
            match best[row] {
                Some((bd, _)) if bd <= d => counts.fixes_shadowed += 1,
                Some(_) => {
                    counts.fixes_shadowed += 1;
                    best[row] = Some((d, k));
                }
                None => best[row] = Some((d, k)),
            }
        }
        for (row, b) in rows.iter_mut().zip(&best) {
            if let Some((_, k)) = b {
                row.fix = Some(self.fixes[*k]);
                counts.fixes_placed += 1;
            }
        }

        let placed = || rows.iter().filter_map(|r| r.fix);
        let has_height = placed().all(|f| f.height_m.is_some());
        let has_speed = placed().any(|f| f.speed_mps.is_some());
        let has_course = placed().any(|f| f.course_deg.is_some());
        let span_s = rows.last().map_or(0.0, |r| r.t_s);
        SensorRows {
            utc0_us: rows.first().and_then(|r| r.utc_us),
            span_s,
            has_accel: accel.is_some(),
            has_gyro: gyro.is_some(),
            has_height,
            has_speed,
            has_course,
            counts,
            rows,
        }
    }
}

/// The UTC a GPS fix can carry, microseconds since the Unix epoch: from the
/// GPS epoch (1980-01-06) to 2100. Anything else is a damaged or unset field.
const GPS_UTC_US: std::ops::Range<i64> = 315_964_800_000_000..4_102_444_800_000_000;

/// Microseconds to add to the log's clock (in us) to get UTC: 0 for a Unix
/// clock, else the median over the fixes that carry a UTC in [`GPS_UTC_US`].
fn utc_offset_us(log: &SourceLog) -> Option<i64> {
    if log.clock.epoch == ClockEpoch::Unix {
        return Some(0);
    }
    let mut offsets: Vec<i64> = log
        .fixes
        .iter()
        .filter_map(|f| {
            let utc = f.utc_us.filter(|u| GPS_UTC_US.contains(u))?;
            utc.checked_sub(log.clock.to_us(f.t))
        })
        .collect();
    if offsets.is_empty() {
        return None;
    }
    let mid = offsets.len() / 2;
    Some(*offsets.select_nth_unstable(mid).1)
}

fn sorted(series: &ImuSeries) -> Vec<TimedVec3> {
    let mut s = series.samples.clone();
    if !s.windows(2).all(|w| w[0].t <= w[1].t) {
        s.sort_by_key(|x| x.t);
    }
    s
}

/// The index of the sample nearest in time to `t` (the earlier on a tie).
fn nearest_index(samples: &[TimedVec3], t: i64) -> Option<usize> {
    if samples.is_empty() {
        return None;
    }
    let after = samples.partition_point(|s| s.t < t);
    if after == 0 {
        return Some(0);
    }
    if after == samples.len() {
        return Some(after - 1);
    }
    let (a, b) = (&samples[after - 1], &samples[after]);
    Some(if t - a.t <= b.t - t { after - 1 } else { after })
}

/// A cursor for nearest-in-time look-ups at increasing times.
struct Nearest<'a> {
    samples: &'a [TimedVec3],
    i: usize,
}

impl<'a> Nearest<'a> {
    fn new(samples: &'a [TimedVec3]) -> Nearest<'a> {
        Nearest { samples, i: 0 }
    }

    /// The sample nearest to `t` if within `limit` ticks; `t` must not
    /// decrease between calls.
    fn at(&mut self, t: i64, limit: i64) -> Option<[f64; 3]> {
        let s = self.samples;
        while self.i + 1 < s.len() && s[self.i + 1].t <= t {
            self.i += 1;
        }
        let mut k = self.i;
        let here = s.get(k)?;
        if here.t < t && k + 1 < s.len() && s[k + 1].t - t < t - here.t {
            k += 1;
        }
        ((s[k].t - t).abs() <= limit).then_some(s[k].v)
    }
}

/// Write the rows as the sensor-log CSV: `t_s`, `utc` where known,
/// `mx_uT, my_uT, mz_uT`, the GPS columns where the log has fixes
/// (`height_m` only if every placed fix has one; `speed_mps`,
/// `course_deg` where any has one), `ax, ay, az` and `gx, gy, gz` where the
/// log has them. Numbers are written in full (shortest round-trip form).
///
/// ```
/// use logio::formats::{write_rows_csv, SensorRow, SensorRows};
/// let rows = SensorRows {
///     rows: vec![SensorRow { t_s: 0.0, utc_us: None, mag_ut: [1.0, 2.0, 3.5], accel: None, gyro: None, fix: None }],
///     counts: Default::default(), utc0_us: None, span_s: 0.0,
///     has_accel: false, has_gyro: false, has_height: true, has_speed: false, has_course: false,
/// };
/// let mut out = Vec::new();
/// write_rows_csv(&rows, false, &mut out).unwrap();
/// assert_eq!(String::from_utf8(out).unwrap(), "t_s,mx_uT,my_uT,mz_uT\n0,1,2,3.5\n");
/// ```
pub fn write_rows_csv<W: Write>(rows: &SensorRows, gps: bool, out: &mut W) -> std::io::Result<()> {
    let utc = rows.utc0_us.is_some();
    let mut header = String::from("t_s");
    if utc {
        header.push_str(",utc");
    }
    header.push_str(",mx_uT,my_uT,mz_uT");
    if gps {
        header.push_str(",lat_deg,lon_deg");
        if rows.has_height {
            header.push_str(",height_m");
        }
        if rows.has_speed {
            header.push_str(",speed_mps");
        }
        if rows.has_course {
            header.push_str(",course_deg");
        }
    }
    if rows.has_accel {
        header.push_str(",ax,ay,az");
    }
    if rows.has_gyro {
        header.push_str(",gx,gy,gz");
    }
    writeln!(out, "{header}")?;

    let mut line = String::with_capacity(256);
    for r in &rows.rows {
        use std::fmt::Write as _;
        line.clear();
        let _ = write!(line, "{}", r.t_s);
        if utc {
            line.push(',');
            if let Some(u) = r.utc_us {
                line.push_str(&rfc3339_us(u));
            }
        }
        for v in r.mag_ut {
            let _ = write!(line, ",{v}");
        }
        if gps {
            let f = r.fix;
            let cell = |line: &mut String, v: Option<f64>| {
                line.push(',');
                if let Some(v) = v {
                    let _ = write!(line, "{v}");
                }
            };
            cell(&mut line, f.map(|f| f.lat_deg));
            cell(&mut line, f.map(|f| f.lon_deg));
            if rows.has_height {
                cell(&mut line, f.and_then(|f| f.height_m));
            }
            if rows.has_speed {
                cell(&mut line, f.and_then(|f| f.speed_mps));
            }
            if rows.has_course {
                cell(&mut line, f.and_then(|f| f.course_deg));
            }
        }
        for (has, v) in [(rows.has_accel, r.accel), (rows.has_gyro, r.gyro)] {
            if has {
                match v {
                    Some(v) => {
                        let _ = write!(line, ",{},{},{}", v[0], v[1], v[2]);
                    }
                    None => line.push_str(",,,"),
                }
            }
        }
        line.push('\n');
        out.write_all(line.as_bytes())?;
    }
    Ok(())
}

/// `YYYY-MM-DDTHH:MM:SS.uuuuuuZ`.
fn rfc3339_us(unix_us: i64) -> String {
    let days = unix_us.div_euclid(86_400_000_000);
    let us_of_day = unix_us.rem_euclid(86_400_000_000);
    let (y, mo, d) = geomag::civil_from_days(days);
    let (h, rest) = (us_of_day / 3_600_000_000, us_of_day % 3_600_000_000);
    let (mi, rest) = (rest / 60_000_000, rest % 60_000_000);
    let (s, us) = (rest / 1_000_000, rest % 1_000_000);
    format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{us:06}Z")
}

#[cfg(test)]
mod tests {
    use super::super::*;
    use super::*;

    fn v(t: i64, x: f64) -> TimedVec3 {
        TimedVec3 {
            t,
            v: [x, 0.0, 0.0],
        }
    }

    fn fix(t: i64, lat: f64) -> GpsFix {
        GpsFix {
            t,
            lat_deg: lat,
            lon_deg: 10.0,
            height_m: Some(5.0),
            speed_mps: Some(1.0),
            course_deg: None,
            utc_us: None,
        }
    }

    fn log(mag: Vec<TimedVec3>, accel: Vec<TimedVec3>, fixes: Vec<GpsFix>) -> SourceLog {
        SourceLog {
            file: "t".into(),
            format: SourceFormat::Ulog,
            clock: SourceClock::BOOT_US,
            mag: MagSeries {
                topic: "m".into(),
                instance: 0,
                frame: MagFrame::Body,
                field: MagField::Raw,
                unit: MagUnit::MicroTesla,
                samples: mag,
                sensor_to_body: None,
            },
            accel: Some(ImuSeries {
                topic: "a".into(),
                frame: MagFrame::Body,
                samples: accel,
            }),
            gyro: None,
            fixes,
            params: Default::default(),
            notes: vec![],
            counts: Default::default(),
        }
    }

    #[test]
    fn accel_nearest_in_time_on_every_row() {
        let mag = (0..10).map(|i| v(i * 100_000, i as f64)).collect();
        // Accelerometer at 30 ms, 130 ms, ...: nearest to each row is its own.
        let accel = (0..10).map(|i| v(i * 100_000 + 30_000, i as f64)).collect();
        let rows = log(mag, accel, vec![]).to_rows();
        for (i, r) in rows.rows.iter().enumerate() {
            assert_eq!(r.accel.unwrap()[0], i as f64);
        }
        // Accelerometer at 70 ms, ...: the row at i takes sample i-1.
        let mag = (0..10).map(|i| v(i * 100_000, i as f64)).collect();
        let accel = (0..10).map(|i| v(i * 100_000 + 70_000, i as f64)).collect();
        let rows = log(mag, accel, vec![]).to_rows();
        assert_eq!(rows.rows[0].accel.unwrap()[0], 0.0);
        for (i, r) in rows.rows.iter().enumerate().skip(1) {
            assert_eq!(r.accel.unwrap()[0], (i - 1) as f64);
        }
    }

    #[test]
    fn nearest_cursor_matches_binary_search() {
        let samples: Vec<_> = [3, 7, 7, 20, 21, 40]
            .iter()
            .map(|&t| v(t, t as f64))
            .collect();
        let mut cursor = Nearest::new(&samples);
        for t in 0..50 {
            let want = samples[nearest_index(&samples, t).unwrap()].t;
            let got = cursor.at(t, 1000).unwrap()[0] as i64;
            assert_eq!((got - t).abs(), (want - t).abs(), "t = {t}");
        }
    }

    #[test]
    fn several_fixes_nearest_one_row_keep_the_nearest() {
        let mag = vec![v(0, 0.0), v(1_000_000, 1.0)];
        let fixes = vec![
            fix(100_000, 1.0),
            fix(50_000, 2.0),
            fix(200_000, 3.0),
            fix(5_000_000, 4.0),
        ];
        let rows = log(mag, vec![], fixes).to_rows();
        assert_eq!(rows.rows[0].fix.unwrap().lat_deg, 2.0);
        assert!(rows.rows[1].fix.is_none());
        assert_eq!(rows.counts.fixes_placed, 1);
        assert_eq!(rows.counts.fixes_shadowed, 2);
        assert_eq!(rows.counts.fixes_far, 1);
        assert_eq!(rows.counts.accel_far_rows, 2);
    }

    #[test]
    fn unsorted_and_repeated_samples_are_sorted_and_counted() {
        let mag = vec![v(300, 3.0), v(100, 1.0), v(200, 2.0), v(200, 2.5)];
        let rows = log(mag, vec![], vec![]).to_rows();
        assert!(rows.counts.reordered);
        assert_eq!(rows.counts.repeated_time, 1);
        let t: Vec<f64> = rows.rows.iter().map(|r| r.t_s).collect();
        assert_eq!(t, vec![0.0, 0.0001, 0.0002]);
    }

    #[test]
    fn csv_is_read_back_by_the_sensor_log_reader() {
        let mag = (0..5).map(|i| v(i * 200_000, 20.0 + i as f64)).collect();
        let accel = (0..5).map(|i| v(i * 200_000, 9.8)).collect();
        let mut f = fix(400_000, 45.5);
        f.utc_us = Some(1_432_562_400_000_000);
        let rows = log(mag, accel, vec![f]).to_rows();
        let mut out = Vec::new();
        write_rows_csv(&rows, true, &mut out).unwrap();
        let text = String::from_utf8(out.clone()).unwrap();
        assert!(text.starts_with(
            "t_s,utc,mx_uT,my_uT,mz_uT,lat_deg,lon_deg,height_m,speed_mps,ax,ay,az\n"
        ));
        assert!(text.contains("2015-05-25T13:59:59.600000Z"), "{text}");
        let source = crate::SensorLogSource::from_bytes("mem.csv", out);
        let read = crate::SensorLog::from_source(source, &crate::ReadOptions::default()).unwrap();
        assert_eq!(read.len(), 5);
        assert_eq!(read.unit, MagUnit::MicroTesla);
        assert_eq!(read.fixes.len(), 1);
        assert_eq!(read.fixes[0].row, 2);
    }

    #[test]
    fn rfc3339_microseconds() {
        assert_eq!(
            rfc3339_us(1_432_562_400_000_020),
            "2015-05-25T14:00:00.000020Z"
        );
        assert_eq!(rfc3339_us(-1), "1969-12-31T23:59:59.999999Z");
    }
}
