"""Joint rotations, prismatic joints and fixed joints (docs/model-format.md, "Joints"): the two
routes agree on random trees that use them; closed forms (a slider under gravity on a moving
base, a pendulum hung from a rotated joint frame); a fixed joint is the same as the body merged
into its parent by hand; a rotation of the joint frame about the joint axis changes nothing but
the body frame."""

import math

import numpy as np
import pytest
from conftest import ROOT, call, load_model, model_from_text
from test_routes import assert_routes_agree, random_mass_lines

from eomgen_deriver.derive import derive_by

ROUTES = ("lagrange", "newton-euler")


def joints_tree_text(rng: np.random.Generator, n: int) -> str:
    """A model of `n` bodies: random parents, joint types (revolute, prismatic, fixed), joint-frame
    rotations (rpy or quaternion), offsets, masses and inertias; some fixed bodies massless
    frames. The first body moves (a tree needs a coordinate)."""
    axes = ['"x"', '"y"', '"z"', '"-y"', "[0.3, -0.5, 0.8]", "[1, 1, 0]"]
    lines = ['name = "joints"', "[parameters]", "g = 9.81", "m0 = 0.7", "[base]", 'gravity = "g"']
    for i in range(n):
        parent = "base" if i == 0 else rng.choice(["base"] + [f"b{k}" for k in range(i)])
        kind = "revolute" if i == 0 else rng.choice(["revolute", "prismatic", "fixed"], p=[0.45, 0.3, 0.25])
        lines += ["[[bodies]]", f'name = "b{i}"', f'parent = "{parent}"']
        if kind == "fixed" and rng.uniform() < 0.3:
            lines.append("massless = true")
        else:
            lines += random_mass_lines(rng, '"m0"' if i == 0 else None)
        origin = ", ".join(repr(float(x)) for x in rng.uniform(-0.2, 0.2, 3))
        fields = [f'type = "{kind}"', f"origin = [{origin}]"]
        if kind != "fixed":
            fields += [f'coordinate = "q{i}"', f"axis = {axes[rng.integers(0, len(axes))]}"]
        r = rng.uniform()
        if r < 0.4:
            rpy = ", ".join(repr(float(x)) for x in rng.uniform(-math.pi, math.pi, 3))
            fields.append(f"rotation = {{ rpy = [{rpy}] }}")
        elif r < 0.7:
            quat = ", ".join(repr(float(x)) for x in rng.uniform(-1, 1, 4))
            fields.append(f"rotation = {{ quaternion = [{quat}] }}")
        lines.append(f"joint = {{ {', '.join(fields)} }}")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("seed", range(8))
def test_routes_agree_on_random_trees_with_rotations_prismatic_and_fixed_joints(seed):
    rng = np.random.default_rng(500 + seed)
    model = model_from_text(joints_tree_text(rng, int(rng.integers(2, 8))))
    kinds = {b.joint_type for b in model.bodies}
    assert "revolute" in kinds
    assert_routes_agree(model, "parametric", rng, points=3)


def test_the_random_trees_use_every_feature():
    rng = np.random.default_rng(500)
    seen = set()
    for _ in range(20):
        model = model_from_text(joints_tree_text(rng, 6))
        for b in model.bodies:
            seen.add(b.joint_type)
            seen.add("rotation" if b.rotation is not None else "none")
    assert seen == {"revolute", "prismatic", "fixed", "rotation", "none"}


MODELS = ROOT / "tests" / "models"


@pytest.mark.parametrize("route", ROUTES)
def test_a_slider_on_an_incline_feels_gravity_along_it(route):
    # the joint frame is pitched by θ about y: the axis x of the joint frame is tilted so that a
    # positive slide goes down (Ry(θ) x = (cos θ, 0, −sin θ)); J = m, f = m g sin θ, on a base at
    # rest; with the base accelerating upwards by a, f = m (g + a) sin θ
    theta = 0.3
    model = load_model(MODELS / "slider_incline.toml")
    module = derive_by(model, "fixed", route)
    base = np.zeros(15)
    for a in (0.0, 1.7):
        base[14] = a
        for s, sd in ((0.0, 0.0), (0.4, -2.0)):
            J, f = call(module.functions[0], [s], [sd], base, [])
            assert J[0, 0] == pytest.approx(2.0, rel=1e-15)
            assert f[0] == pytest.approx(2.0 * (9.81 + a) * math.sin(theta), rel=1e-14)
    # a base turning about z at a constant rate ω: the centrifugal force on the com, along the axis
    w = 1.3
    base = np.zeros(15)
    base[4] = w  # psi_dot: the default sequence x, z, y; at zero angles the second axis is z
    s = 0.4
    J, f = call(module.functions[0], [s], [0.0], base, [])
    axis = np.array([math.cos(theta), 0.0, -math.sin(theta)])
    rot = np.array([[math.cos(theta), 0, math.sin(theta)], [0, 1, 0], [-math.sin(theta), 0, math.cos(theta)]])
    com = axis * s + rot @ np.array([0.1, 0.0, 0.05])
    centrifugal = 2.0 * w * w * np.array([com[0], com[1], 0.0])
    expected = 2.0 * 9.81 * math.sin(theta) + centrifugal @ axis
    assert f[0] == pytest.approx(expected, rel=1e-14)


PENDULUM = """
name = "pendulum"
[base]
gravity = 9.81
[[bodies]]
name = "rod"
parent = "base"
mass = 1.5
com = [0.0, 0.0, -0.4]
inertia = { xx = 0.02, yy = 0.02, zz = 0.001 }
joint = { coordinate = "theta", axis = "z", origin = [0.1, 0.2, 0.3], rotation = { rpy = [%r, 0.0, 0.0] } }
"""


@pytest.mark.parametrize("route", ROUTES)
def test_a_pendulum_hung_from_a_rotated_joint_frame(route):
    # the joint frame is rolled by π/2 about x: the joint axis z of the joint frame is the
    # parent's −y, horizontal. A centre of mass on the axis: J = I_zz, no gravity torque.
    model = model_from_text(PENDULUM % (math.pi / 2))
    module = derive_by(model, "fixed", route)
    m, l, g = 1.5, 0.4, 9.81
    for theta in (0.0, 0.7, -2.1):
        J, f = call(module.functions[0], [theta], [0.0], np.zeros(15), [])
        assert J[0, 0] == pytest.approx(0.001, rel=1e-14)
        assert f[0] == pytest.approx(0.0, abs=1e-14)
    model = model_from_text(PENDULUM.replace("com = [0.0, 0.0, -0.4]", "com = [0.0, -0.4, 0.0]") % (math.pi / 2))
    module = derive_by(model, "fixed", route)
    for theta in (0.0, 0.7, -2.1):
        J, f = call(module.functions[0], [theta], [0.0], np.zeros(15), [])
        assert J[0, 0] == pytest.approx(0.001 + m * l * l, rel=1e-14)
        # com in the body frame (0, −l, 0): turned by θ about z: (l sin θ, −l cos θ, 0); rolled by
        # π/2 about x: (l sin θ, 0, −l cos θ): a pendulum hanging down, U = −m g l cos θ
        assert f[0] == pytest.approx(-m * g * l * math.sin(theta), rel=1e-13, abs=1e-14)


def merged_by_hand() -> str:
    """tests/models/welded_tool.toml with `tool` merged into `upper` numerically and `lower` re-hung
    on `upper` (the massless frame between them is the identity)."""
    from eomgen_deriver.model import rpy_matrix

    r = np.array(rpy_matrix(0.0, 0.0, 0.7))
    o = np.array([0.0, 0.3, 0.0])
    m1, c1, i1 = 1.0, np.array([0.0, 0.1, 0.0]), np.diag([0.01, 0.012, 0.014])
    m2, c2 = 0.5, o + r @ np.array([0.02, 0.0, 0.03])
    i2 = r @ np.array([[0.002, 0.0001, 0], [0.0001, 0.003, 0], [0, 0, 0.004]]) @ r.T
    m = m1 + m2
    c = (m1 * c1 + m2 * c2) / m
    inertia = np.zeros((3, 3))
    for mk, ck, ik in ((m1, c1, i1), (m2, c2, i2)):
        d = ck - c
        inertia += ik + mk * (d @ d * np.eye(3) - np.outer(d, d))
    origin = o + r @ np.array([0.05, 0.0, 0.1])
    r = r @ np.array(rpy_matrix(0.0, 0.0, -0.4))  # the lower arm's joint frame in the upper arm
    f = lambda v: ", ".join(repr(float(x)) for x in v)  # noqa: E731
    # the rotation of `lower`'s joint frame is r: written as a quaternion
    w = math.sqrt(max(0.0, 1 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    quat = [w, (r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w)]
    keys = {"xx": (0, 0), "yy": (1, 1), "zz": (2, 2), "xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}
    entries = ", ".join(f"{k} = {float(inertia[i, j])!r}" for k, (i, j) in keys.items())
    return f"""
name = "merged"
[base]
gravity = 9.81
[[bodies]]
name = "upper"
parent = "base"
mass = {float(m)!r}
com = [{f(c)}]
inertia = {{ {entries} }}
joint = {{ coordinate = "q1", axis = "x" }}
[[bodies]]
name = "lower"
parent = "upper"
mass = 0.8
com = [0.0, 0.0, -0.2]
inertia = {{ xx = 0.011, yy = 0.009, zz = 0.004 }}
joint = {{ coordinate = "q2", axis = "y", origin = [{f(origin)}], rotation = {{ quaternion = [{f(quat)}] }} }}
"""


@pytest.mark.parametrize("route", ROUTES)
def test_a_fixed_joint_is_its_body_merged_into_the_parent(route):
    welded = derive_by(load_model(MODELS / "welded_tool.toml"), "fixed", route)
    merged = derive_by(model_from_text(merged_by_hand()), "fixed", route)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, qd, base = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 15)
        (J1, f1), (J2, f2) = call(welded.functions[0], q, qd, base, []), call(merged.functions[0], q, qd, base, [])
        assert np.allclose(J1, J2, rtol=1e-13, atol=1e-14)
        assert np.allclose(f1, f2, rtol=1e-13, atol=1e-13)
        (K1, U1), (K2, U2) = call(welded.functions[1], q, qd, base, []), call(merged.functions[1], q, qd, base, [])
        assert K1 == pytest.approx(K2, rel=1e-13)
        assert U1 == pytest.approx(U2, rel=1e-13, abs=1e-14)
