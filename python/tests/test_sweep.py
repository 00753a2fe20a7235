"""eomgen.sweep: the tables of `eomgen sweep --jobs 1`, `--jobs 2`, the threads engine and the Ray
engine equal row for row (wall times aside); a Ray worker killed in the middle of a chunk is
retried and nothing is lost or repeated; a subset of samples gives the rows of the whole sweep;
bad input raises the right exception and writes nothing.

Every sweep here is six samples of the gimbal on the ship cut to 0.1 s (1000 RK4 steps), two of
them with a gear stiff enough to blow up. One local Ray cluster (2 CPUs) serves the module.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import ray

import eomgen
from conftest import ROOT, run_cli

SCENARIO = ROOT / "scenarios" / "gimbal_ship_los.toml"

VARIED = """
[vary]
"model.gears.gear1.stiffness" = { kind = "grid", values = [300.0, 3.0e8] }
"model.motors.R1.resistance" = { kind = "normal", mean = 2.0, std = 0.1 }
"model.parameters.I1_zz" = { kind = "uniform", low = 0.0135, high = 0.0165 }

[metrics]
final_state = true
columns = [{ column = "T_E_gear1", stats = ["min", "max", "rms", "final"] }]
"""


def sweep_file(folder: Path, body: str = VARIED, head: str = "samples = 3\nseed = 11", name: str = "s.toml") -> Path:
    path = folder / name
    path.write_text(f"scenario = {str(SCENARIO)!r}\n{head}\n{body}\n[set]\nduration = 0.1\n")
    return path


@pytest.fixture(scope="module")
def ray_cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def cli_table(sweep: Path, out: Path, *flags: str):
    done = run_cli("sweep", str(sweep), "-o", str(out), *flags)
    assert done.returncode == 0, done.stderr
    return pq.read_table(out)


def without_wall_time(table):
    return table.drop_columns(["wall_time_s"])


def assert_same_rows(a, b):
    assert a.schema.metadata == b.schema.metadata
    assert without_wall_time(a).equals(without_wall_time(b)), (without_wall_time(a), without_wall_time(b))


def test_cli_threads_and_ray_tables_are_equal(tmp_path: Path, ray_cluster) -> None:
    sweep = sweep_file(tmp_path)
    one = cli_table(sweep, tmp_path / "one.parquet", "--jobs", "1")
    two = cli_table(sweep, tmp_path / "two.parquet", "--jobs", "2")
    threads = eomgen.sweep.run(sweep, jobs=2, output=tmp_path / "threads.parquet")
    on_ray = eomgen.sweep.run(sweep, engine="ray", chunk=2, output=tmp_path / "ray.parquet")
    assert one.column("status").to_pylist() == ["ok", "ok", "ok", "blow-up", "blow-up", "blow-up"]
    for other in (two, pq.read_table(tmp_path / "threads.parquet"), pq.read_table(tmp_path / "ray.parquet")):
        assert_same_rows(one, other)
    # the returned tables are the written ones (pandas: nulls as NaN / None)
    expected = one.to_pandas()
    for frame in (threads, on_ray):
        assert list(frame.columns) == one.column_names
        shown = frame.drop(columns="wall_time_s")
        assert shown.equals(expected.drop(columns="wall_time_s").astype(shown.dtypes.to_dict())), shown


def alive(pid: int) -> bool:
    """Whether process `pid` runs (a zombie not yet reaped by its parent counts as dead)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = Path(f"/proc/{pid}/stat")
    return not (stat.exists() and stat.read_text().rsplit(")", 1)[-1].split()[0] == "Z")


def test_a_killed_ray_worker_is_retried_and_nothing_is_lost(tmp_path: Path, ray_cluster) -> None:
    sweep = sweep_file(tmp_path)
    one = cli_table(sweep, tmp_path / "one.parquet", "--jobs", "1")
    marker = tmp_path / "killed"
    eomgen.sweep.run(sweep, engine="ray", chunk=3, output=tmp_path / "ray.parquet", _kill_once=marker)
    # a worker ran one sample of its chunk of three and was killed: its process is gone
    assert not alive(int(marker.read_text()))
    table = pq.read_table(tmp_path / "ray.parquet")
    assert table.column("index").to_pylist() == list(range(6))
    assert_same_rows(one, table)


def test_a_subset_of_samples_gives_the_rows_of_the_whole_sweep(tmp_path: Path) -> None:
    sweep = eomgen.sweep.Sweep.load(sweep_file(tmp_path))
    assert sweep.samples == 6
    whole = sweep.run_samples(range(6), jobs=2)
    part = sweep.run_samples([4, 1], jobs=1)
    strip = lambda r: r[:6]  # noqa: E731 (everything but the wall time)
    assert [strip(r) for r in part] == [strip(whole[4]), strip(whole[1])]
    assert [r[0] for r in whole] == list(range(6))
    assert sweep.values(4) == whole[4][1]
    with pytest.raises(ValueError, match="sample 6: not a sample"):
        sweep.run_samples([6])
    with pytest.raises(ValueError, match="sample 1 given twice"):
        sweep.run_samples([1, 1])
    with pytest.raises(ValueError, match="no row of sample 0"):
        sweep.write(whole[1:], tmp_path / "t.parquet")
    assert not (tmp_path / "t.parquet").exists()


def test_without_pandas_the_table_is_a_dict_of_arrays(tmp_path: Path) -> None:
    columns = eomgen.sweep.run(sweep_file(tmp_path), jobs=1, pandas=False)
    sweep = eomgen.sweep.Sweep.load(tmp_path / "s.toml")
    assert list(columns) == sweep.columns
    assert columns["index"].dtype == np.uint64 and list(columns["index"]) == list(range(6))
    assert list(columns["status"]) == ["ok"] * 3 + ["blow-up"] * 3
    ok = columns["tracking_rms_alpha_rad"][:3]
    assert np.all(np.isfinite(ok)) and np.all(np.isnan(columns["tracking_rms_alpha_rad"][3:]))
    assert np.all(np.isnan(columns["failure_time_s"][:3])) and np.all(columns["failure_time_s"][3:] < 0.1)
    assert columns["message"][0] is None and columns["message"][3]


def test_bad_input_raises_and_writes_nothing(tmp_path: Path) -> None:
    with pytest.raises(eomgen.InputError) as bad_key:
        eomgen.sweep.run(sweep_file(tmp_path, head="samples = 2\nseed = 1\ncolour = 3"))
    assert bad_key.value.field == "colour" and bad_key.value.file.endswith("s.toml")
    # a drawn value the model refuses: named with its sample
    negative = '[vary]\n"model.parameters.m2" = { kind = "uniform", low = -1.0, high = 1.0 }\n'
    with pytest.raises(eomgen.InputError) as refused:
        eomgen.sweep.run(sweep_file(tmp_path, body=negative, head="samples = 8\nseed = 3"))
    assert refused.value.field.startswith("sample ") and "model.parameters.m2" in refused.value.field
    assert float(refused.value.value) <= 0
    good = sweep_file(tmp_path, name="good.toml")
    with pytest.raises(eomgen.InputError) as wrong_format:
        eomgen.sweep.run(good, output=tmp_path / "t.csv")
    assert wrong_format.value.field == "output" and "Parquet" in wrong_format.value.reason
    with pytest.raises(eomgen.InputError) as unknown_metric:
        eomgen.sweep.run(good, output=tmp_path / "t.parquet", plot_metric="speed")
    assert unknown_metric.value.field == "plot_metric" and unknown_metric.value.value == "speed"
    with pytest.raises(ValueError, match="engine 'dask'"):
        eomgen.sweep.run(good, engine="dask")
    with pytest.raises(ValueError, match="chunk 0"):
        eomgen.sweep.run(good, engine="ray", chunk=0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.toml", "s.toml"]
