"""Shared by the tests: run the generator into a temporary directory and read the result."""

import subprocess
import sys
import tomllib
from pathlib import Path

from conftest import PACKAGE_DIR, REPO_ROOT


def run(args, cwd=REPO_ROOT):
    """Runs `python -m eomgen_manipulator ARGS`; returns the CompletedProcess."""
    env = {"PYTHONPATH": str(PACKAGE_DIR), "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-m", "eomgen_manipulator", *args], cwd=cwd, env=env,
                          capture_output=True, text=True)


def generate(tmp_path: Path, *args, name="m"):
    """Generates a model into tmp_path/name.toml and returns (parsed TOML, text)."""
    out = tmp_path / f"{name}.toml"
    proc = run([*args, "-o", str(out)])
    assert proc.returncode == 0, proc.stderr
    text = out.read_text()
    return tomllib.loads(text), text

