//! The backends that evaluate a model's `J`, `f`, `K`, `U`: the one place where they are wired
//! (used by `eomgen check`, `eomgen eval`, `eomgen simulate` and the Python package).

use eomgen_codegen::interp::IrDynamics;
use eomgen_codegen::ir::IrFile;
use eomgen_generated::Mode;
use eomgen_runtime::verify::{BackendError, BackendFactory};
use eomgen_runtime::{Backend, Dynamics, Model, NewtonEuler, Scenario};

use std::fs;
use std::path::{Path, PathBuf};

/// A factory of `kind` backends for `model` (parameter values in file order → backend), or why
/// that backend is not available for this model. `auto` is the generated code when it is
/// available, else Newton-Euler.
///
/// `fixed`: the backend evaluates the model at its default parameter values only (the fixed-mode
/// generated code); the factory refuses other values. Newton-Euler evaluates any values either way.
pub fn factory<'m>(
    model: &'m Model,
    kind: Backend,
    fixed: bool,
) -> Result<Box<BackendFactory<'m>>, BackendError> {
    match kind {
        Backend::Auto => factory(model, Backend::Generated, fixed)
            .or_else(|_| factory(model, Backend::NewtonEuler, fixed)),
        Backend::NewtonEuler => {
            let defaults = model.default_values();
            Ok(Box::new(move |values: &[f64]| {
                if fixed && values != defaults.as_slice() {
                    return Err(BackendError::FixedDefaultsOnly);
                }
                let mechanism = model.mechanism(values)?;
                Ok(Box::new(NewtonEuler::new(mechanism)) as Box<dyn Dynamics>)
            }))
        }
        Backend::Generated => {
            let mode = if fixed { Mode::Fixed } else { Mode::Parametric };
            let generated = eomgen_generated::find(&model.sha256, mode).ok_or_else(|| {
                BackendError::Unavailable(format!(
                    "no {} generated code for model {:?} with this file's sha256 {} \
                     (run `cargo run --release -- generate {}`)",
                    if fixed { "fixed" } else { "parametric" },
                    model.name,
                    model.sha256,
                    model.source.display()
                ))
            })?;
            let used = model.mechanism_parameters();
            let defaults = model.default_values();
            Ok(Box::new(move |values: &[f64]| {
                if fixed && values != defaults.as_slice() {
                    return Err(BackendError::FixedDefaultsOnly);
                }
                let params: Vec<f64> = used.iter().map(|&i| values[i]).collect();
                let dynamics =
                    (generated.construct)(&params).map_err(|e| BackendError::Failed(e.into()))?;
                Ok(dynamics as Box<dyn Dynamics>)
            }))
        }
        Backend::Ir => {
            let module = if fixed {
                format!("{}_fixed", model.name)
            } else {
                model.name.clone()
            };
            let path = repo_root()
                .join("generated")
                .join("ir")
                .join(format!("{module}.json"));
            if !path.exists() {
                return Err(BackendError::Unavailable(format!(
                    "no IR file {}",
                    path.display()
                )));
            }
            let ir = IrFile::load(&path).map_err(|e| BackendError::Failed(e.into()))?;
            if ir.model_sha256 != model.sha256 {
                return Err(BackendError::Unavailable(format!(
                    "{} was derived from another version of {} (sha256 {} vs {})",
                    path.display(),
                    model.source.display(),
                    ir.model_sha256,
                    model.sha256
                )));
            }
            let used = model.mechanism_parameters();
            let defaults = model.default_values();
            Ok(Box::new(move |values: &[f64]| {
                if fixed && values != defaults.as_slice() {
                    return Err(BackendError::FixedDefaultsOnly);
                }
                let params: Vec<f64> = if fixed {
                    Vec::new()
                } else {
                    used.iter().map(|&i| values[i]).collect()
                };
                IrDynamics::with_parameters(&ir, &params)
                    .map(|d| Box::new(d) as Box<dyn Dynamics>)
                    .ok_or_else(|| {
                        BackendError::Failed(
                            format!(
                                "the IR {} expects another number of parameters",
                                path.display()
                            )
                            .into(),
                        )
                    })
            }))
        }
    }
}

/// The mechanism a simulation runs on, and how it was chosen.
pub struct SimulationBackend {
    pub dynamics: Box<dyn Dynamics>,
    /// `generated (fixed)`, `generated (parametric)` or `newton-euler`: for the summary.
    pub name: String,
    /// One line for stderr when `auto` fell back to Newton-Euler.
    pub notice: Option<String>,
}

/// Chooses the backend of a simulation (`requested` is the scenario's `backend` or `--backend`):
/// - `generated`: the generated code of the model (matched by name and sha256 of the model file);
///   fixed mode when no mechanism parameter is overridden by the scenario (drivetrain-only
///   parameters do not enter `J`, `f`), else parametric; unavailable → an error (exit 2);
/// - `newton-euler`: the numeric Newton-Euler form, any model;
/// - `auto`: `generated` when available, else Newton-Euler with a one-line notice.
///
/// Everything goes through [`factory`]: wiring `Backend::Generated` there wires this too.
pub fn simulation_backend(
    scenario: &Scenario,
    requested: Backend,
) -> Result<SimulationBackend, BackendError> {
    let model = &scenario.model;
    let values = model.default_values();
    if requested != Backend::NewtonEuler {
        // the file as written: the generated code was derived from it (its sha256 is the file's)
        let original = Model::from_file(&scenario.model_path)?;
        let defaults = original.default_values();
        // overrides of the mechanism itself (not of parameter values) change the model's hash
        let edited = (model.sha256 != original.sha256).then(|| BackendError::MechanismEdited {
            file: original.source.display().to_string(),
            as_run: model.sha256[..12].to_string(),
            as_written: original.sha256[..12].to_string(),
        });
        let fixed = edited.is_none()
            && original
                .mechanism_parameters()
                .iter()
                .all(|&i| defaults[i] == values[i]);
        let generated = match edited {
            Some(reason) => Err(reason),
            None => factory(&original, Backend::Generated, fixed),
        };
        let generated = generated.and_then(|mut make| {
            let args = if fixed {
                defaults.clone()
            } else {
                values.clone()
            };
            make(&args)
        });
        match (generated, requested) {
            (Ok(dynamics), _) => {
                let name = if fixed {
                    "generated (fixed)"
                } else {
                    "generated (parametric)"
                };
                return Ok(SimulationBackend {
                    dynamics,
                    name: name.into(),
                    notice: None,
                });
            }
            (Err(reason), Backend::Generated) => {
                return Err(BackendError::Requested {
                    backend: Backend::Generated,
                    cause: Box::new(reason),
                });
            }
            (Err(reason), _) => {
                let notice = format!(
                    "eomgen: notice: backend auto: generated code {reason}; using newton-euler (slower)"
                );
                let dynamics = factory(model, Backend::NewtonEuler, false)?(&values)?;
                return Ok(SimulationBackend {
                    dynamics,
                    name: "newton-euler".into(),
                    notice: Some(notice),
                });
            }
        }
    }
    let dynamics = factory(model, Backend::NewtonEuler, false)?(&values)?;
    Ok(SimulationBackend {
        dynamics,
        name: "newton-euler".into(),
        notice: None,
    })
}

/// The repository root: the nearest ancestor of the current directory whose Cargo.toml is the
/// eomgen workspace, else the directory this binary was built from.
pub fn repo_root() -> PathBuf {
    let is_root = |d: &Path| {
        fs::read_to_string(d.join("Cargo.toml"))
            .is_ok_and(|t| t.contains("[workspace]") && t.contains("name = \"eomgen\""))
    };
    if let Ok(cwd) = std::env::current_dir()
        && let Some(d) = cwd.ancestors().find(|d| is_root(d))
    {
        return d.to_path_buf();
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}
