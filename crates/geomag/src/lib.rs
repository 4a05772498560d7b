//! The geomagnetic field model: IGRF-14 and WMM2025 (built in) and any `.shc`
//! or `.COF` coefficient file, evaluated in f64 at a geodetic WGS84 point.
//!
//! SKELETON: the public API below is the contract other crates code against;
//! the bodies are being written (issue 2).
#![cfg_attr(not(feature = "std"), no_std)]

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
    #[error("cannot read {0:?} as a decimal year, a date (2015-05-25) or an RFC 3339 UTC time")]
    BadDate(
        /// What was wrong with it.
        &'static str,
    ),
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
    /// all values finite, height within the supported range.
    pub fn new(lat_deg: f64, lon_deg: f64, height_km: f64) -> Result<Self, GeomagError> {
        let _ = (lat_deg, lon_deg, height_km);
        todo!("issue 2")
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
    pub fn new(year: f64) -> Result<Self, GeomagError> {
        let _ = year;
        todo!("issue 2")
    }
    /// From a UTC calendar date and time of day.
    pub fn from_utc(year: i32, month: u32, day: u32, hour: u32, minute: u32, second: f64) -> Result<Self, GeomagError> {
        let _ = (year, month, day, hour, minute, second);
        todo!("issue 2")
    }
    /// From seconds since 1970-01-01T00:00:00Z (UTC, no leap seconds).
    pub fn from_unix_seconds(unix_s: f64) -> Result<Self, GeomagError> {
        let _ = unix_s;
        todo!("issue 2")
    }
    /// Reads `2015.394`, `2015-05-25` or an RFC 3339 UTC time `2015-05-25T13:45:00Z`.
    pub fn parse(text: &str) -> Result<Self, GeomagError> {
        let _ = text;
        todo!("issue 2")
    }
    /// The decimal year as a number.
    pub fn value(self) -> f64 {
        self.0
    }
}

/// Parses an RFC 3339 UTC time (`2015-05-25T13:45:00Z`, `+00:00` offsets and
/// other offsets accepted) to seconds since the Unix epoch.
pub fn parse_rfc3339_unix_seconds(text: &str) -> Result<f64, GeomagError> {
    let _ = text;
    todo!("issue 2")
}

/// A spherical-harmonic main-field model with its secular variation.
#[derive(Debug, Clone)]
pub struct Model {
    _private: (),
}

impl Model {
    /// IGRF-14, valid 1900.0 to 2030.0, built in.
    pub fn igrf14() -> Model {
        todo!("issue 2")
    }
    /// WMM2025, valid 2025.0 to 2030.0, built in.
    pub fn wmm2025() -> Model {
        todo!("issue 2")
    }
    /// A short name: `igrf14`, `wmm2025`, or the file's model name.
    pub fn name(&self) -> &str {
        todo!("issue 2")
    }
    /// First and last valid decimal year.
    pub fn validity(&self) -> (f64, f64) {
        todo!("issue 2")
    }
    /// The field and its secular variation at `position` and `time`.
    pub fn field(&self, position: &Geodetic, time: DecimalYear) -> Result<MagneticField, GeomagError> {
        let _ = (position, time);
        todo!("issue 2")
    }
}
