"""The IR writer and the command line: schema, SSA, a Python interpretation of the ops against
CasADi's reference evaluations, determinism, bad input (the checked-in files' freshness:
`cargo xtask codegen --check`)."""

import json
import math
import os
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest
from conftest import DERIVER, GIMBAL, ROOT, referenced_gimbal_parameters

from eomgen_deriver.ir import IrError, function_ir, ir_text, module_ir

UNARY = {"neg": lambda a: -a, "sq": lambda a: a * a, "twice": lambda a: 2 * a, "inv": lambda a: 1 / a,
         "sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "tan": math.tan, "abs": abs}
BINARY = {"add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
          "div": lambda a, b: a / b, "pow": lambda a, b: a**b}


def interpret(fn_ir: dict, inputs: dict) -> dict:
    """Evaluates the IR's ops (docs/ir.md) and returns the outputs dense."""
    names = [i["name"] for i in fn_ir["inputs"]]
    w = []
    for op in fn_ir["ops"]:
        kind = op[0]
        if kind == "input":
            w.append(inputs[names[op[1]]][op[2]])
        elif kind == "const":
            w.append(op[1])
        elif kind in UNARY:
            w.append(UNARY[kind](w[op[1]]))
        else:
            w.append(BINARY[kind](w[op[1]], w[op[2]]))
    out = {}
    for o in fn_ir["outputs"]:
        dense = np.zeros(o["shape"])
        for idx, v in zip(o["nonzeros"], o["values"]):
            dense[tuple(idx)] = w[v]
            if o["symmetric"]:
                dense[tuple(reversed(idx))] = w[v]
        out[o["name"]] = dense
    return out


def run_cli(*args, cwd=ROOT):
    env = dict(os.environ, PYTHONPATH=str(DERIVER))
    return subprocess.run([sys.executable, "-m", "eomgen_deriver", *args], cwd=cwd, env=env, capture_output=True, text=True)


@pytest.fixture(scope="module")
def gimbal_ir(gimbal_parametric):
    return module_ir(gimbal_parametric, "models/gimbal.toml", GIMBAL.read_bytes())


@pytest.fixture(scope="module")
def gimbal_fixed_ir(gimbal_fixed):
    return module_ir(gimbal_fixed, "models/gimbal.toml", GIMBAL.read_bytes())


def test_schema_header(gimbal_ir, gimbal_fixed_ir):
    assert gimbal_ir["schema"] == "eomgen-ir/1"
    assert (gimbal_ir["module"], gimbal_ir["mode"], gimbal_ir["strategy"]) == ("gimbal", "parametric", "newton-euler")
    assert (gimbal_fixed_ir["module"], gimbal_fixed_ir["mode"]) == ("gimbal_fixed", "fixed")
    assert gimbal_ir["model_file"] == "models/gimbal.toml"
    assert [p["name"] for p in gimbal_ir["parameters"]] == referenced_gimbal_parameters()
    assert gimbal_fixed_ir["parameters"] == []
    assert gimbal_ir["base_inputs"][:3] == ["delta", "psi", "gamma"] and len(gimbal_ir["base_inputs"]) == 15
    assert gimbal_ir["derivatives"] is True
    assert gimbal_ir["forward_dynamics"] is True
    assert [f["name"] for f in gimbal_ir["functions"]] == [
        "mass_matrix_and_bias", "energies", "derivatives", "forward_dynamics"
    ]
    shapes = [i["shape"] for i in gimbal_fixed_ir["functions"][0]["inputs"]]
    assert shapes == [[4], [4], [15], [0]]


def test_ops_are_ssa_and_outputs_listed_upper_triangle(gimbal_ir):
    for fn in gimbal_ir["functions"]:
        for k, op in enumerate(fn["ops"]):
            if op[0] not in ("input", "const"):
                assert all(0 <= a < k for a in op[1:]), (k, op)
        for o in fn["outputs"]:
            assert o["nonzeros"] == sorted(o["nonzeros"])
            if o["symmetric"]:
                assert all(i <= j for i, j in o["nonzeros"])
        arithmetic = sum(1 for op in fn["ops"] if op[0] not in ("input", "const"))
        assert arithmetic <= fn["casadi_op_count"]
    J = gimbal_ir["functions"][0]["outputs"][0]
    assert J["nonzeros"] == [[0, 0], [0, 2], [0, 3], [1, 1], [2, 2], [3, 3]]
    K = gimbal_ir["functions"][1]["outputs"][0]
    assert K["shape"] == [] and K["nonzeros"] == [[]]


@pytest.mark.parametrize("which", ["gimbal_ir", "gimbal_fixed_ir"])
def test_ir_interpretation_matches_casadi_references(which, request):
    doc = request.getfixturevalue(which)
    for fn in doc["functions"]:
        assert len(fn["reference"]) == 3
        for ref in fn["reference"]:
            got = interpret(fn, ref["inputs"])
            for name, want in ref["outputs"].items():
                np.testing.assert_allclose(got[name], np.array(want), rtol=1e-12, atol=1e-15, err_msg=name)


def test_unknown_op_code_is_an_error_naming_it():
    x = ca.SX.sym("x", 2)
    fn = ca.Function("g", [x], [ca.atan2(x[0], x[1])], ["x"], ["y"])
    with pytest.raises(IrError, match="OP_ATAN2"):
        function_ir(fn, [])


def test_floats_shortest_round_trip_and_one_op_per_line(gimbal_ir):
    text = ir_text(gimbal_ir)
    assert json.loads(text) == json.loads(json.dumps(gimbal_ir))
    assert '      "ops": [\n        ["input", ' in text
    for p in gimbal_ir["parameters"]:
        assert f'{{"name": "{p["name"]}", "default": {p["default"]!r}}}' in text


def test_derivation_is_deterministic(tmp_path):
    outs = []
    for seed in ("1", "2"):
        d = tmp_path / seed
        env_seed = dict(PYTHONHASHSEED=seed)
        env = dict(os.environ, PYTHONPATH=str(DERIVER), **env_seed)
        r = subprocess.run([sys.executable, "-m", "eomgen_deriver", "derive", "models/gimbal.toml",
                            "--out-dir", str(d), "--c-dir", str(d)], cwd=ROOT, env=env, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        outs.append({p.name: p.read_bytes() for p in sorted(d.iterdir())})
    assert sorted(outs[0]) == ["gimbal.c", "gimbal.json", "gimbal_fixed.c", "gimbal_fixed.json"]
    assert outs[0] == outs[1]


def test_bad_model_exits_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(GIMBAL.read_text().replace("m2 = 0.8", "m2 = -0.8"))
    out = tmp_path / "out"
    r = run_cli("derive", "models/gimbal.toml", str(bad), "--out-dir", str(out), "--c-dir", str(out))
    assert r.returncode == 2
    assert "bodies[2].mass = -0.8 (parameter m2): mass must be > 0" in r.stderr
    assert not out.exists() or list(out.iterdir()) == []


def test_an_unknown_strategy_exits_2_with_a_clear_message(tmp_path):
    m = tmp_path / "bad.toml"
    m.write_text(GIMBAL.read_text().replace('name = "gimbal"', 'name = "gimbal"\nstrategy = "hamilton"', 1))
    r = run_cli("derive", str(m), "--out-dir", str(tmp_path / "out"))
    assert r.returncode == 2
    assert 'strategy = "hamilton"' in r.stderr
    assert not (tmp_path / "out").exists()


def test_general_axes_and_massless_frames_go_through_the_ir():
    # a tree with a tilted axis, a negative axis, a massless frame and literal zeros
    from conftest import derive, model_from_text

    text = """
name = "tree"
[parameters]
m = 0.5
[base]
sequence = ["z", "y", "x"]
angles = ["a", "b", "c"]
[[bodies]]
name = "hub"
parent = "base"
massless = true
joint = { coordinate = "q0", axis = [1, 1, 0], origin = [0.1, 0, 0.2] }
[[bodies]]
name = "arm"
parent = "hub"
mass = "m"
com = [0.3, 0, -0.1]
inertia = { xx = 0.02, yy = 0.03, zz = 0.04, xz = 0.001 }
joint = { coordinate = "q1", axis = "-z", origin = [0, 0.05, 0] }
[[bodies]]
name = "tip"
parent = "base"
mass = 0.2
inertia = { xx = 0.001, yy = 0.001, zz = 0.001 }
joint = { coordinate = "q2", axis = "y" }
"""
    model = model_from_text(text)
    for mode in ("parametric", "fixed"):
        doc = module_ir(derive(model, mode), "tree.toml", text.encode())
        assert doc["base_inputs"][:6] == ["a", "b", "c", "a_dot", "b_dot", "c_dot"]
        for fn in doc["functions"]:
            for ref in fn["reference"]:
                got = interpret(fn, ref["inputs"])
                for name, want in ref["outputs"].items():
                    np.testing.assert_allclose(got[name], np.array(want), rtol=1e-12, atol=1e-15, err_msg=name)
