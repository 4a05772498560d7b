//! Where a sample was taken.

use geomag::{Geodetic, GeomagError};
use serde::{Deserialize, Serialize};

/// A WGS84 position as logs and files carry it: degrees, and metres above
/// the ellipsoid. Not validated: [`Position::geodetic`] validates it for the
/// field model, which works in kilometres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Position {
    /// Geodetic latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees east, -180..=180.
    pub lon_deg: f64,
    /// Height above the WGS84 ellipsoid, metres.
    pub height_m: f64,
}

impl Position {
    /// The field model's position (latitude in -90..=90 degrees, all
    /// finite), height converted to kilometres.
    ///
    /// ```
    /// let p = magtypes::Position { lat_deg: 45.5, lon_deg: -73.57, height_m: 50.0 };
    /// assert_eq!(p.geodetic()?.height_km(), 0.05);
    /// assert!(magtypes::Position { lat_deg: 91.0, ..p }.geodetic().is_err());
    /// # Ok::<(), geomag::GeomagError>(())
    /// ```
    pub fn geodetic(&self) -> Result<Geodetic, GeomagError> {
        Geodetic::new(self.lat_deg, self.lon_deg, self.height_m / 1000.0)
    }
}
