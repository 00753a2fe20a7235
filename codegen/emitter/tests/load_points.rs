//! The IR's `load_generalized_force` (the deriver's `Q = (∂p/∂q)ᵀ F + (∂ω/∂q̇)ᵀ M`, by
//! differentiation) against the runtime's Newton-Euler recursion started with the loads at the
//! load points (`newton_euler::load_generalized_force`), for every IR of `generated/ir` that has
//! load points: 300 random cases each (parameters, `q`, base angles, loads), to roundoff.

mod common;

use common::{generated_irs, root};
use eomgen_codegen::{IrDynamics, IrFile};
use eomgen_runtime::verify::{self, BackendError, BackendFactory};
use eomgen_runtime::{Dynamics, Model, NewtonEuler};

const CASES: usize = 300;
const MAX_REL: f64 = 1e-12;

fn irs_with_load_points() -> Vec<IrFile> {
    generated_irs(|ir| !ir.load_points.is_empty())
}

#[test]
fn ir_load_force_equals_newton_euler() {
    let irs = irs_with_load_points();
    assert!(
        irs.len() >= 2,
        "expected the manipulator models' IRs to have load points"
    );
    for ir in &irs {
        let model = Model::from_file(root().join(&ir.model_file)).unwrap();
        assert_eq!(model.sha256, ir.model_sha256, "{} is stale", ir.module);
        let names: Vec<&str> = model.load_points.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ir.load_points, "{}", ir.module);
        let used = model.mechanism_parameters();
        let parametric = !ir.parameters.is_empty();
        let mut candidate = |values: &[f64]| -> Result<Box<dyn Dynamics>, BackendError> {
            let params: Vec<f64> = if parametric {
                used.iter().map(|&i| values[i]).collect()
            } else {
                Vec::new()
            };
            IrDynamics::with_parameters(ir, &params)
                .map(|d| Box::new(d) as Box<dyn Dynamics>)
                .ok_or_else(|| BackendError::Failed("parameter count".into()))
        };
        let mut reference = |values: &[f64]| -> Result<Box<dyn Dynamics>, BackendError> {
            let mechanism = model.mechanism(values)?;
            Ok(Box::new(NewtonEuler::new(mechanism)))
        };
        let c = verify::compare_load_generalized_force(
            &model,
            &mut candidate as &mut BackendFactory,
            &mut reference as &mut BackendFactory,
            CASES,
            verify::DEFAULT_SEED,
            parametric,
        )
        .unwrap();
        println!(
            "{}: load_generalized_force max rel {:.2e}",
            ir.module, c.max_rel
        );
        assert!(
            c.max_rel <= MAX_REL,
            "{}: IR vs Newton-Euler max rel {:.3e}\n{}",
            ir.module,
            c.max_rel,
            c.worst
        );
    }
}
