#!/usr/bin/env python3
"""Summarize criterion's results of `cargo bench` into a Markdown table.

Reads every `<criterion dir>/**/new/{benchmark,estimates}.json` (criterion 0.8's layout), prints
per bench group the time per call (mean with criterion's 95% confidence interval, and the
median), the ratios of the sequential means (for tracking one function against its own history;
ratios to quote come from `cargo bench --bench interleaved`), and the machine it ran on (CPU,
cores, rustc, gcc, RUSTFLAGS, date).

    python3 scripts/bench_table.py                      # print
    python3 scripts/bench_table.py --out bench.md       # also write the file
    python3 scripts/bench_table.py --criterion-dir other/target/criterion
"""

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

# (label, numerator bench, denominator bench): ratios of mean times within one group.
RATIOS = [
    ("generated / CasADi C", "generated", "casadi_c"),
    ("generated fixed / CasADi C fixed", "generated_fixed", "casadi_c_fixed"),
    ("Newton-Euler / generated", "newton_euler", "generated"),
    ("generated / Newton-Euler", "generated", "newton_euler"),
    ("interpreter / generated", "interpreter", "generated"),
]


def load_results(root):
    """{group: {function: estimates}} from criterion's `new/` directories under `root`."""
    groups = {}
    for bench_file in sorted(root.glob("**/new/benchmark.json")):
        estimates_file = bench_file.with_name("estimates.json")
        if not estimates_file.is_file():
            continue
        bench = json.loads(bench_file.read_text())
        est = json.loads(estimates_file.read_text())
        groups.setdefault(bench["group_id"], {})[bench["function_id"]] = est
    return groups


def fmt_time(ns):
    """A duration given in ns, in the unit that keeps 3-4 significant digits."""
    for unit, scale in (("ns", 1.0), ("µs", 1e3), ("ms", 1e6), ("s", 1e9)):
        if ns < 1e4 * scale or unit == "s":
            value = ns / scale
            return f"{value:.0f} {unit}" if value >= 100 else f"{value:.3g} {unit}"
    raise AssertionError("unreachable")


def mean(groups, group, function):
    try:
        return groups[group][function]["mean"]["point_estimate"]
    except KeyError:
        return None


def command_line(args):
    try:
        out = subprocess.run(args, capture_output=True, text=True, check=False)
        return out.stdout.strip().splitlines()[0] if out.stdout.strip() else "unknown"
    except OSError:
        return "unknown"


def machine():
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        cpu = platform.processor() or "unknown"
    return [
        ("CPU", cpu),
        ("cores", str(os.cpu_count())),
        ("rustc", command_line(["rustc", "--version"])),
        ("gcc (CasADi C, `-O3 -march=native`)", command_line(["gcc", "--version"])),
        ("RUSTFLAGS", os.environ.get("RUSTFLAGS", "") or "(none)"),
        ("date", datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")),
    ]


def table(groups):
    lines = ["| group | bench | mean | 95% CI of the mean | median |", "| --- | --- | ---: | ---: | ---: |"]
    for group in sorted(groups, key=group_order):
        for function in sorted(groups[group], key=lambda f: bench_order(f)):
            est = groups[group][function]
            m, ci = est["mean"], est["mean"]["confidence_interval"]
            lines.append(f"| `{group}` | {function} | {fmt_time(m['point_estimate'])} | "
                         f"{fmt_time(ci['lower_bound'])} – {fmt_time(ci['upper_bound'])} | "
                         f"{fmt_time(est['median']['point_estimate'])} |")
    return lines


def ratio_table(groups):
    lines = ["| group | " + " | ".join(label for label, _, _ in RATIOS) + " |",
             "| --- |" + " ---: |" * len(RATIOS)]
    for group in sorted(groups, key=group_order):
        cells = []
        for _, a, b in RATIOS:
            x, y = mean(groups, group, a), mean(groups, group, b)
            cells.append("—" if x is None or y is None else f"{x / y:.2f}")
        if any(c != "—" for c in cells):
            lines.append(f"| `{group}` | " + " | ".join(cells) + " |")
    return lines


ORDER = ["generated", "generated_fixed", "casadi_c", "casadi_c_fixed", "newton_euler", "interpreter"]


def bench_order(function):
    return (ORDER.index(function) if function in ORDER else len(ORDER), function)


def group_order(group):
    model = group.split("/")[0]
    if model.startswith("chain_"):
        try:
            return (1, int(model.split("_")[1]), group)
        except ValueError:
            pass
    return (0, 0, group)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--criterion-dir", type=Path, default=Path("target/criterion"),
                        help="criterion's output directory (default: target/criterion)")
    parser.add_argument("--out", type=Path, help="also write the Markdown to this file")
    args = parser.parse_args(argv)
    if not args.criterion_dir.is_dir():
        print(f"bench_table: {args.criterion_dir}: no such directory (run `cargo bench` first)", file=sys.stderr)
        return 2
    groups = load_results(args.criterion_dir)
    if not groups:
        print(f"bench_table: {args.criterion_dir}: no criterion results (*/new/estimates.json)", file=sys.stderr)
        return 2
    out = ["### Machine", "", "| | |", "| --- | --- |"]
    out += [f"| {k} | {v} |" for k, v in machine()]
    out += ["", "### Time per call", ""] + table(groups)
    out += ["", "### Ratios of mean times (sequential timings: regression tracking, not a ratio to quote)", ""]
    out += ratio_table(groups)
    text = "\n".join(out) + "\n"
    sys.stdout.write(text)
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
