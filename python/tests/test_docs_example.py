"""docs/python.md's worked example runs as written: the fenced block after the `worked example`
marker, run by the test venv's interpreter in a scratch folder that sees the repository's
`models/` and `scenarios/` where the example expects them (the repository root)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from conftest import ROOT


def example_code() -> str:
    text = (ROOT / "docs" / "python.md").read_text()
    after = text.split("<!-- worked example -->", 1)[1]
    block = after.split("```python\n", 1)[1].split("\n```", 1)[0]
    return block


def test_worked_example_runs_and_draws(tmp_path: Path) -> None:
    for folder in ("models", "scenarios"):
        (tmp_path / folder).symlink_to(ROOT / folder, target_is_directory=True)
    (tmp_path / "example.py").write_text(example_code())
    done = subprocess.run([sys.executable, "example.py"], cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "J[alpha, alpha] from" in done.stdout
    png = (tmp_path / "gimbal_example.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 20_000
