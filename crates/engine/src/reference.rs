//! The reference field along the trajectory: the model evaluated once per
//! GPS fix (or at a fixed place at the first and last time) and interpolated
//! in time to every row, or a constant radius.

use calib::reference::{FixTime, ReferenceTrack, SphereReference};
use geomag::Geodetic;
use logio::MagUnit;

use crate::samples::{Positions, Samples};
use crate::EngineError;

/// Where `F_ref` comes from.
#[derive(Debug, Clone)]
pub enum ReferenceSpec {
    /// A geomagnetic model, with the name the params and summary files record
    /// (`igrf14`, `wmm2025`, or the coefficient file's path).
    Model(geomag::Model, String),
    /// A constant radius in the data unit: fitted to the samples (`None`) or
    /// given (from a params file).
    Sphere(Option<f64>),
}

impl ReferenceSpec {
    /// A built-in model by name: `igrf14` or `wmm2025`.
    ///
    /// ```
    /// assert_eq!(engine::ReferenceSpec::builtin("igrf14").unwrap().name(), "igrf14");
    /// assert!(engine::ReferenceSpec::builtin("igrf13").is_none());
    /// ```
    pub fn builtin(name: &str) -> Option<ReferenceSpec> {
        geomag::Model::builtin(name).map(|m| ReferenceSpec::Model(m, name.to_string()))
    }

    /// The name for the params and summary files.
    pub fn name(&self) -> String {
        match self {
            ReferenceSpec::Model(_, name) => name.clone(),
            ReferenceSpec::Sphere(_) => "sphere".into(),
        }
    }
}

/// The reference evaluated for one log.
#[derive(Debug, Clone)]
pub struct Reference {
    field: Field,
    name: String,
}

#[derive(Debug, Clone)]
enum Field {
    /// The model along the track (nT), and the data unit's nT factor.
    Track(ReferenceTrack, f64),
    /// A constant magnitude, data unit.
    Sphere(f64),
}

/// What the reference gives at one row, in the data unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefAt {
    /// Reference magnitude `F_ref`.
    pub f: f64,
    /// The model field vector, NED (None for a sphere).
    pub ned: Option<[f64; 3]>,
    /// Declination, degrees east (None for a sphere).
    pub d_deg: Option<f64>,
    /// Inclination, degrees down (None for a sphere).
    pub i_deg: Option<f64>,
}

impl Reference {
    /// The reference of `samples`: the model at each GPS fix (or at the fixed
    /// place at the first and last time), or the sphere radius, given or
    /// fitted to the data.
    ///
    /// ```
    /// use engine::{Reference, ReferenceSpec, Samples};
    /// let samples = Samples::new("here", logio::MagUnit::Gauss, vec![0.0, 1.0], vec![[0.2, 0.0, 0.5]; 2])?
    ///     .with_start_utc("2015-05-25T14:00:00Z")?
    ///     .with_fixed_location(logio::Position { lat_deg: 45.5, lon_deg: -73.57, height_m: 50.0 })?;
    /// let reference = Reference::build(&samples, &ReferenceSpec::builtin("igrf14").unwrap())?;
    /// let f = reference.at(&mut 0, 0.5).f; // gauss
    /// assert!((f - 0.5404).abs() < 1e-3);
    /// # Ok::<(), engine::EngineError>(())
    /// ```
    pub fn build(samples: &Samples, spec: &ReferenceSpec) -> Result<Reference, EngineError> {
        let name = samples.name();
        match spec {
            ReferenceSpec::Sphere(given) => {
                let radius = match given {
                    Some(r) => *r,
                    None => {
                        SphereReference::fit(&samples.mag().to_vec())
                            .map_err(|source| EngineError::Sphere {
                                name: name.to_string(),
                                source,
                            })?
                            .radius
                    }
                };
                Ok(Reference::sphere(radius))
            }
            ReferenceSpec::Model(model, model_name) => {
                let t = samples.t_s();
                Reference::model(
                    model,
                    model_name,
                    name,
                    samples.unit(),
                    samples.positions(),
                    (t[0], t[t.len() - 1]),
                )
            }
        }
    }

    /// A constant radius, data unit.
    pub fn sphere(radius: f64) -> Reference {
        Reference {
            field: Field::Sphere(radius),
            name: "sphere".into(),
        }
    }

    /// The model `model_name` at each fix of `positions` (or at the fixed
    /// place at the first and last time of `span_s`), for samples named
    /// `name` in `unit`: for a caller that streams the rows and kept only
    /// their positions.
    pub fn model(
        model: &geomag::Model,
        model_name: &str,
        name: &str,
        unit: MagUnit,
        positions: &Positions,
        (first_t_s, last_t_s): (f64, f64),
    ) -> Result<Reference, EngineError> {
        if positions.fixes.is_empty() && positions.fixed_location.is_none() {
            return Err(EngineError::NoLocation {
                name: name.into(),
                dated: positions.unix_s0.is_some(),
            });
        }
        let unix0 = positions.unix_s0.ok_or_else(|| logio::LogError::NoDate {
            file: name.to_string(),
        })?;
        let geodetic =
            |f: &logio::Fix| Geodetic::new(f.lat_deg, f.lon_deg, f64::from(f.height_m) / 1000.0);
        for f in &positions.fixes {
            geodetic(f).map_err(|source| EngineError::BadFix {
                name: name.into(),
                place: match f.line {
                    0 => format!("row {}", f.row),
                    line => format!("line {line}"),
                },
                source,
            })?;
        }
        let track = match positions.fixed_location {
            Some(p) if positions.fixes.is_empty() => {
                let position = Geodetic::new(p.lat_deg, p.lon_deg, p.height_m / 1000.0)
                    .map_err(|source| EngineError::BadFixedLocation { source })?;
                let at = |t_s: f64| FixTime {
                    t_s,
                    unix_s: unix0 + t_s,
                    position,
                };
                ReferenceTrack::from_fixes(model, &[at(first_t_s), at(last_t_s)])
            }
            // The fixes converted one at a time, not copied all at once.
            _ => ReferenceTrack::from_fix_fn(model, positions.fixes.len(), |i| {
                let f = &positions.fixes[i];
                FixTime {
                    t_s: f.t_s,
                    unix_s: unix0 + f.t_s,
                    position: geodetic(f).expect("every fix was checked above"),
                }
            }),
        }
        .map_err(|source| EngineError::Reference {
            name: name.into(),
            model: model_name.into(),
            source,
        })?;
        Ok(Reference {
            field: Field::Track(track, unit.nt_per_unit()),
            name: model_name.into(),
        })
    }

    /// The reference at time `t_s`. `hint` is a cursor into the track,
    /// 0 at first: rows in time order cost O(1) each.
    pub fn at(&self, hint: &mut usize, t_s: f64) -> RefAt {
        match &self.field {
            Field::Track(track, nt_per_unit) => {
                let p = track.at_from(hint, t_s);
                let k = 1.0 / *nt_per_unit;
                RefAt {
                    f: p.f_nt * k,
                    ned: Some(p.ned_nt.map(|v| v * k)),
                    d_deg: Some(p.d_deg),
                    i_deg: Some(p.i_deg),
                }
            }
            Field::Sphere(r) => RefAt {
                f: *r,
                ned: None,
                d_deg: None,
                i_deg: None,
            },
        }
    }

    /// True for a model along the track (a field vector at every row).
    pub fn has_vector(&self) -> bool {
        matches!(self.field, Field::Track(..))
    }

    /// The name the params and summary files record.
    pub fn name(&self) -> &str {
        &self.name
    }
}
