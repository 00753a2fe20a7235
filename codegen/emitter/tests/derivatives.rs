//! The IR's `derivatives` (CasADi's `jacobian` of the deriver's `f` and `J a`) against the
//! runtime's complex step through Newton-Euler (`runtime/src/newton_euler_derivatives.rs`), for
//! every IR of `generated/ir` whose model asks for them (`derivatives = true`): 300 random cases
//! each (parameters, state, base motion, `a`), to roundoff; and every such IR emits (the
//! emitter's own check of its statements against CasADi's references passes).

mod common;

use common::{generated_irs, root};
use eomgen_codegen::{IrDynamics, IrFile, emit_module};
use eomgen_runtime::newton_euler_derivatives::NewtonEulerDerivatives;
use eomgen_runtime::verify;
use eomgen_runtime::{Dynamics, MechanismDerivatives, Model};
use nalgebra::DMatrix;

const CASES: usize = 300;
const MAX_REL: f64 = 1e-11;

fn irs_with_derivatives() -> Vec<IrFile> {
    generated_irs(|ir| ir.derivatives)
}

/// `|a − b| ≤ MAX_REL · max |b|` entry by entry; the worst ratio.
fn within(what: &str, a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    let scale = b.amax().max(f64::MIN_POSITIVE);
    let worst = (a - b).amax() / scale;
    assert!(worst <= MAX_REL, "{what}: {worst:e}\n{a}\n{b}");
    worst
}

#[test]
fn ir_derivatives_equal_the_complex_step_through_newton_euler() {
    let irs = irs_with_derivatives();
    assert!(
        irs.len() >= 2,
        "expected the gimbal's two IRs to have derivatives"
    );
    for ir in irs {
        let model = Model::from_file(root().join(&ir.model_file)).unwrap();
        assert!(model.derivatives, "{}: the model file asks", ir.module);
        let used = model.mechanism_parameters();
        let n = model.dof();
        let mut rng = verify::rng(18);
        let mut worst: f64 = 0.0;
        for case in 0..CASES {
            let values = if ir.parameters.is_empty() {
                model.default_values()
            } else {
                verify::random_parameters(&model, &mut rng)
            };
            let params: Vec<f64> = if ir.parameters.is_empty() {
                Vec::new()
            } else {
                used.iter().map(|&i| values[i]).collect()
            };
            let mut interpreter = IrDynamics::with_parameters(&ir, &params).unwrap();
            let mut ne = NewtonEulerDerivatives::new(model.mechanism(&values).unwrap());
            let (q, qd) = verify::random_state(n, &mut rng);
            let base = verify::random_base_motion(&mut rng);
            let (_, a) = verify::random_state(n, &mut rng); // `a` in [−3, 3]
            let mut d = MechanismDerivatives::zeros(n);
            assert!(interpreter.derivatives(&q, &qd, &base, &a, &mut d));
            let bias = ne.bias_jacobian(&q, &qd, &base);
            let what = |name: &str| format!("{}, case {case}: {name}", ir.module);
            worst = worst.max(within(&what("df_dq"), &d.df_dq, &bias.q));
            worst = worst.max(within(&what("df_dqd"), &d.df_dqd, &bias.qd));
            worst = worst.max(within(&what("df_dbase"), &d.df_dbase, &bias.base));
            let dja = ne.mass_matrix_product_jacobian(&q, &a);
            worst = worst.max(within(&what("dJa_dq"), &d.dja_dq, &dja));
        }
        eprintln!("{}: worst {worst:.2e}", ir.module);
    }
}

#[test]
fn ir_with_derivatives_emits_them() {
    for ir in irs_with_derivatives() {
        let m = emit_module(&ir).unwrap_or_else(|e| panic!("{e}"));
        let count = m
            .counts
            .iter()
            .find(|c| c.function == "derivatives")
            .unwrap();
        assert!(count.emitted <= count.casadi, "{count}");
        assert!(m.source.contains("pub fn derivatives("), "{}", ir.module);
        assert!(
            m.source.contains("const HAS_DERIVATIVES: bool = true;"),
            "{}",
            ir.module
        );
        syn::parse_str::<syn::File>(&m.source).unwrap();
    }
}
