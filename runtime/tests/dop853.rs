//! DOP853 (issue 14): the order conditions of its tableau (and, as a check of the checker, of
//! the other tableaus) over every rooted tree, the observed order, tolerance proportionality,
//! the order-7 dense output, the refusals of `dense_output`, and the work to reach 1e-7 on the
//! Arenstorf orbit against Dormand–Prince 5(4).

use eomgen_runtime::integrate::problems::{Arenstorf, HarmonicOscillator, ProblemA};
use eomgen_runtime::integrate::tableau::{DORMAND_PRINCE_5, RK4, RK10};
use eomgen_runtime::integrate::{
    AdaptiveOptions, ButcherTableau, DOP853, DenseOutputError, Dop853, ExplicitRk, Integrator,
    IntervalSettings, Method, Stats, Unswitched, dop853_tableau,
};
use eomgen_runtime::{OdeSystem, RhsError};

// ---------------------------------------------------------------------------------------------
// Order conditions over rooted trees (Butcher; HNW I, section II.2, Theorem 2.13): a method has
// order p iff Σ_i b_i Φ_i(t) = 1/γ(t) for every rooted tree t with at most p vertices, where
// Φ_i(leaf) = 1, Φ_i([t1 … tm]) = Π_k Σ_j a_ij Φ_j(t_k), γ(leaf) = 1, γ([t1 … tm]) = |t| Π γ(t_k).

/// Every rooted tree with at most `max_order` vertices, each as its children's indices (into
/// the list itself, non-increasing: one representative per tree), with its order.
fn rooted_trees(max_order: usize) -> Vec<(usize, Vec<usize>)> {
    let mut trees: Vec<(usize, Vec<usize>)> = vec![(1, vec![])];
    for order in 2..=max_order {
        let mut new = Vec::new();
        // multisets of existing trees (non-increasing index) whose orders sum to order − 1
        fn extend(
            trees: &[(usize, Vec<usize>)],
            remaining: usize,
            max_index: usize,
            current: &mut Vec<usize>,
            out: &mut Vec<Vec<usize>>,
        ) {
            if remaining == 0 {
                out.push(current.clone());
                return;
            }
            for k in (0..=max_index.min(trees.len() - 1)).rev() {
                if trees[k].0 <= remaining {
                    current.push(k);
                    extend(trees, remaining - trees[k].0, k, current, out);
                    current.pop();
                }
            }
        }
        extend(
            &trees,
            order - 1,
            trees.len() - 1,
            &mut Vec::new(),
            &mut new,
        );
        trees.extend(new.into_iter().map(|children| (order, children)));
    }
    trees
}

/// The largest residual `|Σ b Φ(t) − 1/γ(t)|` over the trees of each order 1..=max_order.
fn order_residuals(tab: &ButcherTableau, max_order: usize) -> Vec<f64> {
    let s = tab.stages();
    let trees = rooted_trees(max_order);
    let mut phi: Vec<Vec<f64>> = Vec::new();
    let mut gamma: Vec<f64> = Vec::new();
    let mut worst = vec![0.0f64; max_order];
    for (order, children) in &trees {
        let mut p = vec![1.0; s];
        let mut g = *order as f64;
        for &c in children {
            for (i, pi) in p.iter_mut().enumerate() {
                let a_phi: f64 = tab.row(i).iter().zip(&phi[c]).map(|(a, f)| a * f).sum();
                *pi *= a_phi;
            }
            g *= gamma[c];
        }
        let lhs: f64 = tab.b.iter().zip(&p).map(|(b, f)| b * f).sum();
        worst[order - 1] = worst[order - 1].max((lhs - 1.0 / g).abs());
        phi.push(p);
        gamma.push(g);
    }
    worst
}

/// The counts of rooted trees (1, 1, 2, 4, 9, 20, 48, 115, 286, 719: OEIS A000081) confirm the
/// enumeration; RK4, Dormand–Prince 5 and Hairer's RK10 satisfy their conditions and fail the
/// next order, which checks the checker; DOP853 satisfies all 200 conditions up to order 8 to
/// rounding and fails at order 9.
#[test]
fn order_conditions_over_all_rooted_trees() {
    let trees = rooted_trees(10);
    let counts: Vec<usize> = (1..=10)
        .map(|n| trees.iter().filter(|t| t.0 == n).count())
        .collect();
    assert_eq!(counts, [1, 1, 2, 4, 9, 20, 48, 115, 286, 719]);
    for (tab, order, tol) in [
        (RK4, 4, 1e-15),
        (DORMAND_PRINCE_5, 5, 1e-15),
        (RK10, 10, 1e-13),
        (DOP853, 8, 1e-13),
    ] {
        let r = order_residuals(&tab, order + 1);
        let shown: Vec<String> = r.iter().map(|v| format!("{v:.1e}")).collect();
        eprintln!("{}: residuals per order {shown:?}", tab.name);
        for (k, &v) in r[..order].iter().enumerate() {
            assert!(v < tol, "{}: order {} residual {v:e}", tab.name, k + 1);
        }
        assert!(
            r[order] > 1e-6,
            "{}: order {} holds too",
            tab.name,
            order + 1
        );
    }
}

/// The embedded estimators: the fifth-order weights `b − E5` satisfy the conditions up to order
/// 5 (they are a solution of order 5), the third-order weights (stages 0, 8, 11) those up to 3;
/// the extra stages' coefficients sum to their nodes.
#[test]
fn dop853_embedded_weights_and_extra_stages() {
    let b5: Vec<f64> = (0..12)
        .map(|i| dop853_tableau::B[i] - dop853_tableau::ERROR_5[i])
        .collect();
    let b5: &'static [f64] = Box::leak(b5.into_boxed_slice());
    let fifth = ButcherTableau { b: b5, ..DOP853 };
    let r = order_residuals(&fifth, 5);
    assert!(r.iter().all(|&v| v < 1e-13), "fifth order: {r:?}");
    let mut b3 = [0.0; 12];
    for (j, w) in dop853_tableau::THIRD_ORDER {
        b3[j] = w;
    }
    let b3: &'static [f64] = Box::leak(Box::new(b3));
    let third = ButcherTableau { b: b3, ..DOP853 };
    let r = order_residuals(&third, 3);
    assert!(r.iter().all(|&v| v < 1e-14), "third order: {r:?}");
    for (row, c) in dop853_tableau::A_EXTRA.iter().zip(dop853_tableau::C_EXTRA) {
        let s: f64 = row.iter().sum();
        assert!((s - c).abs() < 1e-14, "extra stage: Σa = {s}, c = {c}");
    }
}

// ---------------------------------------------------------------------------------------------
// Convergence

fn run_adaptive<S: OdeSystem>(
    method: Method,
    system: S,
    x0: &[f64],
    t_end: f64,
) -> (Vec<f64>, Stats) {
    let mut sys = Unswitched(system);
    let mut integ = Integrator::new(method, x0.len(), 0).unwrap();
    let mut x = x0.to_vec();
    let mut stats = Stats::default();
    integ
        .integrate(
            &mut sys,
            IntervalSettings::new(0.0, t_end, t_end),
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

/// The twelve-stage method with fixed steps on Problem A (`y(2)` known to 60 digits): halving
/// the step divides the error by about 2^8 (observed orders of successive halvings printed; the
/// last pair before rounding takes over is asserted).
#[test]
fn dop853_fixed_steps_converge_at_order_8() {
    let error = |n: u32| {
        let mut rk = ExplicitRk::new(DOP853, 1);
        let (mut x, mut out) = ([1.0], [0.0]);
        let h = 2.0 / n as f64;
        let mut stats = Stats::default();
        for k in 0..n {
            rk.step(&mut ProblemA, k as f64 * h, h, &x, &mut out, &mut stats)
                .unwrap();
            x = out;
        }
        (x[0] - ProblemA::Y_AT_2).abs()
    };
    let e: Vec<f64> = [2, 4, 8, 16].iter().map(|&n| error(n)).collect();
    let p: Vec<f64> = e.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    let shown: Vec<String> = e.iter().map(|v| format!("{v:.3e}")).collect();
    eprintln!("dop853 fixed on Problem A: errors {shown:?}, orders {p:.2?}");
    assert!((7.5..9.0).contains(&p[2]), "observed order {}", p[2]);
}

/// Tolerance proportionality on Problem A: the global error follows the tolerance (a log-log
/// slope near 1 from 1e-5 to 1e-11) and stays within 10 tol; each tighter tolerance takes more
/// steps. Evaluations: 2 for the initial step, 11 per attempt after it (its first stage comes
/// from the initial step or is re-evaluated: 12 per accepted step).
#[test]
fn dop853_error_follows_the_tolerance() {
    let tols = [1e-5, 1e-7, 1e-9, 1e-11];
    let mut errors = Vec::new();
    let mut last_steps = 0;
    for tol in tols {
        let (x, stats) = run_adaptive(
            Method::Dop853(AdaptiveOptions::uniform(tol, tol)),
            ProblemA,
            &[1.0],
            2.0,
        );
        let err = (x[0] - ProblemA::Y_AT_2).abs();
        eprintln!(
            "dop853 tol {tol:e}: error {err:.3e}, {} steps, {} rejected, {} evaluations",
            stats.steps, stats.rejected_steps, stats.rhs_evaluations
        );
        assert!(err <= 10.0 * tol, "tol {tol:e}: error {err:e}");
        assert!(stats.steps > last_steps);
        last_steps = stats.steps;
        assert_eq!(
            stats.rhs_evaluations,
            2 + 12 * stats.steps + 11 * stats.rejected_steps - 1
        );
        errors.push(err);
    }
    let slope = (errors[0] / errors[3]).log10() / (tols[0] / tols[3]).log10();
    eprintln!("dop853 error-tolerance slope {slope:.2}");
    assert!((0.6..1.3).contains(&slope), "slope {slope}");
}

/// One step of `y' = y` from `y = 1`: the dense output is the end points exactly and of local
/// order 8 inside (a seventh-order interpolant: halving h divides its error by about 2^8).
#[test]
fn dop853_dense_output_is_seventh_order() {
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
    let interp_error = |h: f64| {
        let mut stats = Stats::default();
        let mut dp = Dop853::new(1);
        let attempt = dp
            .attempt(&mut Growth, 0.0, h, &[1.0], &options, &mut stats)
            .unwrap();
        assert!(attempt.accepted);
        dp.prepare_dense_output(&mut Growth, &mut stats).unwrap();
        let mut y = [0.0];
        dp.dense_output(0.0, &mut y);
        assert_eq!(y[0], 1.0);
        dp.dense_output(1.0, &mut y);
        assert!((y[0] - dp.new_state()[0]).abs() < 1e-15);
        [0.2, 0.5, 0.8]
            .iter()
            .map(|&th| {
                dp.dense_output(th, &mut y);
                (y[0] - (th * h).exp()).abs()
            })
            .fold(0.0, f64::max)
    };
    let (e1, e2) = (interp_error(0.8), interp_error(0.4));
    let p = (e1 / e2).log2();
    eprintln!("dop853 dense: e(0.8) = {e1:.3e}, e(0.4) = {e2:.3e}, local order {p:.2}");
    assert!((7.3..9.0).contains(&p), "dense output local order {p}");
}

/// After a run with dense output, the last step's interpolant matches the oscillator's exact
/// solution; `dense_output` refuses a time outside that step, a run without dense output, and a
/// fixed-step method.
#[test]
fn dense_output_refuses_what_it_cannot_give() {
    let osc = HarmonicOscillator { omega: 2.0 };
    let tol = 1e-11;
    for dense in [true, false] {
        let mut integ =
            Integrator::new(Method::Dop853(AdaptiveOptions::uniform(tol, tol)), 2, 0).unwrap();
        let mut x = vec![1.0, 0.5];
        let mut starts = Vec::new();
        let mut settings = IntervalSettings::new(0.0, 3.0, 0.1);
        settings.dense_output = dense;
        integ
            .integrate(
                &mut Unswitched(osc),
                settings,
                &mut x,
                &mut Stats::default(),
                |step| starts.push(step.t_start),
            )
            .unwrap();
        let t_start = *starts.last().unwrap();
        let t_mid = 0.5 * (t_start + 3.0);
        let mut y = [0.0; 2];
        if dense {
            integ.dense_output(t_mid, &mut y).unwrap();
            let exact = osc.exact([1.0, 0.5], t_mid);
            assert!(max_abs_diff(&y, &exact) < 100.0 * tol, "{y:?} vs {exact:?}");
            let before = t_start - 0.01 * (3.0 - t_start);
            assert!(matches!(
                integ.dense_output(before, &mut y),
                Err(DenseOutputError::OutsideStep { .. })
            ));
            assert!(matches!(
                integ.dense_output(3.0 + 1e-9, &mut y),
                Err(DenseOutputError::OutsideStep { .. })
            ));
        } else {
            assert_eq!(
                integ.dense_output(t_mid, &mut y),
                Err(DenseOutputError::NotPrepared)
            );
        }
    }
    let integ = Integrator::new(Method::Rk4, 2, 0).unwrap();
    let err = integ.dense_output(0.0, &mut [0.0; 2]).unwrap_err();
    assert!(err.to_string().contains("rk4 has no dense output"), "{err}");
    let integ =
        Integrator::new(Method::Dop853(AdaptiveOptions::uniform(1e-6, 1e-6)), 2, 0).unwrap();
    assert_eq!(
        integ.dense_output(0.0, &mut [0.0; 2]),
        Err(DenseOutputError::NoStep)
    );
}

// ---------------------------------------------------------------------------------------------
// Work on a non-stiff orbit

/// Right-hand-side evaluations to reach an error of 1e-7 at the end of one Arenstorf period
/// (max over the state, against the periodic initial state), for the first tolerance of
/// 10^(−k/4) that reaches it. A measurement, printed (measured: dopri5 10850 evaluations at
/// tol 5.6e-12, dop853 3284 at 1.8e-11, ratio 0.30); the counts are deterministic (no timing),
/// so the target is asserted: DOP853 needs at most 0.4 times the evaluations.
#[test]
fn arenstorf_evaluations_to_reach_1e_7() {
    let x0 = Arenstorf::INITIAL;
    let work = |dop853: bool| {
        for k in 16..80 {
            let tol = 10f64.powf(-k as f64 / 4.0);
            let options = AdaptiveOptions::uniform(tol, tol);
            let method = if dop853 {
                Method::Dop853(options)
            } else {
                Method::DormandPrince5(options)
            };
            let (x, stats) = run_adaptive(method, Arenstorf, &x0, Arenstorf::PERIOD);
            let err = max_abs_diff(&x, &x0);
            if err <= 1e-7 {
                return (tol, err, stats);
            }
        }
        panic!("1e-7 not reached");
    };
    let (tol5, err5, s5) = work(false);
    let (tol8, err8, s8) = work(true);
    let ratio = s8.rhs_evaluations as f64 / s5.rhs_evaluations as f64;
    eprintln!(
        "arenstorf to 1e-7: dopri5 tol {tol5:.1e} error {err5:.2e} {} evaluations ({} steps, {} rejected); \
         dop853 tol {tol8:.1e} error {err8:.2e} {} evaluations ({} steps, {} rejected); ratio {ratio:.3}",
        s5.rhs_evaluations,
        s5.steps,
        s5.rejected_steps,
        s8.rhs_evaluations,
        s8.steps,
        s8.rejected_steps
    );
    assert!(ratio <= 0.4, "ratio {ratio}");
}
