"""From a validated model to the two CasADi Functions of one module (parametric or fixed).

Symbols: `q [n]`, `qd [n]`, `base [15]` (`a1 a2 a3, ȧ1 ȧ2 ȧ3, ä1 ä2 ä3, v_a, a_a`, docs/model-format.md)
and `params [p]`: the parameters the mechanism uses, in file order (parametric), or none (fixed:
every parameter is its default before differentiating, so CasADi folds the constants).

The derivation route is chosen by the model's `strategy`; `ROUTES` maps a route's name to its
function `(model, symbols, resolve) -> (J, f, K, U)`: `lagrange` differentiates `L = K − U`
(the thesis's method), `newton-euler` traces the composite-rigid-body and recursive Newton-Euler
algorithms (`newton_euler.py`). `auto` derives both and keeps the one whose `J`+`f` function has
fewer operations after CSE (ties go to Lagrange).

A model with `derivatives = true` gets a fourth function (third without load points),
`derivatives`: CasADi's `jacobian` of the kept route's `f` and `J a` (docs/ir.md).

A module whose articulated-body forward dynamics (`articulated.py`) takes fewer operations than
its `J` + `f` and an `L D Lᵀ` solve with `J` (the runtime's) gets it as its last function, `forward_dynamics`
(`q̈` from `Ξ`; [`wants_forward_dynamics`]).
"""

from dataclasses import dataclass

import casadi as ca

from . import articulated, lagrange, load, newton_euler
from .model import Literal, Model, Parameter

ROUTES = {"lagrange": lagrange.mass_matrix_and_bias, "newton-euler": newton_euler.mass_matrix_and_bias}
MODES = ("parametric", "fixed")


class DeriveError(Exception):
    """A model the deriver cannot handle (exit status 2)."""


@dataclass
class Symbols:
    q: ca.SX
    qd: ca.SX
    base: ca.SX
    params: ca.SX

    @property
    def base_angles(self):
        return self.base[0:3]

    @property
    def base_rates(self):
        return self.base[3:6]

    @property
    def base_accelerations(self):
        return self.base[6:9]

    @property
    def v_a(self):
        return self.base[9:12]

    @property
    def a_a(self):
        return self.base[12:15]


@dataclass
class Module:
    """One derived module: its Functions and what the IR records about them."""

    model: Model
    name: str  # <model> or <model>_fixed
    mode: str
    strategy: str
    parameters: list[tuple[str, float]]  # the params input, in order
    # mass_matrix_and_bias, energies[, load_generalized_force][, derivatives] (CSE'd)
    functions: list[ca.Function]
    inputs: list[ca.SX]  # the symbols q, qd, base, params
    outputs: list[list[ca.SX]]  # per function, its output expressions (after CSE)
    load: ca.SX | None = None  # the symbol `load` (6 per load point), for a model with load points
    acceleration: ca.SX | None = None  # the symbol `a` of `derivatives`, for a model with them
    xi: ca.SX | None = None  # the symbol `xi` (Ξ) of `forward_dynamics`, for a module with it

    def function_inputs(self, k: int) -> list[ca.SX]:
        """The input symbols of function `k`: q, qd, base, params, then `load` for
        `load_generalized_force`, `a` for `derivatives` or `xi` for `forward_dynamics`."""
        name = self.functions[k].name()
        if name == "load_generalized_force":
            return self.inputs + [self.load]
        if name == "derivatives":
            return self.inputs + [self.acceleration]
        if name == "forward_dynamics":
            return self.inputs + [self.xi]
        return self.inputs


def base_input_names(model: Model) -> list[str]:
    a = list(model.base.angles)
    return a + [f"{x}_dot" for x in a] + [f"{x}_ddot" for x in a] + [
        "v_a_x", "v_a_y", "v_a_z", "a_a_x", "a_a_y", "a_a_z"
    ]


def symmetrize(J: ca.SX) -> ca.SX:
    """`J` from its upper triangle only, so both halves are the same expressions."""
    upper = ca.triu(J)
    return upper + ca.triu(J, False).T


def derive(model: Model, mode: str) -> Module:
    """Derives `mass_matrix_and_bias` and `energies` of `model` in `mode` (parametric or fixed),
    by the route the model's `strategy` names (`auto`, the default: both, keeping the cheaper)."""
    return cheapest(derive_candidates(model, mode))


def derive_candidates(model: Model, mode: str) -> list[Module]:
    """The modules of every route the model's `strategy` asks for: one, or all of ROUTES for
    `auto`."""
    if model.strategy == "auto":
        return [derive_by(model, mode, route) for route in ROUTES]
    if model.strategy not in ROUTES:
        raise DeriveError(
            f'{model.source}: strategy = "{model.strategy}": unknown derivation route '
            f'(use "lagrange", "newton-euler" or "auto")'
        )
    return [derive_by(model, mode, model.strategy)]


def cheapest(candidates: list[Module]) -> Module:
    """The module whose `mass_matrix_and_bias` takes the fewest CasADi operations (the first of
    equals, so the Lagrange route of the thesis wins ties)."""
    from .ir import casadi_op_count  # ir imports this module

    return min(candidates, key=lambda m: casadi_op_count(m.functions[0]))


def derive_by(model: Model, mode: str, strategy: str) -> Module:
    """Derives one module by one route (`strategy`, a key of ROUTES)."""
    route = ROUTES[strategy]
    n = len(model.coordinates)
    used = model.mechanism_parameters() if mode == "parametric" else []
    params = ca.SX.sym("params", len(used))
    position = {p: k for k, p in enumerate(used)}
    sym = Symbols(ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("base", 15), params)

    def resolve(s):
        if isinstance(s, Literal):
            return s.value
        if not isinstance(s, Parameter):
            return s  # an expression of the moving tree (tree.py: merged fixed bodies)
        if mode == "parametric":
            return params[position[s.index]]
        return model.parameters[s.index].default

    J, f, K, U = route(model, sym, resolve)
    J = symmetrize(ca.sparsify(ca.SX(J)))
    f = ca.sparsify(ca.densify(ca.SX(f)))
    K = ca.SX(K)
    U = ca.SX(U)
    # the derivatives differentiate these very expressions (before CSE)
    J_exact, f_exact = J, f
    J, f = ca.cse([J, f])
    K, U = ca.cse([K, U])
    ins = [sym.q, sym.qd, sym.base, sym.params]
    in_names = ["q", "qd", "base", "params"]
    functions = [
        ca.Function("mass_matrix_and_bias", ins, [J, f], in_names, ["J", "f"]),
        ca.Function("energies", ins, [K, U], in_names, ["K", "U"]),
    ]
    outputs = [[J, f], [K, U]]
    load_sym = None
    if model.load_points:
        # only models with load points get the third function (docs/ir.md)
        load_sym = ca.SX.sym("load", 6 * len(model.load_points))
        Q = ca.sparsify(ca.densify(ca.SX(load.load_generalized_force(model, sym, load_sym, resolve))))
        (Q,) = ca.cse([Q])
        functions.append(
            ca.Function("load_generalized_force", ins + [load_sym], [Q], in_names + ["load"], ["Q"])
        )
        outputs.append([Q])
    acceleration = None
    if model.derivatives:
        # only models that ask for them get this last function (docs/ir.md)
        acceleration = ca.SX.sym("a", n)
        jacobians = derivatives(J_exact, f_exact, sym, acceleration)
        functions.append(
            ca.Function("derivatives", ins + [acceleration], jacobians, in_names + ["a"], DERIVATIVE_OUTPUTS)
        )
        outputs.append(jacobians)
    xi = ca.SX.sym("xi", n)
    (qdd,) = ca.cse([ca.sparsify(ca.densify(ca.SX(articulated.forward_dynamics(model, sym, resolve, xi))))])
    direct = ca.Function("forward_dynamics", ins + [xi], [qdd], in_names + ["xi"], ["qdd"])
    if wants_forward_dynamics(n, functions[0], direct):
        # only modules where it is cheaper get this last function (docs/ir.md)
        functions.append(direct)
        outputs.append([qdd])
    else:
        xi = None
    name = model.name if mode == "parametric" else f"{model.name}_fixed"
    parameters = [(model.parameters[i].name, model.parameters[i].default) for i in used]
    return Module(model, name, mode, strategy, parameters, functions, ins, outputs, load_sym, acceleration, xi)


def ldlt_solve_ops(n: int) -> float:
    """Operations of solving `J q̈ = b` by `L D Lᵀ` with reciprocal pivots (the runtime's
    `forward_dynamics.rs`), each multiply-add two: `n³/6` multiply-adds for the factors and `n²`
    for the two triangular substitutions (`n²/2` each; the `n` reciprocal pivots, the scaling by
    them and the factors' lower-order terms left out, in the solve's favour)."""
    return 2 * (n**3 / 6 + n**2)


def wants_forward_dynamics(n: int, mass_matrix_and_bias: ca.Function, direct: ca.Function) -> bool:
    """Whether the articulated-body function `direct` is emitted: its CasADi operation count below
    that of `mass_matrix_and_bias` plus [`ldlt_solve_ops`]. Of the shipped models the
    gimbal (537 against 519 + 53 fixed), chain_16, chain_24 and the flexible manipulators get
    it; chain_4, chain_8 and the UR5 do not (their `J` is cheap for its size; docs/ir.md)."""
    from .ir import casadi_op_count  # ir imports this module

    return casadi_op_count(direct) < casadi_op_count(mass_matrix_and_bias) + ldlt_solve_ops(n)


# The outputs of `derivatives`, in order (docs/ir.md).
DERIVATIVE_OUTPUTS = ["df_dq", "df_dqd", "dJa_dq", "df_dbase"]


def derivatives(J: ca.SX, f: ca.SX, sym: Symbols, a: ca.SX) -> list[ca.SX]:
    """`∂f/∂q`, `∂f/∂q̇`, `∂(J a)/∂q` (n × n) and `∂f/∂base` (n × 15) by CasADi's `jacobian`
    (forward or reverse mode, CasADi's choice), entry `(i, j)` the derivative of row `i` by
    input `j`; numerical zeros dropped, then CSE over the four together."""
    Ja = ca.mtimes(J, a)
    outs = [
        ca.jacobian(f, sym.q), ca.jacobian(f, sym.qd), ca.jacobian(Ja, sym.q), ca.jacobian(f, sym.base),
    ]
    return ca.cse([ca.sparsify(ca.SX(o)) for o in outs])
