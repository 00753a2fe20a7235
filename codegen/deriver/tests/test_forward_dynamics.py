"""The articulated-body forward dynamics (`articulated.py`) solves the model's own equation: its
`q̈` is `solve(J, Ξ + f)` of the module's `mass_matrix_and_bias` at random points, on the chains,
the UR5, random trees (general axes, a massless frame, fixed joints, prismatic joints), a
pendulum of the flexible-manipulator models and the gimbal on its moving base; and the emission
rule (`wants_forward_dynamics`) keeps it exactly where it is cheaper than `J + f` and an
`L D Lᵀ` solve."""

import numpy as np
import pytest
from conftest import ROOT, call, defaults, model_from_text
from test_routes import random_point, random_tree_text

from eomgen_deriver.derive import Module, ldlt_solve_ops, derive, derive_by
from eomgen_deriver.ir import casadi_op_count
from eomgen_deriver.model import load_model


def direct_and_reference(module: Module, point, xi):
    """`q̈` of `forward_dynamics` (the Function, emitted or not) and of `solve(J, Ξ + f)`."""
    (J, f) = call(module.functions[0], *point)
    fd = [fn for fn in module.functions if fn.name() == "forward_dynamics"]
    assert fd, f"{module.name}: no forward_dynamics"
    got = np.array(fd[0](*[np.asarray(x, float) for x in point], xi).full()).ravel()
    return got, np.linalg.solve(J, xi + f.ravel()), np.linalg.cond(J)


def with_forward_dynamics(model, mode, strategy=None) -> Module:
    """The module with its `forward_dynamics` Function kept whether or not the rule emits it."""
    import eomgen_deriver.derive as d

    keep = d.wants_forward_dynamics
    d.wants_forward_dynamics = lambda *_: True
    try:
        return derive_by(model, mode, strategy) if strategy else derive(model, mode)
    finally:
        d.wants_forward_dynamics = keep


def assert_solves(module: Module, rng, points=4):
    n = len(module.model.coordinates)
    for _ in range(points):
        p = defaults(module) * (1 + 0.2 * rng.uniform(-1, 1, len(module.parameters)))
        point = random_point(rng, n, p)
        xi = rng.uniform(-5, 5, n)
        got, want, cond = direct_and_reference(module, point, xi)
        # both solve one system: they may differ by its condition times the rounding of either
        scale = max(1.0, np.abs(want).max())
        assert np.abs(got - want).max() <= 1e-13 * cond * scale, f"{module.name} at {point}, Ξ = {xi}"


SHIPPED = ["chain_4", "chain_8", "chain_24", "ur5", "gimbal", "pendulum_t3"]


@pytest.mark.parametrize("name", SHIPPED)
@pytest.mark.parametrize("mode", ["parametric", "fixed"])
def test_forward_dynamics_solves_the_shipped_models(name, mode):
    model = load_model(ROOT / "models" / f"{name}.toml", shown_as=f"models/{name}.toml")
    assert_solves(with_forward_dynamics(model, mode), np.random.default_rng(11))


@pytest.mark.parametrize("seed", range(6))
def test_forward_dynamics_solves_random_trees(seed):
    rng = np.random.default_rng(300 + seed)
    model = model_from_text(random_tree_text(rng, int(rng.integers(2, 8))))
    assert_solves(with_forward_dynamics(model, "parametric"), rng, points=3)


# A tree with a fixed joint (welded into its parent), a prismatic joint and a branch.
WELDED_AND_SLIDING = """
name = "welded"
[parameters]
g = 9.81
[base]
gravity = "g"
[[bodies]]
name = "a"
parent = "base"
mass = 1.2
com = [0.05, 0.01, -0.02]
inertia = { xx = 0.012, yy = 0.010, zz = 0.009, xy = 0.0004, xz = -0.0003, yz = 0.0002 }
joint = { coordinate = "qa", axis = "z", origin = [0.0, 0.0, 0.1] }
[[bodies]]
name = "bracket"
parent = "a"
mass = 0.4
com = [0.02, 0.0, 0.01]
inertia = { xx = 0.002, yy = 0.003, zz = 0.002, xy = 0.0, xz = 0.0, yz = 0.0 }
joint = { type = "fixed", origin = [0.2, 0.0, 0.0], rotation = { rpy = [0.3, -0.2, 0.5] } }
[[bodies]]
name = "slider"
parent = "bracket"
mass = 0.7
com = [0.0, 0.03, 0.0]
inertia = { xx = 0.004, yy = 0.005, zz = 0.003, xy = 0.0001, xz = 0.0, yz = -0.0002 }
joint = { type = "prismatic", coordinate = "d", axis = [0.6, 0.0, 0.8], origin = [0.05, 0.02, 0.0] }
[[bodies]]
name = "arm"
parent = "slider"
mass = 0.5
com = [0.1, 0.0, 0.0]
inertia = { xx = 0.001, yy = 0.006, zz = 0.006, xy = 0.0, xz = 0.0002, yz = 0.0 }
joint = { coordinate = "qb", axis = "y", origin = [0.0, 0.1, 0.0] }
[[bodies]]
name = "twig"
parent = "a"
mass = 0.3
com = [0.0, 0.0, 0.05]
inertia = { xx = 0.001, yy = 0.001, zz = 0.0005, xy = 0.0, xz = 0.0, yz = 0.0 }
joint = { coordinate = "qc", axis = "-x", origin = [-0.1, 0.05, 0.0] }
"""


@pytest.mark.parametrize("mode", ["parametric", "fixed"])
def test_forward_dynamics_solves_a_welded_sliding_tree(mode):
    model = model_from_text(WELDED_AND_SLIDING)
    assert_solves(with_forward_dynamics(model, mode), np.random.default_rng(5))


@pytest.mark.parametrize("name", ["chain_4", "chain_24", "gimbal", "ur5"])
def test_the_rule_keeps_forward_dynamics_where_cheaper(name):
    model = load_model(ROOT / "models" / f"{name}.toml", shown_as=f"models/{name}.toml")
    n = len(model.coordinates)
    for mode in ("parametric", "fixed"):
        emitted, forced = derive(model, mode), with_forward_dynamics(model, mode)
        direct = casadi_op_count(forced.functions[-1])
        cheaper = direct < casadi_op_count(forced.functions[0]) + ldlt_solve_ops(n)
        names = [fn.name() for fn in emitted.functions]
        assert ("forward_dynamics" in names) == cheaper, (name, mode, direct)
        assert (emitted.xi is not None) == cheaper
    # the shipped long chain is where it pays: fewer operations than J + f alone
    if name == "chain_24":
        assert direct < casadi_op_count(forced.functions[0])
