//! Spherical-harmonic synthesis of the field and its secular variation in one
//! pass, and the WGS84 geodetic <-> geocentric geometry around it.
//!
//! The associated Legendre functions for m >= 1 are carried as
//! `Q(n,m) = P(n,m) / sin(theta)`. Every term then stays finite at the
//! geographic poles, where the east component needs `m P(n,m) / sin(theta)`,
//! and the result there is the limit along the given meridian without any
//! special case.
//!
//! The code is generic over [`Lanes`]: `f64` for one point, a
//! [`crate::lanes::Pack`] for several points of the same time segment at
//! once. Only the sines and cosines of the inputs come from the maths library
//! ([`trig`]); everything after them is IEEE arithmetic in one fixed order,
//! so a point gets the same bits alone or in a pack.

use crate::lanes::Lanes;
use crate::math;
use crate::table::{pair_index, VALUES_PER_PAIR};
use crate::Geodetic;

/// WGS84 semi-major axis, km.
pub const WGS84_A_KM: f64 = 6378.137;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// Reference radius of IGRF and WMM, km.
pub const REFERENCE_RADIUS_KM: f64 = 6371.2;

/// The sines and cosines of a position, the only transcendental functions
/// the synthesis needs: `[sin_lat, cos_lat, sin_lon, cos_lon]`.
#[inline]
pub(crate) fn trig(p: &Geodetic) -> [f64; 4] {
    let lat = p.lat_deg();
    // cos(pi/2) is 6e-17 in f64; the exact pole keeps sin(theta) = 0.
    let (sin_lat, cos_lat) = if lat.abs() == 90.0 {
        (lat.signum(), 0.0)
    } else {
        math::sin_cos(lat.to_radians())
    };
    let (sin_lon, cos_lon) = math::sin_cos(p.lon_deg().to_radians());
    [sin_lat, cos_lat, sin_lon, cos_lon]
}

/// A point in geocentric spherical coordinates with what the rotation back to
/// the geodetic frame needs.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Spherical<T> {
    r_km: T,
    cos_theta: T,
    sin_theta: T,
    cos_lon: T,
    sin_lon: T,
    /// Geodetic minus geocentric latitude.
    cos_delta: T,
    sin_delta: T,
}

impl<T: Lanes> Spherical<T> {
    /// From the sines and cosines of [`trig`] and the height above the
    /// ellipsoid (km).
    #[inline(always)]
    pub(crate) fn new([sin_lat, cos_lat, sin_lon, cos_lon]: [T; 4], h: T) -> Spherical<T> {
        let e2 = T::splat(WGS84_F * (2.0 - WGS84_F));
        let one = T::splat(1.0);
        let n = T::splat(WGS84_A_KM) / (one - e2 * sin_lat * sin_lat).sqrt();
        let rho = (n + h) * cos_lat;
        let z = (n * (one - e2) + h) * sin_lat;
        let r = (rho * rho + z * z).sqrt();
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
    #[inline(always)]
    fn to_geodetic(self, v: [T; 3]) -> [T; 3] {
        [
            v[0] * self.cos_delta + v[2] * self.sin_delta,
            v[1],
            -v[0] * self.sin_delta + v[2] * self.cos_delta,
        ]
    }
}

impl Spherical<f64> {
    pub(crate) fn from_geodetic(p: &Geodetic) -> Spherical<f64> {
        Spherical::new(trig(p), p.height_km())
    }
}

/// Running sums over n for one order m of the segment's four values per
/// pair (`g`, `h` and their slopes `gd`, `hd`), weighted by dP/dtheta (x),
/// P/sin(theta) (y) and (n+1) P (z).
struct Sums<T> {
    x: [T; 4],
    y: [T; 4],
    z: [T; 4],
}

impl<T: Lanes> Sums<T> {
    #[inline(always)]
    fn zero() -> Self {
        let z = [T::splat(0.0); 4];
        Sums { x: z, y: z, z }
    }
    #[inline(always)]
    fn add(&mut self, c: &[f64; 4], kdp: T, kq: T, kp: T) {
        for (i, &ci) in c.iter().enumerate() {
            let ci = T::splat(ci);
            self.x[i] = self.x[i] + kdp * ci;
            self.y[i] = self.y[i] + kq * ci;
            self.z[i] = self.z[i] + kp * ci;
        }
    }
}

/// Field and SV (geodetic NED, nT and nT/yr) of one time segment's
/// coefficients `coeffs` (layout of [`crate::table`]) at `dt` years after
/// the segment start, summed to `degree`.
#[inline(always)]
pub(crate) fn synthesize<T: Lanes>(
    coeffs: &[f64],
    legendre: &[[f64; 3]],
    degree: usize,
    dt: T,
    at: &Spherical<T>,
) -> ([T; 3], [T; 3]) {
    let pairs = crate::table::pair_count(degree);
    let coeffs = &coeffs[..pairs * VALUES_PER_PAIR];
    let legendre = &legendre[..pairs];
    let (x, s) = (at.cos_theta, at.sin_theta);
    let ar = T::splat(REFERENCE_RADIUS_KM) / at.r_km;
    let ar3 = ar * ar * ar;
    // The sums are linear in the coefficients, so they are taken over the
    // segment's start values and slopes as stored; the field at t is then
    // S(start) + dt S(slope) and the SV is S(slope).
    let coeff = |idx: usize| -> &[f64; 4] {
        let c = &coeffs[idx * VALUES_PER_PAIR..(idx + 1) * VALUES_PER_PAIR];
        c.try_into().expect("4 values per pair")
    };
    let zero = T::splat(0.0);
    // Geocentric north, east, down: field in [0], SV in [1].
    let mut b = [[zero; 3]; 2];

    // m = 0: P(n,0) and its derivative by recursion (no division by sin);
    // only g and its slope are used (h is 0 and there is no east term).
    {
        let (mut p1, mut p2, mut d1, mut d2) = (T::splat(1.0), zero, zero, zero);
        let mut k = ar3;
        let (mut sx, mut sz) = ([zero; 2], [zero; 2]);
        let mut n1 = T::splat(2.0);
        for n in 1..=degree {
            let idx = pair_index(n, 0);
            let [a, bb, _] = legendre[idx];
            let (a, bb) = (T::splat(a), T::splat(bb));
            let p = a * x * p1 - bb * p2;
            let dp = a * (x * d1 - s * p1) - bb * d2;
            let (kdp, kp) = (k * dp, k * p * n1);
            let c = coeff(idx);
            for (i, ci) in [c[0], c[2]].into_iter().enumerate() {
                sx[i] = sx[i] + kdp * T::splat(ci);
                sz[i] = sz[i] + kp * T::splat(ci);
            }
            (p2, p1, d2, d1) = (p1, p, d1, dp);
            k = k * ar;
            n1 = n1 + T::splat(1.0);
        }
        b[0][0] = b[0][0] + (sx[0] + dt * sx[1]);
        b[0][2] = b[0][2] - (sz[0] + dt * sz[1]);
        b[1][0] = b[1][0] + sx[1];
        b[1][2] = b[1][2] - sz[1];
    }

    // m >= 1: Q(n,m) = P(n,m)/sin(theta); dP/dtheta = n cos(theta) Q(n,m) - c Q(n-1,m).
    let (mut cos_m, mut sin_m) = (T::splat(1.0), zero);
    let mut q_mm = T::splat(1.0);
    let mut k_mm = ar3;
    for m in 1..=degree {
        (cos_m, sin_m) = (
            cos_m * at.cos_lon - sin_m * at.sin_lon,
            sin_m * at.cos_lon + cos_m * at.sin_lon,
        );
        let mut idx = pair_index(m, m);
        if m >= 2 {
            q_mm = q_mm * (T::splat(legendre[idx][0]) * s);
            k_mm = k_mm * ar;
        }
        let mut sums = Sums::zero();
        let (mut q, mut q1, mut q2) = (q_mm, zero, zero);
        let mut k = k_mm;
        let mf = m as f64;
        // n and n + 1 as floats, counted up exactly.
        let (mut nf, mut n1) = (T::splat(mf), T::splat(mf + 1.0));
        for n in m..=degree {
            let [a, bb, c] = legendre[idx];
            if n > m {
                q = T::splat(a) * x * q1 - T::splat(bb) * q2;
            }
            let dp = nf * x * q - T::splat(c) * q1;
            let kq = k * q;
            sums.add(coeff(idx), k * dp, kq, kq * s * n1);
            (q2, q1) = (q1, q);
            k = k * ar;
            idx += n + 1;
            nf = n1;
            n1 = n1 + T::splat(1.0);
        }
        let mf = T::splat(mf);
        let at_t = |v: &[T; 4]| [v[0] + dt * v[2], v[1] + dt * v[3], v[2], v[3]];
        let (sx, sy, sz) = (at_t(&sums.x), at_t(&sums.y), at_t(&sums.z));
        for (out, i) in [(0, 0), (1, 2)] {
            let (g, h) = (i, i + 1);
            b[out][0] = b[out][0] + (sx[g] * cos_m + sx[h] * sin_m);
            b[out][1] = b[out][1] + mf * (sy[g] * sin_m - sy[h] * cos_m);
            b[out][2] = b[out][2] - (sz[g] * cos_m + sz[h] * sin_m);
        }
    }
    (at.to_geodetic(b[0]), at.to_geodetic(b[1]))
}
