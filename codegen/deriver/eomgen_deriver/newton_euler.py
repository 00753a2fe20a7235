"""The Newton-Euler route: `J` by the composite-rigid-body algorithm and `f = −τ(q, q̇, q̈ = 0)` by
the recursive Newton-Euler algorithm, both traced on CasADi SX instead of differentiating `L`.

The Lagrange route's op count grows as n² with the number of joints through the derivatives of a
dense `L`; these recursions cost O(n) for `f` and O(n·depth) for `J`, which wins on long chains.
The two routes are independent derivations of the same equations; the tests hold them to each
other at roundoff. Frames and conventions are those of `kinematics.py` (docs/conventions.md).

Joints (docs/model-format.md): links of the moving tree (`tree.py`: fixed joints welded away);
a prismatic link does not turn, its joint point moves along the axis, `τ_i = n_i · F_i` (the
force, not the moment), and its column of `J` starts from the subtree sliding along the axis.

Moving base, as the flexible-manipulator paper's recursion (appendix (1.1)-(1.28)) with the base
as body 0: `ω₀` from (2.13), `ω̇₀ = dω₀/dt` by the chain rule through the base angles and rates,
and the base point a accelerating at `⁰T^G (a_a + g ẑ_G)`, gravity entering as an upward
acceleration of the base.
"""

import casadi as ca

from .kinematics import base_angular_velocity, base_rotation
from .lagrange import energies
from .tree import joint_origin, joint_rotation, moving_tree


def _vec(resolve, v):
    return ca.vertcat(*[resolve(s) for s in v])


def _inertia(resolve, b):
    xx, yy, zz, xy, xz, yz = (resolve(s) for s in b.inertia)
    return ca.vertcat(ca.horzcat(xx, xy, xz), ca.horzcat(xy, yy, yz), ca.horzcat(xz, yz, zz))


def _origin(resolve, b, coordinate):
    """The joint point of link `b` in its parent's frame (moved by the coordinate if prismatic)."""
    if b.joint_type == "prismatic":
        return joint_origin(b, coordinate, resolve)
    return _vec(resolve, b.origin)


def q_zero_accelerations(model, sym, resolve, rotations, links):
    """The forward pass of RNEA at `q̈ = 0` with gravity and base motion on: per link its angular
    velocity, angular acceleration, joint-point acceleration, and the force and moment (about its
    joint point) its own mass needs for them, frame i (fresh lists: the caller may sum into them).
    """
    seq = model.base.sequence
    g = resolve(model.base.gravity)
    g_T_0 = base_rotation(seq, sym.base_angles)
    omega_0 = base_angular_velocity(seq, sym.base_angles, sym.base_rates)
    domega_0 = ca.jtimes(
        omega_0,
        ca.vertcat(sym.base_angles, sym.base_rates),
        ca.vertcat(sym.base_rates, sym.base_accelerations),
    )
    acc_0 = ca.mtimes(g_T_0.T, sym.a_a + ca.vertcat(0, 0, g))
    n = len(links)
    omega, domega, acc = [None] * n, [None] * n, [None] * n
    force, moment = [None] * n, [None] * n
    # forward pass: velocities and accelerations, parents first
    for i, b in enumerate(links):
        if b.parent is None:
            w_p, dw_p, a_p = omega_0, domega_0, acc_0
        else:
            w_p, dw_p, a_p = omega[b.parent], domega[b.parent], acc[b.parent]
        r_t = rotations[i].T  # ⁱT^p
        o = _origin(resolve, b, sym.q[i])
        axis_rate = ca.DM(list(b.axis)) * sym.qd[i]
        if b.joint_type == "prismatic":
            omega[i] = ca.mtimes(r_t, w_p)
            domega[i] = ca.mtimes(r_t, dw_p)
            acc[i] = ca.mtimes(r_t, a_p + ca.cross(dw_p, o) + ca.cross(w_p, ca.cross(w_p, o))) + 2 * ca.cross(
                omega[i], axis_rate
            )  # joint point, Coriolis of the sliding
        else:
            omega[i] = ca.mtimes(r_t, w_p) + axis_rate  # angular velocity
            domega[i] = ca.mtimes(r_t, dw_p) + ca.cross(omega[i], axis_rate)  # angular acceleration, q̈ = 0
            acc[i] = ca.mtimes(r_t, a_p + ca.cross(dw_p, o) + ca.cross(w_p, ca.cross(w_p, o)))  # joint point
        if b.massless:
            force[i], moment[i] = ca.SX.zeros(3, 1), ca.SX.zeros(3, 1)
            continue
        m, c, inertia = resolve(b.mass), _vec(resolve, b.com), _inertia(resolve, b)
        acc_c = acc[i] + ca.cross(domega[i], c) + ca.cross(omega[i], ca.cross(omega[i], c))
        force[i] = m * acc_c  # Newton
        moment[i] = ca.mtimes(inertia, domega[i]) + ca.cross(omega[i], ca.mtimes(inertia, omega[i]))  # Euler
        moment[i] = moment[i] + ca.cross(c, force[i])  # about the joint point
    return omega, domega, acc, force, moment


def bias(model, sym, resolve, rotations, links):
    """`f = −τ(q, q̇, 0)`: RNEA with gravity and base motion on."""
    force, moment = q_zero_accelerations(model, sym, resolve, rotations, links)[3:5]
    n = len(links)
    # backward pass: forces and moments, children first; τ_i = n_i · moment_i
    tau = [None] * n
    for i in reversed(range(n)):
        b = links[i]
        tau[i] = ca.dot(ca.DM(list(b.axis)), force[i] if b.joint_type == "prismatic" else moment[i])
        if b.parent is not None:
            r, o = rotations[i], _origin(resolve, b, sym.q[i])
            f_p = ca.mtimes(r, force[i])
            force[b.parent] = force[b.parent] + f_p
            moment[b.parent] = moment[b.parent] + ca.mtimes(r, moment[i]) + ca.cross(o, f_p)
    return -ca.vertcat(*tau)


def mass_matrix(model, sym, resolve, rotations, links):
    """`J` by the composite-rigid-body algorithm: each subtree's mass, first moment and inertia about
    its joint point, then the torque that a unit acceleration of joint i needs at i and at every
    ancestor."""
    n = len(links)
    mass, first, inertia = [None] * n, [None] * n, [None] * n
    eye = ca.DM.eye(3)
    for i, b in enumerate(links):
        if b.massless:
            mass[i], first[i], inertia[i] = ca.SX(0), ca.SX.zeros(3, 1), ca.SX.zeros(3, 3)
            continue
        m, c = resolve(b.mass), _vec(resolve, b.com)
        mass[i] = ca.SX(m)
        first[i] = m * c
        inertia[i] = _inertia(resolve, b) + m * (ca.dot(c, c) * eye - ca.mtimes(c, c.T))  # about the joint point
    # composite bodies, children into parents: parallel-axis theorem about the parent's joint point
    for i in reversed(range(n)):
        p = links[i].parent
        if p is None:
            continue
        r, o = rotations[i], _origin(resolve, links[i], sym.q[i])
        h = ca.mtimes(r, first[i])
        moved = (
            ca.mtimes([r, inertia[i], r.T])
            + mass[i] * (ca.dot(o, o) * eye - ca.mtimes(o, o.T))
            + 2 * ca.dot(o, h) * eye
            - ca.mtimes(o, h.T)
            - ca.mtimes(h, o.T)
        )
        mass[p] = mass[p] + mass[i]
        first[p] = first[p] + h + mass[i] * o
        inertia[p] = inertia[p] + moved
    J = ca.SX.zeros(n, n)
    for i, b in enumerate(links):
        axis = ca.DM(list(b.axis))
        if b.joint_type == "prismatic":
            force = mass[i] * axis  # unit q̈_i: the subtree slides along the axis
            moment = ca.cross(first[i], axis)
            J[i, i] = ca.dot(axis, force)
        else:
            force = ca.cross(axis, first[i])  # unit q̈_i: the subtree turns about the axis through i
            moment = ca.mtimes(inertia[i], axis)
            J[i, i] = ca.dot(axis, moment)
        j, k = i, b.parent
        while k is not None:
            r, o = rotations[j], _origin(resolve, links[j], sym.q[j])
            force = ca.mtimes(r, force)
            moment = ca.mtimes(r, moment) + ca.cross(o, force)
            along = force if links[k].joint_type == "prismatic" else moment
            J[k, i] = ca.dot(ca.DM(list(links[k].axis)), along)
            J[i, k] = J[k, i]
            j, k = k, links[k].parent
    return J


def mass_matrix_and_bias(model, sym, resolve):
    """`(J, f, K, U)` by the composite-rigid-body and recursive Newton-Euler algorithms."""
    links = moving_tree(model, resolve).links
    rotations = [joint_rotation(b, sym.q[i]) for i, b in enumerate(links)]
    K, U = energies(model, sym, resolve)
    return (
        mass_matrix(model, sym, resolve, rotations, links),
        bias(model, sym, resolve, rotations, links),
        K,
        U,
    )
