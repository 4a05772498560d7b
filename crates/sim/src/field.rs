//! The model field along a simulated path: IGRF evaluated once a second and
//! interpolated linearly in between (the field is smooth along a drive: the
//! paper saw at most 3e-4 G of change over 22 km).

use geomag::{DecimalYear, Model};

use crate::linalg::Vec3;
use crate::{Position, SimError};

/// nT per gauss.
pub(crate) const NT_PER_GAUSS: f64 = 1e5;

/// The model's NED field (gauss) at every row, from evaluations at every
/// `knot_every`-th row and at the last row.
pub(crate) fn along_rows(
    model: &Model,
    positions: &[Position],
    unix_ms: &[i64],
    knot_every: usize,
) -> Result<Vec<Vec3>, SimError> {
    let n = positions.len();
    let mut knots: Vec<usize> = (0..n).step_by(knot_every.max(1)).collect();
    if n > 0 && knots.last() != Some(&(n - 1)) {
        knots.push(n - 1);
    }
    let values = knots
        .iter()
        .map(|&i| field_ned_gauss(model, &positions[i], unix_ms[i]))
        .collect::<Result<Vec<_>, _>>()?;
    let mut out = Vec::with_capacity(n);
    for w in 0..knots.len().saturating_sub(1) {
        let (i0, i1) = (knots[w], knots[w + 1]);
        for i in i0..i1 {
            let u = (i - i0) as f64 / (i1 - i0) as f64;
            out.push([0, 1, 2].map(|j| values[w][j] + u * (values[w + 1][j] - values[w][j])));
        }
    }
    if let Some(last) = values.last() {
        out.push(*last);
    }
    Ok(out)
}

/// The model's field at one place and time, NED, gauss.
pub(crate) fn field_ned_gauss(model: &Model, p: &Position, unix_ms: i64) -> Result<Vec3, SimError> {
    let place = p.geodetic()?;
    let time = DecimalYear::from_unix_seconds(unix_ms as f64 / 1000.0)?;
    let f = model.field(&place, time)?;
    Ok([f.x_nt, f.y_nt, f.z_nt].map(|c| c / NT_PER_GAUSS))
}
