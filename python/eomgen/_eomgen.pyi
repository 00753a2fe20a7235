"""Type stubs of the extension module eomgen._eomgen (re-exported by eomgen)."""

from os import PathLike
from typing import Any, Literal, Mapping, Sequence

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
    def _linearize(
        self,
        at: float | None = None,
        equilibrium: bool = False,
        inputs: list[str] | None = None,
        outputs: list[str] | None = None,
        backend: RunBackend | None = None,
    ) -> tuple[str, str | None]:
        """The plant.json text of the linear model and the backend notice, if any (GIL
        released); eomgen.linearize wraps it."""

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

# (index, values, status, failure_time, message, metrics, wall_time): a row of a sweep's table
SweepRow = tuple[int, list[float], str, float | None, str | None, list[float | None], float]

class Sweep:
    """A sweep file (docs/sweep-format.md) read and checked; exported as eomgen.sweep.Sweep."""

    @staticmethod
    def load(path: str | PathLike[str], check: bool = True, jobs: int | None = None) -> Sweep:
        """Reads the sweep and checks every sample (check=False: sample 0 only), GIL released.
        Raises eomgen.InputError naming the file, the sample and field, the drawn value."""
    @property
    def path(self) -> str: ...
    @property
    def sha256(self) -> str:
        """SHA-256 of the sweep file's text."""
    @property
    def samples(self) -> int: ...
    @property
    def fields(self) -> list[str]:
        """Paths of the varied fields, in table order."""
    @property
    def metrics(self) -> list[str]:
        """Metric names, in table order."""
    @property
    def columns(self) -> list[str]:
        """Every column of the table, in order."""
    def values(self, index: int) -> list[float]:
        """The drawn values of sample index (fields order); IndexError beyond the sweep."""
    def run_samples(self, indices: Sequence[int], jobs: int = 1, progress: bool = False) -> list[SweepRow]:
        """Runs these samples (each at most once) on jobs threads, GIL released; rows in the order
        given. Ctrl-C stops the runs and raises KeyboardInterrupt."""
    def check_outputs(
        self,
        output: str | PathLike[str] | None = None,
        csv: str | PathLike[str] | None = None,
        plot: str | PathLike[str] | None = None,
        plot_metric: str | None = None,
    ) -> None:
        """Checks the outputs as eomgen sweep does; eomgen.InputError (field: the option)."""
    def write(
        self,
        rows: Sequence[SweepRow],
        output: str | PathLike[str] | None = None,
        csv: str | PathLike[str] | None = None,
        plot: str | PathLike[str] | None = None,
        plot_metric: str | None = None,
    ) -> None:
        """Writes the rows (every sample once) as the CLI's Parquet table, CSV and plot."""

def _panic_for_test() -> None: ...
