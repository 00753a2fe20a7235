"""eomgen.Scenario and eomgen.Run: the data equal the CLI's CSV bit for bit, the summary its JSON,
the figure its plot; bad files raise InputError naming the field as the CLI does; a blow-up raises
SimulationError with the partial run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import eomgen
from conftest import ROOT, run_cli

SHIP = ROOT / "scenarios" / "gimbal_ship_los.toml"
BLOWUP = ROOT / "tests" / "heldout" / "rotor_blowup.toml"
BAD = ROOT / "tests" / "heldout" / "bad"


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    """The CLI's CSV: header and numbers, parsed exactly (Python's float is correctly rounded)."""
    lines = [line for line in path.read_text().splitlines() if line and not line.startswith("#")]
    header = lines[0].split(",")
    rows = [[float(x) for x in line.split(",")] for line in lines[1:]]
    return header, np.array(rows, dtype=np.float64).reshape(len(rows), len(header))


def simulate(tmp: Path, scenario: Path, *flags: str) -> tuple[int, Path, str]:
    csv = tmp / "run.csv"
    done = run_cli("simulate", str(scenario), "-o", str(csv), *flags)
    return done.returncode, csv, done.stderr


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.fixture(scope="module")
def ship_run() -> eomgen.Run:
    return eomgen.Scenario.load(str(SHIP)).run(duration=1.0)


def test_run_equals_the_cli_csv_summary_and_plot(ship_run: eomgen.Run, tmp_path: Path) -> None:
    code, csv, stderr = simulate(tmp_path, SHIP, "--duration", "1.0", "--plot", str(tmp_path / "cli.svg"))
    assert code == 0, stderr
    header, numbers = read_csv(csv)
    assert ship_run.columns == header
    assert same_bits(ship_run.data, numbers)
    assert same_bits(ship_run.time, numbers[:, 0]) and ship_run.columns[0] == "t"
    assert same_bits(ship_run.column("alpha"), numbers[:, header.index("alpha")])
    assert len(ship_run) == numbers.shape[0]
    cli_summary = json.loads((tmp_path / "run.json").read_text())
    summary = ship_run.summary
    for key in ("wall_time_s", "outputs"):
        cli_summary.pop(key), summary.pop(key)
    # wall-clock figures of each run; how many evaluations were timed is the run's own
    for timing in (cli_summary["rhs_timing"], summary["rhs_timing"]):
        assert timing["seconds_per_evaluation"] > 0, timing
        assert 0 < timing.pop("mass_matrix_and_bias_share") < 1, timing
        timing.pop("seconds_per_evaluation")
    assert summary == cli_summary
    assert ship_run.switch_log == cli_summary["switch_log"]
    ship_run.plot(tmp_path / "py.svg")
    assert (tmp_path / "py.svg").read_bytes() == (tmp_path / "cli.svg").read_bytes()


def test_data_is_read_only(ship_run: eomgen.Run) -> None:
    with pytest.raises(ValueError):
        ship_run.data[0, 0] = 1.0


def test_to_pandas(ship_run: eomgen.Run) -> None:
    frame = ship_run.to_pandas()
    assert list(frame.columns) == ship_run.columns
    assert same_bits(frame.to_numpy(), ship_run.data)


def test_unknown_column_and_plot_format(ship_run: eomgen.Run, tmp_path: Path) -> None:
    with pytest.raises(KeyError, match="zeta"):
        ship_run.column("zeta")
    with pytest.raises(ValueError, match="use .png or .svg"):
        ship_run.plot(tmp_path / "run.pdf")


@pytest.mark.parametrize("bad", sorted(p.name for p in BAD.glob("*.toml")))
def test_bad_file_raises_input_error_as_the_cli_exits_2(tmp_path: Path, bad: str) -> None:
    code, csv, stderr = simulate(tmp_path, BAD / bad)
    assert code == 2
    with pytest.raises(eomgen.InputError) as caught:
        eomgen.Scenario.load(str(BAD / bad)).run()
    e = caught.value
    assert e.file and e.field and e.reason
    assert e.reason in stderr and e.file in stderr


def test_blow_up_raises_simulation_error_with_the_partial_run(tmp_path: Path) -> None:
    code, csv, stderr = simulate(tmp_path, BLOWUP, "--no-plot")
    assert code == 1
    header, numbers = read_csv(tmp_path / "run.partial.csv")
    with pytest.raises(eomgen.SimulationError) as caught:
        eomgen.Scenario.load(str(BLOWUP)).run()
    e = caught.value
    assert e.cause and e.cause in stderr and 0 < e.time < 50.0
    assert set(e.state) <= set(header)
    assert e.run.columns == header and same_bits(e.run.data, numbers)
    assert e.run.summary["completed"] is False and e.run.summary["failure"]["cause"] == e.cause


def test_run_options_are_checked() -> None:
    s = eomgen.Scenario.load(str(SHIP))
    with pytest.raises(eomgen.InputError, match="duration"):
        s.run(duration=-1.0)
    with pytest.raises(ValueError, match="backend"):
        s.run(backend="casadi")


MOTOR = ROOT / "scenarios" / "motor_step.toml"
MOTOR_SET = {
    "duration": 0.05,
    "integrator.step": 2.0e-5,
    "model.motors.M.resistance": 2.5,
    "model.parameters.J_rotor": 2.2e-5,
    "control.open_loop.M": {"kind": "step", "before": 0.0, "after": 4.0, "time": 0.005},
}


def test_overrides_equal_the_cli_set_flags(tmp_path: Path) -> None:
    flags: list[str] = []
    for path, value in MOTOR_SET.items():
        text = (
            "{" + ", ".join(f"{k} = {json.dumps(v)}" for k, v in value.items()) + "}"
            if isinstance(value, dict)
            else repr(value)
        )
        flags += ["--set", f"{path}={text}"]
    code, csv, stderr = simulate(tmp_path, MOTOR, "--no-plot", *flags)
    assert code == 0, stderr
    header, numbers = read_csv(csv)
    run = eomgen.Scenario.load(str(MOTOR), overrides=MOTOR_SET).run()
    assert run.columns == header and same_bits(run.data, numbers)
    assert run.time[-1] == pytest.approx(0.05)
    # the overrides took effect: not the file's run
    plain = eomgen.Scenario.load(str(MOTOR)).run(duration=0.05)
    assert not same_bits(plain.data, run.data)
    assert eomgen.Scenario.load(str(MOTOR), overrides=MOTOR_SET).model.parameters["J_rotor"] == 2.2e-5


def test_overrides_are_checked_as_a_set_and_named_in_errors() -> None:
    # zz = 3e-5 alone breaks the triangle inequality with xx = yy = 1.2e-5; with xx raised it holds
    with pytest.raises(eomgen.InputError, match="triangle"):
        eomgen.Scenario.load(str(MOTOR), overrides={"model.parameters.J_rotor": 3.0e-5})
    both = {"model.parameters.J_rotor": 3.0e-5, "model.bodies.rotor.inertia.xx": 2.0e-5}
    assert eomgen.Scenario.load(str(MOTOR), overrides=both).model.parameters["J_rotor"] == 3.0e-5
    with pytest.raises(eomgen.InputError) as caught:
        eomgen.Scenario.load(str(MOTOR), overrides={"model.motors.M.resistance": -1.0})
    assert "resistance" in caught.value.field and "override" in caught.value.file
    with pytest.raises(eomgen.InputError, match="not a TOML value"):
        eomgen.Scenario.load(str(MOTOR), overrides={"duration": object()})
    with pytest.raises(eomgen.InputError):
        eomgen.Scenario.load(str(MOTOR), overrides={"integrator.no_such_field": 1})
    with pytest.raises(eomgen.InputError):
        eomgen.Scenario.load(str(MOTOR), overrides={3: 1.0})
