"""Forward dynamics directly: `q̈` with `J q̈ = Ξ + f` by the articulated-body algorithm
(Featherstone's ABA), traced on CasADi SX, without forming `J` or factoring it.

Frames, signs and inputs are those of the traced Newton-Euler route (`newton_euler.py`): every
quantity of link i in frame i, moments about its joint point o_i (the frame's origin), the base
motion and gravity as the base's acceleration. Spatial vectors are `[angular; linear]` pairs of
3-vectors (docs/conventions.md; symbols in NOTATION.md, "Articulated-body algorithm").

The accelerations of the bodies are split in two. The part at `q̈ = 0` (velocity products, base
motion, gravity) is the forward pass of the Newton-Euler route, and its body wrenches `p_i` (moment
about o_i, force) are `bias`'s before they are summed: with `τ = −f` at `q̈ = 0`. What `q̈` adds,
`Δ_i = (Δω̇_i, Δa_i)`, is linear in `q̈` and free of velocities, so it moves between frames as a
rigid-body acceleration: `Δ_i = X_i Δ_p + S_i q̈_i` with `X_i Δ = (ⁱT^p Δω̇, ⁱT^p (Δa − o_i × Δω̇))`
and the joint's motion subspace `S_i = (n_i, 0)` (revolute) or `(0, n_i)` (prismatic); each body
answers with the wrench `p_i + I_i Δ_i`, `I_i` its spatial inertia about o_i. The joint equation
`S_iᵀ (wrench of the subtree at i) = Ξ_i` is `J q̈ − f = Ξ`, the model's equation.

Then the three passes of the algorithm:
1. outwards: the velocity-product accelerations and `p_i` (as `bias`);
2. inwards: the articulated inertia `Iᴬ_i = I_i + Σ_children X_cᵀ (Iᴬ_c − U_c U_cᵀ / D_c) X_c` and
   bias `pᴬ_i = p_i + Σ_children X_cᵀ (pᴬ_c + U_c u_c / D_c)`, with `U_i = Iᴬ_i S_i`,
   `D_i = S_iᵀ U_i` and `u_i = Ξ_i − S_iᵀ pᴬ_i`;
3. outwards: `q̈_i = (u_i − U_iᵀ X_i Δ_p) / D_i`, `Δ_i = X_i Δ_p + S_i q̈_i`, the base's `Δ` zero (its
   motion is prescribed).
Its cost is O(n) in the number of links against the O(n·depth) of `J`, the O(n) of `f` and the
O(n³) factorization of `J`; `emit_forward_dynamics` decides by the operation counts whether a
module gets it.
"""

import casadi as ca

from .newton_euler import _inertia, _origin, _vec, q_zero_accelerations
from .tree import joint_rotation, moving_tree


def _cross_matrix(v) -> ca.SX:
    """`[v×]`: `[v×] w = v × w`."""
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def _symmetric(m: ca.SX) -> ca.SX:
    """`m` from its upper triangle (the lower entries the same expressions, never computed)."""
    return ca.triu(m) + ca.triu(m, False).T


def _spatial_inertia(resolve, b):
    """The 6 × 6 spatial inertia of link `b` about its joint point, in its frame: the blocks
    `(I_o, m [c×]; −m [c×], m E)` of `(moment, force) = I (Δω̇, Δa)`."""
    if b.massless:
        return ca.SX.zeros(6, 6)
    m, c = resolve(b.mass), _vec(resolve, b.com)
    eye = ca.DM.eye(3)
    i_o = _inertia(resolve, b) + m * (ca.dot(c, c) * eye - ca.mtimes(c, c.T))
    mc = m * _cross_matrix(c)
    return _symmetric(ca.vertcat(ca.horzcat(i_o, mc), ca.horzcat(-mc, m * eye)))


def _to_parent_inertia(inertia, r, o):
    """`Xᵀ I X`: an inertia about the child's joint point in its frame, as the parent sees it
    (about the parent's joint point, parent components); `r = ᵖR_i`, `o` the child's joint point
    in the parent's frame. Rotated first, then moved by `o` (the blocks written out:
    `A' − B'[o×] − (B'[o×])ᵀ − [o×]C'[o×]`, `B' + [o×]C'`, `C'`)."""
    a, b, c = inertia[0:3, 0:3], inertia[0:3, 3:6], inertia[3:6, 3:6]
    a = _symmetric(ca.mtimes([r, a, r.T]))
    b = ca.mtimes([r, b, r.T])
    c = _symmetric(ca.mtimes([r, c, r.T]))
    ox = _cross_matrix(o)
    b_ox = ca.mtimes(b, ox)
    b_moved = b + ca.mtimes(ox, c)
    a_moved = _symmetric(a - b_ox - b_ox.T - ca.mtimes([ox, c, ox]))
    return _symmetric(ca.vertcat(ca.horzcat(a_moved, b_moved), ca.horzcat(b_moved.T, c)))


def _to_parent_wrench(w, r, o):
    """`Xᵀ w`: a wrench (moment about the child's joint point, force; child components) about the
    parent's joint point in parent components."""
    force = ca.mtimes(r, w[3:6])
    return ca.vertcat(ca.mtimes(r, w[0:3]) + ca.cross(o, force), force)


def _to_child_motion(d, r, o):
    """`X Δ`: a rigid-body acceleration increment (angular, linear at the parent's joint point;
    parent components) at the child's joint point in child components."""
    dw = d[0:3]
    return ca.vertcat(ca.mtimes(r.T, dw), ca.mtimes(r.T, d[3:6] - ca.cross(o, dw)))


def _subspace(b):
    axis = ca.DM(list(b.axis))
    zero = ca.DM.zeros(3, 1)
    return ca.vertcat(zero, axis) if b.joint_type == "prismatic" else ca.vertcat(axis, zero)


def forward_dynamics(model, sym, resolve, xi) -> ca.SX:
    """`q̈` with `J q̈ = Ξ + f` (`xi` the symbol of `Ξ`, n) by the articulated-body algorithm."""
    links = moving_tree(model, resolve).links
    n = len(links)
    rotations = [joint_rotation(b, sym.q[i]) for i, b in enumerate(links)]
    origins = [_origin(resolve, b, sym.q[i]) for i, b in enumerate(links)]
    # pass 1: the wrenches at q̈ = 0 (velocity products, base motion, gravity), as `bias`
    force, moment = q_zero_accelerations(model, sym, resolve, rotations, links)[3:5]
    inertia = [_spatial_inertia(resolve, b) for b in links]
    wrench = [ca.vertcat(moment[i], force[i]) for i in range(n)]
    # pass 2: articulated inertias and biases, children into parents
    subspace = [_subspace(b) for b in links]
    U, inv_d, u = [None] * n, [None] * n, [None] * n
    for i in reversed(range(n)):
        U[i] = ca.mtimes(inertia[i], subspace[i])
        inv_d[i] = 1 / ca.dot(subspace[i], U[i])  # 1 / D_i, the one division per link
        u[i] = xi[i] - ca.dot(subspace[i], wrench[i])
        p = links[i].parent
        if p is None:
            continue
        scaled = U[i] * inv_d[i]  # U_i / D_i
        passed = _symmetric(inertia[i] - ca.mtimes(scaled, U[i].T))
        inertia[p] = inertia[p] + _to_parent_inertia(passed, rotations[i], origins[i])
        passed_wrench = wrench[i] + scaled * u[i]
        wrench[p] = wrench[p] + _to_parent_wrench(passed_wrench, rotations[i], origins[i])
    # pass 3: accelerations, parents first
    delta = [None] * n
    qdd = [None] * n
    for i, b in enumerate(links):
        if b.parent is None:
            moved = ca.SX.zeros(6, 1)
        else:
            moved = _to_child_motion(delta[b.parent], rotations[i], origins[i])
        qdd[i] = (u[i] - ca.dot(U[i], moved)) * inv_d[i]
        delta[i] = moved + subspace[i] * qdd[i]
    return ca.vertcat(*qdd)
