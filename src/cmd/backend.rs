//! The backends that evaluate a model's `J`, `f`, `K`, `U`: the one place where they are wired
//! (used by `eomgen check` and `eomgen eval`).

use eomgen_runtime::verify::BackendFactory;
use eomgen_runtime::{Dynamics, Model, NewtonEuler};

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
