"""The generated tree, read back with an independent forward kinematics (numpy), against the
planar linearized model of `modes.py` at the hanging configuration q = 0.

Forward kinematics per docs/model-format.md: a child frame turns by θ about its joint axis (fixed
in the parent): R_child = R_parent Rot(axis, θ); its origin is p_parent + R_parent · origin.
Mass matrix M = Σ m Jvᵀ Jv + Jωᵀ R I Rᵀ Jω with Jω's column j = world axis of joint j (if it is
an ancestor), Jv's column = axis_j × (r_com − p_j). Potential U = Σ m g z_com + ½ Σ k θ².
"""

import numpy as np
import pytest

from eomgen_manipulator.modes import planar_chain, stiffness_and_mass
from eomgen_manipulator.spec import build_design
from helpers import generate

AXES = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}


def axis_vector(a):
    if isinstance(a, str):
        return -np.array(AXES[a[1]], float) if a.startswith("-") else np.array(AXES[a], float)
    v = np.array(a, float)
    return v / np.linalg.norm(v)


def rot(axis, angle):
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


class Tree:
    def __init__(self, model):
        self.p = model["parameters"]
        self.bodies = model["bodies"]
        self.names = [b["name"] for b in self.bodies]
        self.springs = {s["joint"]: self.val(s["stiffness"]) for s in model.get("springs", [])}
        self.g = self.val(model["base"]["gravity"])

    def val(self, v):
        return self.p[v] if isinstance(v, str) else float(v)

    def vec(self, v):
        return np.array([self.val(x) for x in v])

    def frames(self, q):
        out = {"base": (np.eye(3), np.zeros(3))}
        for b, qi in zip(self.bodies, q):
            R, p = out[b["parent"]]
            origin = self.vec(b["joint"].get("origin", [0, 0, 0]))
            out[b["name"]] = (R @ rot(axis_vector(b["joint"]["axis"]), qi), p + R @ origin)
        return out

    def ancestors(self, idx):
        chain, name = [], self.names[idx]
        while name != "base":
            i = self.names.index(name)
            chain.append(i)
            name = self.bodies[i]["parent"]
        return chain

    def mass_matrix(self, q):
        f = self.frames(q)
        n = len(self.bodies)
        M = np.zeros((n, n))
        for i, b in enumerate(self.bodies):
            if b.get("massless"):
                continue
            R, p = f[b["name"]]
            r = p + R @ self.vec(b["com"])
            inertia = {k: self.val(v) for k, v in b["inertia"].items()}
            I = np.diag([inertia.get("xx", 0), inertia.get("yy", 0), inertia.get("zz", 0)])
            Jv, Jw = np.zeros((3, n)), np.zeros((3, n))
            for j in self.ancestors(i):
                Rp, _ = f[self.bodies[j]["parent"]]
                w = Rp @ axis_vector(self.bodies[j]["joint"]["axis"])
                Jw[:, j] = w
                Jv[:, j] = np.cross(w, r - f[self.names[j]][1])
            M += self.val(b["mass"]) * Jv.T @ Jv + Jw.T @ R @ I @ R.T @ Jw
        return M

    def potential(self, q):
        f = self.frames(q)
        U = 0.0
        for b, qi in zip(self.bodies, q):
            c = b["joint"]["coordinate"]
            U += 0.5 * self.springs.get(c, 0.0) * qi**2
            if not b.get("massless"):
                R, p = f[b["name"]]
                U += self.val(b["mass"]) * self.g * (p + R @ self.vec(b["com"]))[2]
        return U

    def potential_hessian(self, q, h=1e-4):
        n = len(q)
        H = np.zeros((n, n))
        for i in range(n):
            for j in range(n):
                e_i, e_j = np.eye(n)[i] * h, np.eye(n)[j] * h
                H[i, j] = (self.potential(q + e_i + e_j) - self.potential(q + e_i - e_j)
                           - self.potential(q - e_i + e_j) + self.potential(q - e_i - e_j)) / (4 * h * h)
        return H


@pytest.mark.parametrize("kind", ["T1", "T2", "T3"])
def test_in_plane_block_matches_planar_chain(tmp_path, kind):
    model, _ = generate(tmp_path, "--members", "2", "--segments", "3", "--type", kind)
    tree = Tree(model)
    coords = [b["joint"]["coordinate"] for b in model["bodies"]]
    plane = [i for i, c in enumerate(coords) if c.startswith("a") or c.endswith("z")]
    other = [i for i in range(len(coords)) if i not in plane]
    q0 = np.zeros(len(coords))
    M = tree.mass_matrix(q0)
    K = tree.potential_hessian(q0)
    design = build_design(name="m", members=2, segments=3, analysis=kind, spec_path=None)
    K_ref, M_ref = (np.array(a) for a in stiffness_and_mass(planar_chain(design), 9.81))
    np.testing.assert_allclose(M[np.ix_(plane, plane)], M_ref, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(K[np.ix_(plane, plane)], K_ref, rtol=1e-6, atol=1e-6 * np.abs(K_ref).max())
    # at q = 0 the in-plane motion decouples from the out-of-plane bending and the torsion
    if other:
        assert np.abs(M[np.ix_(plane, other)]).max() < 1e-15
        assert np.abs(K[np.ix_(plane, other)]).max() < 1e-6 * np.abs(K_ref).max()


def test_hanging_is_an_equilibrium_and_swing_is_in_xz(tmp_path):
    model, _ = generate(tmp_path, "--members", "2", "--segments", "4", "--type", "T3")
    tree = Tree(model)
    n = len(model["bodies"])
    # the tip hangs 1 m below the base point
    f = tree.frames(np.zeros(n))
    np.testing.assert_allclose(f["m2s3"][1] + f["m2s3"][0] @ np.array([0, 0, -0.125]), [0, 0, -1.0], atol=1e-15)
    # gradient of U at q = 0 vanishes (central differences)
    h = 1e-6
    grad = [(tree.potential(h * np.eye(n)[i]) - tree.potential(-h * np.eye(n)[i])) / (2 * h) for i in range(n)]
    assert np.abs(grad).max() < 1e-8
    # a positive active angle moves the tip towards -x in the x-z plane (rotation about +y)
    q = np.zeros(n)
    q[0] = 0.1
    f = tree.frames(q)
    tip = f["m2s3"][1] + f["m2s3"][0] @ np.array([0, 0, -0.125])
    np.testing.assert_allclose(tip, [-np.sin(0.1), 0, -np.cos(0.1)], atol=1e-14)


def test_mass_matrix_positive_definite_at_random_states(tmp_path):
    model, _ = generate(tmp_path, "--members", "2", "--segments", "3", "--type", "T3")
    tree = Tree(model)
    rng = np.random.default_rng(7)
    for _ in range(5):
        M = tree.mass_matrix(rng.uniform(-1, 1, len(model["bodies"])))
        np.testing.assert_allclose(M, M.T, atol=1e-16)
        assert np.linalg.eigvalsh(M).min() > 0
