//! The reference field per sample: the model evaluated once per GPS fix (or
//! at a fixed place at the first and last time), then interpolated linearly
//! in time to every sample, so a 50 Hz log costs one model evaluation per fix,
//! not one per sample.
//!
//! Linear interpolation over one fix interval is far below the sensor noise:
//! along a car route the field changes by a few nT per kilometre.

use geomag::{DecimalYear, Geodetic, MagneticField, Model};
use serde::{Deserialize, Serialize};

use crate::error::CalibError;

/// One GPS fix (or a fixed location at one time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixTime {
    /// The log's time of the fix, seconds (the `t_s` axis samples use).
    pub t_s: f64,
    /// The fix's UTC time, seconds since the Unix epoch.
    pub unix_s: f64,
    /// Where the fix is.
    pub position: Geodetic,
}

/// The reference field at one instant, geodetic NED frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReferencePoint {
    /// Field vector (north, east, down), nT.
    pub ned_nt: [f64; 3],
    /// Total intensity F, nT (interpolated from the model's F at the fixes).
    pub f_nt: f64,
    /// Declination, degrees east of north (from the interpolated vector).
    pub d_deg: f64,
    /// Inclination, degrees, positive down (from the interpolated vector).
    pub i_deg: f64,
}

impl ReferencePoint {
    fn from_field(f: &MagneticField) -> ReferencePoint {
        ReferencePoint {
            ned_nt: [f.x_nt, f.y_nt, f.z_nt],
            f_nt: f.f_nt,
            d_deg: f.d_deg,
            i_deg: f.i_deg,
        }
    }
}

/// The model's field at a sequence of fixes, for interpolation in time.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceTrack {
    t_s: Vec<f64>,
    ned_nt: Vec<[f64; 3]>,
    f_nt: Vec<f64>,
}

impl ReferenceTrack {
    /// Evaluates `model` once per fix. Fixes must be in increasing `t_s`
    /// (equal times are merged, the first kept); a date outside the model
    /// comes back as [`CalibError::Model`].
    ///
    /// ```
    /// use calib::reference::{FixTime, ReferenceTrack};
    /// use geomag::{Geodetic, Model};
    /// let here = Geodetic::new(45.5, -73.57, 0.05)?;
    /// let t0 = 1_432_562_400.0; // 2015-05-25T14:00:00Z
    /// let fixes = [FixTime { t_s: 0.0, unix_s: t0, position: here },
    ///              FixTime { t_s: 600.0, unix_s: t0 + 600.0, position: here }];
    /// let track = ReferenceTrack::from_fixes(&Model::igrf14(), &fixes)?;
    /// let mut cursor = track.interpolator();
    /// let p = cursor.at(300.0);
    /// // IGRF-14 in Montreal that day: F 54,043 nT, D -14.6 deg, I 70.2 deg.
    /// assert!((p.f_nt - 54_043.0).abs() < 1.0 && (p.i_deg - 70.2).abs() < 0.1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn from_fixes(model: &Model, fixes: &[FixTime]) -> Result<ReferenceTrack, CalibError> {
        ReferenceTrack::from_fix_fn(model, fixes.len(), |i| fixes[i])
    }

    /// [`ReferenceTrack::from_fixes`] of `n` fixes, fix `i` given by
    /// `fix(i)`: for a caller that holds its fixes in a form of its own,
    /// so that they are not copied all at once.
    ///
    /// ```
    /// use calib::reference::{FixTime, ReferenceTrack};
    /// use geomag::{Geodetic, Model};
    /// let fix = |i: usize| FixTime {
    ///     t_s: i as f64,
    ///     unix_s: 1_432_562_400.0 + i as f64,
    ///     position: Geodetic::new(45.5 + i as f64 * 1e-4, -73.57, 0.05).unwrap(),
    /// };
    /// let fixes: Vec<FixTime> = (0..3).map(fix).collect();
    /// let model = Model::igrf14();
    /// let a = ReferenceTrack::from_fix_fn(&model, 3, fix)?;
    /// assert_eq!(a, ReferenceTrack::from_fixes(&model, &fixes)?);
    /// # Ok::<(), calib::CalibError>(())
    /// ```
    pub fn from_fix_fn(
        model: &Model,
        n: usize,
        fix: impl Fn(usize) -> FixTime + Sync,
    ) -> Result<ReferenceTrack, CalibError> {
        use rayon::prelude::*;
        // Chunks of points through the model's batch synthesis, in parallel:
        // each point's bits are those of `Model::field`.
        const CHUNK: usize = 1024;
        let validity = model.validity();
        let mut times = Vec::with_capacity(n);
        for index in 0..n {
            let fix = fix(index);
            if !(fix.t_s.is_finite() && fix.unix_s.is_finite()) {
                return Err(CalibError::NotFinite {
                    what: "gps fix time",
                    index,
                });
            }
            let t = DecimalYear::from_unix_seconds(fix.unix_s)?;
            if !(validity.0..=validity.1).contains(&t.value()) {
                // The model's own error for the first date it does not cover.
                model.field(&fix.position, t)?;
            }
            times.push(t);
        }
        if n == 0 {
            return ReferenceTrack::from_points(&[]);
        }
        // A block of fixes at a time, so that the model's full output (14
        // numbers a point) is held for one block, not for every fix.
        const BLOCK: usize = 64 * CHUNK;
        let mut track = ReferenceTrack::with_capacity(n);
        let mut fields = vec![MagneticField::default(); BLOCK.min(n)];
        for first in (0..n).step_by(BLOCK) {
            let len = BLOCK.min(n - first);
            let out = &mut fields[..len];
            out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, out)| {
                let start = first + c * CHUNK;
                let points = start..start + out.len();
                let p: Vec<Geodetic> = points.clone().map(|i| fix(i).position).collect();
                model
                    .field_many(&p, &times[points], out)
                    .expect("every date was checked above");
            });
            for (k, field) in out.iter().enumerate() {
                let index = first + k;
                track.push(index, fix(index).t_s, &ReferencePoint::from_field(field))?;
            }
        }
        track.shrink_to_fit();
        Ok(track)
    }

    /// A fixed location: the model at the first and the last time only.
    pub fn fixed_location(
        model: &Model,
        position: Geodetic,
        (t0_s, unix0_s): (f64, f64),
        (t1_s, unix1_s): (f64, f64),
    ) -> Result<ReferenceTrack, CalibError> {
        let fixes = [
            FixTime {
                t_s: t0_s,
                unix_s: unix0_s,
                position,
            },
            FixTime {
                t_s: t1_s,
                unix_s: unix1_s,
                position,
            },
        ];
        ReferenceTrack::from_fixes(model, &fixes)
    }

    /// From field values already known at times `t_s` (any source).
    pub fn from_points(points: &[(f64, ReferencePoint)]) -> Result<ReferenceTrack, CalibError> {
        if points.is_empty() {
            return Err(CalibError::TooFewSamples {
                what: "gps fixes for the reference field",
                needed: 1,
                got: 0,
            });
        }
        let mut track = ReferenceTrack::with_capacity(points.len());
        for (index, (t, p)) in points.iter().enumerate() {
            track.push(index, *t, p)?;
        }
        Ok(track)
    }

    fn with_capacity(n: usize) -> ReferenceTrack {
        ReferenceTrack {
            t_s: Vec::with_capacity(n),
            ned_nt: Vec::with_capacity(n),
            f_nt: Vec::with_capacity(n),
        }
    }

    fn shrink_to_fit(&mut self) {
        self.t_s.shrink_to_fit();
        self.ned_nt.shrink_to_fit();
        self.f_nt.shrink_to_fit();
    }

    /// Appends point `index` of a sequence (a time equal to the last is
    /// merged, the first kept).
    fn push(&mut self, index: usize, t: f64, p: &ReferencePoint) -> Result<(), CalibError> {
        if !t.is_finite() {
            return Err(CalibError::NotFinite {
                what: "gps fix time",
                index,
            });
        }
        if !(p.f_nt.is_finite() && p.ned_nt.iter().all(|v| v.is_finite())) {
            return Err(CalibError::NotFinite {
                what: "reference field",
                index,
            });
        }
        match self.t_s.last() {
            Some(&last) if t < last => {
                return Err(CalibError::TimeNotIncreasing {
                    what: "gps fixes",
                    index,
                    t_s: t,
                });
            }
            Some(&last) if t == last => return Ok(()),
            _ => {}
        }
        self.t_s.push(t);
        self.ned_nt.push(p.ned_nt);
        self.f_nt.push(p.f_nt);
        Ok(())
    }

    /// Number of distinct fix times.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Never true: construction needs at least one fix.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The field at `t_s` by binary search, O(log n). Before the first fix or
    /// after the last, the nearest fix's field is held.
    pub fn at(&self, t_s: f64) -> ReferencePoint {
        let k = self.t_s.partition_point(|&t| t <= t_s).saturating_sub(1);
        self.interpolate(k, t_s)
    }

    /// A cursor for samples in increasing time: O(1) amortised per sample.
    pub fn interpolator(&self) -> Interpolator<'_> {
        Interpolator { track: self, k: 0 }
    }

    /// The field at `t_s`, searching from the fix interval `hint` (0 at
    /// first) and leaving it there: O(1) amortised for times in increasing
    /// order, as [`Interpolator`], for a caller that owns the track.
    ///
    /// ```
    /// # use calib::reference::{ReferencePoint, ReferenceTrack};
    /// let p = |x: f64| ReferencePoint { ned_nt: [x, 0.0, 0.0], f_nt: x, d_deg: 0.0, i_deg: 0.0 };
    /// let track = ReferenceTrack::from_points(&[(0.0, p(100.0)), (1.0, p(200.0))])?;
    /// let mut hint = 0;
    /// assert_eq!(track.at_from(&mut hint, 0.25).f_nt, 125.0);
    /// # Ok::<(), calib::CalibError>(())
    /// ```
    pub fn at_from(&self, hint: &mut usize, t_s: f64) -> ReferencePoint {
        let t = &self.t_s;
        if t_s < t[*hint] {
            *hint = t.partition_point(|&x| x <= t_s).saturating_sub(1);
        }
        while *hint + 1 < t.len() && t[*hint + 1] <= t_s {
            *hint += 1;
        }
        self.interpolate(*hint, t_s)
    }

    /// Interpolates on the interval starting at fix `k`.
    fn interpolate(&self, k: usize, t_s: f64) -> ReferencePoint {
        let last = self.t_s.len() - 1;
        let (ned, f) = if k >= last || t_s <= self.t_s[k] {
            let k = if t_s <= self.t_s[0] { 0 } else { k.min(last) };
            (self.ned_nt[k], self.f_nt[k])
        } else {
            let u = ((t_s - self.t_s[k]) / (self.t_s[k + 1] - self.t_s[k])).clamp(0.0, 1.0);
            let (a, b) = (self.ned_nt[k], self.ned_nt[k + 1]);
            let lerp = |x: f64, y: f64| x + u * (y - x);
            (
                [lerp(a[0], b[0]), lerp(a[1], b[1]), lerp(a[2], b[2])],
                lerp(self.f_nt[k], self.f_nt[k + 1]),
            )
        };
        let h = ned[0].hypot(ned[1]);
        ReferencePoint {
            ned_nt: ned,
            f_nt: f,
            d_deg: ned[1].atan2(ned[0]).to_degrees(),
            i_deg: ned[2].atan2(h).to_degrees(),
        }
    }
}

/// A forward-moving cursor over a [`ReferenceTrack`]. Times that go
/// backwards are still answered correctly (by a search), just not in O(1).
#[derive(Debug, Clone)]
pub struct Interpolator<'a> {
    track: &'a ReferenceTrack,
    k: usize,
}

impl Interpolator<'_> {
    /// The field at `t_s`.
    pub fn at(&mut self, t_s: f64) -> ReferencePoint {
        self.track.at_from(&mut self.k, t_s)
    }
}

/// `--reference sphere`: a constant field magnitude for logs with no location,
/// in the data's unit, and no field vector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SphereReference {
    /// The constant magnitude, data unit.
    pub radius: f64,
}

impl SphereReference {
    /// The radius of the data's own best-fitting ellipsoid (Li & Griffiths),
    /// taken as the geometric mean of its semi-axes, so that the calibrated
    /// field keeps the volume the raw data spanned. Needs orientations that
    /// cover the sphere well; see [`crate::ellipsoid`].
    pub fn fit(mag: &[[f64; 3]]) -> Result<SphereReference, CalibError> {
        let radius = crate::ellipsoid::fit_quadric(mag)?.mean_radius();
        Ok(SphereReference { radius })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOL_NT: f64 = 1e-9;

    fn point(x: f64, y: f64, z: f64) -> ReferencePoint {
        let f = (x * x + y * y + z * z).sqrt();
        ReferencePoint {
            ned_nt: [x, y, z],
            f_nt: f,
            d_deg: 0.0,
            i_deg: 0.0,
        }
    }

    fn track() -> ReferenceTrack {
        ReferenceTrack::from_points(&[
            (0.0, point(17_000.0, -4_000.0, 51_000.0)),
            (1.0, point(17_010.0, -4_000.0, 51_020.0)),
            (1.0, point(0.0, 0.0, 0.0)), // repeated time: merged, first kept
            (3.0, point(17_030.0, -4_010.0, 51_000.0)),
        ])
        .unwrap()
    }

    #[test]
    fn interpolates_linearly_and_holds_outside() {
        let tr = track();
        assert_eq!(tr.len(), 3);
        let p = tr.at(2.0);
        assert!((p.ned_nt[0] - 17_020.0).abs() < TOL_NT);
        assert!((p.ned_nt[1] + 4_005.0).abs() < TOL_NT);
        assert!((p.ned_nt[2] - 51_010.0).abs() < TOL_NT);
        assert!((tr.at(-5.0).ned_nt[0] - 17_000.0).abs() < TOL_NT);
        assert!((tr.at(99.0).ned_nt[0] - 17_030.0).abs() < TOL_NT);
        let d = (-4_005.0f64).atan2(17_020.0).to_degrees();
        assert!((p.d_deg - d).abs() < 1e-12);
    }

    #[test]
    fn cursor_matches_search_forwards_and_backwards() {
        let tr = track();
        let mut c = tr.interpolator();
        for t in [-1.0, 0.0, 0.5, 1.0, 1.5, 2.9, 3.0, 4.0, 0.25, 2.0] {
            assert_eq!(c.at(t), tr.at(t), "t = {t}");
        }
    }

    proptest::proptest! {
        #[test]
        fn cursor_equals_search_on_any_time_sequence(
            times in proptest::collection::vec(-1.0f64..4.0, 1..50),
        ) {
            let tr = track();
            let mut sorted = times.clone();
            sorted.sort_by(f64::total_cmp);
            let mut c = tr.interpolator();
            for t in sorted.iter().chain(&times) {
                proptest::prop_assert_eq!(c.at(*t), tr.at(*t));
            }
        }
    }

    #[test]
    fn rejects_bad_fixes() {
        assert!(matches!(
            ReferenceTrack::from_points(&[]),
            Err(CalibError::TooFewSamples { .. })
        ));
        let back = [(1.0, point(1.0, 0.0, 0.0)), (0.5, point(1.0, 0.0, 0.0))];
        assert!(matches!(
            ReferenceTrack::from_points(&back),
            Err(CalibError::TimeNotIncreasing { index: 1, .. })
        ));
        let nan = [(0.0, point(f64::NAN, 0.0, 0.0))];
        assert!(matches!(
            ReferenceTrack::from_points(&nan),
            Err(CalibError::NotFinite { .. })
        ));
    }
}
