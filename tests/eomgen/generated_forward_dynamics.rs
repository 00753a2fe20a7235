//! The emitted `forward_dynamics` (the articulated-body algorithm, docs/ir.md) of every
//! generated module that has it, at random physical parameters (parametric modules; fixed ones at
//! the defaults), states, base motion and generalized forces `Ξ` (fixed seed):
//!
//! - `Dynamics::forward_dynamics` is `true` exactly for the modules whose IR has the function;
//! - its `q̈` equals `J⁻¹ (Ξ + f)` of the same module's emitted `mass_matrix_and_bias` solved by
//!   the runtime's `L D Lᵀ` solve (`ForwardDynamics`), and of the runtime's numeric Newton-Euler solved
//!   the same way. Both sides solve one system, each backward stable, so their difference is
//!   bounded by J's condition number `κ(J)` (2-norm, from its eigenvalues) times the rounding of
//!   either: the test allows `TOLERANCE · κ(J) · max(1, |q̈|_∞)`;
//! - the public function runs the variant `fma_enabled` chose: the emitter's plan of the IR
//!   (portable: the interpreter's operations; fused: one rounding per multiply-add), bit for bit;
//! - the IR interpreter's `forward_dynamics` (`IrDynamics`) is the portable
//!   plan's, bit for bit, and `false` where the IR has none.

use std::path::PathBuf;

use eomgen::runtime::forward_dynamics::ForwardDynamics;
use eomgen::runtime::fused::fma_enabled;
use eomgen::runtime::verify;
use eomgen::runtime::{Dynamics, Model, NewtonEuler};
use eomgen_codegen::plan::Plan;
use eomgen_codegen::{IrDynamics, IrFile};
use eomgen_generated::{GeneratedModel, MODELS, Mode};
use nalgebra::{DMatrix, DVector};
use rand::RngExt;

const CASES: usize = 200;
/// Allowed difference per unit of `κ(J)` and of `max(1, |q̈|_∞)`: a few hundred roundings.
const TOLERANCE: f64 = 256.0 * f64::EPSILON;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn ir(g: &GeneratedModel) -> IrFile {
    let path = root()
        .join("generated/ir")
        .join(format!("{}.json", g.module));
    IrFile::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// `κ₂(J)` of a symmetric positive definite `J`.
fn condition(j: &DMatrix<f64>) -> f64 {
    let eigen = j.clone().symmetric_eigen().eigenvalues;
    let (lo, hi) = eigen.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), &x| {
        (lo.min(x), hi.max(x))
    });
    assert!(lo > 0.0, "J is not positive definite: eigenvalues {eigen}");
    hi / lo
}

/// `J⁻¹ (Ξ + f)` of `dynamics` by the runtime's `L D Lᵀ` solve, and `κ(J)`.
fn solved(dynamics: &mut dyn Dynamics, case: &verify::Case, xi: &[f64]) -> (DVector<f64>, f64) {
    let n = xi.len();
    let (mut j, mut f) = (DMatrix::zeros(n, n), DVector::zeros(n));
    dynamics.mass_matrix_and_bias(&case.q, &case.qd, &case.base, &mut j, &mut f);
    let mut qdd = DVector::zeros(n);
    ForwardDynamics::new(n)
        .solve(&j, xi, &f, &mut qdd)
        .expect("J positive definite");
    (qdd, condition(&j))
}

fn assert_close(what: &str, got: &[f64], want: &DVector<f64>, kappa: f64) {
    let scale = want.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
    let allowed = TOLERANCE * kappa * scale;
    for (k, (a, b)) in got.iter().zip(want.iter()).enumerate() {
        assert!(
            (a - b).abs() <= allowed,
            "{what}: q̈[{k}] = {a:e} vs {b:e}: beyond {allowed:e} (κ(J) = {kappa:e})"
        );
    }
}

#[test]
fn emitted_forward_dynamics_solves_j_and_f() {
    let mut with = Vec::new();
    for g in MODELS {
        let ir = ir(g);
        let model = Model::from_file(root().join(g.model_file)).unwrap_or_else(|e| panic!("{e}"));
        let n = model.dof();
        let used = model.mechanism_parameters();
        let function = ir.forward_dynamics();
        let plan = function.map(Plan::new);
        let mut rng = verify::rng(0xfd);
        let (mut work, mut outs) = (Vec::new(), vec![Vec::new()]);
        for case_index in 0..CASES {
            let mut case = verify::random_case(&model, &mut rng);
            if g.mode == Mode::Fixed {
                case.parameters = model.default_values();
            }
            let xi: Vec<f64> = (0..n).map(|_| rng.random_range(-5.0..5.0)).collect();
            let params: Vec<f64> = used.iter().map(|&i| case.parameters[i]).collect();
            let mut emitted = (g.construct)(&params).unwrap();
            let mut interpreter = match g.mode {
                Mode::Fixed => IrDynamics::new(&ir),
                Mode::Parametric => IrDynamics::with_parameters(&ir, &params).unwrap(),
            };
            let mut qdd = vec![f64::NAN; n];
            let direct = emitted.forward_dynamics(&case.q, &case.qd, &case.base, &xi, &mut qdd);
            assert_eq!(
                direct, ir.forward_dynamics,
                "{}: whether it has the function",
                g.module
            );
            let (Some(f), Some(plan)) = (function, &plan) else {
                assert!(qdd.iter().all(|x| x.is_nan()), "{}: wrote q̈", g.module);
                let absent =
                    interpreter.forward_dynamics(&case.q, &case.qd, &case.base, &xi, &mut qdd);
                assert!(
                    !absent && qdd.iter().all(|x| x.is_nan()),
                    "{}: interpreter",
                    g.module
                );
                break;
            };
            let what = format!("{} case {case_index}", g.module);
            let (by_ldlt, kappa) = solved(&mut *emitted, &case, &xi);
            assert_close(&format!("{what}, emitted J, f"), &qdd, &by_ldlt, kappa);
            let mechanism = model.mechanism(&case.parameters).unwrap();
            let (by_newton_euler, kappa) = solved(&mut NewtonEuler::new(mechanism), &case, &xi);
            assert_close(
                &format!("{what}, Newton-Euler"),
                &qdd,
                &by_newton_euler,
                kappa,
            );
            // the public function is the plan's variant, bit for bit
            let base = case.base.to_array();
            let inputs: [&[f64]; 5] = [&case.q, &case.qd, &base, &params, &xi];
            work.resize(f.ops.len(), 0.0);
            plan.eval(f, &inputs, fma_enabled(), &mut work, &mut outs);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&qdd), bits(&outs[0]), "{what}: not the plan's bits");
            // the interpreter's is the IR's operations one by one: the portable plan's bits
            let mut by_interpreter = vec![f64::NAN; n];
            assert!(interpreter.forward_dynamics(
                &case.q,
                &case.qd,
                &case.base,
                &xi,
                &mut by_interpreter
            ));
            plan.eval(f, &inputs, false, &mut work, &mut outs);
            assert_eq!(
                bits(&by_interpreter),
                bits(&outs[0]),
                "{what}: the interpreter is not the portable plan"
            );
        }
        if ir.forward_dynamics {
            with.push(g.module);
        }
    }
    // the rule keeps it on the long chains and the gimbal (docs/ir.md)
    for module in [
        "chain_24",
        "chain_24_fixed",
        "chain_16",
        "gimbal",
        "gimbal_fixed",
    ] {
        assert!(
            with.contains(&module),
            "{module} has no forward_dynamics: {with:?}"
        );
    }
    for module in ["chain_4", "chain_8_fixed", "ur5"] {
        assert!(!with.contains(&module), "{module} has forward_dynamics");
    }
}
