//! `magswarm.field`: geomag's model at broadcast points.

use std::path::PathBuf;

use geomag::{DecimalYear, FieldManyError, Geodetic, GeomagError, MagneticField, Model};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{datetime64_unix_s, flat_f64, is_datetime64, shape_of, to_numpy};
use crate::{bad, value_error};

/// Reads one output value from the field.
type Getter = fn(&MagneticField) -> f64;

/// The output keys (the CLI's batch columns, then the JSON's SV of H, D, I)
/// and how each is read from the field.
const COLUMNS: [(&str, Getter); 14] = [
    ("X_nT", |b| b.x_nt),
    ("Y_nT", |b| b.y_nt),
    ("Z_nT", |b| b.z_nt),
    ("F_nT", |b| b.f_nt),
    ("H_nT", |b| b.h_nt),
    ("D_deg", |b| b.d_deg),
    ("I_deg", |b| b.i_deg),
    ("dX_nT_per_yr", |b| b.dx_nt_per_yr),
    ("dY_nT_per_yr", |b| b.dy_nt_per_yr),
    ("dZ_nT_per_yr", |b| b.dz_nt_per_yr),
    ("dF_nT_per_yr", |b| b.df_nt_per_yr),
    ("dH_nT_per_yr", |b| b.dh_nt_per_yr),
    ("dD_deg_per_yr", |b| b.dd_deg_per_yr),
    ("dI_deg_per_yr", |b| b.di_deg_per_yr),
];

/// A built-in model by name, else a coefficient file (as `--model`).
pub(crate) fn load_model(spec: &PathBuf) -> PyResult<Model> {
    Model::load(spec).map_err(|e| value_error(&e))
}

/// Decimal years from numbers, datetime64 or date strings (as `--date`).
/// Each point's result on its own, so that the caller names the point.
fn decimal_years(date: &Bound<'_, PyAny>) -> PyResult<Vec<Result<DecimalYear, GeomagError>>> {
    let py = date.py();
    let np = py.import("numpy")?;
    let kind: String = np
        .call_method1("asarray", (date,))?
        .getattr("dtype")?
        .getattr("kind")?
        .extract()?;
    Ok(if is_datetime64(date)? {
        datetime64_unix_s(date, "date")?
            .into_iter()
            .map(DecimalYear::from_unix_seconds)
            .collect::<Vec<_>>()
    } else if kind == "U" || kind == "S" {
        let texts: Vec<String> = np
            .call_method1("ravel", (np.call_method1("asarray", (date, "str"))?,))?
            .call_method0("tolist")?
            .extract()?;
        texts
            .iter()
            .map(|t| DecimalYear::parse(t))
            .collect::<Vec<_>>()
    } else {
        flat_f64(date, "date")?
            .into_iter()
            .map(DecimalYear::new)
            .collect::<Vec<_>>()
    })
}

/// The geomagnetic field at points given as arrays or scalars that
/// broadcast together; `date` in decimal years, numpy datetime64 (UTC) or
/// date strings as the CLI's `--date`. Returns a dict of float64 arrays of
/// the broadcast shape named as the CLI's CSV columns.
#[pyfunction]
#[pyo3(signature = (lat_deg, lon_deg, height_km, date, model = PathBuf::from("igrf14")))]
pub(crate) fn field<'py>(
    py: Python<'py>,
    lat_deg: &Bound<'py, PyAny>,
    lon_deg: &Bound<'py, PyAny>,
    height_km: &Bound<'py, PyAny>,
    date: &Bound<'py, PyAny>,
    model: PathBuf,
) -> PyResult<Bound<'py, PyDict>> {
    let model = load_model(&model)?;
    let np = py.import("numpy")?;
    // Broadcast first (numpy's rules and message), then read flat copies.
    let inputs = [lat_deg, lon_deg, height_km, date]
        .into_iter()
        .map(|a| np.call_method1("asarray", (a,)))
        .collect::<PyResult<Vec<_>>>()?;
    let broadcast = np
        .call_method1(
            "broadcast_arrays",
            (&inputs[0], &inputs[1], &inputs[2], &inputs[3]),
        )
        .map_err(|e| {
            bad(format!(
                "lat_deg, lon_deg, height_km and date do not broadcast together: {e}"
            ))
        })?;
    let [lat, lon, height, date]: [Bound<'py, PyAny>; 4] = broadcast
        .extract::<Vec<Bound<'py, PyAny>>>()?
        .try_into()
        .map_err(|_| bad("numpy.broadcast_arrays returned other than four arrays"))?;
    let shape = shape_of(&lat)?;
    let (lat, lon, height) = (
        flat_f64(&lat, "lat_deg")?,
        flat_f64(&lon, "lon_deg")?,
        flat_f64(&height, "height_km")?,
    );
    let dates = decimal_years(&date)?;
    let n = lat.len();
    let at = |i: usize, e: GeomagError| {
        if shape.is_empty() {
            bad(e.to_string())
        } else {
            bad(format!("point {i}: {e}"))
        }
    };
    let (mut positions, mut times) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for (i, date) in dates.into_iter().enumerate() {
        positions.push(Geodetic::new(lat[i], lon[i], height[i]).map_err(|e| at(i, e))?);
        times.push(date.map_err(|e| at(i, e))?);
    }
    let mut fields = vec![MagneticField::default(); n];
    py.detach(|| model.field_many(&positions, &times, &mut fields))
        .map_err(|e| match e {
            FieldManyError::Point { index, source } => at(index, source),
            other => value_error(&other),
        })?;
    let out = COLUMNS.map(|(_, get)| fields.iter().map(get).collect::<Vec<f64>>());
    let dict = PyDict::new(py);
    for (values, (name, _)) in out.into_iter().zip(COLUMNS) {
        dict.set_item(name, to_numpy(py, values, &shape)?)?;
    }
    Ok(dict)
}
