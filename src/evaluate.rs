//! Evaluation of a model's `J`, `f` (2.95) and `K`, `U` at given states: the one implementation
//! behind `eomgen eval` (`docs/eval.md`) and the Python package's `Model.mass_matrix_and_bias` and
//! `Model.energies` (`docs/python.md`).
//!
//! An [`Evaluator`] owns a backend factory and rebuilds the backend only when the parameter values
//! change; [`BaseInput`] maps the base-motion input names (`delta`, `psi_dot`, `v_a`, …) of a model
//! to the fields of [`BaseMotion`].

use eomgen_runtime::verify::{BackendError, BackendFactory};
use eomgen_runtime::{Backend, BaseMotion, Dynamics, Energies, Model};
use nalgebra::{DMatrix, DVector};

use crate::backend;

/// One base-motion input of a model, by the name the eval format uses (`docs/eval.md`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseInput {
    /// Base angle `a_k` (rad), named as the model's `[base] angles`.
    Angle(usize),
    /// `ȧ_k` (rad/s), the angle's name with `_dot`.
    Rate(usize),
    /// `ä_k` (rad/s²), the angle's name with `_ddot`.
    Acceleration(usize),
    /// `v_a`: velocity of point a, G components (m/s), three numbers.
    PointVelocity,
    /// `a_a`: acceleration of point a, G components (m/s²), three numbers.
    PointAcceleration,
}

impl BaseInput {
    /// The input called `key` in `model`, or the reason there is none (the expected names).
    pub fn find(model: &Model, key: &str) -> Result<BaseInput, UnknownBaseInput> {
        let angles = &model.base.angles;
        let slot = |suffix: &str| angles.iter().position(|a| format!("{a}{suffix}") == key);
        if let Some(k) = slot("") {
            Ok(BaseInput::Angle(k))
        } else if let Some(k) = slot("_dot") {
            Ok(BaseInput::Rate(k))
        } else if let Some(k) = slot("_ddot") {
            Ok(BaseInput::Acceleration(k))
        } else if key == "v_a" {
            Ok(BaseInput::PointVelocity)
        } else if key == "a_a" {
            Ok(BaseInput::PointAcceleration)
        } else {
            Err(UnknownBaseInput {
                angles: angles.to_vec(),
            })
        }
    }

    /// How many numbers the input takes: 1 for an angle or its derivatives, 3 for `v_a`, `a_a`.
    pub fn width(self) -> usize {
        match self {
            BaseInput::PointVelocity | BaseInput::PointAcceleration => 3,
            _ => 1,
        }
    }

    /// Writes `values` (of [`BaseInput::width`] numbers) into `base`.
    pub fn set(self, base: &mut BaseMotion, values: &[f64]) {
        match self {
            BaseInput::Angle(k) => base.angles[k] = values[0],
            BaseInput::Rate(k) => base.rates[k] = values[0],
            BaseInput::Acceleration(k) => base.accelerations[k] = values[0],
            BaseInput::PointVelocity => base.velocity.copy_from_slice(&values[..3]),
            BaseInput::PointAcceleration => base.acceleration.copy_from_slice(&values[..3]),
        }
    }
}

/// A base-input name that is none of the model's.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown base input (expected {}, each also with _dot and _ddot, v_a, a_a)",
    .angles.join(", ")
)]
pub struct UnknownBaseInput {
    /// The model's base angles.
    pub angles: Vec<String>,
}

/// Parameter values at which the backend cannot be built: `params: why`.
#[derive(Debug, thiserror::Error)]
#[error("params: {0}")]
pub struct ParametersRefused(pub BackendError);

/// Evaluates one model with one backend, at any states and parameter values.
pub struct Evaluator<'m> {
    model: &'m Model,
    factory: Box<BackendFactory<'m>>,
    /// The parameter values the current backend was built with, and the backend.
    current: Option<(Vec<f64>, Box<dyn Dynamics>)>,
    /// `J` (n × n) of the last [`Evaluator::mass_matrix_and_bias`].
    pub mass_matrix: DMatrix<f64>,
    /// `f` (n) of the last [`Evaluator::mass_matrix_and_bias`].
    pub bias: DVector<f64>,
}

impl<'m> Evaluator<'m> {
    /// An evaluator of `model` by `kind` (`fixed`: the fixed-mode code, default parameters
    /// only), or why that backend is not available for this model.
    pub fn new(
        model: &'m Model,
        kind: Backend,
        fixed: bool,
    ) -> Result<Evaluator<'m>, BackendError> {
        let factory = backend::factory(model, kind, fixed)?;
        let n = model.dof();
        Ok(Evaluator {
            model,
            factory,
            current: None,
            mass_matrix: DMatrix::zeros(n, n),
            bias: DVector::zeros(n),
        })
    }

    /// The backend at `parameters` (one value per model parameter, file order), built on the
    /// first call and rebuilt only when they change: for loops over many states at one set of
    /// parameters (the Python package's batches), which call it once and then the backend.
    pub fn dynamics_at(
        &mut self,
        parameters: &[f64],
    ) -> Result<&mut dyn Dynamics, ParametersRefused> {
        Ok(backend_at(&mut self.current, self.model, &mut self.factory, parameters)?.as_mut())
    }

    /// `J` and `f` at `(q, q̇)` (rad, rad/s; n each), base motion and parameters, into
    /// [`Evaluator::mass_matrix`] and [`Evaluator::bias`].
    pub fn mass_matrix_and_bias(
        &mut self,
        q: &[f64],
        qd: &[f64],
        base: &BaseMotion,
        parameters: &[f64],
    ) -> Result<(), ParametersRefused> {
        let dynamics = backend_at(&mut self.current, self.model, &mut self.factory, parameters)?;
        dynamics.mass_matrix_and_bias(q, qd, base, &mut self.mass_matrix, &mut self.bias);
        Ok(())
    }

    /// `K` and `U` (J) at `(q, q̇)`, base motion and parameters.
    pub fn energies(
        &mut self,
        q: &[f64],
        qd: &[f64],
        base: &BaseMotion,
        parameters: &[f64],
    ) -> Result<Energies, ParametersRefused> {
        let dynamics = backend_at(&mut self.current, self.model, &mut self.factory, parameters)?;
        Ok(dynamics.energies(q, qd, base))
    }

    /// Whether the last `J`, `f` are finite.
    pub fn mass_matrix_and_bias_finite(&self) -> bool {
        self.mass_matrix
            .iter()
            .chain(self.bias.iter())
            .all(|x| x.is_finite())
    }
}

/// The backend at `parameters` (one value per model parameter, file order), rebuilt only when
/// they differ from the last call's. Errors name the reason (bad values, fixed mode).
fn backend_at<'a, 'm>(
    current: &'a mut Option<(Vec<f64>, Box<dyn Dynamics>)>,
    model: &Model,
    factory: &mut Box<BackendFactory<'m>>,
    parameters: &[f64],
) -> Result<&'a mut Box<dyn Dynamics>, ParametersRefused> {
    if current
        .as_ref()
        .is_none_or(|(values, _)| values != parameters)
    {
        model
            .mechanism(parameters)
            .map_err(|e| ParametersRefused(e.into()))?;
        let backend = factory(parameters).map_err(ParametersRefused)?;
        *current = Some((parameters.to_vec(), backend));
    }
    Ok(&mut current.as_mut().expect("built above").1)
}
