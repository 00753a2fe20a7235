//! The compiled gimbal modules (`eomgen_generated::gimbal`, `gimbal_fixed`) against the IR
//! interpreter and against CasADi's own evaluations recorded in the IR (`reference`).
//!
//! The portable variant (`*_portable`) and the interpreter run the same operations in the same
//! order (the emitter only merges identical operations and fuses `sin`/`cos` into `sin_cos`,
//! which return the same values): they agree bit for bit. CasADi evaluated the same algorithm
//! with glibc's `sin` and `cos` (`eomgen_runtime::trig` is within an ulp of them): 1e-13
//! relative to each output's largest entry. The fused variant (`*_fma`, where the CPU has FMA) rounds
//! each multiply-add once: it must lie within the emitter's rounding-error bound of each entry
//! (`eomgen_codegen::rounding`); the AVX-512 variant (`*_avx512`, where the CPU has AVX-512F and
//! VL) runs the fused variant's operations and must give its bits; and the public functions
//! must run the variant `eomgen_runtime::fused::variant` chose, bit for bit. Every other module's
//! public `J + f` is held to the plan of the chosen variant, bit for bit, at random states.

use std::path::{Path, PathBuf};

use eomgen::runtime::fused::{cpu_has_avx512, cpu_has_fma, fma_enabled};
use eomgen::runtime::{BaseMotion, Dynamics, Emitted, Model};
use eomgen_codegen::interp::check_references;
use eomgen_codegen::plan::Plan;
use eomgen_codegen::rounding::{output_bounds, within_bound};
use eomgen_codegen::{IrDynamics, IrFile};
use eomgen_generated::{MODELS, gimbal, gimbal_fixed};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const TOLERANCE: f64 = 1e-13;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn load_ir(module: &str) -> IrFile {
    let path = root().join("generated/ir").join(format!("{module}.json"));
    IrFile::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Asserts `got` and `want` agree to [`TOLERANCE`] relative to `want`'s largest entry.
fn assert_close(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    assert_close_normwise(what, got, want, TOLERANCE);
}

/// Asserts `|got − want| ≤ tol · max_k |want_k|` entry by entry: for two different algorithms
/// of the same function, whose roundings differ and whose small entries come from cancellation.
fn assert_close_normwise(what: &str, got: &[f64], want: &[f64], tol: f64) {
    let scale = want.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    for (k, (&a, &b)) in got.iter().zip(want).enumerate() {
        assert!(
            (a - b).abs() <= tol * scale,
            "{what}: entry {k}: {a:e} vs {b:e} (scale {scale:e})"
        );
    }
}

fn dense_row_major(j: &[[f64; 4]; 4]) -> Vec<f64> {
    j.iter().flatten().copied().collect()
}

fn base_from(v: &[f64]) -> BaseMotion {
    BaseMotion::from_array(v.try_into().expect("15 base inputs"))
}

fn array4(v: &[f64]) -> [f64; 4] {
    v.try_into().expect("4 coordinates")
}

#[test]
fn interpreter_matches_casadi_references() {
    for module in ["gimbal", "gimbal_fixed"] {
        let check = check_references(&load_ir(module));
        assert!(check.worst_relative <= TOLERANCE, "{module}: {check:?}");
    }
}

#[test]
fn compiled_gimbal_matches_casadi_references() {
    let ir = load_ir("gimbal");
    for (r, reference) in ir.mass_matrix_and_bias().reference.iter().enumerate() {
        let [q, qd, base, params] = &reference.inputs[..] else {
            panic!("four inputs")
        };
        let p = gimbal::Params::from_values(params.as_slice().try_into().unwrap());
        let (mut j, mut f) = ([[0.0; 4]; 4], [0.0; 4]);
        gimbal::mass_matrix_and_bias_portable(
            &p,
            &array4(q),
            &array4(qd),
            &base_from(base),
            &mut j,
            &mut f,
        );
        assert_close(
            &format!("gimbal J, reference {r}"),
            &dense_row_major(&j),
            &reference.outputs[0],
        );
        assert_close(
            &format!("gimbal f, reference {r}"),
            &f,
            &reference.outputs[1],
        );
    }
    for (r, reference) in ir.energies().reference.iter().enumerate() {
        let [q, qd, base, params] = &reference.inputs[..] else {
            panic!("four inputs")
        };
        let p = gimbal::Params::from_values(params.as_slice().try_into().unwrap());
        let e = gimbal::energies_portable(&p, &array4(q), &array4(qd), &base_from(base));
        assert_close(
            &format!("gimbal K, U, reference {r}"),
            &[e.kinetic, e.potential],
            &[reference.outputs[0][0], reference.outputs[1][0]],
        );
    }
}

#[test]
fn compiled_gimbal_fixed_matches_casadi_references() {
    let ir = load_ir("gimbal_fixed");
    for (r, reference) in ir.mass_matrix_and_bias().reference.iter().enumerate() {
        let [q, qd, base, _] = &reference.inputs[..] else {
            panic!("four inputs")
        };
        let (mut j, mut f) = ([[0.0; 4]; 4], [0.0; 4]);
        gimbal_fixed::mass_matrix_and_bias_portable(
            &array4(q),
            &array4(qd),
            &base_from(base),
            &mut j,
            &mut f,
        );
        assert_close(
            &format!("gimbal_fixed J, reference {r}"),
            &dense_row_major(&j),
            &reference.outputs[0],
        );
        assert_close(
            &format!("gimbal_fixed f, reference {r}"),
            &f,
            &reference.outputs[1],
        );
    }
    for (r, reference) in ir.energies().reference.iter().enumerate() {
        let [q, qd, base, _] = &reference.inputs[..] else {
            panic!("four inputs")
        };
        let e = gimbal_fixed::energies_portable(&array4(q), &array4(qd), &base_from(base));
        assert_close(
            &format!("gimbal_fixed K, U, reference {r}"),
            &[e.kinetic, e.potential],
            &[reference.outputs[0][0], reference.outputs[1][0]],
        );
    }
}

/// A random state and base motion: angles in [−π, π], rates in [−5, 5] rad/s, base angular
/// accelerations and point-a velocity/acceleration in [−3, 3].
fn random_state(rng: &mut ChaCha8Rng) -> ([f64; 4], [f64; 4], BaseMotion) {
    let pi = std::f64::consts::PI;
    let q = std::array::from_fn(|_| rng.random_range(-pi..pi));
    let qd = std::array::from_fn(|_| rng.random_range(-5.0..5.0));
    let base: [f64; 15] = std::array::from_fn(|k| match k {
        0..3 => rng.random_range(-pi..pi),
        3..6 => rng.random_range(-5.0..5.0),
        _ => rng.random_range(-3.0..3.0),
    });
    (q, qd, BaseMotion::from_array(&base))
}

/// Runs `a` and `b` (two `Dynamics` of the same model) at one state and compares J, f, K, U.
fn compare(
    what: &str,
    a: &mut dyn Dynamics,
    b: &mut dyn Dynamics,
    q: &[f64; 4],
    qd: &[f64; 4],
    base: &BaseMotion,
) {
    let (mut ja, mut fa) = (DMatrix::zeros(4, 4), DVector::zeros(4));
    let (mut jb, mut fb) = (DMatrix::zeros(4, 4), DVector::zeros(4));
    a.mass_matrix_and_bias(q, qd, base, &mut ja, &mut fa);
    b.mass_matrix_and_bias(q, qd, base, &mut jb, &mut fb);
    assert_close(&format!("{what}: J"), ja.as_slice(), jb.as_slice());
    assert_close(&format!("{what}: f"), fa.as_slice(), fb.as_slice());
    let (ea, eb) = (a.energies(q, qd, base), b.energies(q, qd, base));
    assert_close(
        &format!("{what}: K, U"),
        &[ea.kinetic, ea.potential],
        &[eb.kinetic, eb.potential],
    );
}

/// J (row-major), f, K, U of one evaluation, concatenated.
type Outputs = Vec<f64>;

/// J, f, K, U of one compiled variant, concatenated (the module's arrays flattened).
fn outputs(j: [[f64; 4]; 4], f: [f64; 4], e: eomgen::runtime::Energies) -> Outputs {
    let mut out = dense_row_major(&j);
    out.extend(f);
    out.extend([e.kinetic, e.potential]);
    out
}

/// J, f, K, U from the emitter's plan of each function (`fused`: one rounding per multiply-add,
/// as the `_fma` variant computes), with the rounding-error bound of each entry.
fn planned(ir: &IrFile, inputs: &[&[f64]], fused: bool) -> (Outputs, Outputs) {
    let (mut values, mut bounds) = (Vec::new(), Vec::new());
    for f in [ir.mass_matrix_and_bias(), ir.energies()] {
        let plan = Plan::new(f);
        let (mut work, mut bound_work) = (vec![0.0; f.ops.len()], vec![0.0; f.ops.len()]);
        let (mut outs, mut outs_bound) = (vec![Vec::new(); 2], vec![Vec::new(); 2]);
        plan.eval(f, inputs, false, &mut work, &mut outs);
        output_bounds(&plan, f, inputs, &work, &mut bound_work, &mut outs_bound);
        plan.eval(f, inputs, fused, &mut work, &mut outs);
        values.extend(outs.concat());
        bounds.extend(outs_bound.concat());
    }
    (values, bounds)
}

/// The interpreter's J, f, K, U (the IR as written, two roundings per multiply-add).
fn interpreted(
    ir: &IrFile,
    params: &[f64],
    q: &[f64; 4],
    qd: &[f64; 4],
    base: &BaseMotion,
) -> Outputs {
    let mut d = IrDynamics::with_parameters(ir, params).unwrap();
    let (mut j, mut f) = (DMatrix::zeros(4, 4), DVector::zeros(4));
    d.mass_matrix_and_bias(q, qd, base, &mut j, &mut f);
    let e = d.energies(q, qd, base);
    let mut out: Vec<f64> = j.transpose().as_slice().to_vec();
    out.extend(f.iter());
    out.extend([e.kinetic, e.potential]);
    out
}

fn assert_same_bits(what: &str, got: &[f64], want: &[f64]) {
    for (k, (a, b)) in got.iter().zip(want).enumerate() {
        assert_eq!(
            a.to_bits(),
            b.to_bits(),
            "{what}: entry {k}: {a:e} vs {b:e}"
        );
    }
}

/// The compiled variants of one module at one state: portable = the interpreter bit for bit;
/// fused = the plan's fused evaluation bit for bit and within the rounding bound of the
/// interpreter; the public functions = the variant `fma_enabled` chose.
fn check_variants(what: &str, ir: &IrFile, params: &[f64], state: &State, variants: [Outputs; 4]) {
    let [public, portable, fma, avx512] = variants;
    let (q, qd, base) = (&state.0, &state.1, &BaseMotion::from_array(&state.2));
    let reference = interpreted(ir, params, q, qd, base);
    assert_same_bits(
        &format!("{what}: portable vs interpreter"),
        &portable,
        &reference,
    );
    let inputs: [&[f64]; 4] = [q, qd, &state.2, params];
    let (planned_fused, bounds) = planned(ir, &inputs, true);
    if cpu_has_fma() {
        assert_same_bits(
            &format!("{what}: fma vs the plan fused"),
            &fma,
            &planned_fused,
        );
        for (k, ((&a, &b), &e)) in fma.iter().zip(&reference).zip(&bounds).enumerate() {
            assert!(
                within_bound(a, b, e),
                "{what}: fma vs interpreter, entry {k}: {a:e} vs {b:e}, bound {e:e}"
            );
        }
    }
    if cpu_has_avx512() {
        assert_same_bits(&format!("{what}: avx512 vs fma"), &avx512, &fma);
    }
    let chosen = if fma_enabled() { &fma } else { &portable };
    assert_same_bits(
        &format!("{what}: public vs chosen variant"),
        &public,
        chosen,
    );
}

/// A random state as arrays: q, q̇ and the 15 base inputs (see [`random_state`]).
type State = ([f64; 4], [f64; 4], [f64; 15]);

fn random_arrays(rng: &mut ChaCha8Rng) -> State {
    let (q, qd, base) = random_state(rng);
    (q, qd, base.to_array())
}

/// Runs `eval(variant)` for the public (0), portable (1), fma (2) and avx512 (3) variants; the
/// fma variant only where the CPU has FMA and AVX2, the avx512 one only where it has AVX-512F
/// and VL too (else the portable or fma values stand in, unused).
fn four(mut eval: impl FnMut(usize) -> Outputs) -> [Outputs; 4] {
    let portable = eval(1);
    let fma = if cpu_has_fma() {
        eval(2)
    } else {
        portable.clone()
    };
    let avx512 = if cpu_has_avx512() {
        eval(3)
    } else {
        fma.clone()
    };
    [eval(0), portable, fma, avx512]
}

#[test]
fn compiled_variants_match_interpreter_and_plan_at_random_states_and_parameters() {
    let ir = load_ir("gimbal");
    let defaults = ir.parameter_values();
    let mut rng = ChaCha8Rng::seed_from_u64(20);
    for case in 0..200 {
        // Every parameter scaled by its own factor in [0.5, 1.5] (physical or not: both sides
        // evaluate the same formulas).
        let params: Vec<f64> = defaults
            .iter()
            .map(|d| d * rng.random_range(0.5..1.5))
            .collect();
        let p = gimbal::Params::from_values(params.as_slice().try_into().unwrap());
        let state = random_arrays(&mut rng);
        let (q, qd, base) = (&state.0, &state.1, &BaseMotion::from_array(&state.2));
        let variants = four(|variant| {
            let (mut j, mut f) = ([[0.0; 4]; 4], [0.0; 4]);
            let e = match variant {
                0 => {
                    gimbal::mass_matrix_and_bias(&p, q, qd, base, &mut j, &mut f);
                    gimbal::energies(&p, q, qd, base)
                }
                1 => {
                    gimbal::mass_matrix_and_bias_portable(&p, q, qd, base, &mut j, &mut f);
                    gimbal::energies_portable(&p, q, qd, base)
                }
                // SAFETY: `four` asks for the fma variant only where the CPU has FMA and AVX2.
                2 => unsafe {
                    gimbal::mass_matrix_and_bias_fma(&p, q, qd, base, &mut j, &mut f);
                    gimbal::energies_fma(&p, q, qd, base)
                },
                // SAFETY: and for the avx512 one only where it has AVX-512F and VL too (the
                // energies have no such variant).
                _ => unsafe {
                    gimbal::mass_matrix_and_bias_avx512(&p, q, qd, base, &mut j, &mut f);
                    gimbal::energies_fma(&p, q, qd, base)
                },
            };
            outputs(j, f, e)
        });
        check_variants(
            &format!("gimbal, case {case}"),
            &ir,
            &params,
            &state,
            variants,
        );
    }
    let ir = load_ir("gimbal_fixed");
    for case in 0..200 {
        let state = random_arrays(&mut rng);
        let (q, qd, base) = (&state.0, &state.1, &BaseMotion::from_array(&state.2));
        let variants = four(|variant| {
            let (mut j, mut f) = ([[0.0; 4]; 4], [0.0; 4]);
            let e = match variant {
                0 => {
                    gimbal_fixed::mass_matrix_and_bias(q, qd, base, &mut j, &mut f);
                    gimbal_fixed::energies(q, qd, base)
                }
                1 => {
                    gimbal_fixed::mass_matrix_and_bias_portable(q, qd, base, &mut j, &mut f);
                    gimbal_fixed::energies_portable(q, qd, base)
                }
                // SAFETY: as above.
                2 => unsafe {
                    gimbal_fixed::mass_matrix_and_bias_fma(q, qd, base, &mut j, &mut f);
                    gimbal_fixed::energies_fma(q, qd, base)
                },
                // SAFETY: as above.
                _ => unsafe {
                    gimbal_fixed::mass_matrix_and_bias_avx512(q, qd, base, &mut j, &mut f);
                    gimbal_fixed::energies_fma(q, qd, base)
                },
            };
            outputs(j, f, e)
        });
        check_variants(
            &format!("gimbal_fixed, case {case}"),
            &ir,
            &[],
            &state,
            variants,
        );
    }
}

/// The fixed module is CasADi's algorithm with the parameters folded in: a different rounding
/// of the same function as the parametric module at the defaults.
#[test]
fn fixed_equals_parametric_at_defaults() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let (mut fixed, mut parametric) = (
        Emitted::<_, 4>(gimbal_fixed::GimbalFixed),
        Emitted::<_, 4>(gimbal::Gimbal::default()),
    );
    for case in 0..200 {
        let (q, qd, base) = random_state(&mut rng);
        let (mut ja, mut fa) = (DMatrix::zeros(4, 4), DVector::zeros(4));
        let (mut jb, mut fb) = (DMatrix::zeros(4, 4), DVector::zeros(4));
        fixed.mass_matrix_and_bias(&q, &qd, &base, &mut ja, &mut fa);
        parametric.mass_matrix_and_bias(&q, &qd, &base, &mut jb, &mut fb);
        assert_close_normwise(
            &format!("case {case}: J"),
            ja.as_slice(),
            jb.as_slice(),
            1e-12,
        );
        assert_close_normwise(
            &format!("case {case}: f"),
            fa.as_slice(),
            fb.as_slice(),
            1e-12,
        );
        let (ea, eb) = (
            fixed.energies(&q, &qd, &base),
            parametric.energies(&q, &qd, &base),
        );
        assert_close_normwise(
            &format!("case {case}: K"),
            &[ea.kinetic],
            &[eb.kinetic],
            1e-12,
        );
        assert_close_normwise(
            &format!("case {case}: U"),
            &[ea.potential],
            &[eb.potential],
            1e-12,
        );
    }
}

/// `J` is symmetric positive definite (a mass matrix); on a base at rest the kinetic energy is
/// `K = ½ q̇ᵀ J q̇`: with the base still, every body velocity is linear in `q̇`, so `K` is a
/// quadratic form in `q̇` whose Hessian is `J` by definition (2.54).
#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let models: [(&str, &mut dyn Dynamics); 2] = [
        ("gimbal", &mut Emitted::<_, 4>(gimbal::Gimbal::default())),
        (
            "gimbal_fixed",
            &mut Emitted::<_, 4>(gimbal_fixed::GimbalFixed),
        ),
    ];
    for (name, d) in models {
        for case in 0..200 {
            let (q, qd, base) = random_state(&mut rng);
            let (mut j, mut f) = (DMatrix::zeros(4, 4), DVector::zeros(4));
            d.mass_matrix_and_bias(&q, &qd, &base, &mut j, &mut f);
            assert_eq!(j, j.transpose(), "{name}, case {case}: J not symmetric");
            assert!(
                j.clone().cholesky().is_some(),
                "{name}, case {case}: J not positive definite: {j}"
            );
            d.mass_matrix_and_bias(&q, &qd, &BaseMotion::FIXED, &mut j, &mut f);
            let qd_v = DVector::from_column_slice(&qd);
            let half_qd_j_qd = 0.5 * qd_v.dot(&(&j * &qd_v));
            let k = d.energies(&q, &qd, &BaseMotion::FIXED).kinetic;
            assert!(
                (k - half_qd_j_qd).abs() <= 1e-12 * k.abs(),
                "{name}, case {case}: K {k} vs ½q̇ᵀJq̇ {half_qd_j_qd}"
            );
        }
    }
}

#[test]
fn registry_finds_the_gimbal_by_model_hash() {
    let model = Model::from_file(root().join("models/gimbal.toml")).unwrap();
    let parametric = eomgen_generated::find(&model.sha256, eomgen_generated::Mode::Parametric)
        .expect("generated/ is stale: run `cargo run --release -- generate`");
    assert_eq!(parametric.module, "gimbal");
    assert_eq!(
        parametric.coordinates,
        ["alpha", "alpha_m", "beta", "beta_m"]
    );
    // The parametric inputs are the mechanism's parameters, in file order.
    let names: Vec<&str> = model
        .mechanism_parameters()
        .iter()
        .map(|&i| model.parameters[i].name.as_str())
        .collect();
    assert_eq!(parametric.parameter_names, names.as_slice());
    assert!((parametric.construct)(&[1.0; 3]).is_err());
    let mut from_registry = (parametric.construct)(parametric.parameter_defaults).unwrap();
    let fixed = eomgen_generated::find(&model.sha256, eomgen_generated::Mode::Fixed).unwrap();
    let mut fixed_from_registry = (fixed.construct)(&[]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let (q, qd, base) = random_state(&mut rng);
    compare(
        "registry parametric",
        &mut from_registry,
        &mut Emitted::<_, 4>(gimbal::Gimbal::default()),
        &q,
        &qd,
        &base,
    );
    compare(
        "registry fixed",
        &mut fixed_from_registry,
        &mut Emitted::<_, 4>(gimbal_fixed::GimbalFixed),
        &q,
        &qd,
        &base,
    );
    assert!(Path::new(&root().join(parametric.model_file)).is_file());
}

/// Every module's public `J + f` (through `Dynamics`, at its defaults) is the emitter's plan of
/// the variant the process chose, bit for bit: portable, fused, or (where the module has one and
/// the CPU has AVX-512) the AVX-512 variant, which must give the fused bits.
#[test]
fn every_module_runs_the_plan_of_the_chosen_variant() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for g in MODELS {
        let ir = load_ir(g.module);
        let f = ir.mass_matrix_and_bias();
        let plan = Plan::new(f);
        let params = g.parameter_defaults;
        let mut dynamics = (g.construct)(params).expect("defaults");
        let n = dynamics.dof();
        let (mut j, mut bias) = (DMatrix::zeros(n, n), DVector::zeros(n));
        let (mut work, mut outs) = (vec![0.0; f.ops.len()], vec![Vec::new(); 2]);
        for case in 0..20 {
            let pi = std::f64::consts::PI;
            let q: Vec<f64> = (0..n).map(|_| rng.random_range(-pi..pi)).collect();
            let qd: Vec<f64> = (0..n).map(|_| rng.random_range(-5.0..5.0)).collect();
            let base: [f64; 15] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            dynamics.mass_matrix_and_bias(&q, &qd, &base_from(&base), &mut j, &mut bias);
            let inputs: [&[f64]; 4] = [&q, &qd, &base, params];
            plan.eval(f, &inputs, fma_enabled(), &mut work, &mut outs);
            let what = format!("{} case {case}", g.module);
            // the plan's J is row-major; nalgebra iterates column by column, and the columns of
            // the transpose are J's rows
            let got: Vec<f64> = j.transpose().iter().chain(bias.iter()).copied().collect();
            let want = outs.concat();
            assert_eq!(got.len(), want.len(), "{what}: lengths");
            assert_same_bits(&what, &got, &want);
        }
    }
}
