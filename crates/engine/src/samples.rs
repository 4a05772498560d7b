//! Typed samples: the columns of a log, validated once at construction.
//!
//! Units and frames: the magnetometer in the sensor frame and in
//! [`Samples::unit`]; the accelerometer in the sensor frame, m/s^2, specific
//! force (about `(0, 0, -9.8)` level, z down); GPS speed m/s, course degrees
//! from true north; times seconds; positions WGS84 degrees and metres above
//! the ellipsoid.
//!
//! Storage follows [`logio::SensorLog`]: accelerometer, speed, course and
//! fix heights in f32 (far below the sensors' noise, 12 B a row instead of
//! 24), so that samples given as f64 arrays and the same values read from a
//! CSV calibrate to the same bits; the magnetometer, speed, course and
//! sections in its compact columns ([`Vec3Column`], [`SparseColumn`],
//! [`RunColumn`]), which give every value back with its bits.

use logio::{
    Fix, FixCollector, LogCounts, MagUnit, Position, RunColumn, SensorLog, SensorLogSource,
    SparseColumn, Vec3Column,
};

use crate::EngineError;

/// Where the samples were taken: the GPS fixes (or a fixed place) and the
/// date, which the model reference needs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Positions {
    /// Unix seconds (UTC) of `t_s = 0`; None when the date is unknown.
    pub unix_s0: Option<f64>,
    /// The fixes in row order (of a run of identical fixes, the first and last).
    pub fixes: Vec<Fix>,
    /// A fixed place, for samples without fixes.
    pub fixed_location: Option<Position>,
}

impl Positions {
    /// A row's position: the fixes interpolated in time, or the fixed place.
    pub fn at(&self, row: usize, t_s: f64) -> Option<Position> {
        logio::position_at(&self.fixes, row, t_s).or(self.fixed_location)
    }

    /// The fixes, a fix repeated on the rows after it counted once, at its first row.
    pub fn distinct_fixes(&self) -> Vec<&Fix> {
        let mut fixes: Vec<&Fix> = Vec::with_capacity(self.fixes.len());
        for f in &self.fixes {
            if fixes.last().is_none_or(|p| {
                (p.lat_deg, p.lon_deg, p.height_m) != (f.lat_deg, f.lon_deg, f.height_m)
            }) {
                fixes.push(f);
            }
        }
        fixes
    }

    /// The vehicle's speed and course from the smoothed fixes, for rows at
    /// times `t_s` (ascending): None with fewer than 3 distinct fixes or
    /// fewer than a tenth of the rows moving above
    /// [`calib::motion::MIN_TURN_SPEED_MPS`] (a sensor at one place, whose
    /// fixes wander). [`Samples::derive_motion`] and the streaming `apply`
    /// both take their speed and course from here, so they agree.
    ///
    /// ```
    /// let fix = |k: u32| logio::Fix { row: 10 * k, t_s: k as f64, line: 0, lat_deg: 45.0 + k as f64 * 1e-4, lon_deg: -73.0, height_m: 50.0 };
    /// let p = engine::Positions { fixes: (0..60).map(fix).collect(), ..Default::default() };
    /// let t: Vec<f64> = (0..590).map(|k| k as f64 * 0.1).collect();
    /// let (v, c) = p.derived_motion(&t).unwrap().rows[300];
    /// assert!((v - 11.1).abs() < 0.1 && (c < 1.0 || c > 359.0));
    /// ```
    pub fn derived_motion(&self, t_s: &[f64]) -> Option<DerivedMotion> {
        let fixes = self.distinct_fixes();
        if fixes.len() < 3 {
            return None;
        }
        let col = |g: fn(&Fix) -> f64| fixes.iter().map(|f| g(f)).collect::<Vec<f64>>();
        let track = calib::kinematics::FixTrack::from_fixes(
            &col(|f| f.t_s),
            &col(|f| f.lat_deg),
            &col(|f| f.lon_deg),
            &col(|f| f64::from(f.height_m)),
        );
        let mut moving = 0usize;
        let rows = t_s
            .iter()
            .map(|&t| match track.at(t) {
                Some(k) => {
                    moving += usize::from(k.speed_mps > calib::motion::MIN_TURN_SPEED_MPS);
                    (k.speed_mps as f32, k.course_deg as f32)
                }
                None => (f32::NAN, f32::NAN),
            })
            .collect();
        (moving * 10 >= t_s.len()).then_some(DerivedMotion {
            rows,
            n_fixes: fixes.len(),
        })
    }

    /// The median time between distinct fixes, seconds (infinite with fewer
    /// than two): the sharpness of anything derived from positions.
    pub fn fix_interval_s(&self) -> f64 {
        let mut gaps: Vec<f64> = self
            .distinct_fixes()
            .windows(2)
            .map(|w| w[1].t_s - w[0].t_s)
            .collect();
        if gaps.is_empty() {
            return f64::INFINITY;
        }
        let mid = gaps.len() / 2;
        *gaps.select_nth_unstable_by(mid, f64::total_cmp).1
    }
}

/// Speed and course from the smoothed fixes ([`Positions::derived_motion`]).
#[derive(Debug, Clone)]
pub struct DerivedMotion {
    /// Each row's speed (m/s) and course (degrees), rounded to f32 as the
    /// samples store them; NaN where the fixes give none (a gap, or the
    /// course below [`calib::kinematics::MIN_COURSE_SPEED_MPS`]).
    pub rows: Vec<(f32, f32)>,
    /// The distinct fixes smoothed.
    pub n_fixes: usize,
}

impl DerivedMotion {
    /// What was derived, for stderr: the columns the log lacks (`has_speed`,
    /// `has_course`: the ones it has).
    pub fn note(&self, has_speed: bool, has_course: bool) -> String {
        let what = match (has_speed, has_course) {
            (false, false) => "speed and course",
            (false, true) => "speed",
            _ => "course",
        };
        format!(
            "{what} at every row from the {} fixes, smoothed",
            self.n_fixes
        )
    }
}

/// The samples of one log, in time order.
///
/// ```
/// use engine::Samples;
/// let t_s = vec![0.0, 0.02, 0.04];
/// let mag = vec![[20.0, 0.0, 45.0], [19.9, 1.2, 45.0], [19.7, 2.4, 45.1]];
/// let samples = Samples::new("drive", logio::MagUnit::MicroTesla, t_s, mag)?
///     .with_start_utc("2015-05-25T14:00:00Z")?
///     .with_positions(&[45.5, f64::NAN, 45.5001], &[-73.57, f64::NAN, -73.57], &[50.0, f64::NAN, 50.0])?;
/// assert_eq!(samples.len(), 3);
/// assert_eq!(samples.positions().fixes.len(), 2);
/// # Ok::<(), engine::EngineError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Samples {
    name: String,
    unit: MagUnit,
    t_s: Vec<f64>,
    mag: Vec3Column,
    accel: Option<Vec<[f32; 3]>>,
    speed_mps: Option<SparseColumn>,
    course_deg: Option<SparseColumn>,
    positions: Positions,
    section: Option<RunColumn>,
    section_labels: Vec<String>,
    counts: LogCounts,
}

impl Samples {
    /// Magnetometer samples (sensor frame, in `unit`) at times `t_s`
    /// (seconds, strictly increasing); `name` stands for them in messages.
    pub fn new(
        name: impl Into<String>,
        unit: MagUnit,
        t_s: Vec<f64>,
        mag: Vec<[f64; 3]>,
    ) -> Result<Samples, EngineError> {
        let name = name.into();
        let bad = |what: String| EngineError::BadSamples {
            name: name.clone(),
            what,
        };
        if t_s.is_empty() {
            return Err(bad("no samples".into()));
        }
        same_length(&name, "mag", mag.len(), t_s.len())?;
        for (row, t) in t_s.iter().enumerate() {
            if !t.is_finite() {
                return Err(bad(format!("row {row}: t_s {t} is not a finite number")));
            }
            if row > 0 && *t <= t_s[row - 1] {
                return Err(bad(format!(
                    "row {row}: t_s {t} is not after the previous row's {} (times must increase)",
                    t_s[row - 1]
                )));
            }
        }
        if let Some(row) = mag.iter().position(|m| !m.iter().all(|v| v.is_finite())) {
            return Err(bad(format!(
                "row {row}: mag holds a value that is not finite"
            )));
        }
        let counts = LogCounts {
            rows: t_s.len() as u64,
            ..LogCounts::default()
        };
        Ok(Samples {
            name,
            unit,
            t_s,
            mag: mag.into(),
            accel: None,
            speed_mps: None,
            course_deg: None,
            positions: Positions::default(),
            section: None,
            section_labels: vec![String::new()],
            counts,
        })
    }

    /// The UTC of `t_s = 0`, RFC 3339 (`2015-05-25T14:00:00Z`).
    pub fn with_start_utc(self, start: &str) -> Result<Samples, EngineError> {
        match geomag::parse_rfc3339_unix_seconds(start) {
            Ok(s) => Ok(self.with_start_unix_s(s)),
            Err(e) => Err(self.bad(format!("start {start:?}: {e}"))),
        }
    }

    /// The UTC of `t_s = 0`, Unix seconds.
    pub fn with_start_unix_s(mut self, unix_s0: f64) -> Samples {
        self.positions.unix_s0 = Some(unix_s0).filter(|s| s.is_finite());
        self
    }

    /// GPS positions per row: latitude and longitude in degrees, height above
    /// the WGS84 ellipsoid in metres; NaN latitude and longitude mean no fix
    /// in that row, and exactly 0, 0 is a receiver's "no fix" (counted, not
    /// used), as in a log file.
    pub fn with_positions(
        mut self,
        lat_deg: &[f64],
        lon_deg: &[f64],
        height_m: &[f64],
    ) -> Result<Samples, EngineError> {
        for (column, len) in [
            ("lat_deg", lat_deg.len()),
            ("lon_deg", lon_deg.len()),
            ("height_m", height_m.len()),
        ] {
            same_length(&self.name, column, len, self.len())?;
        }
        let mut fixes = FixCollector::default();
        for row in 0..self.len() {
            let (lat, lon, h) = (lat_deg[row], lon_deg[row], height_m[row]);
            if lat.is_nan() && lon.is_nan() {
                continue;
            }
            if let Err(e) = geomag::Geodetic::new(lat, lon, h / 1000.0) {
                return Err(self.bad(format!("row {row}: position: {e}")));
            }
            if lat == 0.0 && lon == 0.0 {
                self.counts.no_fix_zero_rows += 1;
                continue;
            }
            self.counts.fix_rows += 1;
            fixes.push(Fix {
                row: row as u32,
                t_s: self.t_s[row],
                line: 0,
                lat_deg: lat,
                lon_deg: lon,
                height_m: h as f32,
            });
        }
        self.positions.fixes = fixes.finish();
        Ok(self)
    }

    /// A fixed place for samples without GPS fixes.
    pub fn with_fixed_location(mut self, p: Position) -> Result<Samples, EngineError> {
        if let Err(e) = geomag::Geodetic::new(p.lat_deg, p.lon_deg, p.height_m / 1000.0) {
            return Err(self.bad(format!("fixed location: {e}")));
        }
        self.positions.fixed_location = Some(p);
        Ok(self)
    }

    /// The accelerometer per row: sensor frame, m/s^2, specific force; a row
    /// holding a NaN has none.
    pub fn with_accel(mut self, accel: &[[f64; 3]]) -> Result<Samples, EngineError> {
        same_length(&self.name, "accel", accel.len(), self.len())?;
        if let Some(row) = accel.iter().position(|a| a.iter().any(|v| v.is_infinite())) {
            return Err(self.bad(format!("row {row}: accel is infinite")));
        }
        self.counts.accel_missing_rows = accel
            .iter()
            .filter(|a| a.iter().any(|v| v.is_nan()))
            .count() as u64;
        self.accel = Some(
            accel
                .iter()
                .map(|a| {
                    let a = if a.iter().any(|v| v.is_nan()) {
                        [f64::NAN; 3]
                    } else {
                        *a
                    };
                    a.map(|v| v as f32)
                })
                .collect(),
        );
        Ok(self)
    }

    /// GPS ground speed per row, m/s; NaN where a row has none.
    pub fn with_speed_mps(mut self, speed_mps: &[f64]) -> Result<Samples, EngineError> {
        self.speed_mps = Some(self.gps_column("speed_mps", speed_mps)?);
        Ok(self)
    }

    /// GPS course over ground per row, degrees from true north; NaN where a
    /// row has none.
    pub fn with_course_deg(mut self, course_deg: &[f64]) -> Result<Samples, EngineError> {
        self.course_deg = Some(self.gps_column("course_deg", course_deg)?);
        Ok(self)
    }

    /// A section label per row (`""` for none): errors are also reported per label.
    pub fn with_sections<S: AsRef<str>>(mut self, labels: &[S]) -> Result<Samples, EngineError> {
        same_length(&self.name, "section", labels.len(), self.len())?;
        let mut index = RunColumn::default();
        for label in labels {
            let label = label.as_ref();
            let id = match self.section_labels.iter().position(|l| l == label) {
                Some(id) => id,
                None => {
                    self.section_labels.push(label.to_string());
                    self.section_labels.len() - 1
                }
            };
            index.push(
                u16::try_from(id).map_err(|_| self.bad("more than 65535 section labels".into()))?,
            );
        }
        index.shrink_to_fit();
        self.section = Some(index);
        Ok(self)
    }

    /// The columns of a log that was read, moved (not copied); the source
    /// stays for the calibrated writer's second pass.
    pub fn from_log(log: SensorLog) -> (Samples, SensorLogSource) {
        let samples = Samples {
            name: log.source.name().to_string(),
            unit: log.unit,
            t_s: log.t_s,
            mag: log.mag,
            accel: log.accel,
            speed_mps: log.speed_mps,
            course_deg: log.course_deg,
            positions: Positions {
                unix_s0: log.time.unix_s0,
                fixes: log.fixes,
                fixed_location: log.fixed_location,
            },
            section: log.section,
            section_labels: log.section_labels,
            counts: log.counts,
        };
        (samples, log.source)
    }

    /// Speed and course at every row from the smoothed fixes
    /// ([`calib::kinematics::FixTrack`]), for samples of a moving vehicle
    /// that have fixes but lack those columns (a phone's position export).
    /// Columns given are kept. Returns what it did, for the user; None when
    /// it did nothing (both columns given, fewer than 3 distinct fixes, or
    /// fewer than a tenth of the rows moving above
    /// [`calib::motion::MIN_TURN_SPEED_MPS`]).
    ///
    /// ```
    /// // Driving north at 10 m/s, a fix a second on a 10 Hz log.
    /// let t: Vec<f64> = (0..300).map(|k| k as f64 * 0.1).collect();
    /// let fix = |k: usize, v: f64| if k % 10 == 0 { v } else { f64::NAN };
    /// let lat: Vec<f64> = (0..300).map(|k| fix(k, 45.0 + t[k] * 10.0 / 111_132.0)).collect();
    /// let lon: Vec<f64> = (0..300).map(|k| fix(k, -73.0)).collect();
    /// let h: Vec<f64> = (0..300).map(|k| fix(k, 50.0)).collect();
    /// let mut s = engine::Samples::new("drive", logio::MagUnit::MicroTesla, t, vec![[20.0, 0.0, 45.0]; 300])?
    ///     .with_positions(&lat, &lon, &h)?;
    /// assert!(s.derive_motion().is_some());
    /// let (v, c) = (s.speed_mps().unwrap().get(150), s.course_deg().unwrap().get(150));
    /// assert!((v - 10.0).abs() < 0.1 && (c.rem_euclid(360.0) - 0.0).abs() < 1.0 || (c - 360.0).abs() < 1.0);
    /// # Ok::<(), engine::EngineError>(())
    /// ```
    pub fn derive_motion(&mut self) -> Option<String> {
        if self.speed_mps.is_some() && self.course_deg.is_some() {
            return None;
        }
        let derived = self.positions.derived_motion(&self.t_s)?;
        let note = derived.note(self.speed_mps.is_some(), self.course_deg.is_some());
        if self.speed_mps.is_none() {
            self.speed_mps = Some(derived.rows.iter().map(|r| r.0).collect());
        }
        if self.course_deg.is_none() {
            self.course_deg = Some(derived.rows.iter().map(|r| r.1).collect());
        }
        Some(note)
    }

    fn gps_column(&self, column: &str, values: &[f64]) -> Result<SparseColumn, EngineError> {
        same_length(&self.name, column, values.len(), self.len())?;
        match values.iter().position(|v| v.is_infinite()) {
            Some(row) => Err(self.bad(format!("row {row}: {column} is infinite"))),
            None => Ok(values.iter().map(|&v| v as f32).collect()),
        }
    }

    fn bad(&self, what: String) -> EngineError {
        EngineError::BadSamples {
            name: self.name.clone(),
            what,
        }
    }

    /// The name used in messages (the file's, for a log).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The magnetometer unit.
    pub fn unit(&self) -> MagUnit {
        self.unit
    }
    /// Number of rows (never 0).
    pub fn len(&self) -> usize {
        self.t_s.len()
    }
    /// Never true: construction needs a sample.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }
    /// Times, seconds, strictly increasing.
    pub fn t_s(&self) -> &[f64] {
        &self.t_s
    }
    /// Magnetometer, sensor frame, [`Samples::unit`].
    pub fn mag(&self) -> &Vec3Column {
        &self.mag
    }
    /// True if the samples have an accelerometer column.
    pub fn has_accel(&self) -> bool {
        self.accel.is_some()
    }
    /// A row's accelerometer (sensor frame, m/s^2), None where absent.
    pub fn accel(&self, row: usize) -> Option<[f64; 3]> {
        let a = self.accel.as_ref()?[row];
        a.iter().all(|v| v.is_finite()).then(|| a.map(f64::from))
    }
    /// GPS ground speed per row, m/s, NaN where absent.
    pub fn speed_mps(&self) -> Option<&SparseColumn> {
        self.speed_mps.as_ref()
    }
    /// GPS course per row, degrees from true north, NaN where absent.
    pub fn course_deg(&self) -> Option<&SparseColumn> {
        self.course_deg.as_ref()
    }
    /// The fixes, the fixed place and the date.
    pub fn positions(&self) -> &Positions {
        &self.positions
    }
    /// A row's position (fixes interpolated in time, or the fixed place).
    pub fn position(&self, row: usize) -> Option<Position> {
        self.positions.at(row, self.t_s[row])
    }
    /// Section index per row into [`Samples::section_labels`], if labelled.
    pub fn section(&self) -> Option<&RunColumn> {
        self.section.as_ref()
    }
    /// Section labels; index 0 is the empty label.
    pub fn section_labels(&self) -> &[String] {
        &self.section_labels
    }
    /// What the read counted (for in-memory samples: rows, fixes, no-fix rows).
    pub fn counts(&self) -> LogCounts {
        self.counts
    }
}

fn same_length(name: &str, column: &str, len: usize, rows: usize) -> Result<(), EngineError> {
    if len == rows {
        return Ok(());
    }
    Err(EngineError::BadSamples {
        name: name.to_string(),
        what: format!("{column} has {len} rows, t_s has {rows}"),
    })
}
