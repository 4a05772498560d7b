//! Which header column holds which quantity (INTERFACE.md names, trimmed).

use crate::error::LogError;
use crate::unit::MagUnit;

/// Column indices of the quantities the reader uses.
#[derive(Debug, Clone)]
pub(crate) struct Columns {
    /// Trimmed header names, BOM removed.
    pub names: Vec<String>,
    pub t_s: Option<usize>,
    pub utc: Option<usize>,
    pub mag: [usize; 3],
    /// The unit named by the magnetometer columns' suffix (`mx_uT`), if any.
    pub mag_unit: Option<MagUnit>,
    pub gps: Option<GpsColumns>,
    pub accel: Option<[usize; 3]>,
    pub speed: Option<usize>,
    pub course: Option<usize>,
    pub section: Option<usize>,
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct GpsColumns {
    pub lat: usize,
    pub lon: usize,
    /// Absent: fixes are taken at 0 m (noted).
    pub height: Option<usize>,
}

/// A magnetometer axis header: `mx`, or `mx` followed by a unit in one of
/// the forms `mx_uT`, `mx[uT]`, `mx(uT)`, `mx (uT)`.
fn mag_axis(name: &str, axis: &str) -> Option<Option<MagUnit>> {
    let rest = name.strip_prefix(axis)?;
    if rest.is_empty() {
        return Some(None);
    }
    let rest = rest.trim_start();
    let inner = rest
        .strip_prefix('_')
        .or_else(|| rest.strip_prefix('[').and_then(|r| r.strip_suffix(']')))
        .or_else(|| rest.strip_prefix('(').and_then(|r| r.strip_suffix(')')))?;
    inner.parse::<MagUnit>().ok().map(Some)
}

impl Columns {
    pub fn from_header(names: Vec<String>, file: &str) -> Result<Columns, LogError> {
        let found = || names.join(", ");
        let missing = |column: &str, why: &'static str| LogError::MissingColumn {
            file: file.to_string(),
            column: column.to_string(),
            why,
            found: found(),
        };
        let exact = |want: &str| -> Result<Option<usize>, LogError> {
            find_unique(&names, file, want, |n| n == want)
        };

        let mut mag = [0usize; 3];
        let mut units: Vec<MagUnit> = Vec::new();
        for (k, axis) in ["mx", "my", "mz"].into_iter().enumerate() {
            let Some(i) = find_unique(&names, file, axis, |n| mag_axis(n, axis).is_some())? else {
                return Err(missing(
                    axis,
                    "the magnetometer; a unit suffix such as mx_uT is also accepted",
                ));
            };
            mag[k] = i;
            if let Some(Some(u)) = mag_axis(&names[i], axis) {
                if !units.contains(&u) {
                    units.push(u);
                }
            }
        }
        let mag_unit = match units.as_slice() {
            [] => None,
            [u] => Some(*u),
            _ => {
                return Err(LogError::HeaderUnitsDisagree {
                    file: file.to_string(),
                    units: units
                        .iter()
                        .map(|u| u.name())
                        .collect::<Vec<_>>()
                        .join(", "),
                })
            }
        };

        let t_s = exact("t_s")?;
        let utc = exact("utc")?;
        if t_s.is_none() && utc.is_none() {
            return Err(missing(
                "t_s",
                "the time of each row; or give a \"utc\" column",
            ));
        }

        let gps = match (exact("lat_deg")?, exact("lon_deg")?, exact("height_m")?) {
            (Some(lat), Some(lon), height) => Some(GpsColumns { lat, lon, height }),
            (None, None, None) => None,
            (Some(_), None, _) => return Err(missing("lon_deg", "lat_deg is present")),
            (None, Some(_), _) => return Err(missing("lat_deg", "lon_deg is present")),
            (None, None, Some(_)) => {
                return Err(missing(
                    "lat_deg",
                    "height_m is present; GPS needs lat_deg and lon_deg",
                ))
            }
        };

        let accel = match (exact("ax")?, exact("ay")?, exact("az")?) {
            (Some(x), Some(y), Some(z)) => Some([x, y, z]),
            (None, None, None) => None,
            (x, y, _) => {
                let column = if x.is_none() {
                    "ax"
                } else if y.is_none() {
                    "ay"
                } else {
                    "az"
                };
                return Err(missing(
                    column,
                    "the accelerometer needs ax, ay and az together",
                ));
            }
        };

        Ok(Columns {
            t_s,
            utc,
            mag,
            mag_unit,
            gps,
            accel,
            speed: exact("speed_mps")?,
            course: exact("course_deg")?,
            section: exact("section")?,
            names,
        })
    }
}

fn find_unique(
    names: &[String],
    file: &str,
    what: &str,
    matches: impl Fn(&str) -> bool,
) -> Result<Option<usize>, LogError> {
    let mut hits = names.iter().enumerate().filter(|(_, n)| matches(n));
    let first = hits.next();
    if let (Some((_, a)), Some((_, b))) = (first, hits.next()) {
        return Err(LogError::DuplicateColumn {
            file: file.to_string(),
            what: what.to_string(),
            first: a.clone(),
            second: b.clone(),
        });
    }
    Ok(first.map(|(i, _)| i))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_suffixes_are_recognised_and_others_are_not() {
        assert_eq!(mag_axis("mx", "mx"), Some(None));
        assert_eq!(mag_axis("mx_uT", "mx"), Some(Some(MagUnit::MicroTesla)));
        assert_eq!(mag_axis("mx (nT)", "mx"), Some(Some(MagUnit::NanoTesla)));
        assert_eq!(mag_axis("mx[gauss]", "mx"), Some(Some(MagUnit::Gauss)));
        assert_eq!(mag_axis("mx_cal", "mx"), None);
        assert_eq!(mag_axis("mxy", "mx"), None);
    }
}
