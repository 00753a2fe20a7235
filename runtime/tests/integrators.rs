//! Integrators (issue 5): the RK10 constants against their 85-digit source, observed orders of
//! convergence, energy drift on a conservative mechanism, adaptive error control and dense
//! output, the two switching policies, and the errors that stop an integration.

use eomgen_runtime::integrate::problems::{
    DoublePendulum, HarmonicOscillator, Kepler, ProblemA, Relay, ThresholdSwitch, UnforcedMechanism,
};
use eomgen_runtime::integrate::{
    rk10_tableau, AdaptiveOptions, DormandPrince, Failure, Integrator, Method, Stats,
    SwitchingPolicy, Unswitched,
};
use eomgen_runtime::{BaseMotion, Dynamics, OdeSystem, RhsError};
use nalgebra::{DMatrix, DVector};

const TABLEAU: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/rk10_tableau.toml");

/// Integrates a plain ODE from `x0` over `[0, t_end]` in `n` fixed steps (or adaptively with
/// first step `t_end / n`).
fn run<S: OdeSystem>(method: Method, system: S, x0: &[f64], t_end: f64, n: u32) -> (Vec<f64>, Stats) {
    let mut sys = Unswitched(system);
    let mut integ = Integrator::new(method, x0.len(), 0).unwrap();
    let mut x = x0.to_vec();
    let mut stats = Stats::default();
    integ
        .integrate(&mut sys, SwitchingPolicy::Thesis, 0.0, t_end, t_end / n as f64, &mut x, &mut stats, |_, _| {})
        .unwrap();
    (x, stats)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// Observed order `log2(e(N) / e(2N))`.
fn order(e_coarse: f64, e_fine: f64) -> f64 {
    (e_coarse / e_fine).log2()
}

// ---------------------------------------------------------------------------------------------
// RK10 constants

fn strings(v: &toml::Value) -> Vec<String> {
    v.as_array().unwrap().iter().map(|s| s.as_str().unwrap().to_owned()).collect()
}

/// Every generated constant is bit-identical to its 85-digit decimal string rounded to f64
/// (`str::parse::<f64>` rounds correctly), and the shapes match the file.
#[test]
fn rk10_constants_equal_the_toml_strings_rounded_to_f64() {
    let text = std::fs::read_to_string(TABLEAU).unwrap();
    let table: toml::Table = text.parse().unwrap();
    assert_eq!(table["stages"].as_integer(), Some(17));
    assert_eq!(table["order"].as_integer(), Some(10));
    let check = |what: &str, s: &str, value: f64| {
        let parsed: f64 = s.parse().unwrap();
        assert_eq!(parsed.to_bits(), value.to_bits(), "{what}: {value:e} != {s} rounded ({parsed:e})");
    };
    let c = strings(&table["c"]);
    let b = strings(&table["b"]);
    assert_eq!((c.len(), b.len()), (rk10_tableau::C.len(), rk10_tableau::B.len()));
    for i in 0..17 {
        check(&format!("c[{i}]"), &c[i], rk10_tableau::C[i]);
        check(&format!("b[{i}]"), &b[i], rk10_tableau::B[i]);
    }
    let rows = table["a"].as_array().unwrap();
    assert_eq!(rows.len(), 17);
    let mut count = 0;
    for (i, row) in rows.iter().enumerate() {
        let row = strings(row);
        assert_eq!(row.len(), i, "a[{i}]");
        for (j, s) in row.iter().enumerate() {
            check(&format!("a[{i}][{j}]"), s, rk10_tableau::A[i * (i.max(1) - 1) / 2 + j]);
            count += 1;
        }
    }
    assert_eq!(count, rk10_tableau::A.len());
}

/// The generated file is what the script writes today (needs `EOMGEN_PYTHON`, a Python ≥ 3.11).
#[test]
fn rk10_generated_file_is_fresh() {
    let Ok(python) = std::env::var("EOMGEN_PYTHON") else {
        eprintln!("EOMGEN_PYTHON not set: freshness of rk10_tableau.rs not checked");
        return;
    };
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let status = std::process::Command::new(python)
        .arg(format!("{root}/scripts/rk10_constants.py"))
        .arg("--check")
        .status()
        .unwrap();
    assert!(status.success(), "stale: regenerate with python3 scripts/rk10_constants.py");
}

// ---------------------------------------------------------------------------------------------
// Observed orders

/// Global error at `t = 2` of the oscillator `q̈ = −q` from `(1, 0)`, exact `(cos 2, −sin 2)`.
fn oscillator_error(method: Method, n: u32) -> f64 {
    let sys = HarmonicOscillator { omega: 1.0 };
    let (x, _) = run(method, sys, &[1.0, 0.0], 2.0, n);
    max_abs_diff(&x, &sys.exact([1.0, 0.0], 2.0))
}

#[test]
fn low_order_methods_converge_at_their_order_on_the_oscillator() {
    // (method, N, expected order): errors far above roundoff at these N.
    for (method, n, p) in [
        (Method::Euler, 400, 1.0),
        (Method::ConstantAcceleration, 400, 1.0),
        (Method::Heun, 200, 2.0),
        (Method::Rk4, 50, 4.0),
    ] {
        let (e1, e2) = (oscillator_error(method.clone(), n), oscillator_error(method.clone(), 2 * n));
        let observed = order(e1, e2);
        eprintln!("{}: e({n}) = {e1:.3e}, e({}) = {e2:.3e}, order {observed:.3}", method.name(), 2 * n);
        assert!((observed - p).abs() < 0.1, "{}: observed order {observed}, expected {p}", method.name());
    }
}

/// The constant-acceleration step is exact when `q̈` is constant (free fall), which explicit
/// Euler is not: `q(t) = q0 + v0 t − g t²/2`.
#[test]
fn constant_acceleration_is_exact_in_free_fall() {
    struct FreeFall;
    impl OdeSystem for FreeFall {
        fn dimension(&self) -> usize {
            2
        }
        fn second_order_dimension(&self) -> usize {
            1
        }
        fn derivative(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
            dx[0] = x[1];
            dx[1] = -9.81;
            Ok(())
        }
    }
    let exact = [2.0 + 3.0 * 1.5 - 0.5 * 9.81 * 1.5 * 1.5, 3.0 - 9.81 * 1.5];
    let (x, _) = run(Method::ConstantAcceleration, FreeFall, &[2.0, 3.0], 1.5, 3);
    assert!(max_abs_diff(&x, &exact) < 1e-14, "{x:?} vs {exact:?}");
    let (x, _) = run(Method::Euler, FreeFall, &[2.0, 3.0], 1.5, 3);
    assert!(max_abs_diff(&x, &exact) > 1.0, "Euler should miss the parabola: {x:?}");
}

/// RK10 on Problem A (`/work/shared/data/README.md`): errors match the README's mpmath table
/// (N = 8: 4.7e-11, N = 16: 3.7e-14) within 10 %, observed order ≈ 10.3 between them.
#[test]
fn rk10_converges_at_order_10_on_problem_a() {
    let err = |n| (run(Method::Rk10, ProblemA, &[1.0], 2.0, n).0[0] - ProblemA::Y_AT_2).abs();
    let (e8, e16, e32) = (err(8), err(16), err(32));
    eprintln!("rk10 problem A: e(8) = {e8:.3e}, e(16) = {e16:.3e}, e(32) = {e32:.3e}");
    assert!((e8 / 4.7e-11 - 1.0).abs() < 0.1, "e(8) = {e8:e}");
    assert!((e16 / 3.7e-14 - 1.0).abs() < 0.1, "e(16) = {e16:e}");
    let p = order(e8, e16);
    assert!((9.5..11.0).contains(&p), "observed order {p}");
    // At N = 32 the truncation error (2.5e-17) is below f64 roundoff.
    assert!(e32 < 5e-16, "e(32) = {e32:e}");
}

/// RK10 on Kepler, e = 0.5, one period (exact: back to the start). README: N = 64: 4.5e-9,
/// N = 128: 5.1e-12, order 9.8.
#[test]
fn rk10_converges_at_order_10_on_kepler() {
    let x0 = Kepler::initial_state(0.5);
    let err = |n| max_abs_diff(&run(Method::Rk10, Kepler, &x0, 2.0 * std::f64::consts::PI, n).0, &x0);
    let (e64, e128) = (err(64), err(128));
    let p = order(e64, e128);
    eprintln!("rk10 kepler: e(64) = {e64:.3e}, e(128) = {e128:.3e}, order {p:.3}");
    assert!((e64 / 4.5e-9 - 1.0).abs() < 0.2 && (e128 / 5.1e-12 - 1.0).abs() < 0.2, "{e64:e} {e128:e}");
    assert!((9.0..11.0).contains(&p), "observed order {p}");
}

/// RK4 and Heun on Problem A too (a nonlinear, non-autonomous problem).
#[test]
fn rk4_and_heun_converge_on_problem_a() {
    for (method, n, p) in [(Method::Heun, 100, 2.0), (Method::Rk4, 20, 4.0)] {
        let err = |n| (run(method.clone(), ProblemA, &[1.0], 2.0, n).0[0] - ProblemA::Y_AT_2).abs();
        let observed = order(err(n), err(2 * n));
        assert!((observed - p).abs() < 0.15, "{}: order {observed}", method.name());
    }
}

/// Work counts: `s` evaluations per fixed step.
#[test]
fn fixed_step_methods_count_steps_and_evaluations() {
    for (method, s) in
        [(Method::Euler, 1), (Method::ConstantAcceleration, 1), (Method::Heun, 2), (Method::Rk4, 4), (Method::Rk10, 17)]
    {
        let (_, stats) = run(method.clone(), ProblemA, &[1.0], 2.0, 40);
        assert_eq!(stats.steps, 40, "{}", method.name());
        assert_eq!(stats.rhs_evaluations, 40 * s, "{}", method.name());
    }
}

// ---------------------------------------------------------------------------------------------
// Energy drift on a conservative mechanism

const PENDULUM: DoublePendulum = DoublePendulum { masses: [1.0, 0.7], lengths: [0.8, 0.5], gravity: 9.81 };

/// The closed-form double pendulum is right: `J` symmetric positive definite, and along
/// `q̈ = J⁻¹ f` the energy is conserved, `dE/dt = ∂E/∂q · q̇ + ∂E/∂q̇ · q̈ = 0` (checked by
/// central differences at a few states).
#[test]
fn double_pendulum_conserves_energy_along_its_equations() {
    let mut d = PENDULUM;
    let mut mech = UnforcedMechanism::new(PENDULUM, BaseMotion::FIXED);
    let (mut j, mut f) = (DMatrix::zeros(2, 2), DVector::zeros(2));
    for x in [[0.3, -1.1, 0.7, 2.0], [2.0, 0.5, -1.5, 0.4], [-0.9, 2.8, 3.0, -2.5]] {
        d.mass_matrix_and_bias(&x[..2], &x[2..], &BaseMotion::FIXED, &mut j, &mut f);
        assert_eq!(j[(0, 1)], j[(1, 0)]);
        assert!(j[(0, 0)] > 0.0 && j.determinant() > 0.0);
        let mut dx = [0.0; 4];
        mech.derivative(0.0, &x, &mut dx).unwrap();
        // Directional derivative of E along dx.
        let eps = 1e-6;
        let shifted = |s: f64| -> [f64; 4] { std::array::from_fn(|i| x[i] + s * dx[i]) };
        let de = (mech.energy(&shifted(eps)) - mech.energy(&shifted(-eps))) / (2.0 * eps);
        let scale = mech.energy(&x).abs().max(1.0);
        assert!(de.abs() < 1e-7 * scale, "dE/dt = {de} at {x:?}");
    }
}

/// Largest `|E(t) − E(0)|` over `[0, 10]` s with step `h`, from a large swing.
fn energy_drift(method: Method, h: f64) -> f64 {
    let mut sys = Unswitched(UnforcedMechanism::new(PENDULUM, BaseMotion::FIXED));
    let mut x = vec![1.2, -0.6, 0.0, 1.5];
    let e0 = sys.0.energy(&x);
    let mut integ = Integrator::new(method, 4, 0).unwrap();
    let mut worst: f64 = 0.0;
    let mut stats = Stats::default();
    // The wrapper is borrowed by the integrator; track energy with a second copy.
    let mut probe = UnforcedMechanism::new(PENDULUM, BaseMotion::FIXED);
    integ
        .integrate(&mut sys, SwitchingPolicy::Thesis, 0.0, 10.0, h, &mut x, &mut stats, |_, x| {
            worst = worst.max((probe.energy(x) - e0).abs());
        })
        .unwrap();
    worst
}

/// Energy drift of every method on the double pendulum over 10 s. A method of order p has
/// energy error `O(h^p)` over a fixed horizon, so halving h divides the drift by about `2^p`;
/// the absolute levels are those measured at the time of writing, with margin.
#[test]
fn energy_drift_of_each_method_on_the_double_pendulum() {
    for (method, h, p, bound) in [
        // measured: 9.5e-2, 3.6e-2, 3.3e-4, 1.6e-4, 5.3e-10 (J); ratio orders 0.74 (Euler is
        // still pre-asymptotic at this h), 1.17, 1.98, 4.88, 10.2.
        (Method::Euler, 1e-4, 1.0, 0.2),
        (Method::ConstantAcceleration, 1e-4, 1.0, 0.1),
        (Method::Heun, 1e-3, 2.0, 1e-3),
        (Method::Rk4, 1e-2, 4.0, 5e-4),
        (Method::Rk10, 2e-2, 10.0, 2e-9),
    ] {
        let (d1, d2) = (energy_drift(method.clone(), h), energy_drift(method.clone(), h / 2.0));
        let observed = order(d1, d2);
        eprintln!("{}: drift {d1:.3e} (h = {h}), {d2:.3e} (h/2), ratio order {observed:.2}", method.name());
        assert!(d1 < bound, "{}: drift {d1:e} over bound {bound:e}", method.name());
        assert!((observed - p).abs() < 0.35 * p.max(1.0), "{}: drift order {observed}, expected {p}", method.name());
    }
    let dp5 = energy_drift(Method::DormandPrince5(AdaptiveOptions::uniform(1e-10, 1e-10)), 1e-3);
    eprintln!("dp5 (tol 1e-10): drift {dp5:.3e}");
    assert!(dp5 < 1e-7, "dp5 drift {dp5:e}");
}
