"""Does a batched evaluation release the GIL? Two threads each evaluating a batch, against one
thread evaluating one batch: with the GIL released and two free cores the two finish in about the
time of one (ratio near 1; 2 if the calls held the GIL). Interleaved rounds, median and spread.
    .venv/bin/python python/bench/bench_gil.py [--states 200000] [--rounds 9]
"""

from __future__ import annotations

import argparse
import statistics
import threading
import time
from pathlib import Path

import numpy as np

import eomgen

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=200_000)
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--backend", default="generated")
    args = parser.parse_args()
    gimbal = eomgen.Model.load(str(ROOT / "models" / "gimbal.toml"))
    rng = np.random.default_rng(1)
    q = rng.uniform(-np.pi, np.pi, (args.states, 4))
    qd = rng.uniform(-3, 3, (args.states, 4))

    def work() -> None:
        gimbal.mass_matrix_and_bias(q, qd, backend=args.backend)

    def one() -> float:
        t = time.perf_counter()
        work()
        return time.perf_counter() - t

    def two() -> float:
        threads = [threading.Thread(target=work) for _ in range(2)]
        t = time.perf_counter()
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        return time.perf_counter() - t

    ratios, ones, twos = [], [], []
    for r in range(args.rounds + 1):
        a, b = (one(), two()) if r % 2 == 0 else tuple(reversed((two(), one())))
        if r > 0:
            ones.append(a)
            twos.append(b)
            ratios.append(b / a)
    q1, med, q3 = statistics.quantiles(ratios, n=4)
    print(f"{args.states} states per batch, {args.rounds} interleaved rounds")
    print(f"  one thread, one batch:   median {statistics.median(ones) * 1e3:.1f} ms")
    print(f"  two threads, two batches: median {statistics.median(twos) * 1e3:.1f} ms")
    print(f"  ratio two/one: median {med:.2f} (quartiles {q1:.2f}-{q3:.2f}, range {min(ratios):.2f}-{max(ratios):.2f})")


if __name__ == "__main__":
    main()
