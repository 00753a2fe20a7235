//! `Scenario.load(path, overrides={...})`: Python values to TOML values, then the runtime's
//! override API (`Scenario::from_file_with_overrides`, docs/scenario-format.md "Overrides"), the
//! same as the CLI's `--set PATH=VALUE`.

use std::path::Path;

use eomgen::runtime::Scenario;
use eomgen::runtime::scenario::{InputError, Override};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyList, PyString, PyTuple};

use crate::errors::input_error;

/// The scenario at `path` with `overrides` (dotted field path → value) applied, validated as a
/// set; `eomgen.InputError` for a bad file, path or value.
pub fn load_scenario(
    py: Python<'_>,
    path: &Path,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<Scenario> {
    let mut list = Vec::new();
    for (key, value) in overrides.into_iter().flat_map(|d| d.iter()) {
        let shown = value.repr().map(|r| r.to_string()).unwrap_or_default();
        let Ok(key) = key.extract::<String>() else {
            let reason = "an override's key is a dotted field path (a string)";
            return Err(input_error(
                py,
                "(override)",
                &key.to_string(),
                &shown,
                reason,
            ));
        };
        let value = toml_value(&value)
            .map_err(|reason| input_error(py, "(override)", &key, &shown, &reason))?;
        list.push(Override::parse(&key, value).map_err(|e| scenario_error(py, e))?);
    }
    py.detach(|| Scenario::from_file_with_overrides(path, &list))
        .map_err(|e| scenario_error(py, e))
}

/// `eomgen.InputError` from a scenario (or model) error.
pub fn scenario_error(py: Python<'_>, e: InputError) -> PyErr {
    crate::errors::located_input_error(py, &e)
}

/// A Python value as TOML: bool, int, float, str, list/tuple, dict of str.
fn toml_value(value: &Bound<'_, PyAny>) -> Result<toml::Value, String> {
    if value.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(
            value.extract::<bool>().map_err(|e| e.to_string())?,
        ));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(
            value.extract::<f64>().map_err(|e| e.to_string())?,
        ));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(
            value.extract::<String>().map_err(|e| e.to_string())?,
        ));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items: Result<Vec<_>, _> = value
            .try_iter()
            .map_err(|e| e.to_string())?
            .map(|item| toml_value(&item.map_err(|e| e.to_string())?))
            .collect();
        return items.map(toml::Value::Array);
    }
    if let Ok(table) = value.cast::<PyDict>() {
        let mut out = toml::Table::new();
        for (k, v) in table.iter() {
            let k: String = k
                .extract()
                .map_err(|_| "a table's keys are strings".to_string())?;
            out.insert(k, toml_value(&v)?);
        }
        return Ok(toml::Value::Table(out));
    }
    // integers (Python's and numpy's, through __index__), then anything float-like (numpy floats)
    if let Ok(i) = value.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(x) = value.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    Err("not a TOML value (expected a number, string, bool, list or dict)".into())
}
