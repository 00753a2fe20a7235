"""Batched `Model.mass_matrix_and_bias` on gimbal states against a Python loop over single calls
and against Pinocchio's Python `crba` + `rnea` on the same states (fixed base: Pinocchio's model of
the gimbal is built here from the model file, and checked against eomgen's J and f first).

Interleaved: each round times the three in turn (the order alternating, ABC then CBA), short
batches; the report gives the median time per state of each and the median of the per-round
ratios, with quartiles and extremes. Run python/bench/setup first, then
    .venv-bench/bin/python python/bench/bench_eval.py [--states 100000] [--rounds 9]
"""

from __future__ import annotations

import argparse
import statistics
import time
import tomllib
from pathlib import Path

import numpy as np

import eomgen

ROOT = Path(__file__).resolve().parents[2]
GIMBAL = ROOT / "models" / "gimbal.toml"


def pinocchio_model(path: Path):
    """The model file as a Pinocchio model (revolute joints, inertias about the COM, fixed base),
    and `order`: Pinocchio's coordinate `i` is the model's coordinate `order[i]`.

    The joints are added depth first: Pinocchio's `crba` takes the joints of each subtree to be
    consecutive (the model file lists body1, R1, body2, R2, where R1 sits between body1 and its
    children; added in that order, `crba` leaves the alpha-beta_m entry of J at 0)."""
    import pinocchio as pin

    doc = tomllib.loads(path.read_text())
    values = doc["parameters"]
    number = lambda x: float(values[x]) if isinstance(x, str) else float(x)  # noqa: E731
    bodies = doc["bodies"]
    coordinate = {b["joint"]["coordinate"]: k for k, b in enumerate(bodies)}

    def depth_first(parent: str) -> list[dict]:
        children = [b for b in bodies if b["parent"] == parent]
        return [x for b in children for x in [b, *depth_first(b["name"])]]

    model = pin.Model()
    joint_of = {"base": 0}
    order = []
    for body in depth_first("base"):
        joint = body["joint"]
        axis = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}[joint["axis"]]
        origin = np.array([number(x) for x in joint.get("origin", [0, 0, 0])])
        placement = pin.SE3(np.eye(3), origin)
        index = model.addJoint(joint_of[body["parent"]], pin.JointModelRevoluteUnaligned(np.array(axis, float)),
                               placement, joint["coordinate"])
        i = body["inertia"]
        get = lambda k: number(i.get(k, 0.0))  # noqa: E731
        inertia = np.array([[get("xx"), get("xy"), get("xz")], [get("xy"), get("yy"), get("yz")],
                            [get("xz"), get("yz"), get("zz")]])
        com = np.array([number(x) for x in body["com"]])
        model.appendBodyToJoint(index, pin.Inertia(number(body["mass"]), com, inertia), pin.SE3.Identity())
        joint_of[body["name"]] = index
        order.append(coordinate[joint["coordinate"]])
    model.gravity.linear = np.array([0.0, 0.0, -number(doc["base"]["gravity"])])
    return model, order


def pinocchio_eval(pin, model, data, q, qd, zero):
    """J (crba, symmetrized) and f = -rnea(q, qd, 0) for each state."""
    n = q.shape[1]
    J = np.empty((len(q), n, n))
    f = np.empty((len(q), n))
    for k in range(len(q)):
        M = pin.crba(model, data, q[k])
        J[k] = np.triu(M) + np.triu(M, 1).T
        f[k] = -pin.rnea(model, data, q[k], qd[k], zero)
    return J, f


def quartiles(xs: list[float]) -> str:
    q = statistics.quantiles(xs, n=4) if len(xs) > 1 else [xs[0]] * 3
    return f"median {q[1]:.3g} (quartiles {q[0]:.3g}-{q[2]:.3g}, range {min(xs):.3g}-{max(xs):.3g})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=100_000, help="states of the batched call")
    parser.add_argument("--loop-states", type=int, default=5_000, help="states of each Python loop")
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--backend", default="generated")
    args = parser.parse_args()

    import pinocchio as pin

    gimbal = eomgen.Model.load(str(GIMBAL))
    n = len(gimbal.coordinates)
    rng = np.random.default_rng(2026)
    q = rng.uniform(-np.pi, np.pi, (args.states, n))
    qd = rng.uniform(-3.0, 3.0, (args.states, n))
    model, order = pinocchio_model(GIMBAL)
    data = model.createData()
    zero = np.zeros(n)
    # the same states in Pinocchio's coordinate order
    q_pin, qd_pin = np.ascontiguousarray(q[:, order]), np.ascontiguousarray(qd[:, order])

    # the same equations: Pinocchio's J and f against eomgen's on the first states (fixed base)
    J, f = gimbal.mass_matrix_and_bias(q[:100], qd[:100], backend=args.backend)
    Jp, fp = pinocchio_eval(pin, model, data, q_pin[:100], qd_pin[:100], zero)
    J, f = J[:, order][:, :, order], f[:, order]
    print(f"check: max |J - J_pin| / max |J| = {np.abs(J - Jp).max() / np.abs(J).max():.2e}, "
          f"max |f - f_pin| / max |f| = {np.abs(f - fp).max() / np.abs(f).max():.2e}")

    loop = slice(0, args.loop_states)

    def batched() -> float:
        t = time.perf_counter()
        gimbal.mass_matrix_and_bias(q, qd, backend=args.backend)
        return (time.perf_counter() - t) / args.states

    def single_calls() -> float:
        t = time.perf_counter()
        for k in range(loop.stop):
            gimbal.mass_matrix_and_bias(q[k], qd[k], backend=args.backend)
        return (time.perf_counter() - t) / loop.stop

    def pinocchio() -> float:
        t = time.perf_counter()
        for k in range(loop.stop):
            pin.crba(model, data, q_pin[k])
            pin.rnea(model, data, q_pin[k], qd_pin[k], zero)
        return (time.perf_counter() - t) / loop.stop

    timed = {"batched": batched, "single calls": single_calls, "pinocchio crba+rnea": pinocchio}
    times: dict[str, list[float]] = {name: [] for name in timed}
    for r in range(args.rounds + 1):
        order = list(timed) if r % 2 == 0 else list(reversed(timed))
        for name in order:
            t = timed[name]()
            if r > 0:  # round 0 warms up
                times[name].append(t)
    print(f"{args.states} states batched, {args.loop_states} per Python loop, {args.rounds} interleaved rounds, backend {args.backend}")
    for name, ts in times.items():
        print(f"  {name:22s} per state: {quartiles([t * 1e9 for t in ts])} ns")
    b = times["batched"]
    for name in ("single calls", "pinocchio crba+rnea"):
        ratios = [x / y for x, y in zip(times[name], b)]
        print(f"  {name} / batched: {quartiles(ratios)}")


if __name__ == "__main__":
    main()
