//! The backends that evaluate a model's `J`, `f`, `K`, `U`: the one place where they are wired
//! (used by `eomgen check`, `eomgen eval` and `eomgen simulate`).

use eomgen_runtime::verify::BackendFactory;
use eomgen_runtime::scenario::Backend;
use eomgen_runtime::{Dynamics, Model, NewtonEuler, Scenario};

/// A backend for `--backend`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendKind {
    /// The emitted Rust code (`eomgen_generated::MODELS`, matched by model name and sha256).
    Generated,
    /// Numeric recursive Newton-Euler on the model file (`runtime::newton_euler`), any model.
    NewtonEuler,
    /// The IR interpreter (`eomgen_codegen::interp`) on `generated/ir/<model>.json`.
    Ir,
}

impl BackendKind {
    /// Every backend, in the order `eomgen check` tries them.
    pub const ALL: [BackendKind; 3] = [BackendKind::Generated, BackendKind::NewtonEuler, BackendKind::Ir];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Generated => "generated",
            BackendKind::NewtonEuler => "newton-euler",
            BackendKind::Ir => "ir",
        }
    }
}

/// A factory of `kind` backends for `model` (parameter values in file order → backend), or why
/// that backend is not available for this model.
///
/// `fixed`: the backend evaluates the model at its default parameter values only (the fixed-mode
/// generated code); the factory refuses other values. Newton-Euler evaluates any values either way.
pub fn factory<'m>(model: &'m Model, kind: BackendKind, fixed: bool) -> Result<Box<BackendFactory<'m>>, String> {
    match kind {
        BackendKind::NewtonEuler => {
            let defaults = model.default_values();
            Ok(Box::new(move |values: &[f64]| {
                if fixed && values != defaults.as_slice() {
                    return Err("fixed mode evaluates the model's default parameters only".to_string());
                }
                let mechanism = model.mechanism(values).map_err(|e| e.to_string())?;
                Ok(Box::new(NewtonEuler::new(mechanism)) as Box<dyn Dynamics>)
            }))
        }
        // Wire here: look up `eomgen_generated::MODELS` by `model.name` and `model.sha256` (and the
        // fixed/parametric variant), map `values` to the generated `Params` by
        // `model.mechanism_parameters()`.
        BackendKind::Generated => Err(format!(
            "not available for this model: no generated code registered for model {:?} (sha256 {})",
            model.name, model.sha256
        )),
        // Wire here: load `generated/ir/<model>.json`, check its sha256 against the model file.
        BackendKind::Ir => Err(format!("not available for this model: the IR interpreter is not wired yet (model {:?})", model.name)),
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
/// Everything goes through [`factory`]: wiring `BackendKind::Generated` there wires this too.
pub fn simulation_backend(scenario: &Scenario, requested: Backend) -> Result<SimulationBackend, String> {
    let model = &scenario.model;
    let values = model.default_values();
    if requested != Backend::NewtonEuler {
        // the file as written: the generated code was derived from it (its sha256 is the file's)
        let original = Model::from_file(&scenario.model_path).map_err(|e| e.to_string())?;
        let defaults = original.default_values();
        let fixed = original.mechanism_parameters().iter().all(|&i| defaults[i] == values[i]);
        let generated = factory(&original, BackendKind::Generated, fixed).and_then(|mut make| {
            let args = if fixed { defaults.clone() } else { values.clone() };
            make(&args)
        });
        match (generated, requested) {
            (Ok(dynamics), _) => {
                let name = if fixed { "generated (fixed)" } else { "generated (parametric)" };
                return Ok(SimulationBackend { dynamics, name: name.into(), notice: None });
            }
            (Err(reason), Backend::Generated) => return Err(format!("backend generated: {reason}")),
            (Err(reason), _) => {
                let notice = format!("eomgen: notice: backend auto: generated code {reason}; using newton-euler (slower)");
                let dynamics = factory(model, BackendKind::NewtonEuler, false)?(&values)?;
                return Ok(SimulationBackend { dynamics, name: "newton-euler".into(), notice: Some(notice) });
            }
        }
    }
    let dynamics = factory(model, BackendKind::NewtonEuler, false)?(&values)?;
    Ok(SimulationBackend { dynamics, name: "newton-euler".into(), notice: None })
}
