"""The generated model files: structure per analysis type, names, parameters (their freshness:
`cargo xtask codegen --check`)."""

import re
import tomllib

import pytest

from conftest import REPO_ROOT
from helpers import generate

PASSIVE_AXES = {"T1": 1, "T2": 2, "T3": 3}
MODEL_AXIS = {"x": "-z", "y": "-x", "z": "y"}


def scalar(model, value):
    return model["parameters"][value] if isinstance(value, str) else value


@pytest.mark.parametrize("kind", ["T1", "T2", "T3"])
@pytest.mark.parametrize("members,segments", [(1, 1), (1, 3), (2, 4), (3, 2)])
def test_counts_per_type(tmp_path, kind, members, segments):
    model, _ = generate(tmp_path, "--members", str(members), "--segments", str(segments), "--type", kind)
    na = PASSIVE_AXES[kind]
    bodies = model["bodies"]
    passive = members * (segments - 1) * na
    # one active joint per member (4.3a), na passive axes at each of the nseg - 1 inner joints (4.3b-d)
    assert len(bodies) == members + passive
    assert sum(1 for b in bodies if b.get("massless")) == members * (segments - 1) * (na - 1)
    assert sum(1 for b in bodies if not b.get("massless")) == members * segments
    assert len(model.get("springs", [])) == passive
    assert "friction" not in model  # default: no friction
    coords = [b["joint"]["coordinate"] for b in bodies]
    assert len(set(coords)) == len(coords)
    assert [c for c in coords if c.startswith("a")] == [f"a{i}" for i in range(1, members + 1)]
    # every spring is on a passive coordinate, each passive coordinate has one spring
    assert sorted(s["joint"] for s in model.get("springs", [])) == sorted(c for c in coords if c.startswith("p"))


@pytest.mark.parametrize("kind", ["T1", "T2", "T3"])
def test_tree_names_and_parameters(tmp_path, kind):
    model, _ = generate(tmp_path, "--members", "2", "--segments", "3", "--type", kind)
    params = model["parameters"]
    assert all(re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", p) for p in params)
    coords = {b["joint"]["coordinate"] for b in model["bodies"]}
    assert not coords & set(params)
    seen = {"base"}
    used = {model["base"]["gravity"]}
    for b in model["bodies"]:
        assert b["parent"] in seen, f"{b['name']}: parent {b['parent']} not listed before"
        seen.add(b["name"])
        values = [b["joint"]["origin"]]
        if not b.get("massless"):
            values += [[b["mass"]], b["com"], list(b["inertia"].values())]
        for group in values:
            used |= {v for v in group if isinstance(v, str)}
    used |= {s["stiffness"] for s in model.get("springs", [])}
    assert used == set(params), "every parameter defined is used and every one used is defined"
    # axes: active joints about y; passive names end with the paper axis, mapped as documented
    for b in model["bodies"]:
        c, axis = b["joint"]["coordinate"], b["joint"]["axis"]
        assert axis == ("y" if c.startswith("a") else MODEL_AXIS[c[-1]])
    # massless frames are followed by a child at the same point
    for idx, b in enumerate(model["bodies"]):
        if b.get("massless"):
            child = model["bodies"][idx + 1]
            assert child["parent"] == b["name"] and child["joint"]["origin"] == [0, 0, 0]


def test_coordinate_order_follows_4_3(tmp_path):
    """(4.3a)/(4.3d): per member the active angle, then per segment θ1, θ2, θ3 (x, y, z)."""
    model, _ = generate(tmp_path, "--members", "2", "--segments", "3", "--type", "T3")
    coords = [b["joint"]["coordinate"] for b in model["bodies"]]
    assert coords == ["a1", "p1_1x", "p1_1y", "p1_1z", "p1_2x", "p1_2y", "p1_2z",
                      "a2", "p2_1x", "p2_1y", "p2_1z", "p2_2x", "p2_2y", "p2_2z"]


def test_geometry_numbers(tmp_path):
    """The default member: 0.5 m aluminium bar 2 mm x 25 mm, 4 segments -> l = 0.125 m."""
    model, _ = generate(tmp_path, "--members", "1", "--segments", "4", "--type", "T3")
    p = model["parameters"]
    l, b, h, rho = 0.125, 0.002, 0.025, 2700.0
    m = rho * b * h * l
    assert p["m1"] == pytest.approx(m, rel=1e-11)
    assert p["l1_z"] == -l and p["c1_z"] == -l / 2
    # model x = paper y (across the bar, along b): I = m (h² + l²)/12; model y = paper z: m (b² + l²)/12
    assert p["I1_xx"] == pytest.approx(m * (h**2 + l**2) / 12, rel=1e-11)
    assert p["I1_yy"] == pytest.approx(m * (b**2 + l**2) / 12, rel=1e-11)
    assert p["I1_zz"] == pytest.approx(m * (b**2 + h**2) / 12, rel=1e-11)
    assert p["k1_z"] == pytest.approx(69e9 * h * b**3 / 12 / l, rel=1e-11)
    assert p["k1_y"] == pytest.approx(69e9 * b * h**3 / 12 / l, rel=1e-11)


def test_friction_entries(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text("[member]\nviscous = 0.02\ncoulomb = 0.05\n")
    model, _ = generate(tmp_path, "--members", "2", "--segments", "2", "--type", "T1", "--spec", str(spec))
    fr = {f["joint"]: f for f in model["friction"]}
    assert set(fr) == {"a1", "a2"}  # (4.6c): no friction on passive joints
    # (4.6b): viscous γ_v and Coulomb γ_c; static level defaults to γ_c, stick band to 1e-3 rad/s
    assert fr["a1"] == {"joint": "a1", "viscous": 0.02, "dynamic": 0.05, "static_max": 0.05, "stick_velocity": 0.001}




def test_example_models_shape():
    t1 = tomllib.loads((REPO_ROOT / "models/pendulum_t1.toml").read_text())
    t3 = tomllib.loads((REPO_ROOT / "models/pendulum_t3.toml").read_text())
    assert t1["name"] == "pendulum_t1" and t3["name"] == "pendulum_t3"
    # section 5: two members, four segments, T1 -> 2 x (1 + 3) = 8 coordinates; T3 -> 2 x (1 + 9) = 20
    assert len(t1["bodies"]) == 8 and len(t3["bodies"]) == 20
    assert "friction" not in t1 and "friction" not in t3  # free pendulum: T_FR = 0
