"""Type stubs of the extension module eomgen._eomgen (re-exported by eomgen)."""

from os import PathLike
from typing import Any, Literal, Mapping

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]
EvalBackend = Literal["auto", "generated", "generated-fixed", "newton-euler", "ir", "ir-fixed"]
RunBackend = Literal["auto", "generated", "newton-euler"]

class Model:
    """A model file (docs/model-format.md), loaded and checked."""

    @staticmethod
    def load(path: str | PathLike[str]) -> Model:
        """Loads a model file (TOML). Raises eomgen.InputError for a bad file."""
    @property
    def name(self) -> str: ...
    @property
    def coordinates(self) -> list[str]:
        """The generalized coordinates q in order (rad; q̇ in rad/s)."""
    @property
    def parameters(self) -> dict[str, float]:
        """Parameter name -> default value (SI units of the model file), file order."""
    @property
    def base_inputs(self) -> list[str]:
        """Keys accepted in `base`: the base angles (rad), with _dot (rad/s) and _ddot (rad/s²),
        v_a (m/s) and a_a (m/s²), three G components each."""
    @property
    def backends(self) -> dict[str, bool]:
        """Backend name -> available and current for this file."""
    def mass_matrix_and_bias(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        base: Mapping[str, ArrayLike] | None = None,
        params: Mapping[str, float] | None = None,
        backend: EvalBackend = "auto",
    ) -> tuple[FloatArray, FloatArray]:
        """(J, f) of J(q) q̈ = Ξ + f(q, q̇, base) (2.95): J in kg m², f in N m.

        q, qd: (n,) for one state -> J (n, n), f (n,); (N, n) for N states -> J (N, n, n),
        f (N, n). base: a value per key, () or (N,) (v_a, a_a: (3,) or (N, 3)); params: name ->
        value, the others at their defaults. Raises ValueError for bad shapes, dtypes, keys or
        values, FloatingPointError for a non-finite result.
        """
    def energies(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        base: Mapping[str, ArrayLike] | None = None,
        params: Mapping[str, float] | None = None,
        backend: EvalBackend = "auto",
    ) -> tuple[Any, Any]:
        """(K, U), kinetic and potential energy in J: floats for one state, (N,) arrays for N."""

class Scenario:
    """A scenario file (docs/scenario-format.md), loaded, overridden and checked."""

    @staticmethod
    def load(path: str | PathLike[str], overrides: Mapping[str, Any] | None = None) -> Scenario:
        """Loads and checks a scenario file with `overrides` (dotted field path -> value, the
        paths of `eomgen simulate --set`: "model.parameters.m2", "control.pid.alpha.kp",
        "integrator.step") applied and validated as a set. Raises eomgen.InputError for a bad
        file, path or value."""
    @property
    def path(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def duration(self) -> float:
        """Simulated time, s."""
    @property
    def model(self) -> Model:
        """The scenario's model with its parameter overrides applied."""
    def run(self, progress: bool = False, backend: RunBackend | None = None, duration: float | None = None) -> Run:
        """Runs the scenario (GIL released). Raises eomgen.SimulationError (with .run, the partial
        run) on a blow-up, eomgen.InputError for a bad duration or an unavailable backend."""

class Run:
    """The rows and results of a run."""

    @property
    def columns(self) -> list[str]:
        """The CSV's column names (t first)."""
    @property
    def data(self) -> FloatArray:
        """(rows, columns) read-only float64 array: the numbers of the CSV, bit for bit."""
    @property
    def time(self) -> FloatArray:
        """Time of each row, s."""
    def column(self, name: str) -> FloatArray:
        """One column by name; KeyError for an unknown one."""
    @property
    def summary(self) -> dict[str, Any]:
        """The JSON summary (as eomgen simulate writes it; output files None)."""
    @property
    def switch_log(self) -> list[dict[str, Any]]:
        """Logged mode switches: {"t": s, "column": name, "to": value}."""
    def __len__(self) -> int: ...
    def to_pandas(self) -> Any:
        """A pandas DataFrame of data (ImportError without pandas)."""
    def plot(self, path: str | PathLike[str]) -> None:
        """Writes the CLI's figure of the run (.png or .svg)."""

def _panic_for_test() -> None: ...
