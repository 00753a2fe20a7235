"""The energies of the gimbal on a moving base against an independent numeric computation.

Independent forward kinematics in numpy from the model's numbers: orientation `ᴳR_i(t) =
ᴳT⁰(a(t)) ⁰R_p R_axis(θ_i)`, centre of mass `r_i(t) = p_a(t) + ᴳT⁰ (o_i + ⁰R_i c_i)` along the
path q(t) = q + q̇ t, a(t) = a + ȧ t + ½ ä t², p_a(t) = v_a t + ½ a_a t²; velocities by
fourth-order central differences in t, angular velocity from `[ω]× = ᴳR_iᵀ dᴳR_i/dt` (body frame).
Then `K = Σ ½ m |ṙ|² + ½ ωᵀ I ω` and `U = Σ m g ẑ·ᴳT⁰ (r_i − o_root(i))` (docs/model-format.md).
"""

import numpy as np
from conftest import call, defaults

from eomgen_deriver.model import Literal


def rot(axis, angle):
    """Active rotation about the unit vector `axis` (Rodrigues)."""
    n = np.asarray(axis, float)
    k = np.array([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])
    return np.cos(angle) * np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * np.outer(n, n)


def numeric_energies(model, values, q, qd, base):
    val = lambda s: s.value if isinstance(s, Literal) else values[s.index]  # noqa: E731
    seq = model.base.sequence
    g = val(model.base.gravity)

    def frames(t):
        a = base[0:3] + base[3:6] * t + 0.5 * base[6:9] * t * t
        p_a = base[9:12] * t + 0.5 * base[12:15] * t * t
        g_T_0 = rot(np.eye(3)[seq[0]], a[0]) @ rot(np.eye(3)[seq[1]], a[1]) @ rot(np.eye(3)[seq[2]], a[2])
        out = []
        for i, b in enumerate(model.bodies):
            theta = q[i] + qd[i] * t
            origin = np.array([val(s) for s in b.origin])
            if b.parent is None:
                R_p, o_p, o_root = np.eye(3), np.zeros(3), origin
            else:
                R_p, o_p, _, o_root = out[b.parent]
            R_i = R_p @ rot(b.axis, theta)
            o_i = o_p + R_p @ origin
            r_i = o_i + R_i @ np.array([val(s) for s in b.com])
            out.append((R_i, o_i, (p_a + g_T_0 @ r_i, g_T_0 @ R_i, g_T_0 @ (r_i - o_root)), o_root))
        return [x[2] for x in out]

    h = 1e-4
    samples = {s: frames(s * h) for s in (-2, -1, 0, 1, 2)}
    K = U = 0.0
    for i, b in enumerate(model.bodies):
        if b.massless:
            continue
        d = lambda k: (-samples[2][i][k] + 8 * samples[1][i][k] - 8 * samples[-1][i][k] + samples[-2][i][k]) / (12 * h)  # noqa: E731
        v, R_dot = d(0), d(1)
        R = samples[0][i][1]
        w = R.T @ R_dot
        omega = np.array([w[2, 1] - w[1, 2], w[0, 2] - w[2, 0], w[1, 0] - w[0, 1]]) / 2
        xx, yy, zz, xy, xz, yz = (val(s) for s in b.inertia)
        inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        m = val(b.mass)
        K += 0.5 * m * v @ v + 0.5 * omega @ inertia @ omega
        U += m * g * samples[0][i][2][2]
    return K, U


def test_gimbal_energies_on_a_moving_base(gimbal_model, gimbal_parametric):
    rng = np.random.default_rng(5)
    used = gimbal_model.mechanism_parameters()
    for _ in range(5):
        p = defaults(gimbal_parametric) * (1 + 0.2 * rng.uniform(-1, 1, len(gimbal_parametric.parameters)))
        values = gimbal_model.default_values()
        for k, i in enumerate(used):
            values[i] = p[k]
        q, qd = rng.uniform(-np.pi, np.pi, 4), rng.uniform(-3, 3, 4)
        base = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 3), rng.uniform(-5, 5, 3),
                               rng.uniform(-2, 2, 3), rng.uniform(-5, 5, 3)])
        K, U = call(gimbal_parametric.functions[1], q, qd, base, p)
        K_num, U_num = numeric_energies(gimbal_model, values, q, qd, base)
        assert abs(K[0, 0] - K_num) <= 1e-9 * abs(K_num), (K[0, 0], K_num)
        assert abs(U[0, 0] - U_num) <= 1e-12 * max(1.0, abs(U_num)), (U[0, 0], U_num)
