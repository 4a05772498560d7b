//! The `--save-params` file as a Python object: `magswarm.load_params`.

use std::path::PathBuf;

use numpy::PyArray2;
use pyo3::prelude::*;

use crate::arrays::{rows3, rows_to_numpy, to_numpy};
use crate::{bad, value_error};

/// A calibration's parameters (the CLI's `--save-params` file):
/// `m_cal = soft_iron @ (m - bias)`, in `unit`. The base class of a
/// calibration's result, whose method may give no single set (`per-sample`):
/// then every parameter raises the library's reason.
#[pyclass(module = "magswarm", subclass, frozen)]
pub(crate) struct Params {
    pub(crate) inner: Result<logio::Params, String>,
}

impl Params {
    fn get(&self) -> PyResult<&logio::Params> {
        self.inner.as_ref().map_err(|why| bad(why.clone()))
    }
}

#[pymethods]
impl Params {
    /// Hard-iron bias, shape (3,), in `unit`.
    #[getter]
    fn bias<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_numpy(py, self.get()?.calibration.bias.to_vec(), &[3])
    }
    /// Soft-iron matrix W, shape (3, 3), row-major.
    #[getter]
    fn soft_iron<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        rows_to_numpy(py, &self.get()?.calibration.soft_iron)
    }
    /// The magnetometer unit: `gauss`, `mG`, `uT` or `nT`.
    #[getter]
    fn unit(&self) -> PyResult<&'static str> {
        Ok(self.get()?.unit.name())
    }
    /// The method that produced the parameters.
    #[getter]
    fn method(&self) -> PyResult<String> {
        Ok(self.get()?.method.clone())
    }
    /// The reference field: `igrf14`, `wmm2025`, a model file or `sphere`.
    #[getter]
    fn reference(&self) -> PyResult<String> {
        Ok(self.get()?.reference.name())
    }
    /// The soft-iron model fitted (`bias`, `diag`, `sym`), None when the
    /// method fits none (ellipsoid).
    #[getter]
    fn model(&self) -> PyResult<Option<&'static str>> {
        Ok(self.get()?.model.map(|m| m.name()))
    }
    /// Beyond this |err| (in `unit`) a row is scored as disturbed; None: no limit.
    #[getter]
    fn disturbance_limit(&self) -> PyResult<Option<f64>> {
        Ok(self.get()?.disturbance_limit)
    }
    /// The vector fit's mounting, sensor to vehicle (3, 3); None without one.
    #[getter]
    fn mounting<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        self.get()?
            .mounting
            .map(|m| rows_to_numpy(py, &m.sensor_to_vehicle))
            .transpose()
    }
    /// The parameters applied to other samples (m, 3) in the same unit.
    fn apply<'py>(
        &self,
        py: Python<'py>,
        mag: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let calibration = self.get()?.calibration;
        let rows = rows3(mag, "mag", None)?;
        let out: Vec<[f64; 3]> = rows.iter().map(|&m| calibration.apply(m)).collect();
        rows_to_numpy(py, &out)
    }
    /// Writes the params file (as `--save-params`).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.get()?.save(&path).map_err(|e| value_error(&e))
    }
    /// The params file's JSON text.
    fn to_json(&self) -> PyResult<String> {
        Ok(self.get()?.to_json())
    }
    fn __repr__(&self) -> String {
        match &self.inner {
            Ok(p) => format!(
                "magswarm.Params(method={:?}, unit={:?}, reference={:?}, bias={:?})",
                p.method,
                p.unit.name(),
                p.reference.name(),
                p.calibration.bias
            ),
            Err(why) => format!("magswarm.Params(none: {why})"),
        }
    }
}

/// Reads and checks a params file (as `apply --params`).
#[pyfunction]
pub(crate) fn load_params(path: PathBuf) -> PyResult<Params> {
    match logio::Params::load(&path) {
        Ok(p) => Ok(Params { inner: Ok(p) }),
        Err(e) => Err(value_error(&e)),
    }
}
