//! The magnetometer unit's inference from the data ([`MagUnit`] itself is
//! in `magtypes`).

use crate::error::LogError;

pub use magtypes::MagUnit;

/// The Earth's field magnitude at the surface lies within this range, nT
/// (about 22,000 nT in the South Atlantic anomaly to 67,000 nT near the
/// poles, with a margin).
pub const EARTH_FIELD_RANGE_NT: (f64, f64) = (15_000.0, 90_000.0);

/// The raw magnitude `|m|` that a field plus hard-iron bias may plausibly
/// have, nT: a check against a spread that only looks like the Earth's field
/// because the sensor barely turned.
pub const PLAUSIBLE_RAW_MAGNITUDE_NT: (f64, f64) = (5_000.0, 300_000.0);

/// Lower and upper percentile of each axis used for the spread, so that a
/// few spikes or a short distorted stretch do not widen it.
const SPREAD_PERCENTILES: (f64, f64) = (0.02, 0.98);

/// At most this many samples per axis go into the percentiles.
const INFERENCE_SAMPLES: usize = 1_000_000;

/// Infers the unit from the data: the field radius is estimated as the
/// median, over the axes that vary, of half the 2nd-to-98th percentile range;
/// the unique unit in which that radius lies within [`EARTH_FIELD_RANGE_NT`]
/// is accepted if the median raw magnitude is also plausible in it
/// ([`PLAUSIBLE_RAW_MAGNITUDE_NT`]). Returns the unit and a note saying why.
///
/// The unit ranges do not overlap (gauss 0.15..0.9, mG 150..900, uT 15..90,
/// nT 15,000..90,000), so at most one unit fits.
///
/// ```
/// // A full turn in the horizontal plane, 20 uT horizontal, 45 uT down.
/// let mag: Vec<[f64; 3]> = (0..360)
///     .map(|d| { let a = (d as f64).to_radians(); [20.0 * a.cos(), 20.0 * a.sin(), 45.0] })
///     .collect();
/// let (unit, note) = logio::infer_unit(&mag, "log.csv").unwrap();
/// assert_eq!(unit, logio::MagUnit::MicroTesla);
/// assert!(note.contains("inferred"));
/// ```
pub fn infer_unit(mag: &[[f64; 3]], file: &str) -> Result<(MagUnit, String), LogError> {
    infer_unit_of(mag.len(), |r| mag[r], file)
}

/// [`infer_unit`] of `n` rows, row `r` given by `row(r)`.
pub(crate) fn infer_unit_of(
    n: usize,
    row: impl Fn(usize) -> [f64; 3],
    file: &str,
) -> Result<(MagUnit, String), LogError> {
    let fail = |detail: String| LogError::UnitNotInferred {
        file: file.to_string(),
        detail,
    };
    if n == 0 {
        return Err(fail("the log has no magnetometer samples".into()));
    }
    let stride = n.div_ceil(INFERENCE_SAMPLES).max(1);
    let rows = || (0..n).step_by(stride).map(&row);
    let mut column: Vec<f64> = Vec::with_capacity(n / stride + 1);
    let mut half_ranges = Vec::with_capacity(3);
    for axis in 0..3 {
        column.clear();
        column.extend(rows().map(|m| m[axis]));
        let lo = percentile(&mut column, SPREAD_PERCENTILES.0);
        let hi = percentile(&mut column, SPREAD_PERCENTILES.1);
        if hi > lo {
            half_ranges.push((hi - lo) / 2.0);
        }
    }
    if half_ranges.is_empty() {
        return Err(fail(
            "the magnetometer does not vary, so its spread says nothing about the unit".into(),
        ));
    }
    half_ranges.sort_by(f64::total_cmp);
    let n = half_ranges.len();
    let radius = if n % 2 == 1 {
        half_ranges[n / 2]
    } else {
        (half_ranges[n / 2 - 1] + half_ranges[n / 2]) / 2.0
    };
    column.clear();
    column.extend(rows().map(|m| (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt()));
    let magnitude = percentile(&mut column, 0.5);
    let Some(unit) = MagUnit::ALL.into_iter().find(|u| {
        let r = u.to_nt(radius);
        r >= EARTH_FIELD_RANGE_NT.0 && r <= EARTH_FIELD_RANGE_NT.1
    }) else {
        return Err(fail(format!(
            "the field radius from the data's spread is {radius:.4} (in the file's unit), which is the Earth's field ({}..{} nT) in none of the units; the sensor may not have turned enough",
            EARTH_FIELD_RANGE_NT.0, EARTH_FIELD_RANGE_NT.1
        )));
    };
    let magnitude_nt = unit.to_nt(magnitude);
    if !(PLAUSIBLE_RAW_MAGNITUDE_NT.0..=PLAUSIBLE_RAW_MAGNITUDE_NT.1).contains(&magnitude_nt) {
        return Err(fail(format!(
            "the spread suggests {unit} (field radius {radius:.4} {unit}) but the median |m| is {magnitude:.4} {unit}, outside the plausible {}..{} {unit}",
            unit.from_nt(PLAUSIBLE_RAW_MAGNITUDE_NT.0),
            unit.from_nt(PLAUSIBLE_RAW_MAGNITUDE_NT.1)
        )));
    }
    let (lo, hi) = (
        unit.from_nt(EARTH_FIELD_RANGE_NT.0),
        unit.from_nt(EARTH_FIELD_RANGE_NT.1),
    );
    Ok((
        unit,
        format!(
            "unit {unit} inferred from the data: field radius {radius:.4} {unit} from the spread (the Earth's field is {lo}..{hi} {unit}), median |m| {magnitude:.4} {unit}; give --mag-unit to override"
        ),
    ))
}

/// The `q` quantile (0..=1) by selection; reorders `values`.
fn percentile(values: &mut [f64], q: f64) -> f64 {
    let k = ((values.len() - 1) as f64 * q).round() as usize;
    *values.select_nth_unstable_by(k, f64::total_cmp).1
}
