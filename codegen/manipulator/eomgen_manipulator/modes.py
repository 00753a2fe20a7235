"""Natural frequencies of the in-plane motion, linearized about the straight hanging configuration.

An estimate for the documentation and the tests, independent of the deriver: at q = 0 the
in-plane motion (active joints and the paper-z passive joints) decouples to first order from the
out-of-plane bending and torsion, and is a planar chain of rigid segments.

Chain of bodies k = 1…N (all segments of all members, base to tip), body k of length l_k, mass
m_k, centre of mass c_k from its proximal joint, central in-plane inertia I_k; relative joint
angles θ, absolute angles φ = S θ (S lower triangular of ones). To first order the horizontal
position of body k's centre of mass is x_k = Σ_{j<k} l_j φ_j + c_k φ_k, so
    T = ½ Σ_k (m_k ẋ_k² + I_k φ̇_k²),   M_φ = Σ_k m_k a_k a_kᵀ + I_k e_k e_kᵀ,  a_k = (l_1, …, l_{k−1}, c_k, 0, …).
Its height is z_k = −Σ_{j<k} l_j cos φ_j − c_k cos φ_k, so U = Σ m_k g z_k has the Hessian
    K_g,φ = diag_j g (m_j c_j + l_j Σ_{k>j} m_k)
and the joint springs add diag(k_j) in θ. Then M = Sᵀ M_φ S, K = Sᵀ K_g,φ S + diag(k),
K v = ω² M v. Solved by Cholesky reduction and cyclic Jacobi rotations (stdlib only).
"""

from __future__ import annotations

import math

from .segment import segment_inertia
from .spec import Design
from .stiffness import passive_stiffness

Matrix = list[list[float]]


def planar_chain(design: Design) -> list[tuple[float, float, float, float, float | None]]:
    """Per body: (l, m, c, I_inplane, spring stiffness about paper z or None for an active joint)."""
    chain = []
    for m in design.members:
        l_seg = m.length / design.segments
        inertia = segment_inertia(m.section, m.density, l_seg)
        k = passive_stiffness(m.section, m.youngs_modulus, m.shear_modulus, l_seg).bending_z
        for j in range(design.segments):
            chain.append((l_seg, inertia.mass, l_seg / 2.0, inertia.about_z, None if j == 0 else k))
    return chain


def stiffness_and_mass(chain, gravity: float) -> tuple[Matrix, Matrix]:
    """K and M of the linearized chain in relative joint angles (see the module text)."""
    n = len(chain)
    m_phi = [[0.0] * n for _ in range(n)]
    for k, (_, mk, ck, ik, _) in enumerate(chain):
        a = [chain[j][0] for j in range(k)] + [ck] + [0.0] * (n - k - 1)
        for r in range(n):
            for c in range(n):
                m_phi[r][c] += mk * a[r] * a[c]
        m_phi[k][k] += ik
    kg_phi = [gravity * (chain[j][1] * chain[j][2] + chain[j][0] * sum(chain[k][1] for k in range(j + 1, n)))
              for j in range(n)]
    # S[r][c] = 1 for r >= c;  (Sᵀ A S)[p][q] = Σ_{r>=p, c>=q} A[r][c]
    mass = [[sum(m_phi[r][c] for r in range(p, n) for c in range(q, n)) for q in range(n)] for p in range(n)]
    stiff = [[sum(kg_phi[r] for r in range(max(p, q), n)) for q in range(n)] for p in range(n)]
    for j, body in enumerate(chain):
        if body[4] is not None:
            stiff[j][j] += body[4]
    return stiff, mass


def _cholesky(a: Matrix) -> Matrix:
    n = len(a)
    low = [[0.0] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            s = a[i][j] - sum(low[i][k] * low[j][k] for k in range(j))
            low[i][j] = math.sqrt(s) if i == j else s / low[j][j]
    return low


def _jacobi_eigenvalues(a: Matrix) -> list[float]:
    n = len(a)
    a = [row[:] for row in a]
    for _ in range(100):
        off = sum(a[i][j] ** 2 for i in range(n) for j in range(n) if i != j)
        if off <= 1e-30 * sum(a[i][i] ** 2 for i in range(n)):
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                if a[p][q] == 0.0:
                    continue
                theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q])
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):
                    akp, akq = a[k][p], a[k][q]
                    a[k][p], a[k][q] = c * akp - s * akq, s * akp + c * akq
                for k in range(n):
                    apk, aqk = a[p][k], a[q][k]
                    a[p][k], a[q][k] = c * apk - s * aqk, s * apk + c * aqk
    return sorted(a[i][i] for i in range(n))


def generalized_eigenvalues(stiff: Matrix, mass: Matrix) -> list[float]:
    """Eigenvalues λ of K v = λ M v (M symmetric positive definite, K symmetric), ascending."""
    n = len(mass)
    low = _cholesky(mass)
    # inverse of the lower triangular factor, by forward substitution on the unit columns
    inv = [[0.0] * n for _ in range(n)]
    for c in range(n):
        for i in range(n):
            s = (1.0 if i == c else 0.0) - sum(low[i][k] * inv[k][c] for k in range(i))
            inv[i][c] = s / low[i][i]
    # A = L⁻¹ K L⁻ᵀ
    tmp = [[sum(inv[i][k] * stiff[k][j] for k in range(n)) for j in range(n)] for i in range(n)]
    a = [[sum(tmp[i][k] * inv[j][k] for k in range(n)) for j in range(n)] for i in range(n)]
    return _jacobi_eigenvalues(a)


def in_plane_frequencies(design: Design, *, clamp_active: bool = False, gravity: float | None = None) -> list[float]:
    """Natural frequencies (Hz) of the in-plane motion about the hanging configuration, ascending.

    `clamp_active` holds every active joint (removes its row and column): the passive modes alone.
    `gravity` defaults to the design's.
    """
    chain = planar_chain(design)
    stiff, mass = stiffness_and_mass(chain, design.gravity if gravity is None else gravity)
    keep = [j for j, body in enumerate(chain) if not (clamp_active and body[4] is None)]
    stiff = [[stiff[r][c] for c in keep] for r in keep]
    mass = [[mass[r][c] for c in keep] for r in keep]
    return [math.sqrt(max(lam, 0.0)) / (2.0 * math.pi) for lam in generalized_eigenvalues(stiff, mass)]


def cantilever_first_frequency(length: float, youngs_modulus: float, second_moment: float, density: float,
                               area: float) -> float:
    """First bending frequency (Hz) of a uniform Euler-Bernoulli cantilever, no gravity:
    f₁ = (β₁L)² / (2π) · sqrt(E I / (ρ A L⁴)), β₁L = 1.875104 (root of cos βL cosh βL = −1;
    e.g. Blevins, Formulas for Natural Frequency and Mode Shape, Table 8-1)."""
    beta_l = 1.8751040687119611
    return beta_l**2 / (2.0 * math.pi) * math.sqrt(youngs_modulus * second_moment / (density * area * length**4))
