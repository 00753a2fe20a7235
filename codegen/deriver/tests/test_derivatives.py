"""`derivatives` (`derivatives = true`, docs/ir.md): CasADi's jacobians of `f` and `J a` against
central differences of the module's own `mass_matrix_and_bias`, in both modes; only the models that
ask for the function get it; the key's bad values are refused."""

import numpy as np
import pytest
from conftest import GIMBAL, call, defaults, model_from_text

from eomgen_deriver.derive import DERIVATIVE_OUTPUTS, derive
from eomgen_deriver.ir import module_ir
from eomgen_deriver.model import ModelError

PENDULUM = """
name = "pendulum"
[parameters]
m = 1.5
[base]
gravity = 9.81
[[bodies]]
name = "link"
parent = "base"
mass = "m"
com = [0.0, 0.0, -0.3]
inertia = { xx = 0.02, yy = 0.01, zz = 0.02 }
joint = { coordinate = "theta", axis = "x" }
"""

STEP = 1e-6


def random_point(rng, n):
    q = rng.uniform(-np.pi, np.pi, n)
    qd = rng.uniform(-3.0, 3.0, n)
    base = np.concatenate([
        rng.uniform(-1.0, 1.0, 3), rng.uniform(-2.0, 2.0, 3), rng.uniform(-5.0, 5.0, 3),
        rng.uniform(-2.0, 2.0, 3), rng.uniform(-5.0, 5.0, 3),
    ])
    return q, qd, base, rng.uniform(-5.0, 5.0, n)


def central_differences(fn, q, qd, base, params, a):
    """`∂f/∂q`, `∂f/∂q̇`, `∂(J a)/∂q`, `∂f/∂base` by central differences of `fn`
    (`mass_matrix_and_bias`), step STEP."""

    def f_and_ja(q, qd, base):
        J, f = call(fn, q, qd, base, params)
        return f[:, 0], J @ a

    def column(which, of, k):
        x = [q.copy(), qd.copy(), base.copy()]
        up, down = [v.copy() for v in x], [v.copy() for v in x]
        up[which][k] += STEP
        down[which][k] -= STEP
        return (f_and_ja(*up)[of] - f_and_ja(*down)[of]) / (2 * STEP)

    n = len(q)
    return {
        "df_dq": np.column_stack([column(0, 0, k) for k in range(n)]),
        "df_dqd": np.column_stack([column(1, 0, k) for k in range(n)]),
        "dJa_dq": np.column_stack([column(0, 1, k) for k in range(n)]),
        "df_dbase": np.column_stack([column(2, 0, k) for k in range(15)]),
    }


def exact(fn, q, qd, base, params, a):
    out = fn(q, qd, base, params, a)
    return {name: np.array(o.full()) for name, o in zip(DERIVATIVE_OUTPUTS, out)}


@pytest.mark.parametrize("mode", ["parametric", "fixed"])
def test_gimbal_derivatives_equal_central_differences(gimbal_model, mode):
    assert gimbal_model.derivatives
    mod = derive(gimbal_model, mode)
    names = [f.name() for f in mod.functions]
    # the gimbal's direct forward dynamics is cheaper than J + f and a solve: it comes last
    assert names == ["mass_matrix_and_bias", "energies", "derivatives", "forward_dynamics"]
    deriv = mod.functions[2]
    assert [deriv.name_in(i) for i in range(deriv.n_in())] == ["q", "qd", "base", "params", "a"]
    rng = np.random.default_rng(31)
    params = defaults(mod) * (1.0 + 0.2 * rng.uniform(-1.0, 1.0, len(mod.parameters)))
    for _ in range(5):
        q, qd, base, a = random_point(rng, 4)
        got = exact(deriv, q, qd, base, params, a)
        want = central_differences(mod.functions[0], q, qd, base, params, a)
        for name in DERIVATIVE_OUTPUTS:
            scale = max(1.0, np.abs(want[name]).max())
            # the differences' own accuracy: truncation h² f''' and rounding ε f / h
            np.testing.assert_allclose(got[name], want[name], rtol=0, atol=1e-7 * scale, err_msg=name)
        # a constant base velocity changes nothing: its columns are exactly zero
        assert np.all(got["df_dbase"][:, 9:12] == 0.0)


def test_pendulum_derivatives_are_the_closed_form():
    """A pendulum about x hanging at θ = 0 (com at `(0, 0, −c)`, test_closed_form.py):
    `f = −m g c sin θ` on a fixed base, so `∂f/∂θ = −m g c cos θ`; `J = I_xx + m c²` constant."""
    mod = derive(model_from_text(PENDULUM.replace('name = "pendulum"', 'name = "pendulum"\nderivatives = true')),
                 "parametric")
    deriv = next(f for f in mod.functions if f.name() == "derivatives")
    m, c, g = 1.5, 0.3, 9.81
    for theta in (-2.0, 0.3, 1.1):
        got = exact(deriv, [theta], [0.7], np.zeros(15), [m], [2.0])
        J, f = call(mod.functions[0], [theta], [0.7], np.zeros(15), [m])
        np.testing.assert_allclose(f[0, 0], -m * g * c * np.sin(theta), rtol=1e-13)
        np.testing.assert_allclose(got["df_dq"][0, 0], -m * g * c * np.cos(theta), rtol=1e-13)
        assert got["df_dqd"][0, 0] == 0.0 and got["dJa_dq"][0, 0] == 0.0


def test_only_models_that_ask_get_the_function():
    plain = derive(model_from_text(PENDULUM), "parametric")
    # (the 1-dof pendulum's direct forward dynamics is cheaper than a solve, test_forward_dynamics.py)
    assert [f.name() for f in plain.functions] == ["mass_matrix_and_bias", "energies", "forward_dynamics"]
    assert "derivatives" not in module_ir(plain, "p.toml", PENDULUM.encode())
    off = model_from_text(PENDULUM.replace('name = "pendulum"', 'name = "pendulum"\nderivatives = false'))
    assert "derivatives" not in [f.name() for f in derive(off, "fixed").functions]


def test_the_ir_of_the_derivatives(gimbal_model):
    mod = derive(gimbal_model, "parametric")
    doc = module_ir(mod, "models/gimbal.toml", GIMBAL.read_bytes())
    fn = doc["functions"][2]
    assert fn["name"] == "derivatives"
    assert [i["name"] for i in fn["inputs"]] == ["q", "qd", "base", "params", "a"]
    assert [(o["name"], o["shape"], o["symmetric"]) for o in fn["outputs"]] == [
        ("df_dq", [4, 4], False), ("df_dqd", [4, 4], False), ("dJa_dq", [4, 4], False),
        ("df_dbase", [4, 15], False),
    ]
    # the first two functions' references do not depend on the derivatives' accelerations
    first = [f["reference"] for f in doc["functions"][:2]]
    plain = derive(model_from_text(GIMBAL.read_text().replace("derivatives = true", "")), "parametric")
    assert first == [f["reference"] for f in module_ir(plain, "models/gimbal.toml", b"")["functions"][:2]]


@pytest.mark.parametrize("value, shown", [('"yes"', '"yes"'), ("1", "1")])
def test_a_bad_derivatives_value_is_refused(value, shown):
    text = PENDULUM.replace('name = "pendulum"', f'name = "pendulum"\nderivatives = {value}')
    with pytest.raises(ModelError) as e:
        model_from_text(text)
    assert "derivatives" in str(e.value) and shown in str(e.value) and "true or false" in str(e.value)
