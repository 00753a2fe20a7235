"""``eomgen.linearize``: a scenario's plant linearized around an operating point (docs/linearize.md),
as numpy arrays with the names of their rows and columns, and its ``.npz`` file.

The work is the Rust library's (``eomgen::linearize``), the same call as ``eomgen linearize``: the
returned dict is that command's plant.json document, with ``A``, ``B``, ``C``, ``D`` as float64
arrays (the same numbers bit for bit).
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ._eomgen import Scenario

MATRICES = {"A": ("states", "states"), "B": ("states", "inputs"), "C": ("outputs", "states"), "D": ("outputs", "inputs")}


def linearize(
    scenario: Scenario | str | os.PathLike[str],
    *,
    at: float | None = None,
    equilibrium: bool = False,
    inputs: list[str] | None = None,
    outputs: list[str] | None = None,
    backend: str | None = None,
    overrides: dict[str, Any] | None = None,
    npz: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """The linear model of ``scenario`` (an ``eomgen.Scenario`` or a scenario file, loaded with
    ``overrides``) at time ``at`` (s, simulated) or at an equilibrium (``equilibrium=True``), from
    ``inputs`` to ``outputs`` (names; default every motor voltage, every coordinate), on
    ``backend`` ("auto", "generated", "newton-euler"; default the scenario's).

    Returns the plant.json document of ``eomgen linearize`` as a dict: ``states``, ``inputs``,
    ``outputs`` (names), ``A`` (states × states), ``B`` (states × inputs), ``C`` (outputs ×
    states), ``D`` (outputs × inputs) as float64 arrays, ``poles``, ``operating_point``,
    ``gears``, ``mechanism_derivatives``. ``npz``: also writes it with :func:`write_npz`.
    Raises ``eomgen.InputError`` for what the CLI refuses (exit status 2), ``RuntimeError`` when
    the run or a solve fails; a backend notice is a warning."""
    if not isinstance(scenario, Scenario):
        scenario = Scenario.load(scenario, overrides)
    elif overrides:
        raise ValueError("overrides: give a scenario file, or apply them with Scenario.load(path, overrides)")
    if npz is not None:
        _check_npz_path(npz)
    text, notice = scenario._linearize(at, equilibrium, inputs, outputs, backend)
    if notice:
        warnings.warn(notice, stacklevel=2)
    plant = json.loads(text)
    for key, (rows, columns) in MATRICES.items():
        plant[key] = np.array(plant[key], dtype=np.float64).reshape(len(plant[rows]), len(plant[columns]))
    if npz is not None:
        write_npz(plant, npz)
    return plant


def _check_npz_path(path: str | os.PathLike[str]) -> Path:
    p = Path(path)
    if p.suffix != ".npz":
        raise ValueError(f"npz {str(path)!r}: the file name must end in .npz")
    if not p.parent.resolve().is_dir():
        raise ValueError(f"npz {str(path)!r}: folder {str(p.parent)!r} does not exist")
    return p


def write_npz(plant: dict[str, Any], path: str | os.PathLike[str]) -> None:
    """Writes ``plant`` (from :func:`linearize`) as an ``.npz`` file (``numpy.savez``), for numpy,
    SciPy, python-control or Matlab's ``py.numpy.load``: ``A``, ``B``, ``C``, ``D`` (float64);
    ``states``, ``inputs``, ``outputs`` (arrays of str, the names of the rows and columns);
    ``x0`` (the operating point's state, in the order of ``states``); ``poles`` (complex128, by
    natural frequency); ``plant_json`` (the whole plant.json document as one str). The file is
    written next to its final name and renamed, so a failure leaves no partial file."""
    p = _check_npz_path(path)
    document = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in plant.items()}
    arrays = {key: np.asarray(plant[key], dtype=np.float64) for key in MATRICES}
    arrays.update({key: np.array(plant[key], dtype=str) for key in ("states", "inputs", "outputs")})
    arrays["x0"] = np.array([plant["operating_point"]["state"][s] for s in plant["states"]], dtype=np.float64)
    arrays["poles"] = np.array([complex(q["re"], q["im"]) for q in plant["poles"]], dtype=np.complex128)
    arrays["plant_json"] = np.array(json.dumps(document))
    staged = p.with_name(f".{p.name}.partial.npz")
    try:
        with open(staged, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(staged, p)
    finally:
        if staged.exists():
            staged.unlink()
