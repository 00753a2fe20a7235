"""The generalized force of external loads at the model's load points (`[[load_points]]`).

A load point is a point `r` of body b (body-frame components); a scenario applies to it a force
`F` and a moment `M`, both in **G components** (the flexible-manipulator paper's force and moment
at the terminal frame, which its Newton-Euler recursion starts from, (1.18), (1.20)). By virtual
work, `Q·q̇ = F·v_r + M·ω_b` for every `q̇`, so

    Q = (∂p/∂q)ᵀ F + (∂ω_b/∂q̇)ᵀ M,

with `p` the position of the point and `ω_b` the angular velocity of its body, both in G
components, computed here by forward kinematics from the base frame (the base's own motion does
not enter: only the coefficients of `q̇` count). The function's input `load` holds
`F_x F_y F_z M_x M_y M_z` per load point, in the order of the model's `[[load_points]]`, N and
N m; its output `Q` (n, N m) adds to `Ξ`.

Architecture invariant: this derivation (differentiating positions and velocities) shares nothing
with the runtime's Newton-Euler, which gets the same `Q` by its backward recursion started with
`−F`, `−M` at the load point (`runtime/src/newton_euler.rs::load_generalized_force`).
"""

import casadi as ca

from .kinematics import base_rotation
from .tree import axis_in_parent, joint_origin, joint_rotation, moving_tree


def load_generalized_force(model, sym, load, resolve) -> ca.SX:
    """`Q` (n) of the loads `load` (6 per load point) at `sym.q`, base angles `sym.base_angles`."""
    g_T_0 = base_rotation(model.base.sequence, sym.base_angles)
    vec = lambda v: ca.vertcat(*[resolve(s) for s in v])  # noqa: E731
    tree = moving_tree(model, resolve)
    rotation: list[ca.SX] = []  # ⁰R_i
    position: list[ca.SX] = []  # origin of link i relative to point a, frame 0
    omega: list[ca.SX] = []  # ω_i from the joint rates alone, frame 0
    for i, b in enumerate(tree.links):
        r = joint_rotation(b, sym.q[i])
        if b.parent is None:
            rot_p, pos_p, omega_p = ca.SX.eye(3), ca.SX.zeros(3, 1), ca.SX.zeros(3, 1)
        else:
            rot_p, pos_p, omega_p = rotation[b.parent], position[b.parent], omega[b.parent]
        position.append(pos_p + ca.mtimes(rot_p, joint_origin(b, sym.q[i], resolve)))
        rot_i = ca.mtimes(rot_p, r)
        rotation.append(rot_i)
        if b.joint_type == "prismatic":
            omega.append(omega_p)
        else:
            omega.append(omega_p + ca.mtimes(rot_p, ca.DM(list(axis_in_parent(b)))) * sym.qd[i])
    q_total = ca.SX.zeros(len(tree.links), 1)
    for k, p in enumerate(model.load_points):
        link, rot, off = tree.anchors[p.body]  # a body welded to its moving ancestor (tree.py)
        local = vec(p.position)
        if rot is not None:
            local = ca.mtimes(ca.DM(rot), local)
        if off is not None:
            local = off + local
        point = ca.mtimes(g_T_0, position[link] + ca.mtimes(rotation[link], local))
        w = ca.mtimes(g_T_0, omega[link])
        force, moment = load[6 * k : 6 * k + 3], load[6 * k + 3 : 6 * k + 6]
        q_total = q_total + ca.gradient(ca.dot(force, point), sym.q)
        q_total = q_total + ca.gradient(ca.dot(moment, w), sym.qd)
    return q_total
