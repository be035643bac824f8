//! `accelsim._accelsim`: the Rust side of the Python package `accelsim`.
//!
//! A thin layer over the library's public API: every quantity is SI (s, Hz, m/s², V),
//! every bad input a `ValueError` carrying the library's own message (file, line, field and
//! the valid range, as the CLI prints it), and every simulation and analysis runs with the
//! GIL released (`Python::detach`). Results of analyses cross as the library's serde
//! values (JSON text) and arrays as NumPy `float64`; the Python package
//! (`python/accelsim/__init__.py`) turns them into objects.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

mod analysis;
mod common;
mod montecarlo;
mod sim;

/// A `ValueError` with `e`'s message and its causes (`error: …` lines of the CLI, joined).
pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

#[pymodule]
fn _accelsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(common::parts, m)?)?;
    m.add_function(wrap_pyfunction!(common::quantity, m)?)?;
    m.add_function(wrap_pyfunction!(common::gravity, m)?)?;
    m.add_class::<common::Spec>()?;
    m.add_class::<common::Part>()?;
    m.add_class::<sim::Simulation>()?;
    m.add_function(wrap_pyfunction!(analysis::allan_json, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::calibrate_json, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo::montecarlo_shard, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo::merge_shards, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo::shard_range, m)?)?;
    Ok(())
}
