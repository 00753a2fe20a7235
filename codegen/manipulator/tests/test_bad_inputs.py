"""Bad inputs: a clear message naming the source, field, value and reason; exit 2; no file."""

import pytest

from helpers import run

CASES = [
    (["--type", "T4"], "--type = 'T4': known analysis types: T1, T2, T3"),
    (["--members", "0"], "--members = 0: need at least one member"),
    (["--segments", "0"], "--segments = 0: need at least one segment per member"),
    (["--name", "Bad-Name"], "--name = 'Bad-Name': model name must match"),
]
SPECS = [
    ("[member]\ndensity = -2700.0\n", "member.density = -2700.0: density must be > 0"),
    ("[member]\nlength = 0.0\n", "member.length = 0.0: length must be > 0"),
    ("[member]\nyoungs_modulus = 0\n", "member.youngs_modulus = 0.0: Young's modulus E must be > 0"),
    ("[member]\nshear_modulus = -1\n", "member.shear_modulus = -1.0: shear modulus G must be > 0"),
    ('[member]\nsection = { shape = "tube", d_out = 0.02, d_in = 0.02 }\n',
     "member.section.d_in = 0.02: inner diameter must be < d_out = 0.02"),
    ('[member]\nsection = { shape = "tube", d_out = -0.02 }\n', "member.section.d_out = -0.02: outer diameter must be > 0"),
    ('[member]\nsection = { shape = "rectangle", b = 0.0, h = 0.02 }\n', "member.section.b = 0.0: side must be > 0"),
    ('[member]\nsection = { shape = "hexagon" }\n', "member.section.shape = 'hexagon': expected \"rectangle\" or \"tube\""),
    ('[member]\nsection = { shape = "tube", d_out = 0.02, b = 0.01 }\n', "member.section.b = 0.01: unknown field for a tube"),
    ("[member]\ndensty = 2700.0\n", "member.densty = 2700.0: unknown field"),
    ("[member]\nviscous = -0.1\n", "member.viscous = -0.1: friction coefficient must be >= 0"),
    ("[member]\ncoulomb = 0.1\nstatic_max = 0.05\n", "member.static_max = 0.05: must be >= coulomb = 0.1"),
    ("[member]\ncoulomb = 0.1\nstick_velocity = 0.0\n", "member.stick_velocity = 0.0: must be > 0"),
    ('[member]\nlength = "long"\n', "member.length = 'long': expected a number"),
    ("[member]\nlength = nan\n", "member.length = nan: must be finite"),
    ("[[members]]\nlength = 0.3\n", "members = 1 entries: --members is 2"),
    ("[[members]]\nlength = 0.3\n[[members]]\nlength = -0.3\n", "members[1].length = -0.3: length must be > 0"),
    ("colour = 1\n", "colour = 1: unknown field"),
    ("gravity = -9.81\n", "gravity = -9.81: gravity must be >= 0"),
    ("[member\n", "(syntax) = -:"),
]


def base_args(out, extra=()):
    args = {"--members": "2", "--segments": "3", "--type": "T1"}
    extra = list(extra)
    for i in range(0, len(extra) - 1, 2):
        if extra[i] in args:
            args[extra[i]] = extra[i + 1]
    rest = [x for i in range(0, len(extra) - 1, 2) if extra[i] not in args for x in extra[i:i + 2]]
    return [w for kv in args.items() for w in kv] + rest + ["-o", str(out)]


@pytest.mark.parametrize("extra,message", CASES)
def test_bad_command_line(tmp_path, extra, message):
    out = tmp_path / "m.toml"
    proc = run(base_args(out, extra))
    assert proc.returncode == 2
    assert "command line: " + message in proc.stderr
    assert not out.exists()


@pytest.mark.parametrize("text,message", SPECS)
def test_bad_spec(tmp_path, text, message):
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    out = tmp_path / "m.toml"
    proc = run(base_args(out, ["--spec", str(spec)]))
    assert proc.returncode == 2, proc.stderr
    assert f"{spec}: {message}" in proc.stderr
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [spec]  # no temporary file left behind


def test_missing_spec_file(tmp_path):
    proc = run(base_args(tmp_path / "m.toml", ["--spec", str(tmp_path / "nope.toml")]))
    assert proc.returncode == 2 and "(file) = -: cannot read" in proc.stderr
