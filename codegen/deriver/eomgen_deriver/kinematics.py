"""Velocities and positions of every body of a tree on a moving base, (2.13)-(2.32), generalised.

Recursion from the base outwards, every vector in the frame of the body it belongs to:
- base (2.13), (2.18): `ω₀ = R_{s3}ᵀ R_{s2}ᵀ e_{s1} ȧ1 + R_{s3}ᵀ e_{s2} ȧ2 + e_{s3} ȧ3` and
  `v_a⁰ = ⁰T^G v_a` (point a, the origin of frame 0);
- body i on parent p, turning by θ_i about the unit axis n_i after the joint's fixed rotation R0_i,
  `ⁱT^p = (R0_i R_{n_i}(θ_i))ᵀ`:
  `ω_i = ⁱT^p ω_p + n_i θ̇_i` (2.15), (2.24), (2.31);
  `v_i = ⁱT^p (v_p + ω_p × o_i)` (2.18), the joint point o_i being the origin of frame i;
  a prismatic joint instead slides frame i by d_i along n_i, `ⁱT^p = R0_iᵀ`, `o_i(d) = o_i + R0_i n_i d_i`:
  `ω_i = ⁱT^p ω_p`, `v_i = ⁱT^p (v_p + ω_p × o_i(d)) + n_i ḋ_i`;
  `v_c,i = v_i + ω_i × c_i` (2.17), (2.22), (2.26), (2.30), c_i the centre of mass;
- heights for the potential (2.34)-(2.49): `h_i = ẑ_G · ᴳT⁰ (r_i − o_root(i))` where r_i is the
  centre of mass relative to a and o_root(i) the origin of the joint by which i's branch hangs on
  the base (the constant `ᴳT⁰ d_b` is dropped, docs/model-format.md "Potential energy").
"""

from dataclasses import dataclass

import casadi as ca

from .rotations import elementary_rotation
from .tree import joint_origin, joint_rotation, moving_tree


@dataclass
class BodyKinematics:
    """One body's kinematic quantities, symbolic."""

    rotation_in_base: ca.SX  # ⁰R_i: body-frame components -> frame-0 components
    angular_velocity: ca.SX  # ω_i, inertial, body-frame components
    origin_velocity: ca.SX  # v_i, inertial velocity of the joint point, body-frame components
    com_velocity: ca.SX  # v_c,i, inertial velocity of the centre of mass, body-frame components
    com_height: ca.SX  # h_i = ẑ_G · ᴳT⁰ (r_i − o_root(i)), m


def base_rotation(sequence, angles) -> ca.SX:
    """`ᴳT⁰ = R_{s1}(a1) R_{s2}(a2) R_{s3}(a3)`, (2.11)."""
    r1, r2, r3 = (elementary_rotation(sequence[k], angles[k]) for k in range(3))
    return ca.mtimes([r1, r2, r3])


def base_angular_velocity(sequence, angles, rates) -> ca.SX:
    """`ω₀` in frame-0 components, (2.13) for any sequence."""
    e = [ca.DM.eye(3)[:, s] for s in sequence]
    r2, r3 = elementary_rotation(sequence[1], angles[1]), elementary_rotation(sequence[2], angles[2])
    return (
        ca.mtimes([r3.T, r2.T, e[0]]) * rates[0]
        + ca.mtimes(r3.T, e[1]) * rates[1]
        + e[2] * rates[2]
    )


def kinematics(model, q, qd, base_angles, base_rates, v_a, resolve) -> list[BodyKinematics]:
    """Kinematics of every link of `model`'s moving tree (`tree.py`: one per coordinate, parents
    first); `resolve` turns a model scalar into an SX expression or a number."""
    seq = model.base.sequence
    g_T_0 = base_rotation(seq, base_angles)
    omega_0 = base_angular_velocity(seq, base_angles, base_rates)
    v_a_0 = ca.mtimes(g_T_0.T, v_a)
    up = g_T_0[2, :]  # ẑ_Gᵀ ᴳT⁰: frame-0 components of the upward unit vector, as a row
    out: list[BodyKinematics] = []
    # per link: position of its origin relative to o_root, frame 0
    origin_rel: list[ca.SX] = []
    for i, b in enumerate(moving_tree(model, resolve).links):
        vec = lambda v: ca.vertcat(*[resolve(s) for s in v])  # noqa: E731
        o_i = joint_origin(b, q[i], resolve)
        c_i = vec(b.com)
        n_i = ca.DM(list(b.axis))
        r = joint_rotation(b, q[i])  # ᵖR_i = (ⁱT^p)ᵀ
        prismatic = b.joint_type == "prismatic"
        if b.parent is None:
            rot_p, omega_p, v_p = ca.SX.eye(3), omega_0, v_a_0
            # o_root is the joint point at coordinate 0 (fixed in frame 0)
            o_rel = o_i - vec(b.origin) if prismatic else ca.SX.zeros(3, 1)
        else:
            parent = out[b.parent]
            rot_p, omega_p, v_p = parent.rotation_in_base, parent.angular_velocity, parent.origin_velocity
            o_rel = origin_rel[b.parent] + ca.mtimes(rot_p, o_i)
        rot_i = ca.mtimes(rot_p, r)
        if prismatic:
            omega_i = ca.mtimes(r.T, omega_p)
            v_i = ca.mtimes(r.T, v_p + ca.cross(omega_p, o_i)) + n_i * qd[i]
        else:
            omega_i = ca.mtimes(r.T, omega_p) + n_i * qd[i]
            v_i = ca.mtimes(r.T, v_p + ca.cross(omega_p, o_i))
        v_c = v_i + ca.cross(omega_i, c_i)
        height = ca.mtimes(up, o_rel + ca.mtimes(rot_i, c_i))
        origin_rel.append(o_rel)
        out.append(BodyKinematics(rot_i, omega_i, v_i, v_c, height))
    return out
