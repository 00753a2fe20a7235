"""eomgen.Model: metadata, and J, f, K, U equal to the CLI's `eomgen eval` to the last bit."""

from __future__ import annotations

import json

import numpy as np
import pytest

import eomgen
from conftest import ROOT, run_cli

GIMBAL = ROOT / "models" / "gimbal.toml"

# the CLI's (--backend, --fixed) for each backend name of the package
CLI_BACKENDS = {
    "generated": ["--backend", "generated"],
    "generated-fixed": ["--backend", "generated", "--fixed"],
    "newton-euler": ["--backend", "newton-euler"],
    "ir": ["--backend", "ir"],
}


def cli_eval(model: str, backend: str, lines: list[dict]) -> list[dict]:
    """`eomgen eval` on `lines`; one parsed result per line."""
    done = run_cli("eval", model, *CLI_BACKENDS[backend], stdin="\n".join(json.dumps(x) for x in lines) + "\n")
    assert done.returncode == 0, done.stderr
    return [json.loads(line) for line in done.stdout.splitlines()]


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def random_states(rng: np.random.Generator, rows: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    return rng.uniform(-np.pi, np.pi, (rows, n)), rng.uniform(-3.0, 3.0, (rows, n))


@pytest.fixture(scope="module")
def gimbal() -> eomgen.Model:
    return eomgen.Model.load(str(GIMBAL))


def test_metadata(gimbal: eomgen.Model) -> None:
    assert gimbal.name == "gimbal"
    assert gimbal.coordinates == ["alpha", "alpha_m", "beta", "beta_m"]
    assert len(gimbal.parameters) == 44 and gimbal.parameters["g"] == pytest.approx(9.81, rel=1e-3)
    assert gimbal.backends == {
        "generated": True, "generated-fixed": True, "newton-euler": True, "ir": True, "ir-fixed": True
    }
    assert "psi_ddot" in gimbal.base_inputs and "a_a" in gimbal.base_inputs


@pytest.mark.parametrize("backend", sorted(CLI_BACKENDS))
def test_single_and_batched_equal_cli_eval(gimbal: eomgen.Model, backend: str) -> None:
    # 22 states: five calls of four states (the emitted `_x4` functions), then two single ones
    rng = np.random.default_rng(7)
    q, qd = random_states(rng, 22, 4)
    psi_dot = rng.uniform(-1, 1, 22)
    a_a = rng.uniform(-2, 2, (22, 3))
    params = {} if backend == "generated-fixed" else {"m2": 1.7, "d_c_x": 0.013}
    lines = [
        {"q": list(q[i]), "qd": list(qd[i]), "params": params,
         "base": {"delta": 0.1, "psi_dot": psi_dot[i], "a_a": list(a_a[i])}}
        for i in range(22)
    ]
    expected = cli_eval(str(GIMBAL), backend, lines)
    base = {"delta": 0.1, "psi_dot": psi_dot, "a_a": a_a}
    J, f = gimbal.mass_matrix_and_bias(q, qd, base=base, params=params, backend=backend)
    K, U = gimbal.energies(q, qd, base=base, params=params, backend=backend)
    assert J.shape == (22, 4, 4) and f.shape == (22, 4) and K.shape == (22,)
    assert same_bits(J, [e["J"] for e in expected])
    assert same_bits(f, [e["f"] for e in expected])
    assert same_bits(K, [e["K"] for e in expected]) and same_bits(U, [e["U"] for e in expected])
    for i in (0, 13, 21):
        base_i = {"delta": 0.1, "psi_dot": psi_dot[i], "a_a": a_a[i]}
        J1, f1 = gimbal.mass_matrix_and_bias(q[i], qd[i], base=base_i, params=params, backend=backend)
        K1, U1 = gimbal.energies(q[i], qd[i], base=base_i, params=params, backend=backend)
        assert J1.shape == (4, 4) and isinstance(K1, float)
        assert same_bits(J1, expected[i]["J"]) and same_bits(f1, expected[i]["f"])
        assert same_bits(K1, expected[i]["K"]) and same_bits(U1, expected[i]["U"])


def test_auto_is_generated_when_current(gimbal: eomgen.Model) -> None:
    q, qd = random_states(np.random.default_rng(1), 5, 4)
    assert same_bits(gimbal.mass_matrix_and_bias(q, qd)[0], gimbal.mass_matrix_and_bias(q, qd, backend="generated")[0])


def test_manipulator_model_equals_cli() -> None:
    path = str(ROOT / "models" / "pendulum_t1.toml")
    model = eomgen.Model.load(path)
    n = len(model.coordinates)
    q, qd = random_states(np.random.default_rng(3), 6, n)
    expected = cli_eval(path, "newton-euler", [{"q": list(q[i]), "qd": list(qd[i])} for i in range(6)])
    J, f = model.mass_matrix_and_bias(q, qd, backend="newton-euler")
    assert same_bits(J, [e["J"] for e in expected]) and same_bits(f, [e["f"] for e in expected])


def test_integer_and_list_inputs_are_converted(gimbal: eomgen.Model) -> None:
    J1, _ = gimbal.mass_matrix_and_bias([0, 1, 0, 1], np.zeros(4, dtype=np.int32))
    J2, _ = gimbal.mass_matrix_and_bias(np.array([0.0, 1.0, 0.0, 1.0]), np.zeros(4))
    assert same_bits(J1, J2)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"q": np.zeros(3), "qd": np.zeros(3)}, "q: shape (3,): expected (4,)"),
        ({"q": np.zeros((2, 5)), "qd": np.zeros((2, 5))}, "q: shape (2, 5)"),
        ({"q": np.zeros((2, 4)), "qd": np.zeros((3, 4))}, "qd: shape (3, 4): expected the shape of q"),
        ({"q": np.zeros(4, dtype=complex), "qd": np.zeros(4)}, "q: dtype complex128"),
        ({"q": np.array(["a"] * 4), "qd": np.zeros(4)}, "q: dtype <U1"),
        ({"q": [0, 0, 0, float("nan")], "qd": np.zeros(4)}, "q: entry 3 (flat index) is NaN"),
        ({"q": np.zeros(4), "qd": np.zeros(4), "base": {"zeta": 1.0}}, 'base["zeta"]: unknown base input'),
        ({"q": np.zeros(4), "qd": np.zeros(4), "base": {"v_a": 1.0}}, 'base["v_a"]: shape (): expected (3,)'),
        ({"q": np.zeros((2, 4)), "qd": np.zeros((2, 4)), "base": {"psi": np.zeros(3)}},
         'base["psi"]: shape (3,): expected () or (2,)'),
        ({"q": np.zeros(4), "qd": np.zeros(4), "params": {"m7": 1.0}}, 'params["m7"]: no parameter'),
        ({"q": np.zeros(4), "qd": np.zeros(4), "params": {"m1": "x"}}, 'params["m1"] = x: expected a number'),
        ({"q": np.zeros(4), "qd": np.zeros(4), "params": {"m1": -1.0}}, "params: "),
        ({"q": np.zeros(4), "qd": np.zeros(4), "backend": "casadi"}, 'backend "casadi": unknown'),
        ({"q": np.zeros(4), "qd": np.zeros(4), "params": {"m1": 2.0}, "backend": "generated-fixed"},
         "fixed mode evaluates the model's default parameters only"),
    ],
)
def test_bad_arguments_raise_value_error(gimbal: eomgen.Model, arguments: dict, message: str) -> None:
    with pytest.raises(ValueError) as caught:
        gimbal.mass_matrix_and_bias(**arguments)
    assert message in str(caught.value)
    assert not isinstance(caught.value, eomgen.InputError)


def test_bad_model_file_raises_input_error(tmp_path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(GIMBAL.read_text().replace('m2 = ', 'm2 = -', 1))
    with pytest.raises(eomgen.InputError) as caught:
        eomgen.Model.load(str(bad))
    done = run_cli("check", str(bad))
    assert done.returncode == 2
    e = caught.value
    assert e.file == str(bad) and e.field and e.reason
    assert str(e) in done.stderr


def test_a_panic_inside_rust_becomes_an_exception() -> None:
    with pytest.raises(eomgen.InternalError, match="deliberate panic for the test"):
        eomgen._panic_for_test()
