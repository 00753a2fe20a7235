"""Shared helpers of the deriver's tests: import path, repository paths, model text builders."""

import sys
from pathlib import Path

import numpy as np
import pytest

DERIVER = Path(__file__).resolve().parents[1]
ROOT = DERIVER.parents[1]
GIMBAL = ROOT / "models" / "gimbal.toml"
sys.path.insert(0, str(DERIVER))

from eomgen_deriver.derive import derive  # noqa: E402
from eomgen_deriver.model import load_model, load_model_text  # noqa: E402


@pytest.fixture(scope="session")
def gimbal_model():
    return load_model(GIMBAL, shown_as="models/gimbal.toml")


@pytest.fixture(scope="session")
def gimbal_parametric(gimbal_model):
    return derive(gimbal_model, "parametric")


@pytest.fixture(scope="session")
def gimbal_fixed(gimbal_model):
    return derive(gimbal_model, "fixed")


def defaults(module) -> np.ndarray:
    return np.array([d for _, d in module.parameters], dtype=float)


def call(fn, q, qd, base, params):
    """Numeric outputs of a module Function as numpy arrays (dense)."""
    out = fn(np.asarray(q, float), np.asarray(qd, float), np.asarray(base, float), np.asarray(params, float))
    return [np.array(o.full()) if hasattr(o, "full") else np.array(o) for o in out]


def model_from_text(text: str, name: str = "test.toml"):
    return load_model_text(text, name)


# The gimbal's parameter names as docs/conventions.md fixes them (44 with every body field a parameter).
GIMBAL_PARAMETER_NAMES = (
    ["m1", "m2", "mR1", "mR2"]
    + [f"{b}_{e}" for b in ("I1", "I2", "IR1", "IR2") for e in ("xx", "yy", "zz", "xy", "xz", "yz")]
    + [f"d_{p}_{c}" for p in "bcdef" for c in "xyz"]
    + ["g"]
)


def referenced_gimbal_parameters() -> list[str]:
    """The gimbal file's parameters that some field names (quoted outside `[parameters]`), in file
    order: read off the text, independently of the parser. 44 for the shipped file; fewer when a
    field is made a literal (e.g. a product of inertia set to 0)."""
    import tomllib

    text = GIMBAL.read_text()
    body = text[text.index("[base]"):]
    return [n for n in tomllib.loads(text)["parameters"] if f'"{n}"' in body]
