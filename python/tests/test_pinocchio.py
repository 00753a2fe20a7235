"""eomgen against Pinocchio on real URDFs (docs/import.md, "Verification against Pinocchio").

Robots of `example-robot-data` (a 6-axis arm, a 7-axis arm with two prismatic fingers, a
branched quadruped) are imported with `eomgen import --fixed-base --ignore-mimic` (Pinocchio
reads Panda's mimic finger as a joint of its own), derived by the deriver
(CasADi functions, no Rust emitted) and evaluated by the runtime's Newton-Euler (`eomgen eval
--backend newton-euler`); `J` must equal Pinocchio's `crba` and `f` equal `−rnea(q, q̇, 0)` on
the same URDF read by Pinocchio's own parser, at random states, to 1e-10 relative.
"""

from __future__ import annotations

import importlib.metadata
import json
import sys

import numpy as np
import pytest
from conftest import ROOT, run_cli

pin = pytest.importorskip("pinocchio", reason="pin is in python/requirements.txt (scripts/setup-python)")
sys.path.insert(0, str(ROOT / "codegen" / "deriver"))

from eomgen_deriver.derive import derive_by  # noqa: E402
from eomgen_deriver.model import load_model  # noqa: E402

ROBOTS = {
    "ur5": "ur_description/urdf/ur5_robot.urdf",  # 6-axis arm
    "panda": "panda_description/urdf/panda.urdf",  # 7-axis arm, two prismatic fingers, fixed hand
    "solo12": "solo_description/robots/solo12.urdf",  # quadruped: a tree of four legs
    # and more shapes: point masses welded on, a mimic gripper, another quadruped, continuous joints
    "talos_left_arm": "talos_data/robots/talos_left_arm.urdf",
    "a1": "a1_description/urdf/a1.urdf",
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
}
STATES = 5
TOLERANCE = 1e-10


def robot_urdf(name: str):
    root = importlib.metadata.distribution("example-robot-data").locate_file(
        "cmeel.prefix/share/example-robot-data/robots"
    )
    return root / ROBOTS[name]


def imported(name: str, folder):
    """`eomgen import --fixed-base` of robot `name` into `folder`: the URDF and the model file."""
    urdf = robot_urdf(name)
    out = folder / f"{name}.toml"
    # Pinocchio reads a <mimic> joint (Panda's second finger) as a joint of its own
    done = run_cli("import", str(urdf), "-o", str(out), "--fixed-base", "--name", name, "--ignore-mimic")
    assert done.returncode == 0, done.stderr
    assert "coordinates" in done.stdout
    return urdf, out


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request, tmp_path_factory):
    urdf, out = imported(request.param, tmp_path_factory.mktemp(request.param))
    return request.param, urdf, out


def pinocchio_q(model, names, q):
    """Pinocchio's configuration of eomgen's coordinates `q` (by joint name)."""
    qp = pin.neutral(model)
    for k, name in enumerate(names):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 1:
            qp[joint.idx_q] = q[k]
        else:  # a continuous joint: (cos θ, sin θ)
            qp[joint.idx_q : joint.idx_q + 2] = [np.cos(q[k]), np.sin(q[k])]
    return qp


def velocity_order(model, names):
    return [model.joints[model.getJointId(n)].idx_v for n in names]


def states(n, seed):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, n), rng.uniform(-2.0, 2.0, n)) for _ in range(STATES)]


def pinocchio_dynamics(model, data, names, q, qd):
    order = velocity_order(model, names)
    qp = pinocchio_q(model, names, q)
    v = np.zeros(model.nv)
    v[order] = qd
    M = pin.crba(model, data, qp)
    M = np.triu(M) + np.triu(M, 1).T
    tau = pin.rnea(model, data, qp, v, np.zeros(model.nv))
    return M[np.ix_(order, order)], -tau[order]


def assert_close(name, what, mine, theirs):
    scale = max(1.0, np.abs(theirs).max())
    err = np.abs(mine - theirs).max() / scale
    assert err <= TOLERANCE, f"{name}: {what} differs from Pinocchio's by {err:.3e} (relative)"


def assert_route_matches(name, urdf, path, route, seed):
    model = load_model(path)
    names = model.coordinates
    pm = pin.buildModelFromUrdf(str(urdf))
    data = pm.createData()
    assert sorted(names) == sorted(pm.names[i] for i in range(1, pm.njoints)), "coordinates by joint name"
    assert len(names) == pm.nv
    module = derive_by(model, "fixed", route)
    for q, qd in states(len(names), seed):
        J, f = (np.array(x.full()) for x in module.functions[0](q, qd, np.zeros(15), []))
        Jp, fp = pinocchio_dynamics(pm, data, names, q, qd)
        assert_close(name, f"J ({route})", J, Jp)
        assert_close(name, f"f ({route})", f[:, 0], fp)


def test_the_deriver_matches_pinocchio(robot):
    assert_route_matches(*robot, "newton-euler", 1)


def test_the_lagrange_route_matches_pinocchio_on_the_arm(tmp_path):
    assert_route_matches("ur5", *imported("ur5", tmp_path), "lagrange", 2)


def test_the_runtimes_newton_euler_matches_pinocchio(robot):
    name, urdf, path = robot
    model = load_model(path)
    names = model.coordinates
    pm = pin.buildModelFromUrdf(str(urdf))
    data = pm.createData()
    cases = states(len(names), 3)
    lines = "".join(json.dumps({"q": list(q), "qd": list(qd)}) + "\n" for q, qd in cases)
    done = run_cli("eval", str(path), "--backend", "newton-euler", stdin=lines)
    assert done.returncode == 0, done.stderr
    results = [json.loads(line) for line in done.stdout.splitlines()]
    assert len(results) == len(cases)
    for (q, qd), r in zip(cases, results):
        Jp, fp = pinocchio_dynamics(pm, data, names, q, qd)
        assert_close(name, "J (Newton-Euler)", np.array(r["J"]), Jp)
        assert_close(name, "f (Newton-Euler)", np.array(r["f"]), fp)


def test_the_robots_have_the_shapes_they_are_chosen_for(robot):
    name, _, path = robot
    model = load_model(path)
    kinds = [b.joint_type for b in model.bodies]
    parents = [b.parent for b in model.bodies if b.coordinate is not None]
    if name == "ur5":
        assert len(model.coordinates) == 6
    if name == "panda":
        assert kinds.count("prismatic") == 2 and "fixed" in kinds
    if name == "solo12":
        # four legs hang on the base: a tree, not a chain
        roots = [b for b in model.bodies if b.parent is None and b.coordinate is not None]
        assert len(roots) == 4, parents
