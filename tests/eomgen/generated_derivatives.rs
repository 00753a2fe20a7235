//! The emitted `derivatives` of the gimbal modules (the models whose file says
//! `derivatives = true`): `∂f/∂q`, `∂f/∂q̇`, `∂(J a)/∂q`, `∂f/∂base`.
//!
//! - against CasADi's own evaluations recorded in the IR (1e-13 of each output's largest entry);
//! - the portable variant against the IR interpreter bit for bit, the fused variant against the
//!   emitter's fused plan bit for bit and within each entry's rounding bound of the interpreter,
//!   the public function the variant `fma_enabled` chose, at random states and parameters;
//! - against the complex step through the runtime's Newton-Euler
//!   (`runtime/src/newton_euler_derivatives.rs`) at random states and parameters: two
//!   independent routes (CasADi's `jacobian` of the deriver's expressions; Newton-Euler's
//!   recursion on complex numbers);
//! - `Dynamics::derivatives` is `false` where a backend has none.

use std::path::PathBuf;

use eomgen::runtime::fused::{cpu_has_fma, fma_enabled};
use eomgen::runtime::newton_euler_derivatives::NewtonEulerDerivatives;
use eomgen::runtime::verify;
use eomgen::runtime::{BaseMotion, Dynamics, MechanismDerivatives, Model, NewtonEuler};
use eomgen_codegen::plan::Plan;
use eomgen_codegen::rounding::{output_bounds, within_bound};
use eomgen_codegen::{IrDynamics, IrFile};
use eomgen_generated::{Mode, gimbal, gimbal_fixed};
use nalgebra::DMatrix;
use rand::RngExt;

const DOF: usize = 4;
/// Four outputs, row-major, concatenated: `∂f/∂q`, `∂f/∂q̇`, `∂(J a)/∂q` (16 each), `∂f/∂base`
/// (60).
type Outputs = Vec<f64>;
type Square = [[f64; DOF]; DOF];
/// `q`, `q̇`, the base motion and the vector `a` of one evaluation.
type Point = ([f64; DOF], [f64; DOF], BaseMotion, [f64; DOF]);
type BaseColumns = [[f64; 15]; DOF];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn load_ir(module: &str) -> IrFile {
    let path = root().join("generated/ir").join(format!("{module}.json"));
    IrFile::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn gimbal_model() -> Model {
    Model::from_file(root().join("models/gimbal.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn concat(df_dq: &Square, df_dqd: &Square, dja_dq: &Square, df_dbase: &BaseColumns) -> Outputs {
    let mut out: Outputs = df_dq.iter().flatten().copied().collect();
    out.extend(df_dqd.iter().flatten());
    out.extend(dja_dq.iter().flatten());
    out.extend(df_dbase.iter().flatten());
    out
}

/// Row-major entries of the four matrices of `d`, concatenated as [`concat`].
fn flatten(d: &MechanismDerivatives) -> Outputs {
    [&d.df_dq, &d.df_dqd, &d.dja_dq, &d.df_dbase]
        .iter()
        .flat_map(|m| m.transpose().as_slice().to_vec())
        .collect()
}

/// Asserts `|got − want| ≤ tol · max_k |want_k|` entry by entry, per output.
fn assert_close_normwise(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    let mut start = 0;
    for (name, len) in [
        ("df_dq", 16),
        ("df_dqd", 16),
        ("dJa_dq", 16),
        ("df_dbase", 60),
    ] {
        let (g, w) = (&got[start..start + len], &want[start..start + len]);
        let scale = w.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        for (k, (&a, &b)) in g.iter().zip(w).enumerate() {
            assert!(
                (a - b).abs() <= tol * scale,
                "{what}: {name}[{k}]: {a:e} vs {b:e} (scale {scale:e})"
            );
        }
        start += len;
    }
}

fn assert_same_bits(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (k, (a, b)) in got.iter().zip(want).enumerate() {
        assert_eq!(
            a.to_bits(),
            b.to_bits(),
            "{what}: entry {k}: {a:e} vs {b:e}"
        );
    }
}

/// A random state, base motion and vector `a` (accelerations in [−5, 5]).
fn random_point(
    rng: &mut rand_chacha::ChaCha8Rng,
) -> ([f64; DOF], [f64; DOF], BaseMotion, [f64; DOF]) {
    let (q, qd) = verify::random_state(DOF, rng);
    let base = verify::random_base_motion(rng);
    let a = std::array::from_fn(|_| rng.random_range(-5.0..5.0));
    (q.try_into().unwrap(), qd.try_into().unwrap(), base, a)
}

/// The emitted parametric `derivatives`: public (0), portable (1), fma (2).
fn gimbal_variant(variant: usize, p: &gimbal::Params, point: &Point) -> Outputs {
    let (q, qd, base, a) = point;
    let (mut dq, mut dqd, mut dja) = ([[0.0; DOF]; DOF], [[0.0; DOF]; DOF], [[0.0; DOF]; DOF]);
    let mut db = [[0.0; 15]; DOF];
    match variant {
        0 => gimbal::derivatives(p, q, qd, base, a, &mut dq, &mut dqd, &mut dja, &mut db),
        1 => gimbal::derivatives_portable(p, q, qd, base, a, &mut dq, &mut dqd, &mut dja, &mut db),
        // SAFETY: called only where the CPU has FMA and AVX2.
        _ => unsafe {
            gimbal::derivatives_fma(p, q, qd, base, a, &mut dq, &mut dqd, &mut dja, &mut db)
        },
    }
    concat(&dq, &dqd, &dja, &db)
}

/// The emitted fixed `derivatives`: public (0), portable (1), fma (2).
fn gimbal_fixed_variant(variant: usize, point: &Point) -> Outputs {
    let (q, qd, base, a) = point;
    let (mut dq, mut dqd, mut dja) = ([[0.0; DOF]; DOF], [[0.0; DOF]; DOF], [[0.0; DOF]; DOF]);
    let mut db = [[0.0; 15]; DOF];
    match variant {
        0 => gimbal_fixed::derivatives(q, qd, base, a, &mut dq, &mut dqd, &mut dja, &mut db),
        1 => {
            gimbal_fixed::derivatives_portable(q, qd, base, a, &mut dq, &mut dqd, &mut dja, &mut db)
        }
        // SAFETY: called only where the CPU has FMA and AVX2.
        _ => unsafe {
            gimbal_fixed::derivatives_fma(q, qd, base, a, &mut dq, &mut dqd, &mut dja, &mut db)
        },
    }
    concat(&dq, &dqd, &dja, &db)
}

#[test]
fn compiled_derivatives_match_casadi_references() {
    for module in ["gimbal", "gimbal_fixed"] {
        let ir = load_ir(module);
        assert!(ir.derivatives, "{module}: the model asks for derivatives");
        let f = ir.derivatives().expect("the derivatives function");
        for (r, reference) in f.reference.iter().enumerate() {
            let [q, qd, base, params, a] = &reference.inputs[..] else {
                panic!("five inputs")
            };
            let point = (
                q.as_slice().try_into().unwrap(),
                qd.as_slice().try_into().unwrap(),
                BaseMotion::from_array(base.as_slice().try_into().unwrap()),
                a.as_slice().try_into().unwrap(),
            );
            let got = if module == "gimbal" {
                let p = gimbal::Params::from_values(params.as_slice().try_into().unwrap());
                gimbal_variant(1, &p, &point)
            } else {
                gimbal_fixed_variant(1, &point)
            };
            assert_close_normwise(
                &format!("{module}, reference {r}"),
                &got,
                &reference.outputs.concat(),
                1e-13,
            );
        }
    }
}

/// The plan's evaluation of `derivatives` (`fused`: one rounding per multiply-add) and each
/// entry's rounding-error bound.
fn planned(ir: &IrFile, inputs: &[&[f64]], fused: bool) -> (Outputs, Outputs) {
    let f = ir.derivatives().unwrap();
    let plan = Plan::new(f);
    let (mut work, mut bound_work) = (vec![0.0; f.ops.len()], vec![0.0; f.ops.len()]);
    let (mut outs, mut bounds) = (vec![Vec::new(); 4], vec![Vec::new(); 4]);
    plan.eval(f, inputs, false, &mut work, &mut outs);
    output_bounds(&plan, f, inputs, &work, &mut bound_work, &mut bounds);
    plan.eval(f, inputs, fused, &mut work, &mut outs);
    (outs.concat(), bounds.concat())
}

/// The variants of one module at one point against the interpreter and the plan.
fn check_variants(
    what: &str,
    ir: &IrFile,
    params: &[f64],
    point: &Point,
    mut variant: impl FnMut(usize) -> Outputs,
) {
    let (q, qd, base, a) = point;
    let mut interpreter = IrDynamics::with_parameters(ir, params).unwrap();
    let mut d = MechanismDerivatives::zeros(DOF);
    assert!(interpreter.derivatives(q, qd, base, a, &mut d));
    let reference = flatten(&d);
    let portable = variant(1);
    assert_same_bits(
        &format!("{what}: portable vs interpreter"),
        &portable,
        &reference,
    );
    let b = base.to_array();
    let inputs: [&[f64]; 5] = [q, qd, &b, params, a];
    let public = variant(0);
    if cpu_has_fma() {
        let fma = variant(2);
        let (planned_fused, bounds) = planned(ir, &inputs, true);
        assert_same_bits(
            &format!("{what}: fma vs the plan fused"),
            &fma,
            &planned_fused,
        );
        for (k, ((&x, &y), &e)) in fma.iter().zip(&reference).zip(&bounds).enumerate() {
            assert!(
                within_bound(x, y, e),
                "{what}: fma vs interpreter, entry {k}: {x:e} vs {y:e}, bound {e:e}"
            );
        }
        if fma_enabled() {
            assert_same_bits(&format!("{what}: public vs fma"), &public, &fma);
            return;
        }
    }
    assert_same_bits(&format!("{what}: public vs portable"), &public, &portable);
}

#[test]
fn compiled_variants_match_interpreter_and_plan_at_random_states_and_parameters() {
    let ir = load_ir("gimbal");
    let defaults = ir.parameter_values();
    let mut rng = verify::rng(40);
    for case in 0..100 {
        let params: Vec<f64> = defaults
            .iter()
            .map(|d| d * rng.random_range(0.5..1.5))
            .collect();
        let p = gimbal::Params::from_values(params.as_slice().try_into().unwrap());
        let point = random_point(&mut rng);
        check_variants(&format!("gimbal, case {case}"), &ir, &params, &point, |v| {
            gimbal_variant(v, &p, &point)
        });
    }
    let ir = load_ir("gimbal_fixed");
    for case in 0..100 {
        let point = random_point(&mut rng);
        check_variants(
            &format!("gimbal_fixed, case {case}"),
            &ir,
            &[],
            &point,
            |v| gimbal_fixed_variant(v, &point),
        );
    }
}

/// The complex-step derivatives of Newton-Euler, as [`flatten`] orders them.
fn complex_step(ne: &mut NewtonEulerDerivatives, point: &Point) -> Outputs {
    let (q, qd, base, a) = point;
    let bias = ne.bias_jacobian(q, qd, base);
    let d = MechanismDerivatives {
        df_dq: bias.q,
        df_dqd: bias.qd,
        dja_dq: ne.mass_matrix_product_jacobian(q, a),
        df_dbase: bias.base,
    };
    flatten(&d)
}

#[test]
fn generated_derivatives_equal_the_complex_step_through_newton_euler() {
    let model = gimbal_model();
    let used = model.mechanism_parameters();
    let mut rng = verify::rng(41);
    let mut worst: f64 = 0.0;
    for (mode, cases) in [(Mode::Parametric, 300), (Mode::Fixed, 100)] {
        let generated = eomgen_generated::find(&model.sha256, mode).expect("generated gimbal");
        for case in 0..cases {
            let values = match mode {
                Mode::Parametric => verify::random_parameters(&model, &mut rng),
                Mode::Fixed => model.default_values(),
            };
            let params: Vec<f64> = used.iter().map(|&i| values[i]).collect();
            let mut dynamics = (generated.construct)(&params).unwrap();
            let mut ne = NewtonEulerDerivatives::new(model.mechanism(&values).unwrap());
            let point = random_point(&mut rng);
            let (q, qd, base, a) = &point;
            let mut d = MechanismDerivatives::zeros(DOF);
            assert!(dynamics.derivatives(q, qd, base, a, &mut d), "{mode:?}");
            let got = flatten(&d);
            let want = complex_step(&mut ne, &point);
            assert_close_normwise(&format!("{mode:?}, case {case}"), &got, &want, 1e-11);
            let scale = want.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            let diff = got
                .iter()
                .zip(&want)
                .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
            worst = worst.max(diff / scale);
        }
    }
    eprintln!("generated derivatives vs complex-step Newton-Euler: worst {worst:.2e}");
}

#[test]
fn backends_without_derivatives_say_so() {
    let model = gimbal_model();
    let mut ne = NewtonEuler::new(model.mechanism(&model.default_values()).unwrap());
    let mut d = MechanismDerivatives::zeros(DOF);
    let base = BaseMotion::FIXED;
    assert!(!ne.derivatives(&[0.0; DOF], &[0.0; DOF], &base, &[0.0; DOF], &mut d));
    assert_eq!(d, MechanismDerivatives::zeros(DOF), "nothing written");
    // a model whose file does not ask: its generated code and its IR have none
    let chain = Model::from_file(root().join("models/chain_4.toml")).unwrap();
    assert!(!chain.derivatives && model.derivatives);
    let n = chain.dof();
    let generated = eomgen_generated::find(&chain.sha256, Mode::Fixed).unwrap();
    let mut dynamics = (generated.construct)(&[]).unwrap();
    let mut d = MechanismDerivatives::zeros(n);
    let zeros = vec![0.0; n];
    assert!(!dynamics.derivatives(&zeros, &zeros, &base, &zeros, &mut d));
    let ir = load_ir("chain_4_fixed");
    assert!(!ir.derivatives && ir.derivatives().is_none());
    let mut interpreter = IrDynamics::new(&ir);
    assert!(!interpreter.derivatives(&zeros, &zeros, &base, &zeros, &mut d));
    assert_eq!(d.df_dq, DMatrix::zeros(n, n));
}
