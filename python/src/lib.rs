//! The Python module `magswarm`: numpy arrays in, the Rust library's answer
//! out. Nothing is computed here beyond converting at the edge; a bad input
//! raises `ValueError` with the message the CLI prints before its exit 2.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

mod arrays;
mod calibrate;
mod field;
mod log;
mod params;

/// The error as the CLI prints it (`{:#}` of its anyhow chain: each cause
/// after a colon), as a `ValueError`.
pub(crate) fn value_error(e: &(dyn std::error::Error + 'static)) -> PyErr {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    PyValueError::new_err(text)
}

/// A `ValueError` with this text.
pub(crate) fn bad(text: impl Into<String>) -> PyErr {
    PyValueError::new_err(text.into())
}

#[pymodule]
#[pyo3(name = "magswarm")]
fn magswarm_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(field::field, m)?)?;
    m.add_function(wrap_pyfunction!(log::read_log, m)?)?;
    m.add_function(wrap_pyfunction!(params::load_params, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::calibrate, m)?)?;
    m.add_class::<params::Params>()?;
    m.add_class::<calibrate::Calibration>()?;
    Ok(())
}
