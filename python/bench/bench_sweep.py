"""Sweep throughput of the three engines, timed interleaved in one process: the Rust sweep on 1
thread (what `eomgen sweep --jobs 1` runs), on 2 threads (`--jobs 2`), and the Ray engine on a
local cluster of 2 CPUs (`eomgen.sweep.run(engine="ray")`, 2 workers), on the example study
`scenarios/gimbal_monte_carlo.toml` cut to a few samples of a shorter duration.

Each round times the three in the order A B C C B A (A: 1 thread, B: 2 threads, C: Ray), so that
a drift of the machine's speed within a round weighs on all alike; a round's ratio is the mean
time of A over the mean time of B (or C): the throughput ratio. Only the runs are timed (the
sweep is loaded and every sample checked once, before the rounds; Ray is started and its workers
warmed up once). The report gives each engine's median throughput, each ratio's median, quartiles
and extremes, and the machine's load average around each round. Nothing is asserted. From the
repository root, in the venv scripts/test sets up (Ray is in python/requirements.txt):

    .venv/bin/python python/bench/bench_sweep.py [--samples 16] [--duration 1] [--rounds 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
import tomllib
from pathlib import Path

import ray

import eomgen
from eomgen.sweep import _run_on_ray, default_chunk

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "scenarios" / "gimbal_monte_carlo.toml"


def cut_study(folder: Path, samples: int, duration: float) -> Path:
    """The study with `samples` samples of `duration` s, its scenario path made absolute."""
    text = STUDY.read_text()
    doc = tomllib.loads(text)
    scenario = (STUDY.parent / doc["scenario"]).resolve()
    body = text[text.index("[vary]") :]
    path = folder / "bench_sweep.toml"
    path.write_text(
        f"scenario = {str(scenario)!r}\nsamples = {samples}\nseed = {doc['seed']}\n"
        f"[set]\nduration = {duration}\n\n{body}"
    )
    return path


def quartiles(values: list[float]) -> str:
    v = sorted(values)
    q = statistics.quantiles(v, n=4, method="inclusive") if len(v) > 1 else [v[0]] * 3
    return f"median {q[1]:.3f}, quartiles {q[0]:.3f} – {q[2]:.3f}, extremes {v[0]:.3f} – {v[-1]:.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--chunk", type=int, default=None, help="samples per Ray task (default: the engine's)")
    o = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        sweep = eomgen.sweep.Sweep.load(cut_study(Path(folder), o.samples, o.duration))
        indices = list(range(sweep.samples))
        chunk = o.chunk or default_chunk(len(indices), 2)
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        engines = {
            "1 thread": lambda: sweep.run_samples(indices, jobs=1),
            "2 threads": lambda: sweep.run_samples(indices, jobs=2),
            "Ray, 2 workers": lambda: _run_on_ray(sweep, indices, None, chunk, None, 3, None),
        }
        engines["Ray, 2 workers"]()  # start the workers, load the sweep in them
        names = list(engines)
        times: dict[str, list[float]] = {n: [] for n in names}
        ratios: dict[str, list[float]] = {n: [] for n in names[1:]}
        loads = []
        for r in range(o.rounds):
            load_before = os.getloadavg()[0]
            taken: dict[str, list[float]] = {n: [] for n in names}
            for name in names + names[::-1]:
                start = time.perf_counter()
                rows = engines[name]()
                taken[name].append(time.perf_counter() - start)
                assert len(rows) == len(indices)
            load_after = os.getloadavg()[0]
            loads.append((load_before, load_after))
            mean = {n: statistics.fmean(t) for n, t in taken.items()}
            for n in names:
                times[n].append(mean[n])
            for n in names[1:]:
                ratios[n].append(mean[names[0]] / mean[n])
            shown = ", ".join(f"{n} {len(indices) / mean[n]:.2f}/s" for n in names)
            print(f"round {r}: {shown}; load average {load_before:.1f} -> {load_after:.1f}", flush=True)
        ray.shutdown()
    print(
        f"sweep throughput, {o.rounds} rounds (A B C C B A) of {o.samples} samples of {o.duration} s "
        f"of {STUDY.relative_to(ROOT)} (Ray: chunks of {chunk}), {os.cpu_count()} CPUs:"
    )
    for n in names:
        print(f"  {n:>15}: median {len(indices) / statistics.median(times[n]):.2f} samples/s")
    for n in names[1:]:
        print(f"  {n} / 1 thread: {quartiles(ratios[n])}")
    flat = [x for pair in loads for x in pair]
    print(f"  load average (1 min) around the rounds: {min(flat):.1f} – {max(flat):.1f}")


if __name__ == "__main__":
    main()
