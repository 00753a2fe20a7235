//! The Python module `eomgen._eomgen` (re-exported by `python/eomgen/__init__.py`): models
//! (`model.rs`), scenarios and runs (`scenario.rs`), sweeps (`sweep.rs`), errors (`errors.rs`).
//! Every call goes through the root crate's library (`eomgen::evaluate`, `eomgen::run`), the
//! same calls the CLI makes.
//!
//! A binding of another area adds its file here and one `register` line in `_eomgen`.

use pyo3::prelude::*;

mod arrays;
mod errors;
mod model;
mod overrides;
mod scenario;
mod sweep;

/// The extension module.
#[pymodule]
fn _eomgen(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(errors::panic_for_test, m)?)?;
    model::register(m)?;
    scenario::register(m)?;
    sweep::register(m)?;
    Ok(())
}
