"""The Lagrange route: `J q̈ = Ξ + f` from `L = K − U`, (2.12)-(2.54).

- `K = Σ ½ m_i v_c,iᵀ v_c,i + ½ ω_iᵀ I_i ω_i` (2.14), (2.19), (2.23), (2.27), moving base included;
- `U = Σ m_i g h_i` (2.34)-(2.49), constants dropped;
- `J = ∂²L/∂q̇²` (2.50)-(2.54), structural zeros kept;
- `f = ∂L/∂q − d/dt(∂L/∂q̇)|_{q̈=0}`, the total time derivative running by the chain rule through
  q (rate q̇), the base angles (rate: angle rates), the angle rates (rate: angle accelerations)
  and v_a (rate: a_a).
Massless bodies carry the kinematics on but contribute no energy.
"""

import casadi as ca

from .kinematics import kinematics
from .tree import moving_tree


def energies(model, sym, resolve):
    """Kinetic and potential energy `(K, U)` of the whole tree."""
    kin = kinematics(model, sym.q, sym.qd, sym.base_angles, sym.base_rates, sym.v_a, resolve)
    g = resolve(model.base.gravity)
    K = ca.SX(0)
    U = ca.SX(0)
    for b, k in zip(moving_tree(model, resolve).links, kin):
        if b.massless:
            continue
        m = resolve(b.mass)
        xx, yy, zz, xy, xz, yz = (resolve(s) for s in b.inertia)
        inertia = ca.vertcat(ca.horzcat(xx, xy, xz), ca.horzcat(xy, yy, yz), ca.horzcat(xz, yz, zz))
        w = k.angular_velocity
        K = K + 0.5 * m * ca.dot(k.com_velocity, k.com_velocity) + 0.5 * ca.dot(w, ca.mtimes(inertia, w))
        U = U + m * g * k.com_height
    return K, U


def mass_matrix_and_bias(model, sym, resolve):
    """`(J, f, K, U)` by Lagrange's equations."""
    K, U = energies(model, sym, resolve)
    L = K - U
    dL_dqd = ca.gradient(L, sym.qd)
    J = ca.jacobian(dL_dqd, sym.qd)
    # d/dt (∂L/∂q̇) with q̈ = 0: forward derivative along the prescribed and the state rates
    x = ca.vertcat(sym.q, sym.base_angles, sym.base_rates, sym.v_a)
    xdot = ca.vertcat(sym.qd, sym.base_rates, sym.base_accelerations, sym.a_a)
    ddt_dL_dqd = ca.jtimes(dL_dqd, x, xdot)
    f = ca.gradient(L, sym.q) - ddt_dL_dqd
    return J, f, K, U
