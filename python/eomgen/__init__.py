"""eomgen from Python: models and simulations of motor-driven tree mechanisms, numpy in and out.

The work is done by the Rust crates (the extension module ``eomgen._eomgen``), through the same
library calls as the ``eomgen`` command line. See docs/python.md.
"""

from ._eomgen import Model, Run, Scenario, __version__, _panic_for_test
from ._errors import InputError, InternalError, SimulationError
from . import sweep  # eomgen.sweep.run: sweeps on threads or on a Ray cluster
from .linearize import linearize, write_npz  # the plant's linear model, numpy arrays and .npz

__all__ = [
    "Model", "Scenario", "Run", "InputError", "InternalError", "SimulationError", "sweep", "linearize", "write_npz",
    "__version__",
]
