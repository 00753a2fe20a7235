"""Shared helpers of the Python package's tests: the repository root, the CLI binary."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def cli_binary() -> Path:
    """The `eomgen` CLI: $EOMGEN_BIN, else target/release/eomgen (scripts/test builds it first)."""
    path = Path(os.environ.get("EOMGEN_BIN", ROOT / "target" / "release" / "eomgen"))
    if not path.is_file():
        raise RuntimeError(f"no eomgen binary at {path}: run `cargo build --release` or set EOMGEN_BIN")
    return path


def run_cli(*args: str, stdin: str = "", cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    """Runs the CLI with `args` from `cwd`, returning the completed process (not checked)."""
    return subprocess.run([str(cli_binary()), *args], input=stdin, capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT
