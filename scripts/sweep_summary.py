"""Summary of a sweep's table (the Parquet file of `eomgen sweep` or `eomgen.sweep.run`): the
counts of each status, the causes of the blow-ups, each metric's range over the completed samples,
and the Pearson correlation of every varied field with each metric (the largest first). The
numbers of docs/gimbal-monte-carlo.md come from it:

    .venv/bin/python scripts/sweep_summary.py out/gimbal_mc.parquet [--metrics NAME ...] [--top 4]
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np
import pyarrow.parquet as pq


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("table")
    parser.add_argument("--metrics", nargs="*", help="metrics to correlate (default: all)")
    parser.add_argument("--top", type=int, default=4, help="correlations shown per metric")
    o = parser.parse_args()
    table = pq.read_table(o.table)
    names = table.column_names
    status = table.column("status").to_pylist()
    fields = names[1 : names.index("status")]
    metrics = names[names.index("message") + 1 : names.index("wall_time_s")]
    print(f"{len(status)} samples: " + ", ".join(f"{n} {s}" for s, n in sorted(Counter(status).items())))
    causes = Counter(m.split(":")[0] for m, s in zip(table.column("message").to_pylist(), status) if s != "ok")
    for cause, n in causes.most_common(5):
        print(f"  {n} x {cause}")
    ok = np.array([s == "ok" for s in status])
    if ok.sum() < 3:
        return
    values = {f: np.array(table.column(f).to_pylist())[ok] for f in fields}
    for m in o.metrics or metrics:
        y = np.array(table.column(m).to_pylist(), dtype=float)[ok]
        if np.ptp(y) == 0:
            print(f"{m}: {y[0]:.4g} in every completed sample")
            continue
        r = {f: float(np.corrcoef(x, y)[0, 1]) for f, x in values.items() if np.ptp(x) > 0}
        best = sorted(r.items(), key=lambda kv: -abs(kv[1]))[: o.top]
        q = np.quantile(y, [0.0, 0.5, 1.0])
        shown = ", ".join(f"{f} {c:+.2f}" for f, c in best)
        print(f"{m}: min {q[0]:.4g}, median {q[1]:.4g}, max {q[2]:.4g}; r: {shown}")


if __name__ == "__main__":
    main()
