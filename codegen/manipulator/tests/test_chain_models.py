"""scripts/chain_models.py: the bench chains are well formed and physically valid (fresh:
`cargo xtask codegen --check`)."""

import subprocess
import sys
import tomllib

import numpy as np
import pytest

from conftest import REPO_ROOT

SIZES = (4, 8, 16, 24)


@pytest.mark.parametrize("n", SIZES)
def test_chain_structure_and_inertia(n):
    model = tomllib.loads((REPO_ROOT / f"models/chain_{n}.toml").read_text())
    p = model["parameters"]
    bodies = model["bodies"]
    assert model["name"] == f"chain_{n}" and len(bodies) == n
    for k, b in enumerate(bodies, start=1):
        assert b["parent"] == ("base" if k == 1 else f"link{k - 1}")
        assert b["joint"]["axis"] == ("z" if k % 2 else "y")
        assert p[b["mass"]] > 0
        i = {key: p[v] for key, v in b["inertia"].items()}
        I = np.array([[i["xx"], i["xy"], i["xz"]], [i["xy"], i["yy"], i["yz"]], [i["xz"], i["yz"], i["zz"]]])
        w = np.linalg.eigvalsh(I)
        assert w.min() > 0
        # triangle inequality of the principal moments, with margin (a box's I_a + I_b - I_c = m c²/6)
        assert w[0] + w[1] - w[2] > 1e-3 * w[2]


def test_bad_size(tmp_path):
    proc = subprocess.run([sys.executable, str(REPO_ROOT / "scripts/chain_models.py"), "--out", str(tmp_path), "0"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "N = 0" in proc.stderr
