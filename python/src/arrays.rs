//! Reading numpy arguments: any array-like of real numbers becomes a contiguous float64 array;
//! anything else is a `ValueError` naming the argument.

use numpy::{PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::value_error;

/// `value` as a contiguous float64 array. Accepted: float and integer arrays, lists, scalars;
/// refused (ValueError): complex, boolean, object and string data.
pub fn float_array<'py>(
    value: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    let numpy = value.py().import("numpy")?;
    let array = numpy
        .call_method1("asarray", (value,))
        .map_err(|e| value_error(format!("{name}: not an array of numbers: {e}")))?;
    let dtype = array.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        return Err(value_error(format!(
            "{name}: dtype {}: expected real numbers (float64; floats and integers are converted)",
            dtype.str()?
        )));
    }
    let keywords = PyDict::new(value.py());
    keywords.set_item("dtype", numpy.getattr("float64")?)?;
    keywords.set_item("order", "C")?;
    // not ascontiguousarray: it turns a 0-d array (a scalar) into shape (1,)
    let converted = numpy.call_method("asarray", (array,), Some(&keywords))?;
    converted.extract()
}

/// The shape of `array` as text, `(3, 2)`.
pub fn shape_text(array: &PyReadonlyArrayDyn<'_, f64>) -> String {
    dims_text(array.shape())
}

/// A shape as numpy prints it: `()`, `(3,)`, `(5, 3)`.
pub fn dims_text(shape: &[usize]) -> String {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    }
}

/// Refuses a NaN or infinite entry of `values` (the CLI's eval refuses them too).
pub fn require_finite(values: &[f64], name: &str) -> PyResult<()> {
    // the common case in one pass without an early exit (the compiler vectorizes it); the
    // offending entry looked for only when there is one
    if values.iter().fold(true, |all, x| all & x.is_finite()) {
        return Ok(());
    }
    match values.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(value_error(format!(
            "{name}: entry {i} (flat index) is {}: expected finite numbers",
            values[i]
        ))),
    }
}
