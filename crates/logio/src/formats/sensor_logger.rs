//! Sensor Logger exports (the phone app): a folder, or a `.zip` of it, with
//! one CSV per sensor. Read with `csv` (columns by name: their order differs
//! between platforms and versions) and `zip` for the zipped export; the
//! member files are found by their base name wherever they sit in the zip.
//!
//! - Magnetometer: `MagnetometerUncalibrated.csv` (raw, preferred), else
//!   `Magnetometer.csv` (the phone's own calibration applied); `x, y, z` in
//!   uT, the phone's device frame.
//! - `time`: nanoseconds since the Unix epoch (UTC), in every file.
//! - `Location.csv`: `latitude`, `longitude`, `altitude`, `speed`, `bearing`;
//!   iOS writes -1 for an invalid speed or bearing, read as absent.
//!   `altitude` is taken as the ellipsoidal height (Android's
//!   `Location.getAltitude()` is above the WGS84 ellipsoid; iOS exports
//!   that carry `altitudeAboveMeanSeaLevel` beside it give the ellipsoidal
//!   one in `altitude`); an iOS export without that column may hold the
//!   height above sea level, and the notes say so.
//! - Accelerometer: `AccelerometerUncalibrated.csv` (gravity included), else
//!   `Accelerometer.csv` (gravity removed) plus `Gravity.csv` at the nearest
//!   time, else `Gravity.csv` alone. Values near 1 in size are in g and are
//!   scaled to m/s^2.
//! - Sign: the sensor-log CSV's accelerometer reads the specific force (up
//!   at rest, like Android's). iOS's Core Motion reports gravity's direction
//!   instead. Where the export has the phone's calibrated `Magnetometer.csv`
//!   and a fix, the sign is checked against the sign of the dip (in the
//!   northern magnetic hemisphere the field points down, so the field and
//!   the specific force point apart) and flipped if it disagrees; else it is
//!   left as logged and the notes say it was not checked.

use std::io::Read;
use std::path::{Path, PathBuf};

use super::{
    GpsFix, ImuSeries, MagField, MagFrame, MagSeries, SourceClock, SourceCounts, SourceError,
    SourceFormat, SourceLog, SourceOptions, TimedVec3, SENSOR_LOGGER_MAG_FILES,
};
use crate::MagUnit;

/// Standard gravity, m/s^2: the unit `g` of an accelerometer in g.
const STANDARD_GRAVITY: f64 = magtypes::STANDARD_GRAVITY_MPS2;
/// |cos| of the angle between field and accelerometer below which the dip
/// check cannot tell the sign (near the magnetic equator, or a poor field).
const DIP_CHECK_MIN_COS: f64 = 0.2;

/// Read a Sensor Logger export (folder or zip).
///
/// ```no_run
/// use logio::formats::{sensor_logger::read_sensor_logger, SourceOptions};
/// let log = read_sensor_logger("export.zip".as_ref(), &SourceOptions::default()).unwrap();
/// println!("{} magnetometer samples", log.mag.samples.len());
/// ```
pub fn read_sensor_logger(path: &Path, options: &SourceOptions) -> Result<SourceLog, SourceError> {
    let mut export = Export::open(path)?;
    let name = export.name.clone();
    let mut notes = Vec::new();

    let mag_file = match &options.mag_topic {
        Some(t) => {
            let f = if t.ends_with(".csv") { t.clone() } else { format!("{t}.csv") };
            if !export.has(&f) {
                return Err(SourceError::NoMagnetometer {
                    file: name,
                    what: format!("no {f} in the export; it has {}", export.listing()),
                });
            }
            f
        }
        None => match SENSOR_LOGGER_MAG_FILES.iter().find(|f| export.has(f)) {
            Some(f) => f.to_string(),
            None => {
                return Err(SourceError::NoMagnetometer {
                    file: name,
                    what: format!(
                        "no MagnetometerUncalibrated.csv or Magnetometer.csv in the export (it has {}); record the magnetometer in Sensor Logger and export again",
                        export.listing()
                    ),
                })
            }
        },
    };
    let field = if mag_file == "MagnetometerUncalibrated.csv" {
        MagField::Raw
    } else {
        MagField::Corrected
    };
    if options.raw_field && field == MagField::Corrected {
        notes.push(format!(
            "--raw-field: the export has no MagnetometerUncalibrated.csv; {mag_file} (the phone's calibrated field) is used"
        ));
    }
    let mag = export.vectors(&mag_file)?.unwrap_or_default();
    if mag.is_empty() {
        return Err(SourceError::NoMagnetometer {
            file: name,
            what: format!("{mag_file} has no rows"),
        });
    }

    let platform = export.platform()?;
    if let Some(p) = &platform {
        notes.push(format!("platform: {p} (Metadata.csv)"));
    }

    let (fixes, without_position, msl) = export.fixes()?;
    if msl {
        notes.push("Location.csv has no altitudeAboveMeanSeaLevel column: on iOS its altitude may be above sea level rather than the ellipsoid".to_string());
    }

    let mut accel = export.accelerometer(&mut notes)?;
    if let Some(a) = &mut accel {
        let calibrated = if field == MagField::Corrected {
            Some(mag.clone())
        } else {
            export.vectors("Magnetometer.csv")?
        };
        check_sign(
            a,
            calibrated.as_deref(),
            &fixes,
            platform.as_deref(),
            &mut notes,
        );
    }
    let gyro = export.vectors("Gyroscope.csv")?.map(|s| ImuSeries {
        topic: "Gyroscope.csv".to_string(),
        frame: MagFrame::Device,
        samples: s,
    });

    Ok(SourceLog {
        file: name,
        format: SourceFormat::SensorLogger,
        clock: SourceClock::UNIX_NS,
        mag: MagSeries {
            topic: mag_file,
            instance: 0,
            frame: MagFrame::Device,
            field,
            unit: MagUnit::MicroTesla,
            samples: mag,
            sensor_to_body: None,
        },
        accel,
        gyro,
        fixes,
        params: Default::default(),
        notes,
        counts: SourceCounts {
            bytes: export.bytes,
            fixes_without_position: without_position,
            ..SourceCounts::default()
        },
    })
}

/// Flip the accelerometer where the dip says it reads gravity's direction.
fn check_sign(
    accel: &mut ImuSeries,
    field: Option<&[TimedVec3]>,
    fixes: &[GpsFix],
    platform: Option<&str>,
    notes: &mut Vec<String>,
) {
    let dip_down = fixes.first().and_then(|f| {
        let unix_s = f.t as f64 * 1e-9;
        let date = geomag::DecimalYear::from_unix_seconds(unix_s).ok()?;
        let at =
            geomag::Geodetic::new(f.lat_deg, f.lon_deg, f.height_m.unwrap_or(0.0) / 1e3).ok()?;
        let b = geomag::Model::igrf14().field_ned(&at, date).ok()?;
        Some(b.b_ned_nt[2] > 0.0)
    });
    let cos = field.and_then(|m| median_cos(m, &accel.samples));
    match (dip_down, cos) {
        (Some(down), Some(c)) if c.abs() >= DIP_CHECK_MIN_COS => {
            // Specific force points up: against a downward field, cos < 0.
            let flipped = (c < 0.0) != down;
            if flipped {
                for s in &mut accel.samples {
                    s.v = s.v.map(|x| -x);
                }
            }
            notes.push(format!(
                "accelerometer sign checked against the dip (median cos(field, accel) = {c:.2}, the field points {} here): {}",
                if down { "down" } else { "up" },
                if flipped {
                    "it read gravity's direction and is negated to the specific force"
                } else {
                    "it reads the specific force, kept"
                }
            ));
        }
        _ => notes.push(format!(
            "accelerometer sign not checked (needs the phone's calibrated Magnetometer.csv and a GPS fix, away from the magnetic equator); kept as logged{}",
            match platform {
                Some(p) if p.eq_ignore_ascii_case("ios") => ": on iOS it may read gravity's direction rather than the specific force",
                _ => "",
            }
        )),
    }
}

/// The median over time of cos(angle) between the field and the nearest
/// accelerometer sample.
fn median_cos(field: &[TimedVec3], accel: &[TimedVec3]) -> Option<f64> {
    let step = (field.len() / 2000).max(1);
    let mut c: Vec<f64> = field
        .iter()
        .step_by(step)
        .filter_map(|m| {
            let a = nearest(accel, m.t)?;
            let dot: f64 = (0..3).map(|k| m.v[k] * a[k]).sum();
            let n = norm(m.v) * norm(a);
            (n > 0.0).then(|| dot / n)
        })
        .collect();
    if c.is_empty() {
        return None;
    }
    let mid = c.len() / 2;
    Some(*c.select_nth_unstable_by(mid, f64::total_cmp).1)
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The sample nearest in time (samples sorted by time).
fn nearest(samples: &[TimedVec3], t: i64) -> Option<[f64; 3]> {
    let i = samples.partition_point(|s| s.t < t);
    let best = match (i.checked_sub(1).map(|j| &samples[j]), samples.get(i)) {
        (Some(a), Some(b)) => {
            if t - a.t <= b.t - t {
                a
            } else {
                b
            }
        }
        (Some(a), None) => a,
        (None, Some(b)) => b,
        (None, None) => return None,
    };
    Some(best.v)
}

/// A folder or a zip archive of CSVs.
struct Export {
    name: String,
    kind: Kind,
    bytes: u64,
}

enum Kind {
    Dir(PathBuf),
    Zip {
        archive: zip::ZipArchive<std::fs::File>,
        /// Base name -> index in the archive.
        members: Vec<(String, usize)>,
    },
}

impl Export {
    fn open(path: &Path) -> Result<Export, SourceError> {
        let name = path.display().to_string();
        if path.is_dir() {
            return Ok(Export {
                name,
                kind: Kind::Dir(path.to_path_buf()),
                bytes: 0,
            });
        }
        let file = std::fs::File::open(path).map_err(|e| SourceError::io(&name, e))?;
        let archive = zip::ZipArchive::new(file).map_err(|e| SourceError::Malformed {
            file: name.clone(),
            what: format!("not a readable zip archive ({e}); give the Sensor Logger export's folder or its zip"),
        })?;
        let members = (0..archive.len())
            .filter_map(|i| {
                let n = archive.name_for_index(i)?.ok()?;
                let base = n.rsplit(['/', '\\']).next()?;
                (!base.is_empty() && !n.contains("__MACOSX")).then(|| (base.to_string(), i))
            })
            .collect();
        Ok(Export {
            name,
            kind: Kind::Zip { archive, members },
            bytes: 0,
        })
    }

    fn has(&self, file: &str) -> bool {
        match &self.kind {
            Kind::Dir(d) => d.join(file).is_file(),
            Kind::Zip { members, .. } => members.iter().any(|(n, _)| n == file),
        }
    }

    fn listing(&self) -> String {
        let mut names: Vec<String> = match &self.kind {
            Kind::Dir(d) => std::fs::read_dir(d)
                .map(|r| {
                    r.filter_map(|e| e.ok()?.file_name().into_string().ok())
                        .filter(|n| n.ends_with(".csv"))
                        .collect()
                })
                .unwrap_or_default(),
            Kind::Zip { members, .. } => members.iter().map(|(n, _)| n.clone()).collect(),
        };
        names.sort();
        if names.is_empty() {
            "no CSV files".to_string()
        } else {
            names.join(", ")
        }
    }

    /// Run `f` on the member's bytes as a reader; None if absent.
    fn with<T>(
        &mut self,
        file: &str,
        f: impl FnOnce(&mut dyn Read, &str) -> Result<T, SourceError>,
    ) -> Result<Option<T>, SourceError> {
        let shown = format!("{}/{file}", self.name);
        match &mut self.kind {
            Kind::Dir(d) => {
                let p = d.join(file);
                if !p.is_file() {
                    return Ok(None);
                }
                let mut r = std::fs::File::open(&p).map_err(|e| SourceError::io(&shown, e))?;
                self.bytes += r.metadata().map(|m| m.len()).unwrap_or(0);
                f(&mut r, &shown).map(Some)
            }
            Kind::Zip { archive, members } => {
                let Some(&(_, i)) = members.iter().find(|(n, _)| n == file) else {
                    return Ok(None);
                };
                let mut r = archive.by_index(i).map_err(|e| SourceError::Malformed {
                    file: shown.clone(),
                    what: format!("cannot read it from the zip: {e}"),
                })?;
                self.bytes += r.size();
                f(&mut r, &shown).map(Some)
            }
        }
    }

    /// `time, x, y, z` rows of a sensor file, sorted by time.
    fn vectors(&mut self, file: &str) -> Result<Option<Vec<TimedVec3>>, SourceError> {
        self.with(file, |r, shown| {
            let mut out = Vec::new();
            read_table(r, shown, &["x", "y", "z"], &[], |t, v| {
                out.push(TimedVec3 {
                    t,
                    v: [
                        v[0].unwrap_or(0.0),
                        v[1].unwrap_or(0.0),
                        v[2].unwrap_or(0.0),
                    ],
                });
            })?;
            if !out.windows(2).all(|w| w[0].t <= w[1].t) {
                out.sort_by_key(|s| s.t);
            }
            Ok(out)
        })
    }

    /// `platform` from Metadata.csv.
    fn platform(&mut self) -> Result<Option<String>, SourceError> {
        Ok(self
            .with("Metadata.csv", |r, _| {
                let mut rd = csv::ReaderBuilder::new().flexible(true).from_reader(r);
                let Ok(h) = rd.headers().cloned() else {
                    return Ok(None);
                };
                let Some(i) = h.iter().position(|c| c.trim() == "platform") else {
                    return Ok(None);
                };
                Ok(rd
                    .records()
                    .next()
                    .and_then(|r| r.ok())
                    .and_then(|r| r.get(i).map(|s| s.trim().to_string())))
            })?
            .flatten())
    }

    /// The fixes of Location.csv, the count without a position, and whether
    /// the export lacks `altitudeAboveMeanSeaLevel` on iOS-like columns.
    fn fixes(&mut self) -> Result<(Vec<GpsFix>, u64, bool), SourceError> {
        let got = self.with("Location.csv", |r, shown| {
            let mut fixes = Vec::new();
            let mut without = 0;
            let cols = read_table(
                r,
                shown,
                &["latitude", "longitude"],
                &[
                    "altitude",
                    "speed",
                    "bearing",
                    "altitudeAboveMeanSeaLevel",
                    "bearingAccuracy",
                ],
                |t, v| {
                    let (lat, lon) = (v[0].unwrap_or(0.0), v[1].unwrap_or(0.0));
                    if (lat == 0.0 && lon == 0.0)
                        || !(-90.0..=90.0).contains(&lat)
                        || !(-180.0..=180.0).contains(&lon)
                    {
                        without += 1;
                        return;
                    }
                    // iOS: -1 marks an invalid speed or bearing.
                    let valid = |x: Option<f64>| x.filter(|&x| x >= 0.0);
                    fixes.push(GpsFix {
                        t,
                        lat_deg: lat,
                        lon_deg: lon,
                        height_m: v[2],
                        speed_mps: valid(v[3]),
                        course_deg: valid(v[4]).map(|b| b.rem_euclid(360.0)),
                        utc_us: Some(t.div_euclid(1000)),
                    });
                },
            )?;
            // `bearingAccuracy` without `altitudeAboveMeanSeaLevel`: an
            // export whose altitude may be MSL (older iOS).
            let msl = !cols[3] && cols[4] && cols[2];
            Ok((fixes, without, msl))
        })?;
        let (mut fixes, without, msl) = got.unwrap_or_default();
        fixes.sort_by_key(|f| f.t);
        Ok((fixes, without, msl))
    }

    /// The accelerometer with gravity, m/s^2, and how it was made.
    fn accelerometer(&mut self, notes: &mut Vec<String>) -> Result<Option<ImuSeries>, SourceError> {
        let (samples, topic) = if let Some(a) = self.vectors("AccelerometerUncalibrated.csv")? {
            (a, "AccelerometerUncalibrated.csv".to_string())
        } else {
            let user = self.vectors("Accelerometer.csv")?;
            let gravity = self.vectors("Gravity.csv")?;
            match (user, gravity) {
                (Some(user), Some(g)) => {
                    let (gs, gn) = to_mps2(g);
                    let (user, _) = to_mps2_like(user, gn);
                    let total = user
                        .into_iter()
                        .filter_map(|u| {
                            let g = nearest(&gs, u.t)?;
                            Some(TimedVec3 {
                                t: u.t,
                                v: [u.v[0] + g[0], u.v[1] + g[1], u.v[2] + g[2]],
                            })
                        })
                        .collect();
                    if gn != 1.0 {
                        notes.push(
                            "Accelerometer.csv and Gravity.csv are in g: scaled to m/s^2"
                                .to_string(),
                        );
                    }
                    (total, "Accelerometer.csv + Gravity.csv".to_string())
                }
                (None, Some(g)) => {
                    let (gs, gn) = to_mps2(g);
                    if gn != 1.0 {
                        notes.push("Gravity.csv is in g: scaled to m/s^2".to_string());
                    }
                    (gs, "Gravity.csv".to_string())
                }
                (Some(_), None) => {
                    notes.push("Accelerometer.csv without Gravity.csv holds no gravity: no accelerometer for the tilt".to_string());
                    return Ok(None);
                }
                (None, None) => return Ok(None),
            }
        };
        let samples = if topic == "AccelerometerUncalibrated.csv" {
            let (s, k) = to_mps2(samples);
            if k != 1.0 {
                notes.push("AccelerometerUncalibrated.csv is in g: scaled to m/s^2".to_string());
            }
            s
        } else {
            samples
        };
        Ok(Some(ImuSeries {
            topic,
            frame: MagFrame::Device,
            samples,
        }))
    }
}

/// Scale to m/s^2 if the median magnitude says g; the factor used.
fn to_mps2(samples: Vec<TimedVec3>) -> (Vec<TimedVec3>, f64) {
    let mut mags: Vec<f64> = samples.iter().map(|s| norm(s.v)).collect();
    if mags.is_empty() {
        return (samples, 1.0);
    }
    let mid = mags.len() / 2;
    let median = *mags.select_nth_unstable_by(mid, f64::total_cmp).1;
    let k = if (0.5..2.0).contains(&median) {
        STANDARD_GRAVITY
    } else {
        1.0
    };
    to_mps2_like(samples, k)
}

fn to_mps2_like(mut samples: Vec<TimedVec3>, k: f64) -> (Vec<TimedVec3>, f64) {
    if k != 1.0 {
        for s in &mut samples {
            s.v = s.v.map(|x| x * k);
        }
    }
    (samples, k)
}

/// Read a CSV with a `time` column (integer ns since the epoch) and the
/// named columns; `each(time, values)` gets the required then the optional
/// values (None where empty or absent). Returns which optional columns exist.
fn read_table(
    r: &mut dyn Read,
    shown: &str,
    required: &[&str],
    optional: &[&str],
    mut each: impl FnMut(i64, &[Option<f64>]),
) -> Result<Vec<bool>, SourceError> {
    let mut rd = csv::ReaderBuilder::new().from_reader(r);
    let bad = |line: u64, what: String| SourceError::Malformed {
        file: format!("{shown}:{line}"),
        what,
    };
    let headers = rd
        .headers()
        .map_err(|e| bad(1, format!("cannot read the header: {e}")))?
        .clone();
    let find = |name: &str| headers.iter().position(|h| h.trim() == name);
    let time = find("time").ok_or_else(|| {
        bad(
            1,
            format!(
                "no \"time\" column (the header has: {})",
                headers.iter().collect::<Vec<_>>().join(", ")
            ),
        )
    })?;
    let mut cols = Vec::new();
    for name in required {
        cols.push(Some(find(name).ok_or_else(|| {
            bad(
                1,
                format!(
                    "no \"{name}\" column (the header has: {})",
                    headers.iter().collect::<Vec<_>>().join(", ")
                ),
            )
        })?));
    }
    cols.extend(optional.iter().map(|n| find(n)));
    let present = cols[required.len()..].iter().map(Option::is_some).collect();
    let mut values = vec![None; cols.len()];
    let mut record = csv::StringRecord::new();
    let mut line = 1u64;
    loop {
        match rd.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => return Err(bad(line + 1, e.to_string())),
        }
        line = record.position().map_or(line + 1, |p| p.line());
        let cell = |i: usize| record.get(i).map(str::trim).unwrap_or("");
        let t_text = cell(time);
        let t = t_text
            .parse::<i64>()
            .ok()
            .or_else(|| {
                t_text
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && x.abs() < 9.2e18)
                    .map(|x| x as i64)
            })
            .ok_or_else(|| {
                bad(
                    line,
                    format!(
                        "column \"time\": cannot read {t_text:?} as nanoseconds since the epoch"
                    ),
                )
            })?;
        for (k, c) in cols.iter().enumerate() {
            values[k] = match c {
                None => None,
                Some(i) => {
                    let text = cell(*i);
                    if text.is_empty() || text.eq_ignore_ascii_case("nan") {
                        None
                    } else {
                        match text.parse::<f64>() {
                            Ok(v) if v.is_finite() => Some(v),
                            _ => {
                                let name = headers.get(*i).unwrap_or("?");
                                return Err(bad(
                                    line,
                                    format!("column \"{name}\": cannot read {text:?} as a number"),
                                ));
                            }
                        }
                    }
                }
            };
            if k < required.len() && values[k].is_none() {
                let name = headers.get(c.unwrap_or(0)).unwrap_or("?");
                return Err(bad(line, format!("column \"{name}\" is empty")));
            }
        }
        each(t, &values);
    }
    Ok(present)
}
