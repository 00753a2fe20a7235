//! `eomgen.Model`: a model file, its metadata and the evaluation of `J`, `f` (2.95), `K`, `U` at
//! one state or a batch of states, through `eomgen::evaluate::Evaluator` (as `eomgen eval`).

use std::path::PathBuf;

use eomgen::backend;
use eomgen::evaluate::{BaseInput, Evaluator};
use eomgen::runtime::{Backend, BaseMotion, Model as RuntimeModel};
use nalgebra::{DMatrix, DMatrixViewMut, DVector};
use numpy::ndarray::{Array, IxDyn};
use numpy::{IntoPyArray, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyFloatingPointError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{dims_text, float_array, require_finite, shape_text};
use crate::errors::{guarded, value_error};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Model>()
}

/// The backend names of the package, as (name, kind, fixed) (`Model.backends`).
const BACKENDS: [(&str, Backend, bool); 5] = [
    ("generated", Backend::Generated, false),
    ("generated-fixed", Backend::Generated, true),
    ("newton-euler", Backend::NewtonEuler, false),
    ("ir", Backend::Ir, false),
    ("ir-fixed", Backend::Ir, true),
];

/// A model file (docs/model-format.md), loaded and checked.
#[pyclass(module = "eomgen", frozen)]
pub struct Model {
    pub model: RuntimeModel,
}

/// One base-motion input of a call: which input, its values, and whether it has one value per row.
struct BaseColumn {
    input: BaseInput,
    values: Vec<f64>,
    per_row: bool,
}

/// The validated arguments of an evaluation.
struct Batch<'py> {
    q: PyReadonlyArrayDyn<'py, f64>,
    qd: PyReadonlyArrayDyn<'py, f64>,
    /// Number of states; `None` for a single state (1-D `q`).
    rows: Option<usize>,
    base: Vec<BaseColumn>,
    parameters: Vec<f64>,
    kind: Backend,
    fixed: bool,
}

/// What a batch computes.
#[derive(Clone, Copy)]
enum Quantity {
    MassMatrixAndBias,
    Energies,
}

#[pymethods]
impl Model {
    /// Loads and checks a model file (TOML). Raises `eomgen.InputError` for a bad file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Model> {
        guarded(py, || {
            let model = py
                .detach(|| RuntimeModel::from_file(&path))
                .map_err(|e| crate::errors::located_input_error(py, &e))?;
            Ok(Model { model })
        })
    }

    /// The model's name (`name` in the file).
    #[getter]
    fn name(&self) -> &str {
        &self.model.name
    }

    /// The generalized coordinates `q` in order (rad each; `q̇` in rad/s).
    #[getter]
    fn coordinates(&self) -> Vec<String> {
        self.model
            .coordinates()
            .iter()
            .map(|c| c.to_string())
            .collect()
    }

    /// The parameters and their default values (SI units as in the model file), file order.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for p in &self.model.parameters {
            dict.set_item(&p.name, p.default)?;
        }
        Ok(dict)
    }

    /// The names accepted as keys of `base`: the base angles (rad), with `_dot` (rad/s) and
    /// `_ddot` (rad/s²), and `v_a` (m/s), `a_a` (m/s²) (three G components each).
    #[getter]
    fn base_inputs(&self) -> Vec<String> {
        let angles = &self.model.base.angles;
        let mut names: Vec<String> = Vec::new();
        for suffix in ["", "_dot", "_ddot"] {
            names.extend(angles.iter().map(|a| format!("{a}{suffix}")));
        }
        names.extend(["v_a".to_string(), "a_a".to_string()]);
        names
    }

    /// Each backend name and whether it is available and current for this file (generated code
    /// and IR match the file's sha256; Newton-Euler always).
    #[getter]
    fn backends<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for (name, kind, fixed) in BACKENDS {
            let available = py.detach(|| backend::factory(&self.model, kind, fixed).is_ok());
            dict.set_item(name, available)?;
        }
        Ok(dict)
    }

    /// `(J, f)` of `J(q) q̈ = Ξ + f(q, q̇, base)` (2.95): `J` in kg m², `f` in N m.
    #[pyo3(signature = (q, qd, base = None, params = None, backend = "auto"))]
    fn mass_matrix_and_bias<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        base: Option<&Bound<'py, PyDict>>,
        params: Option<&Bound<'py, PyDict>>,
        backend: &str,
    ) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
        guarded(py, || {
            let batch = self.batch(q, qd, base, params, backend)?;
            let (j, f) = self.evaluate(py, &batch, Quantity::MassMatrixAndBias)?;
            let n = self.model.dof();
            let (j_shape, f_shape) = match batch.rows {
                Some(rows) => (vec![rows, n, n], vec![rows, n]),
                None => (vec![n, n], vec![n]),
            };
            Ok((array(py, j, j_shape)?, array(py, f, f_shape)?))
        })
    }

    /// `(K, U)`: kinetic and potential energy (J), floats for one state, arrays of shape (N,)
    /// for a batch.
    #[pyo3(signature = (q, qd, base = None, params = None, backend = "auto"))]
    fn energies<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        base: Option<&Bound<'py, PyDict>>,
        params: Option<&Bound<'py, PyDict>>,
        backend: &str,
    ) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
        guarded(py, || {
            let batch = self.batch(q, qd, base, params, backend)?;
            let (k, u) = self.evaluate(py, &batch, Quantity::Energies)?;
            match batch.rows {
                Some(rows) => Ok((array(py, k, vec![rows])?, array(py, u, vec![rows])?)),
                None => Ok((
                    k[0].into_pyobject(py)?.into_any().unbind(),
                    u[0].into_pyobject(py)?.into_any().unbind(),
                )),
            }
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "eomgen.Model({:?}, {} coordinates, {} parameters)",
            self.model.name,
            self.model.dof(),
            self.model.parameters.len()
        )
    }
}

impl Model {
    /// Reads and checks the arguments of an evaluation (ValueError naming the argument).
    fn batch<'py>(
        &self,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        base: Option<&Bound<'py, PyDict>>,
        params: Option<&Bound<'py, PyDict>>,
        backend: &str,
    ) -> PyResult<Batch<'py>> {
        let n = self.model.dof();
        let q = float_array(q, "q")?;
        let qd = float_array(qd, "qd")?;
        let rows = match q.shape() {
            [m] if *m == n => None,
            [rows, m] if *m == n => Some(*rows),
            _ => {
                return Err(value_error(format!(
                    "q: shape {}: expected ({n},) for one state or (N, {n}) for N states (coordinates {})",
                    shape_text(&q),
                    self.model.coordinates().join(", ")
                )));
            }
        };
        if qd.shape() != q.shape() {
            return Err(value_error(format!(
                "qd: shape {}: expected the shape of q, {}",
                shape_text(&qd),
                shape_text(&q)
            )));
        }
        require_finite(q.as_slice()?, "q")?;
        require_finite(qd.as_slice()?, "qd")?;
        let (kind, fixed) = self.backend_choice(backend)?;
        Ok(Batch {
            base: self.base_columns(base, rows)?,
            parameters: self.parameter_values(params)?,
            q,
            qd,
            rows,
            kind,
            fixed,
        })
    }

    /// `base`: each key a base input; a value per state (shape (N,) or (N, 3)) or one for all.
    fn base_columns(
        &self,
        base: Option<&Bound<'_, PyDict>>,
        rows: Option<usize>,
    ) -> PyResult<Vec<BaseColumn>> {
        let Some(base) = base else {
            return Ok(Vec::new());
        };
        let mut columns = Vec::new();
        for (key, value) in base.iter() {
            let key: String = key
                .extract()
                .map_err(|_| value_error(format!("base: key {key}: expected a string")))?;
            let field = format!("base[{key:?}]");
            let input = BaseInput::find(&self.model, &key)
                .map_err(|reason| value_error(format!("{field}: {reason}")))?;
            let array = float_array(&value, &field)?;
            let one: &[usize] = if input.width() == 1 { &[] } else { &[3] };
            let shape = array.shape();
            let per_row = match rows {
                Some(rows)
                    if shape.len() == one.len() + 1 && shape[0] == rows && &shape[1..] == one =>
                {
                    true
                }
                _ if shape == one => false,
                _ => {
                    let expected = match rows {
                        Some(rows) => {
                            let per_row: Vec<usize> = [rows].iter().chain(one).copied().collect();
                            format!("{} or {}", dims_text(one), dims_text(&per_row))
                        }
                        None => dims_text(one),
                    };
                    return Err(value_error(format!(
                        "{field}: shape {}: expected {expected}",
                        shape_text(&array)
                    )));
                }
            };
            let values = array.as_slice()?.to_vec();
            require_finite(&values, &field)?;
            columns.push(BaseColumn {
                input,
                values,
                per_row,
            });
        }
        Ok(columns)
    }

    /// `params`: name → value, the others at their defaults (file order).
    fn parameter_values(&self, params: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<f64>> {
        let mut values = self.model.default_values();
        let Some(params) = params else {
            return Ok(values);
        };
        for (key, value) in params.iter() {
            let name: String = key
                .extract()
                .map_err(|_| value_error(format!("params: key {key}: expected a string")))?;
            let index = self.model.parameter_index(&name).ok_or_else(|| {
                value_error(format!(
                    "params[{name:?}]: no parameter of that name in model {} (parameters: {})",
                    self.model.name,
                    self.model
                        .parameters
                        .iter()
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })?;
            let x: f64 = value.extract().map_err(|_| {
                value_error(format!("params[{name:?}] = {value}: expected a number"))
            })?;
            require_finite(&[x], &format!("params[{name:?}]"))?;
            values[index] = x;
        }
        Ok(values)
    }

    /// `backend`: a name of [`BACKENDS`], or `auto` (parametric generated code when available
    /// and current, else Newton-Euler).
    fn backend_choice(&self, name: &str) -> PyResult<(Backend, bool)> {
        if name == "auto" {
            let generated = backend::factory(&self.model, Backend::Generated, false).is_ok();
            let kind = if generated {
                Backend::Generated
            } else {
                Backend::NewtonEuler
            };
            return Ok((kind, false));
        }
        BACKENDS
            .iter()
            .find(|(n, _, _)| *n == name)
            .map(|&(_, kind, fixed)| (kind, fixed))
            .ok_or_else(|| {
                let names: Vec<&str> = BACKENDS.iter().map(|b| b.0).collect();
                value_error(format!(
                    "backend {name:?}: unknown (expected auto, {})",
                    names.join(", ")
                ))
            })
    }

    /// Evaluates every state of `batch` with the GIL released: two flat row-major outputs.
    fn evaluate(
        &self,
        py: Python<'_>,
        batch: &Batch<'_>,
        quantity: Quantity,
    ) -> PyResult<(Vec<f64>, Vec<f64>)> {
        let (q, qd) = (batch.q.as_slice()?, batch.qd.as_slice()?);
        let (base, parameters) = (&batch.base, &batch.parameters);
        let model = &self.model;
        let (kind, fixed, rows) = (batch.kind, batch.fixed, batch.rows.unwrap_or(1));
        let result = py.detach(|| {
            let mut evaluator = Evaluator::new(model, kind, fixed)
                .map_err(|reason| Failure::Value(format!("backend {kind}: {reason}")))?;
            evaluate_rows(
                &mut evaluator,
                model.dof(),
                q,
                qd,
                base,
                parameters,
                rows,
                quantity,
            )
        });
        result.map_err(|failure| match failure {
            Failure::Value(m) => value_error(m),
            Failure::NotFinite(m) => PyFloatingPointError::new_err(m),
        })
    }
}

/// Why an evaluation stopped.
enum Failure {
    /// Bad values or an unavailable backend (ValueError).
    Value(String),
    /// A non-finite result (FloatingPointError).
    NotFinite(String),
}

/// The loop over the states of a batch (no Python object touched: runs without the GIL). The
/// backend is fetched once (the parameters are those of the whole batch); `J` and `f` are
/// evaluated four states per call ([`Dynamics::mass_matrix_and_bias_x4`], the bits of four
/// single calls), written in place into the preallocated outputs, and their finiteness checked
/// once at the end (the first non-finite state is named).
#[allow(clippy::too_many_arguments)]
fn evaluate_rows(
    evaluator: &mut Evaluator<'_>,
    n: usize,
    q: &[f64],
    qd: &[f64],
    base: &[BaseColumn],
    parameters: &[f64],
    rows: usize,
    quantity: Quantity,
) -> Result<(Vec<f64>, Vec<f64>), Failure> {
    let dynamics = evaluator
        .dynamics_at(parameters)
        .map_err(|e| Failure::Value(e.to_string()))?;
    let (first, second) = match quantity {
        Quantity::MassMatrixAndBias => (n * n, n),
        Quantity::Energies => (1, 1),
    };
    let mut out = (vec![0.0; rows * first], vec![0.0; rows * second]);
    let mut fixed_part = BaseMotion::FIXED;
    for column in base.iter().filter(|c| !c.per_row) {
        column.input.set(&mut fixed_part, &column.values);
    }
    let varying: Vec<&BaseColumn> = base.iter().filter(|c| c.per_row).collect();
    let motion = |row: usize| {
        let mut motion = fixed_part;
        for column in &varying {
            let width = column.input.width();
            column
                .input
                .set(&mut motion, &column.values[row * width..(row + 1) * width]);
        }
        motion
    };
    // J and f four states per call (the emitted `_x4` functions: the bits of four scalar
    // calls), the last rows one by one
    let grouped = match quantity {
        Quantity::MassMatrixAndBias => rows - rows % 4,
        Quantity::Energies => 0,
    };
    let four_states = q[..grouped * n]
        .chunks_exact(4 * n)
        .zip(qd.chunks_exact(4 * n));
    let four_outputs = out
        .0
        .chunks_exact_mut(4 * first)
        .zip(out.1.chunks_exact_mut(4 * second));
    for (group, ((q, qd), (first, second))) in four_states.zip(four_outputs).enumerate() {
        let base = std::array::from_fn(|k| motion(4 * group + k));
        dynamics.mass_matrix_and_bias_x4(q, qd, &base, first, second);
    }
    let (mut j, mut f) = (DMatrix::zeros(n, n), DVector::zeros(n));
    let states = q.chunks_exact(n).zip(qd.chunks_exact(n));
    let outputs = out
        .0
        .chunks_exact_mut(first)
        .zip(out.1.chunks_exact_mut(second));
    for (row, ((q, qd), (first, second))) in states.zip(outputs).enumerate().skip(grouped) {
        let motion = motion(row);
        match quantity {
            Quantity::MassMatrixAndBias => {
                dynamics.mass_matrix_and_bias(q, qd, &motion, &mut j, &mut f);
                // row-major J (entry (r, c) at r n + c) is column-major Jᵀ, nalgebra's layout
                DMatrixViewMut::from_slice(first, n, n).tr_copy_from(&j);
                second.copy_from_slice(f.as_slice());
            }
            Quantity::Energies => {
                let e = dynamics.energies(q, qd, &motion);
                (first[0], second[0]) = (e.kinetic, e.potential);
            }
        }
    }
    let finite = |values: &[f64]| values.iter().fold(true, |all, x| all & x.is_finite());
    if !(finite(&out.0) && finite(&out.1)) {
        let row = (0..rows)
            .find(|&r| {
                !(finite(&out.0[r * first..(r + 1) * first])
                    && finite(&out.1[r * second..(r + 1) * second]))
            })
            .unwrap_or(0);
        return Err(Failure::NotFinite(format!(
            "state {row}: the result is not finite"
        )));
    }
    Ok(out)
}

/// A flat row-major vector as an ndarray of `shape`.
fn array(py: Python<'_>, values: Vec<f64>, shape: Vec<usize>) -> PyResult<Py<PyAny>> {
    let array = Array::from_shape_vec(IxDyn(&shape), values)
        .map_err(|e| value_error(format!("internal: shape {shape:?}: {e}")))?;
    Ok(array.into_pyarray(py).into_any().unbind())
}
