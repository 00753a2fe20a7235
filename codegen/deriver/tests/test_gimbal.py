"""The gimbal's equations: identities and the structure docs/conventions.md states."""

import casadi as ca
import numpy as np
import pytest
from conftest import GIMBAL_PARAMETER_NAMES, call, defaults, referenced_gimbal_parameters

from eomgen_deriver.derive import derive_by
from eomgen_deriver.ir import casadi_op_count
from eomgen_deriver.kinematics import base_angular_velocity


def random_state(rng, n=4):
    q = rng.uniform(-np.pi, np.pi, n)
    qd = rng.uniform(-3, 3, n)
    base = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 3), rng.uniform(-5, 5, 3),
                           rng.uniform(-2, 2, 3), rng.uniform(-5, 5, 3)])
    return q, qd, base


def test_parameters_are_the_referenced_ones_in_file_order(gimbal_parametric):
    names = [n for n, _ in gimbal_parametric.parameters]
    assert names == referenced_gimbal_parameters()
    assert set(names) <= set(GIMBAL_PARAMETER_NAMES)
    assert gimbal_parametric.functions[0].sparsity_in(3).numel() == len(names)


def test_mass_matrix_symmetric_positive_definite(gimbal_parametric):
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, qd, base = random_state(rng)
        p = defaults(gimbal_parametric) * (1 + 0.2 * rng.uniform(-1, 1, len(gimbal_parametric.parameters)))
        J, _ = call(gimbal_parametric.functions[0], q, qd, base, p)
        np.testing.assert_array_equal(J, J.T)
        assert np.linalg.eigvalsh(J).min() > 0


def test_structural_zeros_and_dependencies(gimbal_parametric):
    # docs/conventions.md: sibling joints do not couple, J[α,α_m] = J[α_m,β] = J[α_m,β_m] = J[β,β_m] = 0
    # structurally; J depends on β, β_m only (not on α, α_m, q̇ or the base motion).
    fn = gimbal_parametric.functions[0]
    rows, cols = fn.sparsity_out(0).get_triplet()
    entries = set(zip(rows, cols))
    for i, j in [(0, 1), (1, 2), (1, 3), (2, 3)]:
        assert (i, j) not in entries and (j, i) not in entries
    assert {(0, 0), (1, 1), (2, 2), (3, 3), (0, 2), (0, 3)} <= entries
    J, f = gimbal_parametric.outputs[0]
    q, qd, base, _ = gimbal_parametric.inputs
    assert [ca.depends_on(J, q[k]) for k in range(4)] == [False, False, True, True]
    assert not ca.depends_on(J, qd) and not ca.depends_on(J, base)
    assert all(ca.depends_on(f, q[k]) for k in (2, 3)) and ca.depends_on(f, base)


def test_bias_costs_several_times_the_mass_matrix(gimbal_model):
    # docs/conventions.md: f is about nine times J in operations (the moving-base terms), on the
    # thesis's Lagrange route (the traced Newton-Euler route needs far fewer for f)
    for mod in (derive_by(gimbal_model, mode, "lagrange") for mode in ("parametric", "fixed")):
        J, f = mod.outputs[0]
        ops_J = casadi_op_count(ca.Function("J", mod.inputs, [ca.cse(J)]))
        ops_f = casadi_op_count(ca.Function("f", mod.inputs, [ca.cse(f)]))
        assert 5 <= ops_f / ops_J <= 15, (ops_J, ops_f)


def test_fixed_equals_parametric_at_defaults(gimbal_parametric, gimbal_fixed):
    rng = np.random.default_rng(2)
    p = defaults(gimbal_parametric)
    for _ in range(10):
        q, qd, base = random_state(rng)
        for k in range(2):
            a = call(gimbal_parametric.functions[k], q, qd, base, p)
            b = call(gimbal_fixed.functions[k], q, qd, base, [])
            for x, y in zip(a, b):
                np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-15)


def test_kinetic_energy_is_quadratic_form_on_a_fixed_base(gimbal_parametric):
    # base at rest (any fixed orientation): K = ½ q̇ᵀ J q̇ (2.50)
    rng = np.random.default_rng(3)
    p = defaults(gimbal_parametric)
    for _ in range(10):
        q, qd, _ = random_state(rng)
        base = np.zeros(15)
        base[0:3] = rng.uniform(-1, 1, 3)
        J, _ = call(gimbal_parametric.functions[0], q, qd, base, p)
        K, _ = call(gimbal_parametric.functions[1], q, qd, base, p)
        assert K[0, 0] == pytest.approx(0.5 * qd @ J @ qd, rel=1e-13)


def lagrangian(mod, p):
    E = mod.functions[1]

    def L(q, qd, base):
        K, U = E(q, qd, base, p)
        return float(K) - float(U)

    return L


def test_bias_against_finite_differences_of_the_lagrangian(gimbal_parametric):
    # f = ∂L/∂q − d/dt(∂L/∂q̇)|_{q̈=0}, evaluated numerically from L alone: ∂L/∂q̇ by central
    # differences (exact up to rounding, L is quadratic in q̇), d/dt along the path
    # q(t) = q + q̇ t, a(t) = a + ȧ t + ½ ä t², ȧ(t) = ȧ + ä t, v_a(t) = v_a + a_a t, by a
    # fourth-order central difference in t; ∂L/∂q by central differences.
    rng = np.random.default_rng(4)
    p = defaults(gimbal_parametric) * (1 + 0.2 * rng.uniform(-1, 1, len(gimbal_parametric.parameters)))
    L = lagrangian(gimbal_parametric, p)
    for _ in range(3):
        q, qd, base = random_state(rng)
        _, f = call(gimbal_parametric.functions[0], q, qd, base, p)

        def at(t):
            b = base.copy()
            b[0:3] = base[0:3] + base[3:6] * t + 0.5 * base[6:9] * t * t
            b[3:6] = base[3:6] + base[6:9] * t
            b[9:12] = base[9:12] + base[12:15] * t
            return q + qd * t, b

        def momentum(t):
            qt, bt = at(t)
            e = 1e-3
            return np.array([(L(qt, qd + e * np.eye(4)[k], bt) - L(qt, qd - e * np.eye(4)[k], bt)) / (2 * e) for k in range(4)])

        h = 1e-3
        dpdt = (-momentum(2 * h) + 8 * momentum(h) - 8 * momentum(-h) + momentum(-2 * h)) / (12 * h)
        e = 1e-5
        dLdq = np.array([(L(q + e * np.eye(4)[k], qd, base) - L(q - e * np.eye(4)[k], qd, base)) / (2 * e) for k in range(4)])
        np.testing.assert_allclose(f[:, 0], dLdq - dpdt, rtol=1e-6, atol=1e-8 * np.abs(f).max())


def test_base_angular_velocity_is_thesis_2_13():
    # (2.13) for ᴳT⁰ = Rx(δ) Rz(ψ) Ry(γ):
    # ω₀ = [δ̇ cos ψ cos γ − ψ̇ sin γ, −δ̇ sin ψ + γ̇, δ̇ cos ψ sin γ + ψ̇ cos γ]
    a = ca.SX.sym("a", 3)
    r = ca.SX.sym("r", 3)
    w = ca.Function("w", [a, r], [base_angular_velocity((0, 2, 1), a, r)])
    d, ps, g = 0.3, -0.7, 1.1
    dd, psd, gd = 0.5, 1.3, -0.8
    expected = [dd * np.cos(ps) * np.cos(g) - psd * np.sin(g), -dd * np.sin(ps) + gd, dd * np.cos(ps) * np.sin(g) + psd * np.cos(g)]
    np.testing.assert_allclose(np.array(w([d, ps, g], [dd, psd, gd])).ravel(), expected, rtol=1e-14)
