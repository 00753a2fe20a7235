//! Integrators (issue 5): the RK10 constants against their 85-digit source, observed orders of
//! convergence, energy drift on a conservative mechanism, adaptive error control and dense
//! output, the two switching policies, and the errors that stop an integration.

use eomgen_runtime::integrate::problems::{
    DoublePendulum, HarmonicOscillator, Kepler, ProblemA, Relay, ThresholdSwitch, UnforcedMechanism,
};
use eomgen_runtime::integrate::{
    AdaptiveOptions, DormandPrince, Failure, Integrator, IntervalSettings, Method, Stats,
    SwitchingPolicy, Unswitched, rk10_tableau,
};
use eomgen_runtime::{BaseMotion, Dynamics, OdeSystem, RhsError};
use nalgebra::{DMatrix, DVector};

const TABLEAU: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/rk10_tableau.toml");

/// Integrates a plain ODE from `x0` over `[0, t_end]` in `n` fixed steps (or adaptively with
/// first step `t_end / n`).
fn run<S: OdeSystem>(
    method: Method,
    system: S,
    x0: &[f64],
    t_end: f64,
    n: u32,
) -> (Vec<f64>, Stats) {
    let mut sys = Unswitched(system);
    let mut integ = Integrator::new(method, x0.len(), 0).unwrap();
    let mut x = x0.to_vec();
    let mut stats = Stats::default();
    integ
        .integrate(
            &mut sys,
            IntervalSettings::new(0.0, t_end, t_end / n as f64),
            &mut x,
            &mut stats,
            |_| {},
        )
        .unwrap();
    (x, stats)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Observed order `log2(e(N) / e(2N))`.
fn order(e_coarse: f64, e_fine: f64) -> f64 {
    (e_coarse / e_fine).log2()
}

// ---------------------------------------------------------------------------------------------
// RK10 constants

fn strings(v: &toml::Value) -> Vec<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_owned())
        .collect()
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
        assert_eq!(
            parsed.to_bits(),
            value.to_bits(),
            "{what}: {value:e} != {s} rounded ({parsed:e})"
        );
    };
    let c = strings(&table["c"]);
    let b = strings(&table["b"]);
    assert_eq!(
        (c.len(), b.len()),
        (rk10_tableau::C.len(), rk10_tableau::B.len())
    );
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
            check(
                &format!("a[{i}][{j}]"),
                s,
                rk10_tableau::A[i * (i.max(1) - 1) / 2 + j],
            );
            count += 1;
        }
    }
    assert_eq!(count, rk10_tableau::A.len());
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
        let (e1, e2) = (
            oscillator_error(method.clone(), n),
            oscillator_error(method.clone(), 2 * n),
        );
        let observed = order(e1, e2);
        eprintln!(
            "{}: e({n}) = {e1:.3e}, e({}) = {e2:.3e}, order {observed:.3}",
            method.name(),
            2 * n
        );
        assert!(
            (observed - p).abs() < 0.1,
            "{}: observed order {observed}, expected {p}",
            method.name()
        );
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
    assert!(
        max_abs_diff(&x, &exact) > 1.0,
        "Euler should miss the parabola: {x:?}"
    );
}

/// RK10 on Problem A (`runtime/data/README.md`): errors match the README's mpmath table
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
    let err = |n| {
        max_abs_diff(
            &run(Method::Rk10, Kepler, &x0, 2.0 * std::f64::consts::PI, n).0,
            &x0,
        )
    };
    let (e64, e128) = (err(64), err(128));
    let p = order(e64, e128);
    eprintln!("rk10 kepler: e(64) = {e64:.3e}, e(128) = {e128:.3e}, order {p:.3}");
    assert!(
        (e64 / 4.5e-9 - 1.0).abs() < 0.2 && (e128 / 5.1e-12 - 1.0).abs() < 0.2,
        "{e64:e} {e128:e}"
    );
    assert!((9.0..11.0).contains(&p), "observed order {p}");
}

/// RK4 and Heun on Problem A too (a nonlinear, non-autonomous problem).
#[test]
fn rk4_and_heun_converge_on_problem_a() {
    for (method, n, p) in [(Method::Heun, 100, 2.0), (Method::Rk4, 20, 4.0)] {
        let err = |n| (run(method.clone(), ProblemA, &[1.0], 2.0, n).0[0] - ProblemA::Y_AT_2).abs();
        let observed = order(err(n), err(2 * n));
        assert!(
            (observed - p).abs() < 0.15,
            "{}: order {observed}",
            method.name()
        );
    }
}

/// Work counts: `s` evaluations per fixed step.
#[test]
fn fixed_step_methods_count_steps_and_evaluations() {
    for (method, s) in [
        (Method::Euler, 1),
        (Method::ConstantAcceleration, 1),
        (Method::Heun, 2),
        (Method::Rk4, 4),
        (Method::Rk10, 17),
    ] {
        let (_, stats) = run(method.clone(), ProblemA, &[1.0], 2.0, 40);
        assert_eq!(stats.steps, 40, "{}", method.name());
        assert_eq!(stats.rhs_evaluations, 40 * s, "{}", method.name());
    }
}

// ---------------------------------------------------------------------------------------------
// Energy drift on a conservative mechanism

const PENDULUM: DoublePendulum = DoublePendulum {
    masses: [1.0, 0.7],
    lengths: [0.8, 0.5],
    gravity: 9.81,
};

/// The closed-form double pendulum is right: `J` symmetric positive definite, and along
/// `q̈ = J⁻¹ f` the energy is conserved, `dE/dt = ∂E/∂q · q̇ + ∂E/∂q̇ · q̈ = 0` (checked by
/// central differences at a few states).
#[test]
fn double_pendulum_conserves_energy_along_its_equations() {
    let mut d = PENDULUM;
    let mut mech = UnforcedMechanism::new(PENDULUM, BaseMotion::FIXED);
    let (mut j, mut f) = (DMatrix::zeros(2, 2), DVector::zeros(2));
    for x in [
        [0.3, -1.1, 0.7, 2.0],
        [2.0, 0.5, -1.5, 0.4],
        [-0.9, 2.8, 3.0, -2.5],
    ] {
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

/// Largest `|E(t) − E(0)|` over `[0, horizon]` of any conservative mechanism on a fixed base,
/// from `x0 = [q, q̇]`, with step `h` (generic over `Dynamics`: runs as well on generated code).
fn energy_drift<D: Dynamics + Clone>(
    dynamics: D,
    x0: &[f64],
    method: Method,
    h: f64,
    horizon: f64,
) -> f64 {
    let mut sys = Unswitched(UnforcedMechanism::new(dynamics.clone(), BaseMotion::FIXED));
    // The system is borrowed by the integrator; the observer measures energy on a copy.
    let mut probe = UnforcedMechanism::new(dynamics, BaseMotion::FIXED);
    let mut x = x0.to_vec();
    let e0 = probe.energy(&x);
    let mut integ = Integrator::new(method, x.len(), 0).unwrap();
    let mut worst: f64 = 0.0;
    integ
        .integrate(
            &mut sys,
            IntervalSettings::new(0.0, horizon, h),
            &mut x,
            &mut Stats::default(),
            |step| {
                let x = step.x;
                worst = worst.max((probe.energy(x) - e0).abs());
            },
        )
        .unwrap();
    worst
}

/// The double pendulum from a large swing, over 10 s.
fn pendulum_drift(method: Method, h: f64) -> f64 {
    energy_drift(PENDULUM, &[1.2, -0.6, 0.0, 1.5], method, h, 10.0)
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
        let (d1, d2) = (
            pendulum_drift(method.clone(), h),
            pendulum_drift(method.clone(), h / 2.0),
        );
        let observed = order(d1, d2);
        eprintln!(
            "{}: drift {d1:.3e} (h = {h}), {d2:.3e} (h/2), ratio order {observed:.2}",
            method.name()
        );
        assert!(
            d1 < bound,
            "{}: drift {d1:e} over bound {bound:e}",
            method.name()
        );
        assert!(
            (observed - p).abs() < 0.35 * p.max(1.0),
            "{}: drift order {observed}, expected {p}",
            method.name()
        );
    }
    let dp5 = pendulum_drift(
        Method::DormandPrince5(AdaptiveOptions::uniform(1e-10, 1e-10)),
        1e-3,
    );
    eprintln!("dp5 (tol 1e-10): drift {dp5:.3e}");
    assert!(dp5 < 1e-7, "dp5 drift {dp5:e}");
}

// ---------------------------------------------------------------------------------------------
// Adaptive Dormand–Prince 5(4)

/// With `rtol = atol = tol`, the global error at `t = 2` on Problem A stays within 10 tol, and
/// tighter tolerances take more steps. Hairer's initial step costs 2 evaluations (`F(t0, x0)`,
/// which also starts the first step, and one Euler probe); each attempt costs 6 (FSAL):
/// `evaluations = 2 + 6 (accepted + rejected)`.
#[test]
fn dormand_prince_error_within_tolerance_on_problem_a() {
    let mut last_steps = 0;
    for tol in [1e-6, 1e-8, 1e-10] {
        let (x, stats) = run(
            Method::DormandPrince5(AdaptiveOptions::uniform(tol, tol)),
            ProblemA,
            &[1.0],
            2.0,
            100,
        );
        let err = (x[0] - ProblemA::Y_AT_2).abs();
        eprintln!(
            "dp5 tol {tol:e}: error {err:.3e}, {} steps, {} rejected",
            stats.steps, stats.rejected_steps
        );
        assert!(err <= 10.0 * tol, "tol {tol:e}: error {err:e}");
        assert!(stats.steps > last_steps);
        last_steps = stats.steps;
        assert_eq!(
            stats.rhs_evaluations,
            2 + 6 * (stats.steps + stats.rejected_steps)
        );
    }
}

/// Kepler at e = 0.9: the step must shrink near the pericentre (rejections happen); after one
/// period the state is back at the start. A per-step error controller does not bound the
/// global error by tol; on this orbit it is 2.9e-7 at tol = 1e-10 (measured), asserted < 1e-6.
#[test]
fn dormand_prince_follows_an_eccentric_orbit() {
    let x0 = Kepler::initial_state(0.9);
    let tol = 1e-10;
    let (x, stats) = run(
        Method::DormandPrince5(AdaptiveOptions::uniform(tol, tol)),
        Kepler,
        &x0,
        2.0 * std::f64::consts::PI,
        100,
    );
    let err = max_abs_diff(&x, &x0);
    eprintln!(
        "dp5 kepler e=0.9: error {err:.3e}, {} steps, {} rejected",
        stats.steps, stats.rejected_steps
    );
    assert!(err < 1e-6, "error {err:e}");
    assert!(stats.rejected_steps > 0);
}

/// Per-component tolerances are used: loosening the velocity components of the oscillator
/// takes fewer steps; a tolerance vector of the wrong length is refused with its field named.
#[test]
fn per_component_tolerances() {
    let sys = HarmonicOscillator { omega: 3.0 };
    let tight = AdaptiveOptions::uniform(1e-10, 1e-10);
    let mut loose = tight.clone();
    loose.absolute_tolerance = vec![1e-10, 1e-4];
    loose.relative_tolerance = vec![1e-10, 1e-4];
    let (_, s_tight) = run(Method::DormandPrince5(tight), sys, &[1.0, 0.0], 5.0, 100);
    let (_, s_loose) = run(
        Method::DormandPrince5(loose.clone()),
        sys,
        &[1.0, 0.0],
        5.0,
        100,
    );
    assert!(
        s_loose.steps < s_tight.steps,
        "{} vs {}",
        s_loose.steps,
        s_tight.steps
    );
    let err = Integrator::new(Method::DormandPrince5(loose), 3, 0)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("absolute_tolerance has 2 entries") && err.contains("3"),
        "{err}"
    );
    let mut bad = AdaptiveOptions::uniform(1e-6, 1e-6);
    bad.relative_tolerance = vec![f64::NAN];
    let err = Integrator::new(Method::DormandPrince5(bad), 1, 0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("relative_tolerance[0] = NaN"), "{err}");
}

/// The dense output of one step of `y' = y` from `y = 1` interpolates both ends exactly and is
/// accurate to `O(h^5)` inside (a fourth-order interpolant: halving h divides its error by ≈ 32).
#[test]
fn dormand_prince_dense_output_is_fourth_order() {
    struct Growth;
    impl OdeSystem for Growth {
        fn dimension(&self) -> usize {
            1
        }
        fn derivative(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
            dx[0] = x[0];
            Ok(())
        }
    }
    let options = AdaptiveOptions::uniform(1.0, 1.0);
    let mut stats = Stats::default();
    let mut interp_error = |h: f64| {
        let mut dp = DormandPrince::new(1);
        dp.attempt(&mut Growth, 0.0, h, &[1.0], &options, &mut stats)
            .unwrap();
        let mut y = [0.0];
        dp.dense_output(0.0, &mut y);
        assert_eq!(y[0], 1.0);
        dp.dense_output(1.0, &mut y);
        assert!((y[0] - dp.new_state()[0]).abs() < 1e-15);
        [0.25, 0.5, 0.75]
            .iter()
            .map(|&th| {
                dp.dense_output(th, &mut y);
                (y[0] - (th * h).exp()).abs()
            })
            .fold(0.0, f64::max)
    };
    let (e1, e2) = (interp_error(0.4), interp_error(0.2));
    let p = order(e1, e2);
    eprintln!("dp5 dense: e(0.4) = {e1:.3e}, e(0.2) = {e2:.3e}, local order {p:.2}");
    assert!((4.5..5.8).contains(&p), "dense output local order {p}");
}

/// After a run, the dense output of the last step matches the oscillator's exact solution.
#[test]
fn dormand_prince_dense_output_after_a_run() {
    let osc = HarmonicOscillator { omega: 2.0 };
    let mut sys = Unswitched(osc);
    let tol = 1e-10;
    let mut integ = Integrator::new(
        Method::DormandPrince5(AdaptiveOptions::uniform(tol, tol)),
        2,
        0,
    )
    .unwrap();
    let mut x = vec![1.0, 0.5];
    let mut times = Vec::new();
    integ
        .integrate(
            &mut sys,
            IntervalSettings::new(0.0, 3.0, 0.01),
            &mut x,
            &mut Stats::default(),
            |step| {
                let t = step.t;
                times.push(t)
            },
        )
        .unwrap();
    assert_eq!(*times.last().unwrap(), 3.0);
    let t_mid = 0.5 * (times[times.len() - 2] + 3.0);
    let mut y = [0.0; 2];
    integ.dense_output(t_mid, &mut y).unwrap();
    let exact = osc.exact([1.0, 0.5], t_mid);
    assert!(
        max_abs_diff(&y, &exact) < 100.0 * tol,
        "{y:?} vs {exact:?} at {t_mid}"
    );
}

// ---------------------------------------------------------------------------------------------
// Switching policies

/// Runs [`ThresholdSwitch`] over `[0, 1.5]` and returns the system, the final y and the
/// observed (t, y).
fn threshold_run(
    method: Method,
    policy: SwitchingPolicy,
    h: f64,
) -> (ThresholdSwitch, f64, Vec<(f64, f64)>) {
    let mut sys = ThresholdSwitch::default();
    let mut integ = Integrator::new(method, 1, 1).unwrap();
    let mut x = vec![1.0];
    let mut seen = vec![(0.0, 1.0)];
    integ
        .integrate(
            &mut sys,
            IntervalSettings::new(0.0, 1.5, h).with_policy(policy),
            &mut x,
            &mut Stats::default(),
            |step| {
                let (t, x) = (step.t, step.x);
                seen.push((t, x[0]))
            },
        )
        .unwrap();
    (sys, x[0], seen)
}

/// Known switch time `t* = ln 2` (y' = y from 1 reaches 2). `Located` with RK4, RK10 and DP5
/// switches within 1e-9 of it and ends at the exact `y(1.5) = 2 e^{−(1.5 − ln 2)}` to 1e-8;
/// `Thesis` switches at the first grid point after t*, within one step, and carries the
/// resulting `O(h)` error.
#[test]
fn located_switch_hits_the_known_time_thesis_within_one_step() {
    let t_star = ThresholdSwitch::SWITCH_TIME;
    let y_exact = ThresholdSwitch::exact(1.5);
    let h = 0.01;
    for method in [
        Method::Rk4,
        Method::Rk10,
        Method::DormandPrince5(AdaptiveOptions::uniform(1e-12, 1e-12)),
    ] {
        let (sys, y, seen) = threshold_run(method.clone(), SwitchingPolicy::located(), h);
        let ts = sys.switched_at.unwrap();
        eprintln!(
            "{} located: switch at {ts:.15} (t* = {t_star:.15}), y(1.5) error {:.2e}",
            method.name(),
            y - y_exact
        );
        assert!(
            (ts - t_star).abs() < 1e-9,
            "{}: switch at {ts}, t* = {t_star}",
            method.name()
        );
        assert!(
            (y - y_exact).abs() < 1e-8,
            "{}: y(1.5) = {y}, exact {y_exact}",
            method.name()
        );
        if !method.is_adaptive() {
            // Sample instants stay on the grid: 150 grid points plus the one switch instant.
            assert_eq!(seen.len(), 1 + 150 + 1);
            let off_grid: Vec<f64> = seen
                .iter()
                .map(|p| p.0)
                .filter(|&t| t != (t / h).round() * h)
                .collect();
            assert_eq!(off_grid, vec![ts], "{}", method.name());
        }
    }
    let (sys, y, _) = threshold_run(Method::Rk4, SwitchingPolicy::Thesis, h);
    let ts = sys.switched_at.unwrap();
    eprintln!(
        "rk4 thesis: switch at {ts:.15}, y(1.5) error {:.2e}",
        y - y_exact
    );
    assert!(
        ts > t_star && ts - t_star <= h + 1e-15,
        "thesis: switch at {ts}"
    );
    assert!(
        (ts / h - (ts / h).round()).abs() < 1e-9,
        "thesis switches on the grid: {ts}"
    );
    assert!(
        (y - y_exact).abs() > 1e-4,
        "thesis: y(1.5) error {} should be O(h)",
        y - y_exact
    );
}

/// For Euler the located switch is where the *numerical* solution crosses: a partial Euler
/// step of τ from `(t_k, y_k)` gives `y_k (1 + τ)`, which reaches 2 at `τ = 2/y_k − 1`.
#[test]
fn located_switch_with_euler_is_the_crossing_of_the_partial_step() {
    let (sys, _, seen) = threshold_run(Method::Euler, SwitchingPolicy::located(), 0.05);
    let ts = sys.switched_at.unwrap();
    let &(tk, yk) = seen.iter().rfind(|p| p.0 < ts).unwrap();
    let expected = tk + (2.0 / yk - 1.0);
    assert!(
        ts >= expected - 1e-15 && ts - expected < 2e-12,
        "switch at {ts}, expected {expected}"
    );
}

/// The relay `ẋ = ∓1` chatters around `x = 0` once it gets there at t = x(0) = 0.0155. Located
/// stops locating after `max_switches_per_step` switches in a step, holds the modes for the
/// rest of it and counts that; the run completes and `|x|` stays within one step of motion
/// (for DP5 the step is bounded by `max_step = h`: with held modes nothing else bounds it, the
/// relay's slopes being integrated exactly).
#[test]
fn chattering_is_guarded() {
    let h = 0.01;
    let mut dp5 = AdaptiveOptions::uniform(1e-9, 1e-9);
    dp5.max_step = h;
    for method in [Method::Rk4, Method::DormandPrince5(dp5)] {
        let mut sys = Relay::default();
        let mut integ = Integrator::new(method.clone(), 1, 1).unwrap();
        let mut x = vec![0.0155];
        let mut stats = Stats::default();
        let policy = SwitchingPolicy::Located {
            max_switches_per_step: 4,
            time_tolerance: 1e-12,
        };
        let mut worst: f64 = 0.0;
        integ
            .integrate(
                &mut sys,
                IntervalSettings::new(0.0, 0.1, h).with_policy(policy),
                &mut x,
                &mut stats,
                |step| {
                    let (t, x) = (step.t, step.x);
                    if t > 0.0156 {
                        worst = worst.max(x[0].abs());
                    }
                },
            )
            .unwrap();
        eprintln!("{} relay: {stats:?}, max |x| = {worst:e}", method.name());
        assert!(
            stats.chattering_fallbacks >= 1,
            "{}: {stats:?}",
            method.name()
        );
        assert!(stats.located_switches >= 4);
        assert!(worst <= h * 1.0001, "{}: |x| = {worst}", method.name());
    }
}

// ---------------------------------------------------------------------------------------------
// Errors that stop an integration

/// `t_end − t0` must be a whole number of fixed steps; the message names both numbers.
#[test]
fn fixed_step_interval_must_be_whole_steps() {
    let mut integ = Integrator::new(Method::Rk4, 1, 0).unwrap();
    let mut x = vec![1.0];
    let err = integ
        .integrate(
            &mut Unswitched(ProblemA),
            IntervalSettings::new(0.0, 1.0, 0.3),
            &mut x,
            &mut Stats::default(),
            |_| {},
        )
        .unwrap_err();
    assert_eq!(
        err.cause,
        Failure::NotWholeSteps {
            span: 1.0,
            step: 0.3
        }
    );
    let msg = err.to_string();
    assert!(
        msg.contains("t_end - t0 = 1 s") && msg.contains("h = 0.3 s"),
        "{msg}"
    );
}

/// `y' = y²` from 1 blows up at t = 1 (`y = 1/(1 − t)`): fixed-step RK4 stops with a
/// non-finite state soon after; DP5 follows the pole to within its step size and stops there
/// with a step below its minimum or a non-finite state. Both report the last good (finite)
/// state and its time.
#[test]
fn blow_up_stops_with_time_state_and_cause() {
    struct BlowUp;
    impl OdeSystem for BlowUp {
        fn dimension(&self) -> usize {
            1
        }
        fn derivative(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
            dx[0] = x[0] * x[0];
            Ok(())
        }
    }
    let run_err = |method: Method| {
        let mut integ = Integrator::new(method, 1, 0).unwrap();
        let mut x = vec![1.0];
        let err = integ
            .integrate(
                &mut Unswitched(BlowUp),
                IntervalSettings::new(0.0, 2.0, 0.01),
                &mut x,
                &mut Stats::default(),
                |_| {},
            )
            .unwrap_err();
        assert_eq!(err.state, x, "x holds the last good state");
        assert!(err.state[0].is_finite());
        err
    };
    let err = run_err(Method::Rk4);
    assert!(
        matches!(err.cause, Failure::NonFiniteState { component: 0, .. }),
        "{err}"
    );
    assert!(err.time > 0.9 && err.time < 1.2, "{err}");
    let mut opts = AdaptiveOptions::uniform(1e-8, 1e-8);
    opts.min_step = 1e-10;
    let err = run_err(Method::DormandPrince5(opts));
    assert!(
        matches!(
            err.cause,
            Failure::StepTooSmall { .. } | Failure::NonFiniteState { .. }
        ),
        "{err}"
    );
    assert!((err.time - 1.0).abs() < 1e-6, "{err}");
}

/// An `RhsError` stops the run at the start of the step that raised it, with that state.
#[test]
fn rhs_error_stops_with_time_and_state() {
    struct FailsLate;
    impl OdeSystem for FailsLate {
        fn dimension(&self) -> usize {
            1
        }
        fn derivative(&mut self, t: f64, _x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
            if t >= 0.5 {
                return Err(RhsError::Singular("test matrix".into()));
            }
            dx[0] = 1.0;
            Ok(())
        }
    }
    let mut integ = Integrator::new(Method::Rk4, 1, 0).unwrap();
    let mut x = vec![0.0];
    let err = integ
        .integrate(
            &mut Unswitched(FailsLate),
            IntervalSettings::new(0.0, 1.0, 0.1),
            &mut x,
            &mut Stats::default(),
            |_| {},
        )
        .unwrap_err();
    // The step from 0.4 evaluates at 0.4, 0.45, 0.45, 0.5: the last stage fails.
    assert!(
        (err.time - 0.4).abs() < 1e-15 && (err.state[0] - 0.4).abs() < 1e-15,
        "{err}"
    );
    assert_eq!(
        err.cause,
        Failure::Rhs(RhsError::Singular("test matrix".into()))
    );
    assert!(err.to_string().contains("singular system: test matrix"));
}
