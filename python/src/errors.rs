//! Errors as Python exceptions: `eomgen.InputError` for a bad file, field or override (what the
//! CLI rejects with exit 2), `eomgen.SimulationError` for a blow-up, and no Rust panic crossing
//! into Python (each call runs under [`guarded`], a panic becomes `eomgen.InternalError`).
//!
//! The exception classes are Python classes (`python/eomgen/_errors.py`), raised from here.

use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

/// The exception class `name` of `eomgen._errors`.
fn class<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("eomgen._errors")?.getattr(name)
}

/// `eomgen.InputError(file, field, value, reason)`.
pub fn input_error(py: Python<'_>, file: &str, field: &str, value: &str, reason: &str) -> PyErr {
    match PyTuple::new(py, [file, field, value, reason]) {
        Ok(args) => raise(py, "InputError", args),
        Err(e) => e,
    }
}

/// `eomgen.InputError(file, field, value, reason, place)` of a runtime input error, `place` the
/// `LINE:COLUMN` of the value in the file when known (as the CLI's message shows it).
pub fn located_input_error(py: Python<'_>, e: &eomgen::runtime::input::InputError) -> PyErr {
    let place = e
        .location
        .map_or(String::new(), |l| format!("{}:{}", l.line, l.column));
    match PyTuple::new(py, [&e.file, &e.field, &e.value, &e.reason, &place]) {
        Ok(args) => raise(py, "InputError", args),
        Err(e) => e,
    }
}

/// A `ValueError` with `message` (bad shapes, dtypes, keys of a call's arguments).
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// An instance of `eomgen.<name>` built from `args`, as an error to raise.
pub fn raise<'py>(py: Python<'py>, name: &str, args: Bound<'py, PyTuple>) -> PyErr {
    match class(py, name).and_then(|c| c.call1(args)) {
        Ok(instance) => PyErr::from_value(instance),
        Err(e) => e,
    }
}

/// Runs `work`, turning a Rust panic into `eomgen.InternalError` (a `RuntimeError`) with the panic
/// message, so that no panic unwinds into the interpreter.
pub fn guarded<T>(py: Python<'_>, work: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(work)) {
        Ok(result) => result,
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(no message)".into());
            let message = format!("a Rust panic inside eomgen (a bug): {message}");
            match PyTuple::new(py, [message]) {
                Ok(args) => Err(raise(py, "InternalError", args)),
                Err(e) => Err(e),
            }
        }
    }
}

/// Panics inside Rust (under [`guarded`], as every call of the package): for the test that a
/// panic becomes an exception. Not part of the API.
#[pyfunction]
#[pyo3(name = "_panic_for_test")]
pub fn panic_for_test(py: Python<'_>) -> PyResult<()> {
    guarded(py, || {
        py.detach(|| -> PyResult<()> { panic!("deliberate panic for the test") })
    })
}
