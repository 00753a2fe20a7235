#!/usr/bin/env python3
"""Writes the serial-chain models of the performance benches (issue 7): models/chain_<n>.toml.

    python3 scripts/chain_models.py [--out models] [--seed 2024] [N ...]   (default N: 4 8 16 24)

Chain of n links on the moving base, link k a child of link k-1, revolute joints q1..qn about
z, y, z, y, ... (alternating, so the chain is fully spatial). Each link is a solid box of random
sides 0.03-0.25 m and mass 0.3-2 kg, turned by a random rotation (so its inertia tensor has
products of inertia), with its centre of mass and the next joint's origin at random offsets
(the joint offsets mostly along x, 0.08-0.25 m). Every number is a [parameters] entry (so the
generated code can be benched parametric and fixed) with a literal default drawn from a seeded
generator: the files are reproducible byte for byte. Standard library only.
"""

from __future__ import annotations

import argparse
import math
import os
import random
import sys
import tempfile
from pathlib import Path

DEFAULT_SIZES = (4, 8, 16, 24)


def fmt(x: float) -> str:
    """Six significant digits, always a TOML float."""
    s = f"{x:.6g}"
    return s if any(c in s for c in ".en") else s + ".0"


def random_rotation(rng: random.Random) -> list[list[float]]:
    """A uniformly random rotation matrix from a random unit quaternion (Shoemake 1992)."""
    u1, u2, u3 = rng.random(), rng.random(), rng.random()
    a, b = math.sqrt(1 - u1), math.sqrt(u1)
    w, x, y, z = a * math.sin(2 * math.pi * u2), a * math.cos(2 * math.pi * u2), b * math.sin(2 * math.pi * u3), b * math.cos(2 * math.pi * u3)
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]


def box_inertia(rng: random.Random, mass: float) -> dict[str, float]:
    """Central inertia of a box of random sides a, b, c: diag(m(b²+c²), m(a²+c²), m(a²+b²))/12,
    turned by a random rotation R: I = R D Rᵀ (positive definite, triangle inequality holds)."""
    a, b, c = (rng.uniform(0.03, 0.25) for _ in range(3))
    d = [mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12, mass * (a * a + b * b) / 12]
    r = random_rotation(rng)
    i = [[sum(r[p][k] * d[k] * r[q][k] for k in range(3)) for q in range(3)] for p in range(3)]
    return {"xx": i[0][0], "yy": i[1][1], "zz": i[2][2], "xy": i[0][1], "xz": i[0][2], "yz": i[1][2]}


def chain_model(n: int, seed: int) -> str:
    rng = random.Random(seed * 1000 + n)
    lines = [
        f"# Written by `python3 scripts/chain_models.py` (seed {seed}); do not edit, regenerate.",
        f"# Serial chain of {n} links on a moving base for the performance benches (issue 7): revolute",
        "# joints alternating about z and y; links are randomly sized solid boxes (random but seeded).",
        "",
        f'name = "chain_{n}"',
        f'description = "Serial chain of {n} revolute links, axes z, y, z, ... (bench model)"',
        "# the deriver keeps the cheaper of its two routes (Newton-Euler on long chains)",
        'strategy = "auto"',
        "",
        "[parameters]",
        "g = 9.81",
    ]
    bodies = []
    for k in range(1, n + 1):
        mass = rng.uniform(0.3, 2.0)
        inertia = box_inertia(rng, mass)
        com = [rng.uniform(0.02, 0.12), rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02)]
        origin = ([rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), rng.uniform(0.02, 0.1)] if k == 1 else
                  [rng.uniform(0.08, 0.25), rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03)])
        lines.append(f"m{k} = {fmt(mass)}")
        lines.extend(f"I{k}_{key} = {fmt(v)}" for key, v in inertia.items())
        lines.extend(f"c{k}_{a} = {fmt(v)}" for a, v in zip("xyz", com))
        lines.extend(f"o{k}_{a} = {fmt(v)}" for a, v in zip("xyz", origin))
        parent = "base" if k == 1 else f"link{k - 1}"
        axis = "z" if k % 2 == 1 else "y"
        bodies += [
            "",
            "[[bodies]]",
            f'name = "link{k}"',
            f'parent = "{parent}"',
            f'mass = "m{k}"',
            f'com = ["c{k}_x", "c{k}_y", "c{k}_z"]',
            "inertia = { " + ", ".join(f'{key} = "I{k}_{key}"' for key in inertia) + " }",
            f'joint = {{ coordinate = "q{k}", axis = "{axis}", origin = ["o{k}_x", "o{k}_y", "o{k}_z"] }}',
        ]
    lines += ["", "[base]", 'sequence = ["x", "z", "y"]', 'angles = ["delta", "psi", "gamma"]', 'gravity = "g"']
    return "\n".join(lines + bodies) + "\n"


def write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(text)
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sizes", nargs="*", type=int, default=list(DEFAULT_SIZES), help="chain lengths n")
    parser.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "models"))
    parser.add_argument("--seed", type=int, default=2024)
    args = parser.parse_args(argv)
    out = Path(args.out)
    if not out.is_dir():
        print(f"chain_models: --out = {out}: not a directory", file=sys.stderr)
        return 2
    for n in args.sizes:
        if n < 1:
            print(f"chain_models: N = {n}: a chain needs at least one link", file=sys.stderr)
            return 2
    for n in args.sizes:
        write_atomic(out / f"chain_{n}.toml", chain_model(n, args.seed))
    return 0


if __name__ == "__main__":
    sys.exit(main())
