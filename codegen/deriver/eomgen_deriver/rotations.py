"""Rotation matrices in CasADi SX: the active `R_axis(θ)` of a joint or a base angle.

`R_axis(θ)` maps child-frame components to parent-frame components; its transpose is the passive
matrix `ᶜʰⁱˡᵈT^parent` of (2.7)-(2.10). For a coordinate axis (±x, ±y, ±z) the matrix is written
entry by entry so that its zeros and ones are structural (no `c + (1 − c)` left for CasADi to fold).
"""

import casadi as ca


def elementary_rotation(axis: int, angle) -> ca.SX:
    """Active rotation by `angle` about coordinate axis `axis` (0 = x, 1 = y, 2 = z)."""
    c, s = ca.cos(angle), ca.sin(angle)
    if axis == 0:
        rows = [[1, 0, 0], [0, c, -s], [0, s, c]]
    elif axis == 1:
        rows = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    else:
        rows = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    return ca.vertcat(*[ca.horzcat(*r) for r in rows])


def axis_rotation(axis: tuple[float, float, float], angle) -> ca.SX:
    """Active rotation by `angle` about the unit vector `axis` (Rodrigues' formula
    `R = cos θ I + sin θ [n]× + (1 − cos θ) n nᵀ`; a signed coordinate axis gives the elementary
    matrix)."""
    for k in range(3):
        if axis[k] in (1.0, -1.0) and all(axis[j] == 0.0 for j in range(3) if j != k):
            return elementary_rotation(k, angle if axis[k] > 0 else -angle)
    n = ca.DM(list(axis))
    c, s = ca.cos(angle), ca.sin(angle)
    return c * ca.DM.eye(3) + s * ca.skew(n) + (1 - c) * ca.mtimes(n, n.T)
