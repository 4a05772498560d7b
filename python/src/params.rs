//! The `--save-params` file as a Python object: `magswarm.load_params`.

use std::path::PathBuf;

use numpy::PyArray2;
use pyo3::prelude::*;

use crate::arrays::{rows3, rows_to_numpy};
use crate::value_error;

/// A calibration's parameters (the CLI's `--save-params` file):
/// `m_cal = soft_iron @ (m - bias)`, in `unit`.
#[pyclass(module = "magswarm", subclass, frozen)]
pub(crate) struct Params {
    pub(crate) inner: logio::Params,
}

#[pymethods]
impl Params {
    /// Hard-iron bias, shape (3,), in `unit`.
    #[getter]
    fn bias<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::arrays::to_numpy(py, self.inner.calibration.bias.to_vec(), &[3])
    }
    /// Soft-iron matrix W, shape (3, 3), row-major.
    #[getter]
    fn soft_iron<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        rows_to_numpy(py, &self.inner.calibration.soft_iron)
    }
    /// The magnetometer unit: `gauss`, `mG`, `uT` or `nT`.
    #[getter]
    fn unit(&self) -> &'static str {
        self.inner.unit.name()
    }
    /// The method that produced the parameters.
    #[getter]
    fn method(&self) -> &str {
        &self.inner.method
    }
    /// The reference field: `igrf14`, `wmm2025`, a model file or `sphere`.
    #[getter]
    fn reference(&self) -> String {
        self.inner.reference.name()
    }
    /// The parameters applied to other samples (m, 3) in the same unit.
    fn apply<'py>(
        &self,
        py: Python<'py>,
        mag: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows = rows3(mag, "mag", None)?;
        let out: Vec<[f64; 3]> = rows
            .iter()
            .map(|&m| self.inner.calibration.apply(m))
            .collect();
        rows_to_numpy(py, &out)
    }
    /// Writes the params file (as `--save-params`).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.inner.save(&path).map_err(|e| value_error(&e))
    }
    /// The params file's JSON text.
    fn to_json(&self) -> String {
        self.inner.to_json()
    }
    fn __repr__(&self) -> String {
        format!(
            "magswarm.Params(method={:?}, unit={:?}, reference={:?}, bias={:?})",
            self.inner.method,
            self.inner.unit.name(),
            self.inner.reference.name(),
            self.inner.calibration.bias
        )
    }
}

/// Reads and checks a params file (as `apply --params`).
#[pyfunction]
pub(crate) fn load_params(path: PathBuf) -> PyResult<Params> {
    logio::Params::load(&path)
        .map(|inner| Params { inner })
        .map_err(|e| value_error(&e))
}
