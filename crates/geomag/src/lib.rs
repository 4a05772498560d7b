//! The geomagnetic field model: IGRF-14 and WMM2025 (built in) and any `.shc`
//! or `.COF` coefficient file, evaluated in f64 at a geodetic WGS84 point.
//!
//! Conventions are those of the IGRF (IAGA) and WMM (NOAA) reference codes:
//! coefficients linear in decimal year inside each 5-year interval, the
//! secular variation (SV) of the interval starting at an exact epoch,
//! 2025-2030 extrapolated with the IGRF-14 SV, and values at the geographic
//! poles taken as the limit along the given meridian.
//!
//! ```
//! use geomag::{DecimalYear, Geodetic, Model};
//! let montreal = Geodetic::new(45.50, -73.57, 0.05)?;
//! let t = DecimalYear::from_utc(2015, 5, 25, 0, 0, 0.0)?;
//! let b = Model::igrf14().field(&montreal, t)?;
//! assert!((b.f_nt - 54043.44).abs() < 0.01);
//! # Ok::<(), geomag::GeomagError>(())
//! ```
#![cfg_attr(not(feature = "std"), no_std)]

#[cfg(feature = "alloc")]
extern crate alloc;

mod batch;
mod date;
mod lanes;
pub use date::{civil_from_days, days_from_civil};
mod math;
#[cfg(feature = "alloc")]
mod parse;
mod simd;
mod synth;
mod table;

#[allow(clippy::unreadable_literal, clippy::excessive_precision)]
#[cfg_attr(not(feature = "alloc"), allow(dead_code))]
mod builtin {
    include!(concat!(env!("OUT_DIR"), "/builtin.rs"));
}

#[cfg(feature = "alloc")]
pub use parse::{ParseErrorKind, ParseModelError, MAX_FILE_DEGREE};
pub use synth::{REFERENCE_RADIUS_KM, WGS84_A_KM, WGS84_F};

/// Lowest supported height above the WGS84 ellipsoid, km: below ocean
/// trenches and the deepest boreholes.
pub const MIN_HEIGHT_KM: f64 = -20.0;
/// Highest supported height above the WGS84 ellipsoid, km (about one Earth
/// radius). Further out, external (magnetospheric) fields dominate and a
/// main-field model is no longer a useful reference.
pub const MAX_HEIGHT_KM: f64 = 6000.0;

/// Errors carry the limits that were broken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeomagError {
    /// The date is outside the model's validity.
    #[error("date {year} is outside the model's validity {valid_from} to {valid_to}")]
    DateOutsideModel {
        /// The requested decimal year.
        year: f64,
        /// First valid decimal year.
        valid_from: f64,
        /// Last valid decimal year.
        valid_to: f64,
    },
    /// Latitude outside -90..=90 degrees.
    #[error("latitude {lat_deg} deg is outside -90 to 90")]
    LatitudeOutOfRange {
        /// The latitude given.
        lat_deg: f64,
    },
    /// Height outside the supported range.
    #[error("height {height_km} km is outside {min_km} to {max_km} km")]
    HeightOutOfRange {
        /// The height given.
        height_km: f64,
        /// Lowest supported height.
        min_km: f64,
        /// Highest supported height.
        max_km: f64,
    },
    /// NaN or infinity where a number was expected.
    #[error("{what} is not a finite number")]
    NotFinite {
        /// Which input.
        what: &'static str,
    },
    /// A date or time string that could not be read.
    #[error("cannot read the date: {0} (give a decimal year 2015.394, a date 2015-05-25 or an RFC 3339 UTC time 2015-05-25T13:45:00Z)")]
    BadDate(
        /// What was wrong with it.
        &'static str,
    ),
}

/// Why [`Model::field_many`] computed nothing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FieldManyError {
    /// The three slices must have one entry per point.
    #[error(
        "{positions} positions, {times} times and {outputs} outputs: give one of each per point"
    )]
    LengthMismatch {
        /// Length of the positions.
        positions: usize,
        /// Length of the times.
        times: usize,
        /// Length of the output.
        outputs: usize,
    },
    /// The first point that cannot be evaluated (its date is outside the model).
    #[error("point {index}: {source}")]
    Point {
        /// Index of the point in the slices.
        index: usize,
        /// What is wrong with it.
        source: GeomagError,
    },
}

/// A geodetic WGS84 position: latitude and longitude in degrees, height above
/// the ellipsoid in kilometres. Validated at construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    lat_deg: f64,
    lon_deg: f64,
    height_km: f64,
}

/// A time as a decimal year: `year + (day_of_year - 1 + UT_hours/24) / days_in_year`.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
pub struct DecimalYear(f64);

/// The field and its secular variation at one point, in the geodetic NED frame:
/// X north, Y east, Z down (nT); H, F (nT); D, I (degrees); SV per year.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MagneticField {
    /// North component, nT.
    pub x_nt: f64,
    /// East component, nT.
    pub y_nt: f64,
    /// Down component, nT.
    pub z_nt: f64,
    /// Horizontal intensity, nT.
    pub h_nt: f64,
    /// Total intensity, nT.
    pub f_nt: f64,
    /// Declination, degrees east of true north.
    pub d_deg: f64,
    /// Inclination (dip), degrees, positive down.
    pub i_deg: f64,
    /// Secular variation of X, nT/yr.
    pub dx_nt_per_yr: f64,
    /// Secular variation of Y, nT/yr.
    pub dy_nt_per_yr: f64,
    /// Secular variation of Z, nT/yr.
    pub dz_nt_per_yr: f64,
    /// Secular variation of H, nT/yr.
    pub dh_nt_per_yr: f64,
    /// Secular variation of F, nT/yr.
    pub df_nt_per_yr: f64,
    /// Secular variation of D, deg/yr.
    pub dd_deg_per_yr: f64,
    /// Secular variation of I, deg/yr.
    pub di_deg_per_yr: f64,
}

impl Geodetic {
    /// Validates and builds a position. Latitude must lie in -90..=90 degrees,
    /// all values finite, height within [`MIN_HEIGHT_KM`]..=[`MAX_HEIGHT_KM`].
    /// Any finite longitude is accepted (it is periodic).
    ///
    /// ```
    /// use geomag::{Geodetic, GeomagError};
    /// assert!(Geodetic::new(90.0, 0.0, 0.0).is_ok());
    /// assert_eq!(
    ///     Geodetic::new(91.0, 0.0, 0.0),
    ///     Err(GeomagError::LatitudeOutOfRange { lat_deg: 91.0 })
    /// );
    /// ```
    pub fn new(lat_deg: f64, lon_deg: f64, height_km: f64) -> Result<Self, GeomagError> {
        for (value, what) in [
            (lat_deg, "latitude"),
            (lon_deg, "longitude"),
            (height_km, "height"),
        ] {
            if !value.is_finite() {
                return Err(GeomagError::NotFinite { what });
            }
        }
        if !(-90.0..=90.0).contains(&lat_deg) {
            return Err(GeomagError::LatitudeOutOfRange { lat_deg });
        }
        if !(MIN_HEIGHT_KM..=MAX_HEIGHT_KM).contains(&height_km) {
            return Err(GeomagError::HeightOutOfRange {
                height_km,
                min_km: MIN_HEIGHT_KM,
                max_km: MAX_HEIGHT_KM,
            });
        }
        Ok(Geodetic {
            lat_deg,
            lon_deg,
            height_km,
        })
    }
    /// Latitude, degrees.
    pub fn lat_deg(&self) -> f64 {
        self.lat_deg
    }
    /// Longitude, degrees.
    pub fn lon_deg(&self) -> f64 {
        self.lon_deg
    }
    /// Height above the WGS84 ellipsoid, km.
    pub fn height_km(&self) -> f64 {
        self.height_km
    }
}

impl DecimalYear {
    /// A finite decimal year.
    ///
    /// ```
    /// assert_eq!(geomag::DecimalYear::new(2015.5).unwrap().value(), 2015.5);
    /// assert!(geomag::DecimalYear::new(f64::NAN).is_err());
    /// ```
    pub fn new(year: f64) -> Result<Self, GeomagError> {
        if year.is_finite() {
            Ok(DecimalYear(year))
        } else {
            Err(GeomagError::NotFinite { what: "date" })
        }
    }
    /// From a UTC calendar date and time of day (proleptic Gregorian, years
    /// 1 to 9999; a leap second `60.x` is accepted).
    ///
    /// ```
    /// let t = geomag::DecimalYear::from_utc(2015, 5, 25, 0, 0, 0.0).unwrap();
    /// assert_eq!(t.value(), 2015.0 + 144.0 / 365.0);
    /// ```
    pub fn from_utc(
        year: i32,
        month: u32,
        day: u32,
        hour: u32,
        minute: u32,
        second: f64,
    ) -> Result<Self, GeomagError> {
        date::from_utc(year, month, day, hour, minute, second)
    }
    /// From seconds since 1970-01-01T00:00:00Z (UTC, no leap seconds).
    ///
    /// ```
    /// let t = geomag::DecimalYear::from_unix_seconds(0.0).unwrap();
    /// assert_eq!(t.value(), 1970.0);
    /// ```
    pub fn from_unix_seconds(unix_s: f64) -> Result<Self, GeomagError> {
        date::from_unix_seconds(unix_s)
    }
    /// Reads `2015.394`, `2015-05-25` or an RFC 3339 UTC time `2015-05-25T13:45:00Z`
    /// (fractional seconds and `+hh:mm` offsets accepted).
    ///
    /// ```
    /// use geomag::DecimalYear;
    /// let a = DecimalYear::parse("2015-05-25T00:00:00Z").unwrap();
    /// assert_eq!(a, DecimalYear::parse("2015-05-25").unwrap());
    /// assert_eq!(a, DecimalYear::parse("2015-05-24T19:00:00-05:00").unwrap());
    /// assert_eq!(DecimalYear::parse("2015.5").unwrap().value(), 2015.5);
    /// ```
    pub fn parse(text: &str) -> Result<Self, GeomagError> {
        date::parse(text)
    }
    /// The decimal year as a number.
    pub fn value(self) -> f64 {
        self.0
    }
}

/// Parses an RFC 3339 UTC time (`2015-05-25T13:45:00Z`, `+00:00` offsets and
/// other offsets accepted) to seconds since the Unix epoch.
///
/// ```
/// let s = geomag::parse_rfc3339_unix_seconds("1970-01-02T00:00:01.5+01:00").unwrap();
/// assert_eq!(s, 86_400.0 + 1.5 - 3600.0);
/// ```
pub fn parse_rfc3339_unix_seconds(text: &str) -> Result<f64, GeomagError> {
    date::parse_rfc3339_unix_seconds(text)
}

/// The field vector and its secular variation in the geodetic NED frame,
/// without the derived quantities: the cheap output of [`Model::field_ned`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FieldNed {
    /// (X north, Y east, Z down), nT.
    pub b_ned_nt: [f64; 3],
    /// Secular variation of (X, Y, Z), nT/yr.
    pub sv_ned_nt_per_yr: [f64; 3],
}

impl MagneticField {
    /// Derives H, F, D, I and their secular variation from the NED vector and
    /// its SV. Where H = 0 (exactly on a dip pole) D and its SV are reported
    /// as 0 and the SV of H as the magnitude of the horizontal SV.
    ///
    /// ```
    /// use geomag::{FieldNed, MagneticField};
    /// let b = MagneticField::from_ned(FieldNed { b_ned_nt: [3.0, 4.0, 12.0], sv_ned_nt_per_yr: [0.0; 3] });
    /// assert_eq!((b.h_nt, b.f_nt), (5.0, 13.0));
    /// ```
    pub fn from_ned(ned: FieldNed) -> MagneticField {
        let [x, y, z] = ned.b_ned_nt;
        let [dx, dy, dz] = ned.sv_ned_nt_per_yr;
        let h = math::sqrt(x * x + y * y);
        let f = math::sqrt(h * h + z * z);
        let (dh, dd_rad) = if h > 0.0 {
            ((x * dx + y * dy) / h, (x * dy - y * dx) / (h * h))
        } else {
            (math::sqrt(dx * dx + dy * dy), 0.0)
        };
        let (df, di_rad) = if f > 0.0 {
            ((x * dx + y * dy + z * dz) / f, (h * dz - z * dh) / (f * f))
        } else {
            (0.0, 0.0)
        };
        MagneticField {
            x_nt: x,
            y_nt: y,
            z_nt: z,
            h_nt: h,
            f_nt: f,
            d_deg: math::atan2(y, x).to_degrees(),
            i_deg: math::atan2(z, h).to_degrees(),
            dx_nt_per_yr: dx,
            dy_nt_per_yr: dy,
            dz_nt_per_yr: dz,
            dh_nt_per_yr: dh,
            df_nt_per_yr: df,
            dd_deg_per_yr: dd_rad.to_degrees(),
            di_deg_per_yr: di_rad.to_degrees(),
        }
    }

    /// (X north, Y east, Z down), nT.
    ///
    /// ```
    /// let b = geomag::MagneticField { x_nt: 1.0, y_nt: 2.0, z_nt: 3.0, ..Default::default() };
    /// assert_eq!(b.ned_nt(), [1.0, 2.0, 3.0]);
    /// ```
    pub fn ned_nt(&self) -> [f64; 3] {
        [self.x_nt, self.y_nt, self.z_nt]
    }
}

/// Static tables for the built-in models, owned ones for loaded files.
#[derive(Debug, Clone)]
enum Table<T: 'static> {
    Static(&'static [T]),
    #[cfg(feature = "alloc")]
    Owned(alloc::vec::Vec<T>),
}

impl<T> core::ops::Deref for Table<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        match self {
            Table::Static(s) => s,
            #[cfg(feature = "alloc")]
            Table::Owned(v) => v,
        }
    }
}

#[derive(Debug, Clone)]
enum Name {
    Static(&'static str),
    #[cfg(feature = "alloc")]
    Owned(alloc::string::String),
}

/// A spherical-harmonic main-field model with its secular variation.
///
/// Time is split into segments; in segment `i` each coefficient is
/// `c_i + (t - start_i) * sv_i`. IGRF-14 has one segment per 5-year interval
/// (its 2025-2030 segment is the predictive SV), WMM2025 a single one.
#[derive(Debug, Clone)]
pub struct Model {
    name: Name,
    degree: usize,
    valid_from: f64,
    valid_to: f64,
    seg_start: Table<f64>,
    seg_degree: Table<u16>,
    coeffs: Table<f64>,
    legendre: Table<[f64; 3]>,
}

/// A coefficient file that could not be loaded: which file and why.
#[cfg(feature = "std")]
#[derive(Debug, thiserror::Error)]
pub enum ModelFileError {
    /// The file could not be read.
    #[error("cannot read model file {}: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a valid `.shc` or `.COF` model.
    #[error("model file {}: {source}", path.display())]
    Parse {
        /// The file.
        path: std::path::PathBuf,
        /// Where and what.
        source: ParseModelError,
    },
    /// Neither a built-in model's name nor an existing file ([`Model::load`]).
    #[error(
        "--model {:?} is neither igrf14, wmm2025 nor an existing .shc or .COF file",
        path.display().to_string()
    )]
    NotFound {
        /// What was given.
        path: std::path::PathBuf,
    },
}

impl Model {
    /// IGRF-14, valid 1900.0 to 2030.0, built in.
    ///
    /// ```
    /// assert_eq!(geomag::Model::igrf14().validity(), (1900.0, 2030.0));
    /// ```
    pub fn igrf14() -> Model {
        Model {
            name: Name::Static("igrf14"),
            degree: builtin::IGRF14_DEGREE,
            valid_from: builtin::IGRF14_VALID_FROM,
            valid_to: builtin::IGRF14_VALID_TO,
            seg_start: Table::Static(&builtin::IGRF14_SEG_START),
            seg_degree: Table::Static(&builtin::IGRF14_SEG_DEGREE),
            coeffs: Table::Static(&builtin::IGRF14_COEFFS),
            legendre: Table::Static(&builtin::BUILTIN_LEGENDRE),
        }
    }
    /// WMM2025, valid 2025.0 to 2030.0 (inclusive), built in.
    ///
    /// ```
    /// assert_eq!(geomag::Model::wmm2025().validity(), (2025.0, 2030.0));
    /// ```
    pub fn wmm2025() -> Model {
        Model {
            name: Name::Static("wmm2025"),
            degree: builtin::WMM2025_DEGREE,
            valid_from: builtin::WMM2025_VALID_FROM,
            valid_to: builtin::WMM2025_VALID_TO,
            seg_start: Table::Static(&builtin::WMM2025_SEG_START),
            seg_degree: Table::Static(&builtin::WMM2025_SEG_DEGREE),
            coeffs: Table::Static(&builtin::WMM2025_COEFFS),
            legendre: Table::Static(&builtin::BUILTIN_LEGENDRE),
        }
    }
    /// A built-in model by name, `igrf14` or `wmm2025` (ASCII case ignored).
    ///
    /// ```
    /// assert_eq!(geomag::Model::builtin("WMM2025").unwrap().name(), "wmm2025");
    /// assert!(geomag::Model::builtin("igrf13").is_none());
    /// ```
    pub fn builtin(name: &str) -> Option<Model> {
        if name.eq_ignore_ascii_case("igrf14") {
            Some(Model::igrf14())
        } else if name.eq_ignore_ascii_case("wmm2025") {
            Some(Model::wmm2025())
        } else {
            None
        }
    }
    /// A short name: `igrf14`, `wmm2025`, or the file's model name.
    pub fn name(&self) -> &str {
        match &self.name {
            Name::Static(s) => s,
            #[cfg(feature = "alloc")]
            Name::Owned(s) => s,
        }
    }
    /// First and last valid decimal year (both inclusive).
    pub fn validity(&self) -> (f64, f64) {
        (self.valid_from, self.valid_to)
    }
    /// Highest spherical-harmonic degree.
    ///
    /// ```
    /// assert_eq!(geomag::Model::wmm2025().degree(), 12);
    /// ```
    pub fn degree(&self) -> usize {
        self.degree
    }
    /// The field and its secular variation at `position` and `time`.
    ///
    /// ```
    /// use geomag::{DecimalYear, Geodetic, Model};
    /// let pole = Geodetic::new(90.0, 0.0, 0.0)?;
    /// let b = Model::wmm2025().field(&pole, DecimalYear::new(2025.0)?)?;
    /// assert!(b.y_nt.is_finite() && b.f_nt > 56_000.0);
    /// # Ok::<(), geomag::GeomagError>(())
    /// ```
    pub fn field(
        &self,
        position: &Geodetic,
        time: DecimalYear,
    ) -> Result<MagneticField, GeomagError> {
        self.field_ned(position, time).map(MagneticField::from_ned)
    }
    /// The NED field vector and its SV only (no H, F, D, I): the cheapest call.
    ///
    /// ```
    /// use geomag::{DecimalYear, Geodetic, Model};
    /// let p = Geodetic::new(45.5, -73.57, 0.05)?;
    /// let v = Model::igrf14().field_ned(&p, DecimalYear::new(2015.5)?)?;
    /// assert!(v.b_ned_nt[2] > 50_000.0);
    /// # Ok::<(), geomag::GeomagError>(())
    /// ```
    pub fn field_ned(
        &self,
        position: &Geodetic,
        time: DecimalYear,
    ) -> Result<FieldNed, GeomagError> {
        let t = time.value();
        let seg = self.segment(t)?;
        let (coeffs, degree, start) = self.segment_coeffs(seg);
        let at = synth::Spherical::from_geodetic(position);
        let (b, sv) = synth::synthesize(coeffs, &self.legendre, degree, t - start, &at);
        Ok(FieldNed {
            b_ned_nt: b,
            sv_ned_nt_per_yr: sv,
        })
    }

    /// The field and its secular variation at many points at once:
    /// `out[i]` is what [`Model::field`] gives for `positions[i]` at
    /// `times[i]`, to the bit. Points of the same time segment are
    /// synthesised together in SIMD lanes (8 with AVX-512, 4 with AVX2,
    /// chosen at run time; 2 portably), so a batch costs a fraction of the
    /// calls one by one. Nothing is allocated; the work is on one thread
    /// (split the slices to spread it).
    ///
    /// Every date is checked before anything is computed: on an error `out`
    /// is left as it was.
    ///
    /// ```
    /// use geomag::{DecimalYear, Geodetic, MagneticField, Model};
    /// let model = Model::igrf14();
    /// let positions = [Geodetic::new(45.5, -73.57, 0.05)?, Geodetic::new(-90.0, 0.0, 0.0)?];
    /// let times = [DecimalYear::new(2015.39)?, DecimalYear::new(1900.0)?];
    /// let mut out = [MagneticField::default(); 2];
    /// model.field_many(&positions, &times, &mut out).unwrap();
    /// assert_eq!(out[1], model.field(&positions[1], times[1])?);
    /// # Ok::<(), geomag::GeomagError>(())
    /// ```
    pub fn field_many(
        &self,
        positions: &[Geodetic],
        times: &[DecimalYear],
        out: &mut [MagneticField],
    ) -> Result<(), FieldManyError> {
        if positions.len() != times.len() || times.len() != out.len() {
            return Err(FieldManyError::LengthMismatch {
                positions: positions.len(),
                times: times.len(),
                outputs: out.len(),
            });
        }
        for (index, t) in times.iter().enumerate() {
            self.segment(t.value())
                .map_err(|source| FieldManyError::Point { index, source })?;
        }
        simd::field_many(self, positions, times, out);
        Ok(())
    }

    /// The time segment that holds decimal year `t`: the last one starting
    /// at or before `t` (the last segment also covers the end of validity).
    #[inline]
    fn segment(&self, t: f64) -> Result<usize, GeomagError> {
        if !(self.valid_from..=self.valid_to).contains(&t) {
            return Err(GeomagError::DateOutsideModel {
                year: t,
                valid_from: self.valid_from,
                valid_to: self.valid_to,
            });
        }
        Ok(self
            .seg_start
            .partition_point(|&s| s <= t)
            .saturating_sub(1))
    }

    /// A segment's coefficients, degree and start year.
    #[inline]
    fn segment_coeffs(&self, seg: usize) -> (&[f64], usize, f64) {
        let stride = table::pair_count(self.degree) * table::VALUES_PER_PAIR;
        (
            &self.coeffs[seg * stride..(seg + 1) * stride],
            usize::from(self.seg_degree[seg]),
            self.seg_start[seg],
        )
    }

    #[cfg(feature = "alloc")]
    fn from_parsed(p: parse::ParsedModel) -> Model {
        let legendre = if p.degree <= builtin::BUILTIN_LEGENDRE_DEGREE {
            Table::Static(&builtin::BUILTIN_LEGENDRE[..table::pair_count(p.degree)])
        } else {
            let mut v = alloc::vec::Vec::with_capacity(table::pair_count(p.degree));
            for n in 1..=p.degree {
                for m in 0..=n {
                    v.push(table::legendre_constants(n, m));
                }
            }
            Table::Owned(v)
        };
        Model {
            name: Name::Owned(p.name),
            degree: p.degree,
            valid_from: p.valid_from,
            valid_to: p.valid_to,
            seg_start: Table::Owned(p.seg_start),
            seg_degree: Table::Owned(p.seg_degree),
            coeffs: Table::Owned(p.coeffs),
            legendre,
        }
    }

    /// Reads a `.shc` coefficient file (IGRF style: piecewise linear between
    /// epochs, valid from the first to the last epoch). Named `shc`.
    ///
    /// ```
    /// let text = "1 1 2 2 5\n 2020.0 2025.0\n1 0 -29000 -28950\n1 1 -1500 -1450\n1 -1 4600 4500\n";
    /// let m = geomag::Model::parse_shc(text).unwrap();
    /// assert_eq!((m.validity(), m.degree()), ((2020.0, 2025.0), 1));
    /// ```
    #[cfg(feature = "alloc")]
    pub fn parse_shc(text: &str) -> Result<Model, ParseModelError> {
        parse::parse_shc(text).map(Model::from_parsed)
    }
    /// Reads a `.COF` coefficient file (WMM style: epoch values and SV, valid
    /// 5 years from the epoch). Named after the header's model name.
    ///
    /// ```
    /// let text = "2025.0 TEST 01/01/2025\n1 0 -29000 0 10 0\n1 1 -1500 4500 9 -20\n";
    /// let m = geomag::Model::parse_cof(text).unwrap();
    /// assert_eq!((m.name(), m.validity()), ("TEST", (2025.0, 2030.0)));
    /// ```
    #[cfg(feature = "alloc")]
    pub fn parse_cof(text: &str) -> Result<Model, ParseModelError> {
        parse::parse_cof(text).map(Model::from_parsed)
    }
    /// Reads a `.shc` or `.COF` file, telling them apart by the header (a
    /// `.COF` header has a model name after the epoch).
    #[cfg(feature = "alloc")]
    pub fn parse(text: &str) -> Result<Model, ParseModelError> {
        if parse::looks_like_cof(text) {
            Model::parse_cof(text)
        } else {
            Model::parse_shc(text)
        }
    }
    /// Loads a coefficient file: `.shc` or `.cof` by extension (any case),
    /// otherwise by its header. A `.shc` model is named after the file stem.
    ///
    /// ```no_run
    /// let m = geomag::Model::from_path("data/IGRF14.shc").unwrap();
    /// assert_eq!(m.name(), "IGRF14");
    /// ```
    #[cfg(feature = "std")]
    pub fn from_path(path: impl AsRef<std::path::Path>) -> Result<Model, ModelFileError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ModelFileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        let parsed = if ext.eq_ignore_ascii_case("shc") {
            Model::parse_shc(&text)
        } else if ext.eq_ignore_ascii_case("cof") {
            Model::parse_cof(&text)
        } else {
            Model::parse(&text)
        };
        let mut model = parsed.map_err(|source| ModelFileError::Parse {
            path: path.to_path_buf(),
            source,
        })?;
        if model.name() == "shc" {
            if let Some(stem) = path.file_stem().and_then(|s| s.to_str()) {
                model.name = Name::Owned(stem.into());
            }
        }
        Ok(model)
    }
    /// A built-in model by name ([`Model::builtin`]), else the coefficient
    /// file at that path ([`Model::from_path`]): what the binary's `--model`
    /// and the Python package's `model=` take.
    ///
    /// ```
    /// assert_eq!(geomag::Model::load("igrf14").unwrap().name(), "igrf14");
    /// let e = geomag::Model::load("nosuch.cof").unwrap_err();
    /// assert!(e.to_string().contains("neither igrf14, wmm2025 nor an existing"));
    /// ```
    #[cfg(feature = "std")]
    pub fn load(spec: impl AsRef<std::path::Path>) -> Result<Model, ModelFileError> {
        let path = spec.as_ref();
        if let Some(m) = path.to_str().and_then(Model::builtin) {
            return Ok(m);
        }
        if !path.exists() {
            return Err(ModelFileError::NotFound {
                path: path.to_path_buf(),
            });
        }
        Model::from_path(path)
    }
}
