"""`eomgen.linearize` against `eomgen linearize`: the same plant.json document, the matrices as
float64 arrays bit for bit, the `.npz` file read back, bad input refused as the CLI refuses it."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import ROOT, run_cli

import eomgen

SHIP = str(ROOT / "scenarios" / "gimbal_ship_los.toml")


@pytest.fixture(scope="module")
def cli_plant(tmp_path_factory):
    out = tmp_path_factory.mktemp("plant") / "plant.json"
    r = run_cli("linearize", SHIP, "--at", "0.3", "--outputs", "alpha,beta,T_E_gear1", "-o", str(out))
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    npz = tmp_path_factory.mktemp("npz") / "plant.npz"
    p = eomgen.linearize(SHIP, at=0.3, outputs=["alpha", "beta", "T_E_gear1"], npz=npz)
    return p, npz


def test_the_matrices_are_the_commands_bit_for_bit(plant, cli_plant):
    p, _ = plant
    for key in ("states", "inputs", "outputs", "poles", "operating_point", "gears", "mechanism_derivatives"):
        assert p[key] == cli_plant[key], key
    for key, shape in (("A", (12, 12)), ("B", (12, 2)), ("C", (3, 12)), ("D", (3, 2))):
        assert p[key].dtype == np.float64 and p[key].shape == shape, key
        assert np.array_equal(p[key], np.array(cli_plant[key])), key
    # the generated gimbal has the emitted derivatives (models/gimbal.toml: derivatives = true)
    assert p["mechanism_derivatives"] == "backend"
    assert p["inputs"] == ["u_R1", "u_R2"] and p["outputs"] == ["alpha", "beta", "T_E_gear1"]


def test_the_npz_file_holds_the_named_matrices(plant):
    p, npz = plant
    with np.load(npz) as f:
        assert sorted(f.files) == sorted(["A", "B", "C", "D", "states", "inputs", "outputs", "x0", "poles", "plant_json"])
        for key in "ABCD":
            assert np.array_equal(f[key], p[key]), key
        assert list(f["states"]) == p["states"] and list(f["outputs"]) == p["outputs"]
        assert list(f["inputs"]) == p["inputs"]
        assert np.array_equal(f["x0"], [p["operating_point"]["state"][s] for s in p["states"]])
        assert np.array_equal(f["poles"], [complex(q["re"], q["im"]) for q in p["poles"]])
        document = json.loads(str(f["plant_json"]))
    assert document["outputs"] == p["outputs"] and document["A"] == p["A"].tolist()
    assert not list(npz.parent.glob(".*partial*"))


def test_a_loaded_scenario_and_the_newton_euler_backend(plant):
    p, _ = plant
    scenario = eomgen.Scenario.load(SHIP)
    q = eomgen.linearize(scenario, at=0.3, outputs=["alpha", "beta", "T_E_gear1"], backend="newton-euler")
    assert q["mechanism_derivatives"] == "newton-euler complex step"
    # the two routes (and the two backends' operating points) agree closely, not bit for bit
    for key in "ABCD":
        scale = np.maximum(np.abs(p[key]).max(axis=1, keepdims=True), 1e-300)
        assert np.all(np.abs(q[key] - p[key]) <= 1e-8 * scale), key


def test_bad_input_is_refused_as_the_cli_refuses_it(tmp_path):
    with pytest.raises(eomgen.InputError) as e:
        eomgen.linearize(SHIP, at=-1.0)
    assert e.value.field == "at" and "must be a time within the scenario's run" in e.value.reason
    with pytest.raises(eomgen.InputError) as e:
        eomgen.linearize(SHIP, at=0.0, outputs=["nowhere"])
    assert e.value.field == "outputs" and '"nowhere"' in e.value.reason
    with pytest.raises(eomgen.InputError) as e:
        eomgen.linearize(SHIP, at=0.0, inputs=["u_X"])
    assert e.value.field == "inputs"
    with pytest.raises(eomgen.InputError) as e:
        eomgen.linearize(SHIP)
    assert e.value.field == "at"
    with pytest.raises(ValueError, match="must end in .npz"):
        eomgen.linearize(SHIP, at=0.0, npz=tmp_path / "plant.txt")
    with pytest.raises(ValueError, match="backend"):
        eomgen.linearize(SHIP, at=0.0, backend="fast")
    assert not list(tmp_path.iterdir())
