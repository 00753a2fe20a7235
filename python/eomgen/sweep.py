"""Sweeps from Python: many runs of one scenario with varied fields (docs/sweep-format.md), on the
threads of this machine or as Ray tasks on a cluster, with the same table as ``eomgen sweep``.

``run(path, engine="threads" | "ray", ...)`` returns the table (a pandas DataFrame, or a dict of
numpy arrays without pandas) and writes the CLI's Parquet table when ``output`` is given. Both
engines call the same Rust function as the CLI (``eomgen::sweep::SweepRunner::run_samples``) on
sets of sample indices; a sample's row depends only on the sweep file and its index, so the three
tables are equal row for row (wall times aside). See docs/python.md, "Sweeps".
"""

from __future__ import annotations

import math
import os
import signal
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ._eomgen import Sweep

__all__ = ["Sweep", "run", "table"]

# A row as the Rust side gives it: (index, values, status, failure_time, message, metrics, wall_time)
Row = tuple


def run(
    path: str | os.PathLike[str],
    engine: str = "threads",
    jobs: int | None = None,
    address: str | None = None,
    chunk: int | None = None,
    output: str | os.PathLike[str] | None = None,
    csv: str | os.PathLike[str] | None = None,
    plot: str | os.PathLike[str] | None = None,
    plot_metric: str | None = None,
    max_retries: int = 3,
    progress: bool = False,
    pandas: bool | None = None,
    _kill_once: str | os.PathLike[str] | None = None,
) -> Any:
    """Runs every sample of the sweep file at ``path`` and returns its table.

    ``engine="threads"``: the samples on ``jobs`` threads of this process (default every core),
    the GIL released, as ``eomgen sweep --jobs N``; ``progress`` shows the CLI's progress bar.
    ``engine="ray"``: chunks of ``chunk`` sample indices as Ray tasks (one CPU each, retried up to
    ``max_retries`` times when their worker dies), each running the Rust sweep on its chunk; at
    most ``jobs`` tasks in flight (default: as many as Ray schedules). Ray is initialized with
    ``address`` (``"auto"``: the running cluster; ``None``: a local one) unless it already is, and
    shut down at the end if this call started it.

    Every sample is checked before any run (``eomgen.InputError`` naming the sample, the field,
    the drawn value and the reason), and so are the outputs: ``output`` (``.parquet``), ``csv``,
    ``plot`` (``.png``/``.svg``, histograms and scatters against ``plot_metric``) are written as
    the CLI writes them, only once every sample has its row.

    Returns a pandas DataFrame (``pandas=None``: when pandas is installed) or a dict of numpy
    arrays, column name -> array, in the table's column order; nulls are NaN (numbers) and None
    (``message``). ``_kill_once`` is for the tests only: the first Ray task to find no file at that
    path creates it, runs its first sample and kills its own worker process.
    """
    absolute = Path(path).absolute()
    if engine not in ("threads", "ray"):
        raise ValueError(f"engine {engine!r}: unknown (expected 'threads' or 'ray')")
    for name, value in (("jobs", jobs), ("chunk", chunk)):
        if value is not None and (not isinstance(value, int) or value < 1):
            raise ValueError(f"{name} {value!r}: must be an integer >= 1")
    sweep = Sweep.load(absolute, jobs=jobs if engine == "threads" else None)
    sweep.check_outputs(output, csv, plot, plot_metric)
    indices = list(range(sweep.samples))
    if engine == "threads":
        rows = sweep.run_samples(indices, jobs=jobs or os.cpu_count() or 1, progress=progress)
    else:
        rows = _run_on_ray(sweep, indices, address, chunk, jobs, max_retries, _kill_once)
    rows = _complete(sweep, rows)
    if output is not None or csv is not None or plot is not None:
        sweep.write(rows, output, csv, plot, plot_metric)
    return table(sweep, rows, pandas)


def table(sweep: Sweep, rows: Sequence[Row], pandas: bool | None = None) -> Any:
    """The rows as the table's columns: a pandas DataFrame or a dict of numpy arrays (above)."""
    fields, metrics = sweep.fields, sweep.metrics
    columns: dict[str, np.ndarray] = {"index": np.array([r[0] for r in rows], dtype=np.uint64)}
    for k, name in enumerate(fields):
        columns[name] = np.array([r[1][k] for r in rows], dtype=np.float64)
    columns["status"] = np.array([r[2] for r in rows], dtype=object)
    columns["failure_time_s"] = _floats([r[3] for r in rows])
    columns["message"] = np.array([r[4] for r in rows], dtype=object)
    for k, name in enumerate(metrics):
        columns[name] = _floats([r[5][k] for r in rows])
    columns["wall_time_s"] = np.array([r[6] for r in rows], dtype=np.float64)
    if pandas is False:
        return columns
    try:
        import pandas as pd
    except ImportError:
        if pandas:
            raise ImportError("eomgen.sweep.run(pandas=True) needs pandas (pip install pandas)") from None
        return columns
    return pd.DataFrame(columns)


def _floats(values: list[float | None]) -> np.ndarray:
    return np.array([math.nan if v is None else v for v in values], dtype=np.float64)


def _complete(sweep: Sweep, rows: list[Row]) -> list[Row]:
    """The rows sorted by index, checked: every sample exactly once, its values those drawn here."""
    rows = sorted(rows, key=lambda r: r[0])
    got = [r[0] for r in rows]
    if got != list(range(sweep.samples)):
        missing = sorted(set(range(sweep.samples)) - set(got))
        repeated = sorted({i for i in got if got.count(i) > 1})
        raise RuntimeError(f"sweep {sweep.path}: rows missing for samples {missing[:10]}, repeated for {repeated[:10]}")
    for r in rows:
        if list(r[1]) != sweep.values(r[0]):
            raise RuntimeError(
                f"sweep {sweep.path}: sample {r[0]} ran with other values than the driver draws "
                "(do the workers read the same sweep file?)"
            )
    return rows


# --- the Ray engine -------------------------------------------------------------------------------

# the sweeps a worker process has loaded, by (path, sha256): later chunks of a sweep skip the load
_worker_sweeps: dict[tuple[str, str], Sweep] = {}


def _run_chunk(path: str, sha256: str, indices: list[int], kill_once: str | None = None) -> list[Row]:
    """A Ray task: the rows of the samples ``indices`` of the sweep at ``path`` (in this worker).

    The sweep file must be the driver's (same SHA-256); the driver checked every sample, so the
    worker checks sample 0 only. Runs on one thread, the GIL released.
    """
    key = (path, sha256)
    sweep = _worker_sweeps.get(key)
    if sweep is None:
        sweep = Sweep.load(path, check=False)
        if sweep.sha256 != sha256:
            raise RuntimeError(
                f"{path}: this worker's sweep file has SHA-256 {sweep.sha256}, the driver's {sha256}: "
                "every node must see the same files"
            )
        _worker_sweeps[key] = sweep
    if kill_once is not None:
        _kill_first_attempt(sweep, indices, Path(kill_once))
    return sweep.run_samples(indices, jobs=1)


def _kill_first_attempt(sweep: Sweep, indices: list[int], marker: Path) -> None:
    """For the tests: the first task to find no ``marker`` creates it (with its pid), runs its
    first sample and kills its own worker process, in the middle of its chunk."""
    try:
        with open(marker, "x") as f:
            f.write(str(os.getpid()))
    except FileExistsError:
        return
    sweep.run_samples(indices[:1], jobs=1)
    os.kill(os.getpid(), signal.SIGKILL)


def _run_on_ray(
    sweep: Sweep,
    indices: list[int],
    address: str | None,
    chunk: int | None,
    jobs: int | None,
    max_retries: int,
    kill_once: str | os.PathLike[str] | None,
) -> list[Row]:
    try:
        import ray
    except ImportError:
        raise ImportError('eomgen.sweep.run(engine="ray") needs Ray (pip install ray)') from None
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    try:
        cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        size = chunk or default_chunk(len(indices), cpus)
        chunks = [indices[k : k + size] for k in range(0, len(indices), size)]
        task = ray.remote(num_cpus=1, max_retries=max_retries)(_run_chunk)
        marker = None if kill_once is None else str(Path(kill_once).absolute())
        arguments = [(sweep.path, sweep.sha256, c, marker) for c in chunks]
        return _gather(ray, task, arguments, jobs)
    finally:
        if started:
            ray.shutdown()


def default_chunk(samples: int, cpus: int) -> int:
    """Samples per Ray task by default: about 8 tasks per CPU (the last ones balance the load), at
    most 16 samples (a lost worker costs at most one chunk's runs)."""
    return max(1, min(16, math.ceil(samples / (8 * cpus))))


def _gather(ray: Any, task: Any, arguments: list[tuple], jobs: int | None) -> list[Row]:
    """Submits the tasks, at most ``jobs`` in flight, and returns every row."""
    rows: list[Row] = []
    pending: list[Any] = []
    waiting = list(reversed(arguments))
    limit = jobs or len(arguments)
    while waiting or pending:
        while waiting and len(pending) < limit:
            pending.append(task.remote(*waiting.pop()))
        done, pending = ray.wait(pending, num_returns=1)
        for part in ray.get(done):
            rows.extend(part)
    return rows
