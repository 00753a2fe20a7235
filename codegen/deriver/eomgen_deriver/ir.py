"""The IR writer: a CasADi SX Function's algorithm as the SSA straight-line program of docs/ir.md.

CasADi's algorithm reuses work-vector slots; walking it instruction by instruction (as CasADi's
example `accessing_sx_algorithm.py` does) and giving every instruction that writes a slot a fresh
op index turns it into SSA. Constants are shared by value, dead ops are dropped, op codes map to
IR names through `OP_NAMES` (any other code is an error naming it).
"""

import hashlib
import math

import casadi as ca
import numpy as np

from . import __version__
from .derive import Module, base_input_names

SCHEMA = "eomgen-ir/1"
REFERENCE_SEED = 20240611
REFERENCE_POINTS = 3

OP_NAMES = {
    ca.OP_ADD: "add", ca.OP_SUB: "sub", ca.OP_MUL: "mul", ca.OP_DIV: "div", ca.OP_POW: "pow",
    ca.OP_CONSTPOW: "pow", ca.OP_NEG: "neg", ca.OP_SQ: "sq", ca.OP_TWICE: "twice", ca.OP_INV: "inv",
    ca.OP_SQRT: "sqrt", ca.OP_SIN: "sin", ca.OP_COS: "cos", ca.OP_TAN: "tan", ca.OP_FABS: "abs",
}
BINARY = {"add", "sub", "mul", "div", "pow"}


class IrError(Exception):
    """An algorithm the IR cannot express."""


def op_code_name(code: int) -> str:
    for n in dir(ca):
        if n.startswith("OP_") and getattr(ca, n) == code:
            return n
    return f"#{code}"


def casadi_op_count(fn: ca.Function) -> int:
    """Arithmetic operations in CasADi's algorithm (every instruction but input, output, const)."""
    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER}
    return sum(1 for k in range(fn.n_instructions()) if fn.instruction_id(k) not in skip)


def nonzero_indices(fn: ca.Function, out: int, shape: list[int], symmetric: bool) -> dict[int, tuple]:
    """CasADi's nonzero number -> the IR's index tuple, for the entries the IR lists."""
    sp = fn.sparsity_out(out)
    rows, cols = sp.get_triplet()
    result = {}
    for nz, (r, c) in enumerate(zip(rows, cols)):
        if len(shape) == 0:
            result[nz] = ()
        elif len(shape) == 1:
            result[nz] = (r,)
        elif not symmetric or r <= c:
            result[nz] = (r, c)
    return result


SCALAR_OUTPUTS = ("K", "U")
VECTOR_OUTPUTS = ("f", "Q", "qdd")


def output_shape(fn: ca.Function, out: int, name: str) -> list[int]:
    """`[]` for the energies, `[n]` for `f`, `Q` and `qdd`, `[rows, columns]` for `J` and the
    derivatives."""
    sp = fn.sparsity_out(out)
    if name in SCALAR_OUTPUTS:
        return []
    if name in VECTOR_OUTPUTS:
        return [sp.size1()]
    return [sp.size1(), sp.size2()]


def function_ir(fn: ca.Function, reference: list[dict]) -> dict:
    """The IR of one Function (docs/ir.md, FUNCTION)."""
    ops: list[list] = []
    slot: dict[int, int] = {}  # work-vector slot -> op index currently held
    consts: dict[str, int] = {}
    outputs: list[dict[tuple, int]] = [dict() for _ in range(fn.n_out())]
    out_names = [fn.name_out(i) for i in range(fn.n_out())]
    shapes = [output_shape(fn, i, out_names[i]) for i in range(fn.n_out())]
    symmetric = [out_names[i] == "J" for i in range(fn.n_out())]
    listed = [nonzero_indices(fn, i, shapes[i], symmetric[i]) for i in range(fn.n_out())]
    mirror: list[tuple[int, tuple, int]] = []  # lower-triangle entries, checked against the upper
    for k in range(fn.n_instructions()):
        code = fn.instruction_id(k)
        args = fn.instruction_input(k)
        res = fn.instruction_output(k)
        if code == ca.OP_INPUT:
            ops.append(["input", args[0], args[1]])
            slot[res[0]] = len(ops) - 1
        elif code == ca.OP_CONST:
            x = float(fn.instruction_constant(k))
            key = repr(x)
            if key not in consts:
                ops.append(["const", x])
                consts[key] = len(ops) - 1
            slot[res[0]] = consts[key]
        elif code == ca.OP_OUTPUT:
            out, nz = res[0], res[1]
            if nz in listed[out]:
                outputs[out][listed[out][nz]] = slot[args[0]]
            else:
                r, c = fn.sparsity_out(out).get_triplet()
                mirror.append((out, (c[nz], r[nz]), slot[args[0]]))
        elif code in OP_NAMES:
            name = OP_NAMES[code]
            if name in BINARY:
                ops.append([name, slot[args[0]], slot[args[1]]])
            else:
                ops.append([name, slot[args[0]]])
            slot[res[0]] = len(ops) - 1
        else:
            raise IrError(f"function {fn.name()}: CasADi op code {op_code_name(code)} has no IR op (docs/ir.md)")
    for out, idx, op in mirror:
        if outputs[out].get(idx) != op:
            raise IrError(f"function {fn.name()}: output {out_names[out]} is not symmetric at {idx}")
    ops, outputs = drop_dead(ops, outputs)
    return {
        "name": fn.name(),
        "inputs": [{"name": fn.name_in(i), "shape": input_shape(fn, i)} for i in range(fn.n_in())],
        "outputs": [
            {
                "name": out_names[i],
                "shape": shapes[i],
                "symmetric": symmetric[i],
                "nonzeros": [list(t) for t in sorted(outputs[i])],
                "values": [outputs[i][t] for t in sorted(outputs[i])],
            }
            for i in range(fn.n_out())
        ],
        "ops": ops,
        "casadi_op_count": casadi_op_count(fn),
        "reference": reference,
    }


def input_shape(fn: ca.Function, i: int) -> list[int]:
    return [fn.sparsity_in(i).numel()]


def drop_dead(ops, outputs):
    """Keeps the ops that an output needs, renumbered in their order."""
    live = [False] * len(ops)
    stack = [v for out in outputs for v in out.values()]
    while stack:
        i = stack.pop()
        if live[i]:
            continue
        live[i] = True
        if ops[i][0] not in ("input", "const"):
            stack.extend(ops[i][1:])
    new_index = {}
    kept = []
    for i, op in enumerate(ops):
        if live[i]:
            new_index[i] = len(kept)
            if op[0] in ("input", "const"):
                kept.append(op)
            else:
                kept.append([op[0]] + [new_index[a] for a in op[1:]])
    return kept, [{t: new_index[v] for t, v in out.items()} for out in outputs]


def reference_points(module: Module) -> list[dict]:
    """Inputs at REFERENCE_POINTS random points (fixed seed): q in [−π, π], qd in [−3, 3], base
    angles in [−1, 1], rates in [−2, 2], accelerations in [−5, 5], v_a in [−2, 2], a_a in [−5, 5],
    params = defaults × (1 + 0.2 U(−1, 1))."""
    rng = np.random.default_rng(REFERENCE_SEED)
    n = len(module.model.coordinates)
    points = []
    for _ in range(REFERENCE_POINTS):
        q = rng.uniform(-math.pi, math.pi, n)
        qd = rng.uniform(-3.0, 3.0, n)
        base = np.concatenate([
            rng.uniform(-1.0, 1.0, 3), rng.uniform(-2.0, 2.0, 3), rng.uniform(-5.0, 5.0, 3),
            rng.uniform(-2.0, 2.0, 3), rng.uniform(-5.0, 5.0, 3),
        ])
        defaults = np.array([d for _, d in module.parameters], dtype=float)
        params = defaults * (1.0 + 0.2 * rng.uniform(-1.0, 1.0, len(defaults)))
        points.append({"q": q, "qd": qd, "base": base, "params": params})
    if module.load is not None:
        # drawn after the others (and from their own stream), so the references of the first
        # two functions do not depend on whether the model has load points
        loads = np.random.default_rng(REFERENCE_SEED + 1)
        for p in points:
            p["load"] = loads.uniform(-5.0, 5.0, module.load.numel())
    if module.acceleration is not None:
        # likewise: the accelerations `a` of `derivatives` in [−5, 5], from a third stream
        accelerations = np.random.default_rng(REFERENCE_SEED + 2)
        for p in points:
            p["a"] = accelerations.uniform(-5.0, 5.0, n)
    if module.xi is not None:
        # and the generalized forces `xi` of `forward_dynamics` in [−5, 5], from a fourth
        forces = np.random.default_rng(REFERENCE_SEED + 3)
        for p in points:
            p["xi"] = forces.uniform(-5.0, 5.0, n)
    return points


def evaluate(fn: ca.Function, point: dict) -> dict:
    """`Function.call` at one point, outputs dense."""
    res = fn.call({k: ca.DM(v) for k, v in point.items()})
    out = {}
    for i in range(fn.n_out()):
        name = fn.name_out(i)
        value = np.array(ca.DM(res[name]).full())
        if not np.all(np.isfinite(value)):
            raise IrError(f"function {fn.name()}: output {name} is not finite at a reference point")
        if name in SCALAR_OUTPUTS:
            out[name] = float(value[0, 0])
        elif name in VECTOR_OUTPUTS:
            out[name] = [float(x) for x in value[:, 0]]
        else:
            out[name] = [[float(x) for x in row] for row in value]
    return out


def module_ir(module: Module, model_file: str, model_bytes: bytes) -> dict:
    """The whole IR document of one module."""
    model = module.model
    points = reference_points(module)
    functions = []
    for fn in module.functions:
        names = {fn.name_in(i) for i in range(fn.n_in())}
        reference = []
        for p in points:
            p = {k: v for k, v in p.items() if k in names}
            reference.append({"inputs": {k: [float(x) for x in v] for k, v in p.items()}, "outputs": evaluate(fn, p)})
        functions.append(function_ir(fn, reference))
    doc = {
        "schema": SCHEMA,
        "model": model.name,
        "module": module.name,
        "mode": module.mode,
        "strategy": module.strategy,
        "model_file": model_file,
        "model_sha256": hashlib.sha256(model_bytes).hexdigest(),
        "generator": {"deriver": __version__, "casadi": ca.__version__},
        "coordinates": model.coordinates,
        "base_inputs": base_input_names(model),
        "parameters": [{"name": n, "default": d} for n, d in module.parameters],
    }
    if model.load_points:
        doc["load_points"] = [p.name for p in model.load_points]
    if model.derivatives:
        doc["derivatives"] = True
    if module.xi is not None:
        doc["forward_dynamics"] = True
    doc["functions"] = functions
    return doc


# ---------------------------------------------------------------------------------------------
# JSON text: readable, one op per line, floats in shortest round-trip form.


def _scalar(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        if not math.isfinite(x):
            raise IrError(f"non-finite number {x} in the IR")
        return repr(x)
    if isinstance(x, str):
        import json

        return json.dumps(x, ensure_ascii=False)
    raise TypeError(f"cannot write {type(x).__name__} into the IR")


def _is_flat(v) -> bool:
    return isinstance(v, list) and all(not isinstance(x, (list, dict)) for x in v)


def to_json(v, indent: str = "") -> str:
    """Dicts one key per line; lists of scalars on one line; lists of lists one element per line."""
    inner = indent + "  "
    if isinstance(v, dict):
        if not v:
            return "{}"
        if all(not isinstance(x, (list, dict)) or (_is_flat(x) and len(x) <= 4) for x in v.values()) and len(v) <= 6:
            return "{" + ", ".join(f"{_scalar(k)}: {to_json(x, inner)}" for k, x in v.items()) + "}"
        items = [f"{inner}{_scalar(k)}: {to_json(x, inner)}" for k, x in v.items()]
        return "{\n" + ",\n".join(items) + "\n" + indent + "}"
    if isinstance(v, list):
        if _is_flat(v):
            return "[" + ", ".join(_scalar(x) for x in v) + "]"
        if all(_is_flat(x) for x in v) and all(len(x) == 0 for x in v):
            return "[" + ", ".join("[]" for _ in v) + "]"
        return "[\n" + ",\n".join(inner + to_json(x, inner) for x in v) + "\n" + indent + "]"
    return _scalar(v)


def ir_text(doc: dict) -> str:
    return to_json(doc) + "\n"
