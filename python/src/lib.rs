//! Python bindings of cgmres: the extension module `cgmres._cgmres`, which the `cgmres` package
//! (`python/cgmres`) wraps. Run-time models ([`cgmres::runtime::Model`]), both solvers, closed
//! loops and sweeps, with numpy arrays in and out and the GIL released while Rust works.

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

mod closed_loop;
mod convert;
mod model;
mod solver;

create_exception!(
    cgmres,
    ModelError,
    PyValueError,
    "A model text that is not a valid model, or a parameter that does not exist or has the \
     wrong length. The message shows each mistake with its line and a caret under it; \
     `diagnostics` holds (line, column, message) for each."
);
create_exception!(
    cgmres,
    SolverError,
    PyRuntimeError,
    "An update, initialisation or evaluation that failed. `kind` names the error (for example \
     `GmresBreakdown`, `NonFiniteState`). The solver keeps its last good solution and the next \
     update may go on."
);
create_exception!(
    cgmres,
    SettingsError,
    PyValueError,
    "Settings that cannot be read (an unknown key, a wrong type) or that are out of range."
);

/// The extension module.
#[pymodule]
fn _cgmres(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("SolverError", py.get_type::<SolverError>())?;
    m.add("SettingsError", py.get_type::<SettingsError>())?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<solver::PyUpdateInfo>()?;
    m.add_class::<solver::PyInitInfo>()?;
    m.add_class::<solver::PySingleShooting>()?;
    m.add_class::<solver::PyMultipleShooting>()?;
    m.add_function(wrap_pyfunction!(solver::default_settings, m)?)?;
    m.add_function(wrap_pyfunction!(solver::plain_settings, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::sweep, m)?)?;
    Ok(())
}
