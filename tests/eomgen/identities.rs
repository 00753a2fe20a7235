//! Physics identities of Newton-Euler on the gimbal, hand-written trees and random trees:
//! `J` symmetric positive definite, `K = ½ q̇ᵀ J q̇`, power balance, `f` and `J` against finite
//! differences of the Lagrangian `L = K − U` built from `energies` (fixed and moving base), the
//! base kinematics (2.13), and the structure of the gimbal's `J` (docs/conventions.md).

use eomgen_runtime::forward_dynamics::ForwardDynamics;
use eomgen_runtime::newton_euler::{RootMotion, base_orientation};
use eomgen_runtime::verify::{self, random_inertia};
use eomgen_runtime::{BaseMotion, Dynamics, Model, NewtonEuler};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::newton_euler::load;

const FILES: [&str; 4] = [
    "models/gimbal.toml",
    "tests/models/single_body.toml",
    "tests/models/tree_branching.toml",
    "tests/models/double_pendulum.toml",
];

/// A random tree as model text: 2-6 bodies, random parents (base or an earlier body), named or
/// general axes, random joint origins and centres of mass, masses as parameters, random physical
/// inertias (some diagonal, written without products), massless frames where a body has a child,
/// a random base sequence.
fn random_tree_toml(rng: &mut ChaCha8Rng, index: usize) -> String {
    let n = rng.random_range(2..=6usize);
    let parents: Vec<Option<usize>> = (0..n)
        .map(|k| {
            if k == 0 || rng.random_range(0.0..1.0) < 0.3 {
                None
            } else {
                Some(rng.random_range(0..k))
            }
        })
        .collect();
    let axes = ["x", "y", "z"];
    let s1 = rng.random_range(0..3usize);
    let s2 = (s1 + rng.random_range(1..3usize)) % 3;
    let s3 = (s2 + rng.random_range(1..3usize)) % 3;
    let mut text = format!(
        "name = \"random_tree_{index}\"\n[parameters]\ng = 9.81\n{}\n[base]\nsequence = [\"{}\", \"{}\", \"{}\"]\ngravity = \"g\"\n",
        (0..n)
            .map(|k| format!("m{k} = {}", rng.random_range(0.2..2.0)))
            .collect::<Vec<_>>()
            .join("\n"),
        axes[s1],
        axes[s2],
        axes[s3]
    );
    let v3 = |rng: &mut ChaCha8Rng| -> String {
        let v: Vec<String> = (0..3)
            .map(|_| format!("{}", rng.random_range(-0.2..0.2)))
            .collect();
        format!("[{}]", v.join(", "))
    };
    for k in 0..n {
        let parent = parents[k].map_or("base".to_string(), |p| format!("b{p}"));
        let axis = match rng.random_range(0..4usize) {
            0 => "\"x\"".to_string(),
            1 => "\"-y\"".to_string(),
            2 => "\"z\"".to_string(),
            _ => v3(rng),
        };
        let origin = v3(rng);
        let has_child = parents.contains(&Some(k));
        text += &format!("[[bodies]]\nname = \"b{k}\"\nparent = \"{parent}\"\n");
        if has_child && rng.random_range(0.0..1.0) < 0.25 {
            text += "massless = true\n";
        } else {
            let diagonal = rng.random_range(0.0..1.0) < 0.3;
            let i = random_inertia(rng, if diagonal { 0.0 } else { 1.0 });
            let inertia = if diagonal {
                format!(
                    "{{ xx = {}, yy = {}, zz = {} }}",
                    i[(0, 0)],
                    i[(1, 1)],
                    i[(2, 2)]
                )
            } else {
                format!(
                    "{{ xx = {}, yy = {}, zz = {}, xy = {}, xz = {}, yz = {} }}",
                    i[(0, 0)],
                    i[(1, 1)],
                    i[(2, 2)],
                    i[(0, 1)],
                    i[(0, 2)],
                    i[(1, 2)]
                )
            };
            text += &format!("mass = \"m{k}\"\ncom = {}\ninertia = {inertia}\n", v3(rng));
        }
        text += &format!("joint = {{ coordinate = \"q{k}\", axis = {axis}, origin = {origin} }}\n");
    }
    text
}

/// The checked-in test models and eight random trees.
fn all_models() -> Vec<Model> {
    let mut models: Vec<Model> = FILES.iter().map(|f| load(f)).collect();
    let mut rng = verify::rng(2024);
    for index in 0..8 {
        let text = random_tree_toml(&mut rng, index);
        let model = Model::from_toml_str(&text, format!("random_tree_{index}.toml"))
            .unwrap_or_else(|e| panic!("{e}\n{text}"));
        models.push(model);
    }
    models
}

fn backend(model: &Model, values: &[f64]) -> NewtonEuler {
    NewtonEuler::new(model.mechanism(values).unwrap_or_else(|e| panic!("{e}")))
}

/// `L = K − U` at `(q, q̇)` and base motion.
fn lagrangian(ne: &mut NewtonEuler, q: &[f64], qd: &[f64], base: &BaseMotion) -> f64 {
    let e = ne.energies(q, qd, base);
    e.kinetic - e.potential
}

/// The base inputs at time `t` along the trajectory of constant angular accelerations and
/// constant `a_a` through `base` at t = 0.
fn base_along(base: &BaseMotion, t: f64) -> BaseMotion {
    let mut b = *base;
    for k in 0..3 {
        b.angles[k] = base.angles[k] + base.rates[k] * t + 0.5 * base.accelerations[k] * t * t;
        b.rates[k] = base.rates[k] + base.accelerations[k] * t;
        b.velocity[k] = base.velocity[k] + base.acceleration[k] * t;
    }
    b
}

/// Central difference of `g` at 0 with one Richardson step: `(4 D(h/2) − D(h)) / 3`, error O(h⁴).
fn derivative(mut g: impl FnMut(f64) -> f64, h: f64) -> f64 {
    let mut d = |h: f64| (g(h) - g(-h)) / (2.0 * h);
    let (coarse, fine) = (d(h), d(h / 2.0));
    (4.0 * fine - coarse) / 3.0
}

/// `f` by finite differences of the Lagrangian: `f_i = ∂L/∂q_i − d/dt ∂L/∂q̇_i` at `q̈ = 0`, the
/// time derivative along `q(t) = q + q̇ t` and the base trajectory [`base_along`].
///
/// `L` is quadratic in `q̇` (K is, U does not depend on it), so `∂L/∂q̇_i = (L(q̇ + e_i) −
/// L(q̇ − e_i)) / 2` holds exactly (up to rounding) with a unit step.
fn bias_by_lagrangian(ne: &mut NewtonEuler, q: &[f64], qd: &[f64], base: &BaseMotion) -> Vec<f64> {
    let n = q.len();
    let mut out = vec![0.0; n];
    for i in 0..n {
        let dl_dq = derivative(
            |h| {
                let mut qh = q.to_vec();
                qh[i] += h;
                lagrangian(ne, &qh, qd, base)
            },
            1e-3,
        );
        let momentum_rate = derivative(
            |t| {
                let qt: Vec<f64> = q.iter().zip(qd).map(|(q, v)| q + v * t).collect();
                let bt = base_along(base, t);
                let (mut up, mut down) = (qd.to_vec(), qd.to_vec());
                up[i] += 1.0;
                down[i] -= 1.0;
                (lagrangian(ne, &qt, &up, &bt) - lagrangian(ne, &qt, &down, &bt)) / 2.0
            },
            1e-3,
        );
        out[i] = dl_dq - momentum_rate;
    }
    out
}

/// `J_ij = ∂²K/∂q̇_i ∂q̇_j` by second differences of `L` with unit steps (exact for a quadratic).
fn mass_matrix_by_lagrangian(
    ne: &mut NewtonEuler,
    q: &[f64],
    qd: &[f64],
    base: &BaseMotion,
) -> DMatrix<f64> {
    let n = q.len();
    let mut l = |di: (usize, f64), dj: (usize, f64)| {
        let mut v = qd.to_vec();
        v[di.0] += di.1;
        v[dj.0] += dj.1;
        lagrangian(ne, q, &v, base)
    };
    DMatrix::from_fn(n, n, |i, j| {
        (l((i, 1.0), (j, 1.0)) - l((i, 1.0), (j, -1.0)) - l((i, -1.0), (j, 1.0))
            + l((i, -1.0), (j, -1.0)))
            / 4.0
    })
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    for model in all_models() {
        let n = model.dof();
        let mut rng = verify::rng(1);
        let (mut j, mut f) = (DMatrix::zeros(n, n), DVector::zeros(n));
        for case in 0..100 {
            let c = verify::random_case(&model, &mut rng);
            backend(&model, &c.parameters)
                .mass_matrix_and_bias(&c.q, &c.qd, &c.base, &mut j, &mut f);
            let asym = (&j - j.transpose()).amax() / j.amax();
            assert!(
                asym < 1e-14,
                "{} case {case}: asymmetry {asym:e}\n{j}",
                model.name
            );
            let eigen = j.clone().symmetric_eigen().eigenvalues;
            assert!(
                eigen.min() > 0.0,
                "{} case {case}: eigenvalues {eigen}",
                model.name
            );
        }
    }
}

#[test]
fn kinetic_energy_is_half_qd_j_qd_on_fixed_base() {
    for model in all_models() {
        let n = model.dof();
        let mut rng = verify::rng(2);
        let (mut j, mut f) = (DMatrix::zeros(n, n), DVector::zeros(n));
        for case in 0..100 {
            let c = verify::random_case(&model, &mut rng);
            let base = BaseMotion {
                angles: c.base.angles,
                ..BaseMotion::FIXED
            };
            let mut ne = backend(&model, &c.parameters);
            ne.mass_matrix_and_bias(&c.q, &c.qd, &base, &mut j, &mut f);
            let qd = DVector::from_column_slice(&c.qd);
            let expected = 0.5 * qd.dot(&(&j * &qd));
            let k = ne.energies(&c.q, &c.qd, &base).kinetic;
            assert!(
                (k - expected).abs() <= 1e-13 * expected,
                "{} case {case}: K = {k}, ½ q̇ᵀJq̇ = {expected}",
                model.name
            );
        }
    }
}

#[test]
fn bias_matches_lagrangian_finite_differences_fixed_and_moving_base() {
    for model in all_models() {
        let n = model.dof();
        let mut rng = verify::rng(3);
        let (mut j, mut f) = (DMatrix::zeros(n, n), DVector::zeros(n));
        for case in 0..12 {
            let c = verify::random_case(&model, &mut rng);
            let fixed = BaseMotion {
                angles: c.base.angles,
                ..BaseMotion::FIXED
            };
            for (what, base) in [("fixed base", fixed), ("moving base", c.base)] {
                let mut ne = backend(&model, &c.parameters);
                ne.mass_matrix_and_bias(&c.q, &c.qd, &base, &mut j, &mut f);
                let expected = bias_by_lagrangian(&mut ne, &c.q, &c.qd, &base);
                let scale = f.amax().max(j.amax());
                let err = f
                    .iter()
                    .zip(&expected)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
                    / scale;
                assert!(
                    err < 1e-8,
                    "{} case {case}, {what}: rel error {err:e}\nf = {f}\nLagrangian: {expected:?}\nq = {:?}\nqd = {:?}\nbase = {:?}\nparams = {:?}",
                    model.name,
                    c.q,
                    c.qd,
                    base,
                    c.parameters
                );
            }
        }
    }
}

/// `J` from the Hessian of the energies with the full base motion and a random `d_b` (the root
/// joints' origins) equals Newton-Euler's `J`: `J` depends on neither.
#[test]
fn mass_matrix_is_independent_of_base_motion_and_root_origin() {
    for model in all_models() {
        let n = model.dof();
        let mut rng = verify::rng(4);
        let (mut j, mut f) = (DMatrix::zeros(n, n), DVector::zeros(n));
        for case in 0..20 {
            let c = verify::random_case(&model, &mut rng);
            let mut mechanism = model.mechanism(&c.parameters).unwrap();
            let mut ne = NewtonEuler::new(mechanism.clone());
            ne.mass_matrix_and_bias(&c.q, &c.qd, &c.base, &mut j, &mut f);
            // move every root joint (the gimbal's d_b) by a random offset
            let shift = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            for body in mechanism.bodies.iter_mut().filter(|b| b.parent.is_none()) {
                body.origin += shift;
            }
            let mut shifted = NewtonEuler::new(mechanism);
            let hessian = mass_matrix_by_lagrangian(&mut shifted, &c.q, &c.qd, &c.base);
            let err = (&hessian - &j).amax() / j.amax();
            assert!(
                err < 1e-9,
                "{} case {case}: rel error {err:e}\nNE J = {j}Hessian of K (moving base, shifted d_b) = {hessian}",
                model.name
            );
            let (mut j2, mut f2) = (DMatrix::zeros(n, n), DVector::zeros(n));
            shifted.mass_matrix_and_bias(&c.q, &c.qd, &BaseMotion::FIXED, &mut j2, &mut f2);
            assert!(
                (&j2 - &j).amax() <= 1e-14 * j.amax(),
                "{} case {case}: J changed with d_b / base motion",
                model.name
            );
        }
    }
}

/// Power balance on a fixed base, `d(K + U)/dt = q̇ · Ξ`: integrate `J q̈ = Ξ(t) + f` with RK4
/// together with the work `W' = q̇ · Ξ`, then `E(T) − E(0) = W(T)` up to the integration error
/// (RK4, h = 5e-4 s: O(h⁴)). `Ξ_i(t) = J_ii(q0) A_i sin(ω_i t + φ_i)` keeps accelerations moderate.
#[test]
fn power_balance_on_fixed_base() {
    for model in all_models() {
        let n = model.dof();
        let mut rng = verify::rng(5);
        let mut ne = backend(&model, &model.default_values());
        let base = BaseMotion {
            angles: [0.3, -0.2, 0.5],
            ..BaseMotion::FIXED
        };
        let (q0, qd0) = verify::random_state(n, &mut rng);
        let qd0: Vec<f64> = qd0.iter().map(|v| v / 3.0).collect();
        let (mut j, mut f) = (DMatrix::zeros(n, n), DVector::zeros(n));
        ne.mass_matrix_and_bias(&q0, &qd0, &base, &mut j, &mut f);
        let amplitude: Vec<f64> = (0..n)
            .map(|i| j[(i, i)] * rng.random_range(-3.0..3.0))
            .collect();
        let omega: Vec<f64> = (0..n).map(|_| rng.random_range(1.0..6.0)).collect();
        let phase: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..6.0)).collect();
        let torque = |t: f64, i: usize| amplitude[i] * (omega[i] * t + phase[i]).sin();
        let mut solver = ForwardDynamics::new(n);
        let mut qdd = DVector::zeros(n);
        // state y = [q, q̇, W]
        let mut rhs = |t: f64, y: &[f64], dy: &mut [f64]| {
            let (q, qd) = (&y[..n], &y[n..2 * n]);
            ne.mass_matrix_and_bias(q, qd, &base, &mut j, &mut f);
            let xi: Vec<f64> = (0..n).map(|i| torque(t, i)).collect();
            solver.solve(&j, &xi, &f, &mut qdd).unwrap();
            dy[..n].copy_from_slice(qd);
            dy[n..2 * n].copy_from_slice(qdd.as_slice());
            dy[2 * n] = (0..n).map(|i| qd[i] * xi[i]).sum();
        };
        let mut y: Vec<f64> = q0.iter().chain(&qd0).copied().chain([0.0]).collect();
        let (h, steps) = (5e-4, 2000);
        let m = y.len();
        let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
            vec![0.0; m],
            vec![0.0; m],
            vec![0.0; m],
            vec![0.0; m],
            vec![0.0; m],
        );
        for step in 0..steps {
            let t = step as f64 * h;
            rhs(t, &y, &mut k1);
            (0..m).for_each(|k| tmp[k] = y[k] + 0.5 * h * k1[k]);
            rhs(t + 0.5 * h, &tmp, &mut k2);
            (0..m).for_each(|k| tmp[k] = y[k] + 0.5 * h * k2[k]);
            rhs(t + 0.5 * h, &tmp, &mut k3);
            (0..m).for_each(|k| tmp[k] = y[k] + h * k3[k]);
            rhs(t + h, &tmp, &mut k4);
            (0..m).for_each(|k| y[k] += h / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]));
        }
        let e0 = ne.energies(&q0, &qd0, &base);
        let e1 = ne.energies(&y[..n], &y[n..2 * n], &base);
        let (delta, work) = (
            (e1.kinetic + e1.potential) - (e0.kinetic + e0.potential),
            y[2 * n],
        );
        let scale = work.abs().max(delta.abs()).max(e0.kinetic + e1.kinetic);
        assert!(
            (delta - work).abs() < 1e-9 * scale,
            "{}: ΔE = {delta:e}, ∫q̇·Ξ = {work:e}, scale {scale:e}",
            model.name
        );
        assert!(
            work.abs() > 1e-6 * scale,
            "{}: the torques did no work ({work:e}); the test would be empty",
            model.name
        );
    }
}

/// The base angular velocity for the thesis's sequence equals (2.13) as printed, and for every
/// sequence `ᴳṪ⁰ = ᴳT⁰ [ω₀]×`; its rate and the acceleration input agree with finite differences.
#[test]
fn base_angular_velocity_matches_thesis_2_13_and_finite_differences() {
    let mut rng = verify::rng(6);
    for sequence in [[0, 2, 1], [2, 1, 0], [0, 1, 0], [1, 0, 2]] {
        let text = format!(
            "name = \"one\"\n[base]\nsequence = [\"{}\", \"{}\", \"{}\"]\n[[bodies]]\nname = \"b\"\nparent = \"base\"\nmass = 1.0\ninertia = {{ xx = 1.0, yy = 1.0, zz = 1.0 }}\njoint = {{ coordinate = \"q\", axis = \"z\" }}\n",
            ["x", "y", "z"][sequence[0]],
            ["x", "y", "z"][sequence[1]],
            ["x", "y", "z"][sequence[2]]
        );
        let model = Model::from_toml_str(&text, "one.toml").unwrap();
        let mechanism = model.mechanism(&[]).unwrap();
        for _ in 0..20 {
            let base = verify::random_base_motion(&mut rng);
            let root = RootMotion::from_base(&mechanism, &base);
            let w = root.angular_velocity;
            if sequence == [0, 2, 1] {
                let ([_, psi, gamma], [dd, dp, dg]) = (base.angles, base.rates);
                let thesis = Vector3::new(
                    dd * psi.cos() * gamma.cos() - dp * gamma.sin(),
                    -dd * psi.sin() + dg,
                    dd * psi.cos() * gamma.sin() + dp * gamma.cos(),
                ); // (2.13)
                assert!((w - thesis).norm() < 1e-14, "{w} vs (2.13) {thesis}");
            }
            let h = 1e-5;
            let t = |s: f64| base_orientation(&sequence, &base_along(&base, s).angles);
            let t_dot = (t(h) - t(-h)) / (2.0 * h);
            let skew: Matrix3<f64> = t(0.0).transpose() * t_dot;
            let w_fd = Vector3::new(skew[(2, 1)], skew[(0, 2)], skew[(1, 0)]);
            assert!(
                (w - w_fd).norm() < 1e-8 * (1.0 + w.norm()),
                "sequence {sequence:?}: {w} vs {w_fd}"
            );
            let wd_fd = (RootMotion::from_base(&mechanism, &base_along(&base, h)).angular_velocity
                - RootMotion::from_base(&mechanism, &base_along(&base, -h)).angular_velocity)
                / (2.0 * h);
            assert!(
                (root.angular_acceleration - wd_fd).norm() < 1e-7 * (1.0 + wd_fd.norm()),
                "sequence {sequence:?}"
            );
            let a = t(0.0).transpose()
                * (Vector3::from(base.acceleration) + Vector3::new(0.0, 0.0, 9.81));
            assert!((root.linear_acceleration - a).norm() < 1e-13 * a.norm());
        }
    }
}

/// docs/conventions.md, "Readings of the thesis": sibling joints do not couple,
/// `J[α,α_m] = J[α_m,β] = J[α_m,β_m] = J[β,β_m] = 0`, and `J` depends on `β, β_m` only.
#[test]
fn gimbal_mass_matrix_structure() {
    let model = load("models/gimbal.toml");
    let mut rng = verify::rng(7);
    let (mut j, mut f, mut j2) = (
        DMatrix::zeros(4, 4),
        DVector::zeros(4),
        DMatrix::zeros(4, 4),
    );
    for _ in 0..50 {
        let c = verify::random_case(&model, &mut rng);
        let mut ne = backend(&model, &c.parameters);
        ne.mass_matrix_and_bias(&c.q, &c.qd, &c.base, &mut j, &mut f);
        for (r, s) in [(0, 1), (1, 2), (1, 3), (2, 3)] {
            assert_eq!(j[(r, s)], 0.0, "J[{r},{s}]\n{j}");
            assert_eq!(j[(s, r)], 0.0, "J[{s},{r}]\n{j}");
        }
        let mut q = c.q.clone();
        q[0] += rng.random_range(-3.0..3.0);
        q[1] += rng.random_range(-3.0..3.0);
        ne.mass_matrix_and_bias(&q, &c.qd, &c.base, &mut j2, &mut f);
        assert!(
            (&j2 - &j).amax() < 1e-14 * j.amax(),
            "J changed with alpha, alpha_m"
        );
    }
}
