"""Model-file validation: the same refusals, field paths and messages as runtime/src/model.rs
(the cases of runtime/tests/model_file.rs, plus more of the rules)."""

import pytest
from conftest import GIMBAL, GIMBAL_PARAMETER_NAMES, load_model, load_model_text, referenced_gimbal_parameters

from eomgen_deriver.model import ModelError, rust_exp, rust_float

RUNTIME_CASES = [
    ("m2 = 0.8", "m2 = -0.8", "bodies[2].mass = -0.8 (parameter m2): mass must be > 0"),
    ('axis = "z", origin = ["d_b_x"', 'axis = [0, 0, 0], origin = ["d_b_x"', "bodies[0].joint.axis = [0, 0, 0]: axis must not be zero"),
    ('parent = "body1"', 'parent = "bdy1"', 'bodies[2].parent = "bdy1": no body of that name'),
    ('mass = "m1"', 'mas = "m1"', 'bodies[0].mas = "m1": unknown field'),
    ('mass = "m1"', 'mass = "m_one"', 'bodies[0].mass = "m_one": no parameter of that name'),
    ("I2_xx = 4.0e-3", "I2_xx = -4.0e-3", "bodies[2].inertia"),
    ("I1_zz = 1.5e-2", "I1_zz = 3.0e-2", "triangle inequality"),
    ("inductance = 1.0e-3", "inductance = 0.0", "motors[0].inductance = 0: inductance L must be > 0"),
    ("stick_velocity = 0.05", "stick_velocity = -0.05", "friction[2].stick_velocity = -0.05: stick velocity omega_min must be > 0"),
    ('joint = "alpha_m"\nresistance', 'joint = "alfa_m"\nresistance', 'motors[0].joint = "alfa_m": no joint coordinate'),
    ("g = 9.81", "g = nan", "parameters.g = nan: expected a finite number"),
]

MORE_CASES = [
    ('name = "gimbal"', 'name = "Gimbal"', 'name = "Gimbal": must match [a-z][a-z0-9_]*'),
    ('name = "gimbal"', 'name = "gimbal"\nstrategy = "magic"', 'strategy = "magic": must be "lagrange"'),
    ('name = "gimbal"', 'name = "gimbal"\ncolour = "red"', 'colour = "red": unknown field'),
    ('sequence = ["x", "z", "y"]', 'sequence = ["x", "x", "y"]', 'base.sequence = ["x", "x", "y"]: adjacent axes must differ'),
    ('name = "R1"\nparent = "base"', 'name = "body1"\nparent = "base"', 'bodies[1].name = "body1": body names must be unique'),
    ('coordinate = "beta_m"', 'coordinate = "beta"', 'bodies[3].joint.coordinate = "beta": coordinate names must be unique'),
    ('com = ["d_c_x", "d_c_y", "d_c_z"]', 'com = ["d_c_x", "d_c_y"]', "bodies[0].com = [\"d_c_x\", \"d_c_y\"]: expected an array of 3"),
    ('axis = "x", origin = [0, 0, 0] }\n\n[[bodies]]\nname = "R2"', 'axis = "w", origin = [0, 0, 0] }\n\n[[bodies]]\nname = "R2"', 'bodies[2].joint.axis = "w": expected "x"'),
    ("ratio = 40.0                # N", "ratio = 0.0                # N", "gears[0].ratio = 0: ratio N must not be 0"),
    ('rotor = "beta_m"\nload = "beta"', 'rotor = "beta_m"\nload = "beta_m"', 'gears[1].load = "beta_m": load must differ from rotor'),
    ("static_max = 3.0e-3", "static_max = 1.0e-3", "friction[2].static_max = 0.001: must be >= dynamic (0.002)"),
    ('joint = "beta"\nviscous', 'joint = "alpha"\nviscous', 'friction[1].joint = "alpha": at most one [[friction]] entry per joint'),
    ("resistance = 2.0 ", "resistance = 2.0\nbrushes = 2\n", 'motors[0].brushes = 2: unknown field'),
    ("d_b_z = 0.15", "d_b_z = 0.15\n1bad = 2.0", "parameters.1bad = 2.0: parameter names must match"),
    ("I1_yy = 1.0e-2", "I1_yy = 1.0e-5", "bodies[0].inertia = { xx = 0.012 (parameter I1_xx), yy = 0.00001 (parameter I1_yy), zz = 0.015 (parameter I1_zz), xy = "),
]


def error_after(old: str, new: str) -> str:
    text = GIMBAL.read_text()
    assert old in text, f"test setup: {old!r} not in the gimbal model"
    with pytest.raises(ModelError) as e:
        load_model_text(text.replace(old, new, 1), "bad.toml")
    return str(e.value)


@pytest.mark.parametrize("old,new,expected", RUNTIME_CASES + MORE_CASES)
def test_bad_models_are_refused_with_field_value_and_reason(old, new, expected):
    msg = error_after(old, new)
    assert msg.startswith("bad.toml: "), msg
    assert expected in msg, f"expected {expected!r} in {msg!r}"


def test_gimbal_loads_with_44_mechanism_parameters(gimbal_model):
    assert gimbal_model.coordinates == ["alpha", "alpha_m", "beta", "beta_m"]
    used = [gimbal_model.parameters[i].name for i in gimbal_model.mechanism_parameters()]
    assert used == referenced_gimbal_parameters()
    assert [gimbal_model.parameters[i].name for i in range(len(gimbal_model.parameters))] == GIMBAL_PARAMETER_NAMES
    assert (len(gimbal_model.motors), len(gimbal_model.gears), len(gimbal_model.friction)) == (2, 2, 4)
    assert len(gimbal_model.sha256) == 64


def test_unknown_field_is_reported_before_missing_ones():
    # `mas` is misspelt: the message names the unknown field, not the missing `mass`
    msg = error_after('mass = "m1"', 'mas = "m1"')
    assert "unknown field (expected one of: name, parent, massless, mass, com, inertia, joint" in msg


def test_massless_body_rules():
    base = """name = "m"
[base]
[[bodies]]
name = "frame"
parent = "base"
massless = true
joint = { coordinate = "a", axis = "z" }
"""
    with pytest.raises(ModelError, match=r"bodies\[0\]\.massless = true: a massless body must carry at least one child"):
        load_model_text(base, "m.toml")
    with pytest.raises(ModelError, match=r"bodies\[0\]\.mass = 1: a massless body has no mass"):
        load_model_text(base.replace("massless = true", "massless = true\nmass = 1"), "m.toml")


def test_general_axis_is_normalized():
    text = """name = "m"
[base]
[[bodies]]
name = "b"
parent = "base"
mass = 1
inertia = { xx = 1, yy = 1, zz = 1 }
joint = { coordinate = "a", axis = [3, 0, 4] }
"""
    m = load_model_text(text, "m.toml")
    assert m.bodies[0].axis == pytest.approx((0.6, 0.0, 0.8))


def test_missing_file_and_syntax_error(tmp_path):
    with pytest.raises(ModelError, match=r"nope\.toml: \(file\) = -: cannot read"):
        load_model(tmp_path / "nope.toml", shown_as="nope.toml")
    with pytest.raises(ModelError, match=r"x\.toml: \(syntax\) = -: "):
        load_model_text("name = ", "x.toml")


def test_numbers_are_shown_as_rust_prints_them():
    # Rust `{}` of f64: shortest round-trip digits without exponent; `{:.6e}`: exponent unpadded
    assert [rust_float(x) for x in (-0.8, 0.0, 2.0, 1e-3, 1.5e-7, 1e21)] == [
        "-0.8", "0", "2", "0.001", "0.00000015", "1000000000000000000000"
    ]
    assert rust_exp(0.012) == "1.200000e-2" and rust_exp(-3.5e-7) == "-3.500000e-7"
