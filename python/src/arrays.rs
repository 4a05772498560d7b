//! numpy in and out: float64 columns, (n, 3) rows, datetime64 as Unix seconds.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::bad;

/// `obj` as a flat float64 vector (any shape; C order).
pub(crate) fn flat_f64(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let np = obj.py().import("numpy")?;
    let array = np
        .call_method1("asarray", (obj, "float64"))
        .map_err(|e| bad(format!("{name}: cannot read it as numbers ({e})")))?;
    let flat: PyReadonlyArray1<'_, f64> = np.call_method1("ravel", (array,))?.extract()?;
    Ok(flat.as_slice()?.to_vec())
}

/// A column of `n` float64 values (a 1-d array).
pub(crate) fn column(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    let shape = shape_of(obj)?;
    if shape != [n] {
        return Err(bad(format!(
            "{name}: expected {n} values (one per magnetometer row), got an array of shape {}",
            shape_text(&shape)
        )));
    }
    flat_f64(obj, name)
}

/// An (n, 3) array as rows; `n` None takes the array's own length.
pub(crate) fn rows3(
    obj: &Bound<'_, PyAny>,
    name: &str,
    n: Option<usize>,
) -> PyResult<Vec<[f64; 3]>> {
    let shape = shape_of(obj)?;
    if shape.len() != 2 || shape[1] != 3 || n.is_some_and(|n| shape[0] != n) {
        let rows = n.map_or("n".to_string(), |n| n.to_string());
        return Err(bad(format!(
            "{name}: expected an array of shape ({rows}, 3), got {}",
            shape_text(&shape)
        )));
    }
    Ok(flat_f64(obj, name)?
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect())
}

/// The shape numpy gives the object.
pub(crate) fn shape_of(obj: &Bound<'_, PyAny>) -> PyResult<Vec<usize>> {
    obj.py()
        .import("numpy")?
        .call_method1("shape", (obj,))?
        .extract()
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A float64 numpy array of the given shape.
pub(crate) fn to_numpy<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    let array = PyArray1::from_vec(py, values);
    array.call_method1("reshape", (PyTuple::new(py, shape)?,))
}

/// Rows as an (n, 3) float64 array.
pub(crate) fn rows_to_numpy<'py>(
    py: Python<'py>,
    rows: &[[f64; 3]],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat).reshape([rows.len(), 3])
}

/// True if numpy reads the object as datetime64.
pub(crate) fn is_datetime64(obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    let np = obj.py().import("numpy")?;
    let kind: String = np
        .call_method1("asarray", (obj,))?
        .getattr("dtype")?
        .getattr("kind")?
        .extract()?;
    Ok(kind == "M")
}

/// datetime64 values as Unix seconds (flat, C order); NaT is an error.
pub(crate) fn datetime64_unix_s(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let np = obj.py().import("numpy")?;
    let ns = np
        .call_method1("asarray", (obj, "datetime64[ns]"))?
        .call_method1("astype", ("int64",))?;
    let flat: PyReadonlyArray1<'_, i64> = np.call_method1("ravel", (ns,))?.extract()?;
    let flat = flat.as_slice()?;
    flat.iter()
        .enumerate()
        .map(|(i, &ns)| {
            if ns == i64::MIN {
                Err(bad(format!("{name}[{i}]: NaT is not a time")))
            } else {
                Ok(
                    ns.div_euclid(1_000_000_000) as f64
                        + ns.rem_euclid(1_000_000_000) as f64 * 1e-9,
                )
            }
        })
        .collect()
}

/// Unix seconds as a datetime64[ns] scalar.
pub(crate) fn unix_s_to_datetime64<'py>(
    py: Python<'py>,
    unix_s: f64,
) -> PyResult<Bound<'py, PyAny>> {
    // Whole seconds and the fraction apart: 1e18 ns is beyond f64's exact integers.
    let whole = unix_s.floor();
    let ns = whole as i64 * 1_000_000_000 + ((unix_s - whole) * 1e9).round() as i64;
    py.import("numpy")?.getattr("datetime64")?.call1((ns, "ns"))
}
