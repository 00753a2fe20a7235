//! The compiled gimbal modules (`eomgen_generated::gimbal`, `gimbal_fixed`) against the IR
//! interpreter and against CasADi's own evaluations recorded in the IR (`reference`).
//!
//! The compiled code and the interpreter run the same operations in the same order (the
//! emitter only merges identical operations and fuses `sin`/`cos` into `sin_cos`, which return
//! the same values), so they agree to rounding at most; CasADi evaluated the same algorithm.
//! Tolerance everywhere: 1e-13 relative, entry by entry.

use std::path::{Path, PathBuf};

use eomgen::runtime::{BaseMotion, Dynamics, Model};
use eomgen_codegen::interp::{check_references, relative_difference};
use eomgen_codegen::{IrDynamics, IrFile};
use eomgen_generated::{gimbal, gimbal_fixed};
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

/// Asserts `got` and `want` agree entry by entry to [`TOLERANCE`] relative.
fn assert_close(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (k, (&a, &b)) in got.iter().zip(want).enumerate() {
        let d = relative_difference(a, b);
        assert!(
            d <= TOLERANCE,
            "{what}: entry {k}: {a:e} vs {b:e} (relative {d:e})"
        );
    }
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
        gimbal::mass_matrix_and_bias(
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
        let e = gimbal::energies(&p, &array4(q), &array4(qd), &base_from(base));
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
        gimbal_fixed::mass_matrix_and_bias(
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
        let e = gimbal_fixed::energies(&array4(q), &array4(qd), &base_from(base));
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

#[test]
fn compiled_matches_interpreter_at_random_states_and_parameters() {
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
        let mut interpreted = IrDynamics::with_parameters(&ir, &params).unwrap();
        let mut compiled = gimbal::Gimbal {
            params: gimbal::Params::from_values(params.as_slice().try_into().unwrap()),
        };
        let (q, qd, base) = random_state(&mut rng);
        compare(
            &format!("gimbal, case {case}"),
            &mut compiled,
            &mut interpreted,
            &q,
            &qd,
            &base,
        );
    }
    let ir = load_ir("gimbal_fixed");
    let mut interpreted = IrDynamics::new(&ir);
    for case in 0..200 {
        let (q, qd, base) = random_state(&mut rng);
        compare(
            &format!("gimbal_fixed, case {case}"),
            &mut gimbal_fixed::GimbalFixed,
            &mut interpreted,
            &q,
            &qd,
            &base,
        );
    }
}

/// The fixed module is CasADi's algorithm with the parameters folded in: a different rounding
/// of the same function as the parametric module at the defaults.
#[test]
fn fixed_equals_parametric_at_defaults() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let (mut fixed, mut parametric) = (gimbal_fixed::GimbalFixed, gimbal::Gimbal::default());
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
        ("gimbal", &mut gimbal::Gimbal::default()),
        ("gimbal_fixed", &mut gimbal_fixed::GimbalFixed),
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
        &mut gimbal::Gimbal::default(),
        &q,
        &qd,
        &base,
    );
    compare(
        "registry fixed",
        &mut fixed_from_registry,
        &mut gimbal_fixed::GimbalFixed,
        &q,
        &qd,
        &base,
    );
    assert!(Path::new(&root().join(parametric.model_file)).is_file());
}
