//! Spherical-harmonic synthesis of the field and its secular variation in one
//! pass, and the WGS84 geodetic <-> geocentric geometry around it.
//!
//! The associated Legendre functions for m >= 1 are carried as
//! `Q(n,m) = P(n,m) / sin(theta)`. Every term then stays finite at the
//! geographic poles, where the east component needs `m P(n,m) / sin(theta)`,
//! and the result there is the limit along the given meridian without any
//! special case.

use crate::math;
use crate::table::{pair_index, VALUES_PER_PAIR};
use crate::Geodetic;

/// WGS84 semi-major axis, km.
pub const WGS84_A_KM: f64 = 6378.137;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// Reference radius of IGRF and WMM, km.
pub const REFERENCE_RADIUS_KM: f64 = 6371.2;

/// A point in geocentric spherical coordinates with what the rotation back to
/// the geodetic frame needs.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Spherical {
    r_km: f64,
    cos_theta: f64,
    sin_theta: f64,
    cos_lon: f64,
    sin_lon: f64,
    /// Geodetic minus geocentric latitude.
    cos_delta: f64,
    sin_delta: f64,
}

impl Spherical {
    pub(crate) fn from_geodetic(p: &Geodetic) -> Spherical {
        let lat = p.lat_deg();
        // cos(pi/2) is 6e-17 in f64; the exact pole keeps sin(theta) = 0.
        let (sin_lat, cos_lat) = if lat.abs() == 90.0 {
            (lat.signum(), 0.0)
        } else {
            math::sin_cos(lat.to_radians())
        };
        let (sin_lon, cos_lon) = math::sin_cos(p.lon_deg().to_radians());
        let e2 = WGS84_F * (2.0 - WGS84_F);
        let h = p.height_km();
        let n = WGS84_A_KM / math::sqrt(1.0 - e2 * sin_lat * sin_lat);
        let rho = (n + h) * cos_lat;
        let z = (n * (1.0 - e2) + h) * sin_lat;
        let r = math::sqrt(rho * rho + z * z);
        let cos_theta = z / r;
        let sin_theta = rho / r;
        Spherical {
            r_km: r,
            cos_theta,
            sin_theta,
            cos_lon,
            sin_lon,
            // cos(psi) = sin(theta), sin(psi) = cos(theta) for geocentric latitude psi.
            cos_delta: cos_lat * sin_theta + sin_lat * cos_theta,
            sin_delta: sin_lat * sin_theta - cos_lat * cos_theta,
        }
    }

    /// Geocentric (north, east, down) to geodetic NED.
    #[inline]
    fn to_geodetic(self, v: [f64; 3]) -> [f64; 3] {
        [
            v[0] * self.cos_delta + v[2] * self.sin_delta,
            v[1],
            -v[0] * self.sin_delta + v[2] * self.cos_delta,
        ]
    }
}

/// Running sums over n for one order m: field (`g`, `h`) and SV (`gd`, `hd`)
/// weighted by dP/dtheta (x), P/sin(theta) (y) and (n+1) P (z).
#[derive(Default)]
struct Sums {
    x: [f64; 4],
    y: [f64; 4],
    z: [f64; 4],
}

impl Sums {
    #[inline(always)]
    fn add(&mut self, c: [f64; 4], kdp: f64, kq: f64, kp: f64) {
        for (i, ci) in c.into_iter().enumerate() {
            self.x[i] += kdp * ci;
            self.y[i] += kq * ci;
            self.z[i] += kp * ci;
        }
    }
}

/// Field and SV (geodetic NED, nT and nT/yr) of one time segment's
/// coefficients `coeffs` (layout of [`crate::table`]) at `dt` years after
/// the segment start, summed to `degree`.
pub(crate) fn synthesize(
    coeffs: &[f64],
    legendre: &[[f64; 3]],
    degree: usize,
    dt: f64,
    at: &Spherical,
) -> ([f64; 3], [f64; 3]) {
    let pairs = crate::table::pair_count(degree);
    let coeffs = &coeffs[..pairs * VALUES_PER_PAIR];
    let legendre = &legendre[..pairs];
    let (x, s) = (at.cos_theta, at.sin_theta);
    let ar = REFERENCE_RADIUS_KM / at.r_km;
    let ar3 = ar * ar * ar;
    // The sums are linear in the coefficients, so they are taken over the
    // segment's start values and slopes as stored; the field at t is then
    // S(start) + dt S(slope) and the SV is S(slope).
    let coeff = |idx: usize| -> [f64; 4] {
        let c = &coeffs[idx * VALUES_PER_PAIR..(idx + 1) * VALUES_PER_PAIR];
        [c[0], c[1], c[2], c[3]]
    };
    // Geocentric north, east, down: field in [0], SV in [1].
    let mut b = [[0.0f64; 3]; 2];

    // m = 0: P(n,0) and its derivative by recursion (no division by sin).
    {
        let (mut p1, mut p2, mut d1, mut d2) = (1.0, 0.0, 0.0, 0.0);
        let mut k = ar3;
        let mut sums = Sums::default();
        for n in 1..=degree {
            let idx = pair_index(n, 0);
            let [a, bb, _] = legendre[idx];
            let p = a * x * p1 - bb * p2;
            let dp = a * (x * d1 - s * p1) - bb * d2;
            sums.add(coeff(idx), k * dp, 0.0, k * p * (n as f64 + 1.0));
            (p2, p1, d2, d1) = (p1, p, d1, dp);
            k *= ar;
        }
        b[0][0] += sums.x[0] + dt * sums.x[2];
        b[0][2] -= sums.z[0] + dt * sums.z[2];
        b[1][0] += sums.x[2];
        b[1][2] -= sums.z[2];
    }

    // m >= 1: Q(n,m) = P(n,m)/sin(theta); dP/dtheta = n cos(theta) Q(n,m) - c Q(n-1,m).
    let (mut cos_m, mut sin_m) = (1.0f64, 0.0f64);
    let mut q_mm = 1.0;
    let mut k_mm = ar3;
    for m in 1..=degree {
        (cos_m, sin_m) = (
            cos_m * at.cos_lon - sin_m * at.sin_lon,
            sin_m * at.cos_lon + cos_m * at.sin_lon,
        );
        let mut idx = pair_index(m, m);
        if m >= 2 {
            q_mm *= legendre[idx][0] * s;
            k_mm *= ar;
        }
        let mut sums = Sums::default();
        let (mut q, mut q1, mut q2) = (q_mm, 0.0, 0.0);
        let mut k = k_mm;
        for n in m..=degree {
            let [a, bb, c] = legendre[idx];
            if n > m {
                q = a * x * q1 - bb * q2;
            }
            let dp = n as f64 * x * q - c * q1;
            let kq = k * q;
            sums.add(coeff(idx), k * dp, kq, kq * s * (n as f64 + 1.0));
            (q2, q1) = (q1, q);
            k *= ar;
            idx += n + 1;
        }
        let mf = m as f64;
        let at_t = |v: &[f64; 4]| [v[0] + dt * v[2], v[1] + dt * v[3], v[2], v[3]];
        let (sx, sy, sz) = (at_t(&sums.x), at_t(&sums.y), at_t(&sums.z));
        for (out, i) in [(0, 0), (1, 2)] {
            let (g, h) = (i, i + 1);
            b[out][0] += sx[g] * cos_m + sx[h] * sin_m;
            b[out][1] += mf * (sy[g] * sin_m - sy[h] * cos_m);
            b[out][2] -= sz[g] * cos_m + sz[h] * sin_m;
        }
    }
    (at.to_geodetic(b[0]), at.to_geodetic(b[1]))
}
