"""The two derivation routes, Lagrange (differentiating L) and Newton-Euler (composite-rigid-body
algorithm for J, recursive Newton-Euler for f, traced on SX), agree to roundoff on the gimbal and on
random trees (moving base, general axes, massless frames); `auto` keeps the cheaper one."""

import dataclasses

import numpy as np
import pytest
from conftest import GIMBAL, call, defaults, model_from_text

from eomgen_deriver.derive import derive, derive_by
from eomgen_deriver.ir import casadi_op_count


def random_mass_lines(rng: np.random.Generator, mass: str | None = None) -> list[str]:
    """`mass`, `com` and `inertia` lines of a random body (valid inertia: principal moments near
    1e-2, small products); `mass` given (e.g. a parameter name) or drawn."""
    p = [float(x) for x in rng.uniform(0.7, 1.3, 3) * 1e-2]
    mass = repr(float(rng.uniform(0.2, 2.0))) if mass is None else mass
    return [
        f"mass = {mass}",
        f"com = [{', '.join(repr(float(x)) for x in rng.uniform(-0.1, 0.1, 3))}]",
        f"inertia = {{ xx = {p[0]!r}, yy = {p[1]!r}, zz = {p[2]!r}, xy = {p[0] * 0.05!r}, "
        f"xz = {-p[1] * 0.04!r}, yz = {p[2] * 0.03!r} }}",
    ]


def random_tree_text(rng: np.random.Generator, n: int) -> str:
    """A model file of `n` bodies with random parents, axes (coordinate, negative and tilted),
    offsets, masses and valid inertias; one massless frame when n > 2."""
    axes = ['"x"', '"y"', '"z"', '"-y"', "[0.3, -0.5, 0.8]", "[1, 1, 0]"]
    lines = ['name = "tree"', "[parameters]", "g = 9.81", "[base]", 'gravity = "g"']
    massless = 1 if n > 2 else -1
    for i in range(n):
        parent = "base" if i == 0 else f"b{rng.integers(0, i)}" if i != massless + 1 else f"b{massless}"
        lines += ["[[bodies]]", f'name = "b{i}"', f'parent = "{parent}"']
        if i == massless:
            lines.append("massless = true")
        else:
            lines += random_mass_lines(rng)
        origin = ", ".join(repr(float(x)) for x in rng.uniform(-0.2, 0.2, 3))
        lines.append(f'joint = {{ coordinate = "q{i}", axis = {axes[rng.integers(0, len(axes))]}, origin = [{origin}] }}')
    return "\n".join(lines) + "\n"


def random_point(rng, n, p):
    return (rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.uniform(-2, 2, 15), p)


def assert_routes_agree(model, mode, rng, points=5):
    a, b = derive_by(model, mode, "lagrange"), derive_by(model, mode, "newton-euler")
    n = len(model.coordinates)
    for _ in range(points):
        p = defaults(a) * (1 + 0.2 * rng.uniform(-1, 1, len(a.parameters)))
        point = random_point(rng, n, p)
        (J1, f1), (J2, f2) = call(a.functions[0], *point), call(b.functions[0], *point)
        scale_J, scale_f = max(1.0, np.abs(J1).max()), max(1.0, np.abs(f1).max())
        assert np.abs(J1 - J2).max() <= 1e-13 * scale_J, f"J differs at {point}"
        assert np.abs(f1 - f2).max() <= 1e-13 * scale_f, f"f differs at {point}"
        # the structural zeros are the same (siblings do not couple)
        assert (np.abs(J1) > 0).tolist() == (np.abs(J2) > 0).tolist()


@pytest.mark.parametrize("mode", ["parametric", "fixed"])
def test_routes_agree_on_the_gimbal(gimbal_model, mode):
    assert_routes_agree(gimbal_model, mode, np.random.default_rng(7))


@pytest.mark.parametrize("seed", range(6))
def test_routes_agree_on_random_trees(seed):
    rng = np.random.default_rng(100 + seed)
    model = model_from_text(random_tree_text(rng, int(rng.integers(2, 7))))
    assert_routes_agree(model, "parametric", rng, points=3)


def test_auto_keeps_the_cheaper_route(gimbal_model):
    auto = derive(dataclasses.replace(gimbal_model, strategy="auto"), "parametric")
    costs = {r: casadi_op_count(derive_by(gimbal_model, "parametric", r).functions[0]) for r in ("lagrange", "newton-euler")}
    assert auto.strategy == min(costs, key=costs.get)
    assert casadi_op_count(auto.functions[0]) == min(costs.values())


def test_newton_euler_route_is_cheaper_on_a_long_chain():
    # a 10-link serial chain: the Lagrange route's op count grows faster with n
    rng = np.random.default_rng(3)
    lines = ['name = "chain"', "[base]"]
    for i in range(10):
        parent = "base" if i == 0 else f"l{i - 1}"
        axis = '"z"' if i % 2 == 0 else '"y"'
        lines += [
            "[[bodies]]", f'name = "l{i}"', f'parent = "{parent}"', f"mass = {float(rng.uniform(0.5, 1.5))!r}",
            "com = [0.1, 0.0, 0.0]", "inertia = { xx = 0.001, yy = 0.01, zz = 0.01 }",
            f'joint = {{ coordinate = "q{i}", axis = {axis}, origin = [{0.0 if i == 0 else 0.2}, 0, 0] }}',
        ]
    model = model_from_text("\n".join(lines) + "\n")
    lag = casadi_op_count(derive_by(model, "fixed", "lagrange").functions[0])
    ne = casadi_op_count(derive_by(model, "fixed", "newton-euler").functions[0])
    assert ne < lag, (ne, lag)


def test_auto_keeps_the_cheaper_route_on_the_gimbal(gimbal_model):
    """The default `strategy = "auto"` derives both routes and keeps the one with fewer
    operations; on the gimbal that is the traced Newton-Euler route, about half the Lagrange
    route's count (589 against 1132 in parametric mode when this was written)."""
    for mode in ("parametric", "fixed"):
        counts = {r: casadi_op_count(derive_by(gimbal_model, mode, r).functions[0]) for r in ("lagrange", "newton-euler")}
        chosen = derive(gimbal_model, mode)
        assert chosen.strategy == min(counts, key=counts.get)
        assert casadi_op_count(chosen.functions[0]) == min(counts.values())
        assert counts["newton-euler"] < 0.7 * counts["lagrange"], counts
