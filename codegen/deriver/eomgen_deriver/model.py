"""Model files (`models/*.toml`): parsing and validation, the same rules as `runtime/src/model.rs`.

The format is documented in docs/model-format.md. Every numeric field stays symbolic
(`Literal` or `Parameter`), so one parsed model serves the parametric and the fixed derivation.
Errors read `FILE: FIELD = VALUE: REASON`, with the same field paths, values and reasons as the
Rust runtime, so that the two refuse a bad file with the same message.

Architecture invariant: shares no code with the Rust runtime; the tests hold the two to the same
messages (the cases of runtime/tests/model_file.rs).
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from decimal import Decimal
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

DEFAULT_NUMERICAL_DAMPING = 0.5
TRIANGLE_SLACK = 1e-9
# Largest |a x b| of two unit axes that counts as parallel (the sine of the angle between them).
PARALLEL_AXES_SLACK = 1e-9
STRATEGIES = ("lagrange", "newton-euler", "auto")


class ModelError(Exception):
    """A bad model file: names the file, the field, the value and the reason."""

    def __init__(self, file: str, field: str, value: str, reason: str):
        self.file, self.field, self.value, self.reason = file, field, value, reason
        super().__init__(f"{file}: {field} = {value}: {reason}")


@dataclass(frozen=True)
class Literal:
    """A number written in the file (folded into the equations)."""

    value: float


@dataclass(frozen=True)
class Parameter:
    """Index into `Model.parameters` (a runtime input in parametric mode)."""

    index: int


Scalar = Literal | Parameter
ZERO = Literal(0.0)


@dataclass
class ParameterSpec:
    name: str
    default: float


@dataclass
class BaseSpec:
    """The base body 0: `ᴳT⁰ = R_{s1}(a1) R_{s2}(a2) R_{s3}(a3)`, (2.11)."""

    sequence: tuple[int, int, int]  # axes, 0 = x, 1 = y, 2 = z
    angles: tuple[str, str, str]
    gravity: Scalar


JOINT_TYPES = ("revolute", "prismatic", "fixed")


@dataclass
class BodySpec:
    name: str
    parent: int | None  # None: child of the base
    massless: bool
    mass: Scalar
    com: tuple[Scalar, Scalar, Scalar]  # centre of mass in the body frame
    inertia: tuple[Scalar, ...]  # xx, yy, zz, xy, xz, yz about the centre of mass, body frame
    coordinate: str | None  # None for a fixed joint
    axis: tuple[float, float, float]  # unit joint axis in the joint (= child) frame; 0 if fixed
    origin: tuple[Scalar, Scalar, Scalar]  # joint point in parent-frame components
    joint_type: str = "revolute"  # one of JOINT_TYPES
    # ᵖR_joint, row-major (joint-frame components -> parent-frame components); None: identity
    rotation: tuple[tuple[float, float, float], ...] | None = None


def rpy_matrix(roll: float, pitch: float, yaw: float) -> tuple[tuple[float, float, float], ...]:
    """URDF's roll-pitch-yaw about fixed axes: `R = Rz(yaw) Ry(pitch) Rx(roll)`, row-major."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    )
    return (
        (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        (-sp, cp * sr, cp * cr),
    )


def quaternion_matrix(w: float, x: float, y: float, z: float) -> tuple[tuple[float, float, float], ...]:
    """The rotation of the unit quaternion `w + x i + y j + z k`, row-major."""
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def _axis_in_parent(self) -> tuple[float, float, float]:
    """The joint axis in parent-frame components (`ᵖR_joint e`)."""
    if self.rotation is None:
        return self.axis
    return tuple(sum(self.rotation[r][c] * self.axis[c] for c in range(3)) for r in range(3))


BodySpec.axis_in_parent = _axis_in_parent


@dataclass
class LoadPointSpec:
    """A point of a body where a scenario may apply an external force and moment (the paper's
    terminal frame, (1.18)): the body and the point in its frame."""

    name: str
    body: int
    position: tuple[Scalar, Scalar, Scalar]  # body-frame components, from the body-frame origin


@dataclass
class Model:
    name: str
    description: str
    strategy: str
    source: str
    sha256: str
    parameters: list[ParameterSpec]
    base: BaseSpec
    bodies: list[BodySpec]
    # drivetrain, kept as parsed tables of scalars (the deriver only validates it)
    motors: list[dict] = field(default_factory=list)
    gears: list[dict] = field(default_factory=list)
    friction: list[dict] = field(default_factory=list)
    springs: list[dict] = field(default_factory=list)
    load_points: list[LoadPointSpec] = field(default_factory=list)
    # `derivatives = true`: the deriver also emits the exact first derivatives (docs/ir.md)
    derivatives: bool = False

    @property
    def coordinates(self) -> list[str]:
        """The generalized coordinates: the joints that move (not fixed), in body order."""
        return [b.coordinate for b in self.bodies if b.coordinate is not None]

    @property
    def coordinate_bodies(self) -> list[int]:
        """The body index of each coordinate."""
        return [k for k, b in enumerate(self.bodies) if b.coordinate is not None]

    def default_values(self) -> list[float]:
        return [p.default for p in self.parameters]

    def mechanism_parameters(self) -> list[int]:
        """Indices of the parameters the mechanism (base and bodies) uses, in file order."""
        used = [False] * len(self.parameters)

        def mark(s: Scalar):
            if isinstance(s, Parameter):
                used[s.index] = True

        mark(self.base.gravity)
        for b in self.bodies:
            if not b.massless:
                mark(b.mass)
                for s in (*b.com, *b.inertia):
                    mark(s)
            for s in b.origin:
                mark(s)
        for p in self.load_points:
            for s in p.position:
                mark(s)
        return [i for i, u in enumerate(used) if u]

    def unused_parameters(self) -> list[str]:
        """Names of the parameters no field (mechanism or drivetrain) uses."""
        used = {self.parameters[i].name for i in self.mechanism_parameters()}
        for table in (*self.motors, *self.gears, *self.friction, *self.springs):
            for v in table.values():
                if isinstance(v, Parameter):
                    used.add(self.parameters[v.index].name)
        return [p.name for p in self.parameters if p.name not in used]

    def value(self, s: Scalar, values: list[float]) -> float:
        return s.value if isinstance(s, Literal) else values[s.index]

    def describe(self, s: Scalar, values: list[float]) -> str:
        if isinstance(s, Literal):
            return rust_float(s.value)
        return f"{rust_float(values[s.index])} (parameter {self.parameters[s.index].name})"

    def err(self, field: str, value: str, reason: str) -> ModelError:
        return ModelError(self.source, field, value, reason)

    def check_mechanism(self, values: list[float]) -> None:
        """Masses > 0, inertias positive definite with the triangle inequality, finite numbers."""
        gravity = self.value(self.base.gravity, values)
        if not math.isfinite(gravity):
            raise self.err("base.gravity", self.describe(self.base.gravity, values), "must be finite")
        for k, b in enumerate(self.bodies):

            def vec3(v, what):
                x = [self.value(s, values) for s in v]
                if not all(math.isfinite(c) for c in x):
                    shown = ", ".join(self.describe(s, values) for s in v)
                    raise self.err(f"bodies[{k}].{what}", f"[{shown}]", "must be finite")

            vec3(b.origin, "joint.origin")
            if b.massless:
                continue
            mass = self.value(b.mass, values)
            if not (mass > 0.0 and math.isfinite(mass)):
                raise self.err(f"bodies[{k}].mass", self.describe(b.mass, values), "mass must be > 0 and finite")
            vec3(b.com, "com")
            xx, yy, zz, xy, xz, yz = (self.value(s, values) for s in b.inertia)
            names = ["xx", "yy", "zz", "xy", "xz", "yz"]
            shown = "{ " + ", ".join(f"{n} = {self.describe(s, values)}" for n, s in zip(names, b.inertia)) + " }"
            inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
            if not np.all(np.isfinite(inertia)):
                raise self.err(f"bodies[{k}].inertia", shown, "must be finite")
            m = sorted(np.linalg.eigvalsh(inertia))
            moments = ", ".join(rust_exp(x) for x in m)
            if b.joint_type == "fixed" and m[0] < 0.0:
                # a welded point mass or thin rod is physical: merged into a moving body
                raise self.err(f"bodies[{k}].inertia", shown, f"not positive semidefinite (principal moments {moments})")
            if b.joint_type != "fixed" and m[0] <= 0.0:
                raise self.err(f"bodies[{k}].inertia", shown, f"not positive definite (principal moments {moments})")
            if m[0] + m[1] < m[2] * (1.0 - TRIANGLE_SLACK):
                raise self.err(
                    f"bodies[{k}].inertia",
                    shown,
                    f"principal moments {moments} violate the triangle inequality I_a + I_b >= I_c",
                )
        for k, p in enumerate(self.load_points):
            x = [self.value(s, values) for s in p.position]
            if not all(math.isfinite(c) for c in x):
                shown = ", ".join(self.describe(s, values) for s in p.position)
                raise self.err(f"load_points[{k}].position", f"[{shown}]", "must be finite")

    def check_drivetrain(self, values: list[float]) -> None:
        """R, L > 0, ω_min > 0, … (the numeric rules of the runtime)."""

        def get(s, field, ok, reason):
            x = self.value(s, values)
            if math.isfinite(x) and ok(x):
                return x
            raise self.err(field, self.describe(s, values), reason)

        positive = lambda x: x > 0.0  # noqa: E731
        non_negative = lambda x: x >= 0.0  # noqa: E731
        for k, m in enumerate(self.motors):
            f = lambda n: f"motors[{k}].{n}"  # noqa: E731
            get(m["resistance"], f("resistance"), positive, "resistance R must be > 0")
            get(m["inductance"], f("inductance"), positive, "inductance L must be > 0")
            get(m["torque_constant"], f("torque_constant"), positive, "must be > 0")
            get(m["back_emf_constant"], f("back_emf_constant"), non_negative, "must be >= 0")
            for key in ("current_limit", "voltage_limit"):
                if m[key] is not None:
                    get(m[key], f(key), positive, "must be > 0")
        for k, g in enumerate(self.gears):
            f = lambda n: f"gears[{k}].{n}"  # noqa: E731
            get(g["ratio"], f("ratio"), lambda x: x != 0.0, "ratio N must not be 0")
            get(g["stiffness"], f("stiffness"), positive, "stiffness k_s must be > 0")
            get(g["damping"], f("damping"), non_negative, "damping c_s must be >= 0")
            get(g["backlash"], f("backlash"), non_negative, "backlash eta must be >= 0")
        for k, fr in enumerate(self.friction):
            f = lambda n: f"friction[{k}].{n}"  # noqa: E731
            get(fr["viscous"], f("viscous"), non_negative, "must be >= 0")
            dynamic = get(fr["dynamic"], f("dynamic"), non_negative, "must be >= 0")
            static_max = get(fr["static_max"], f("static_max"), non_negative, "must be >= 0")
            get(fr["numerical_damping"], f("numerical_damping"), positive, "mu must be > 0")
            if static_max < dynamic:
                raise self.err(
                    f("static_max"), self.describe(fr["static_max"], values), f"must be >= dynamic ({rust_float(dynamic)})"
                )
            if dynamic > 0.0 and static_max == 0.0:
                raise self.err(f("static_max"), "0", "dry friction (dynamic > 0) needs static_max > 0")
            if fr["stick_velocity"] is not None:
                get(fr["stick_velocity"], f("stick_velocity"), positive, "stick velocity omega_min must be > 0")
            elif static_max > 0.0:
                raise self.err(f("stick_velocity"), "(missing)", "required when static_max > 0")
        for k, s in enumerate(self.springs):
            f = lambda n: f"springs[{k}].{n}"  # noqa: E731
            get(s["stiffness"], f("stiffness"), non_negative, "stiffness must be >= 0")
            get(s["rest"], f("rest"), lambda x: True, "must be finite")


# ---------------------------------------------------------------------------------------------
# Formatting of values as the Rust runtime prints them.


def rust_float(x: float) -> str:
    """`format!("{x}")` of an f64: shortest round-trip digits, never an exponent."""
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    text = format(Decimal(repr(x)), "f")
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return text


def rust_exp(x: float) -> str:
    """`format!("{x:.6e}")` of an f64, e.g. `1.200000e-2`."""
    m, _, e = f"{x:.6e}".partition("e")
    return f"{m}e{int(e)}"


def _debug_str(s: str) -> str:
    """Rust's `{:?}` of a string."""
    out = []
    for c in s:
        if c in '"\\':
            out.append("\\" + c)
        elif c == "\n":
            out.append("\\n")
        elif c == "\r":
            out.append("\\r")
        elif c == "\t":
            out.append("\\t")
        elif ord(c) < 0x20 or ord(c) == 0x7F:
            out.append(f"\\u{{{ord(c):x}}}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def _toml_value(v) -> str:
    """A TOML value written back as TOML (the Rust `toml::Value` display)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "-nan" if math.copysign(1.0, v) < 0 else "nan"
        if v == 0.0:
            return "-0.0" if math.copysign(1.0, v) < 0 else "0.0"
        text = rust_float(v)
        return text + ".0" if math.isfinite(v) and v % 1.0 == 0.0 else text
    if isinstance(v, str):
        return _debug_str(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        if not v:
            return "{}"
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    return str(v)


def show(v) -> str:
    """The value as the Rust messages show it: strings quoted, the rest as TOML."""
    return _debug_str(v) if isinstance(v, str) else _toml_value(v)


def _is_identifier(s: str) -> bool:
    """`[A-Za-z_][A-Za-z0-9_]*`."""
    return bool(s) and (s[0].isascii() and (s[0].isalpha() or s[0] == "_")) and all(
        c.isascii() and (c.isalnum() or c == "_") for c in s
    )


def _is_float(v) -> bool:
    return isinstance(v, float)


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


# ---------------------------------------------------------------------------------------------
# Parsing: TOML values to specs, every unknown key and wrong type an error with its path.


class _Fields:
    """The keys of one TOML table, taken one by one; leftovers are unknown fields."""

    def __init__(self, path: str, table: dict):
        self.path, self.table = path, dict(table)

    def key(self, k: str) -> str:
        return f"{self.path}.{k}" if self.path else k


class _Parser:
    def __init__(self, file: str):
        self.file = file

    def err(self, field: str, value: str, reason: str) -> ModelError:
        return ModelError(self.file, field, value, reason)

    def fields(self, path: str, v) -> _Fields:
        if isinstance(v, dict):
            return _Fields(path, v)
        raise self.err(path, show(v), "expected a table")

    def known(self, f: _Fields, allowed: list[str]) -> None:
        """Refuses any key not in `allowed` before the fields are read (a typo is reported as an
        unknown field, not as a missing one)."""
        for k, v in f.table.items():
            if k not in allowed:
                raise self.err(
                    f.key(k), show(v), f"unknown field (expected one of: {', '.join(allowed)}; see docs/model-format.md)"
                )

    def finish(self, f: _Fields) -> None:
        for k, v in f.table.items():
            raise self.err(f.key(k), show(v), "unknown field (see docs/model-format.md)")

    def required(self, f: _Fields, key: str):
        if key not in f.table:
            raise self.err(f.key(key), "(missing)", "required field")
        return f.table.pop(key)

    def string(self, f: _Fields, key: str) -> str | None:
        if key not in f.table:
            return None
        v = f.table.pop(key)
        if isinstance(v, str):
            return v
        raise self.err(f.key(key), show(v), "expected a string")

    def required_string(self, f: _Fields, key: str) -> str:
        s = self.string(f, key)
        if s is None:
            raise self.err(f.key(key), "(missing)", "required field")
        return s

    def scalar_value(self, path: str, v, params: list[ParameterSpec]) -> Scalar:
        if _is_float(v):
            if math.isfinite(v):
                return Literal(v)
            raise self.err(path, rust_float(v), "must be finite")
        if _is_int(v):
            return Literal(float(v))
        if isinstance(v, str):
            for i, p in enumerate(params):
                if p.name == v:
                    return Parameter(i)
            raise self.err(path, _debug_str(v), "no parameter of that name in [parameters]")
        raise self.err(path, show(v), "expected a number or a parameter name")

    def scalar(self, f: _Fields, key: str, params) -> Scalar | None:
        if key not in f.table:
            return None
        return self.scalar_value(f.key(key), f.table.pop(key), params)

    def required_scalar(self, f: _Fields, key: str, params) -> Scalar:
        path = f.key(key)
        return self.scalar_value(path, self.required(f, key), params)

    def vec3(self, f: _Fields, key: str, params):
        path = f.key(key)
        if key not in f.table:
            return None
        v = f.table.pop(key)
        if isinstance(v, list) and len(v) == 3:
            return tuple(self.scalar_value(f"{path}[{i}]", x, params) for i, x in enumerate(v))
        raise self.err(path, show(v), "expected an array of 3 numbers or parameter names")

    def coordinate(self, f: _Fields, key: str, coordinates: list[str]) -> int:
        path = f.key(key)
        name = self.required_string(f, key)
        if name in coordinates:
            return coordinates.index(name)
        raise self.err(
            path, _debug_str(name), f"no joint coordinate of that name (coordinates: {', '.join(coordinates)})"
        )

    def array_of_tables(self, top: _Fields, key: str) -> list[tuple[str, _Fields]]:
        if key not in top.table:
            return []
        v = top.table.pop(key)
        if not isinstance(v, list):
            raise self.err(key, show(v), "expected an array of tables ([[...]])")
        return [(f"{key}[{i}]", self.fields(f"{key}[{i}]", x)) for i, x in enumerate(v)]

    def axis(self, path: str, v) -> tuple[float, float, float]:
        raw = None
        if isinstance(v, str):
            sign, letter = (-1.0, v[1:]) if v.startswith("-") else (1.0, v)
            if letter in ("x", "y", "z"):
                raw = [0.0, 0.0, 0.0]
                raw["xyz".index(letter)] = sign
        elif isinstance(v, list) and len(v) == 3 and all(_is_float(x) or _is_int(x) for x in v):
            raw = [float(x) for x in v]
        if raw is None:
            raise self.err(path, show(v), 'expected "x", "y", "z" (optionally with -) or 3 literal numbers')
        norm = math.sqrt(raw[0] * raw[0] + raw[1] * raw[1] + raw[2] * raw[2])
        if not math.isfinite(norm):
            raise self.err(path, show(v), "must be finite")
        if norm < 1e-12:
            raise self.err(path, show(v), "axis must not be zero")
        return tuple(c / norm for c in raw)

    def rotation(self, path: str, v) -> tuple[tuple[float, float, float], ...]:
        """`{ rpy = [r, p, y] }` (URDF: `R = Rz(y) Ry(p) Rx(r)`) or `{ quaternion = [w, x, y, z] }`
        (normalized): the rotation matrix ᵖR_joint, row-major."""
        expected = "expected { rpy = [r, p, y] } or { quaternion = [w, x, y, z] } (literal numbers)"
        if not isinstance(v, dict) or len(v) != 1 or next(iter(v)) not in ("rpy", "quaternion"):
            if isinstance(v, dict) and "rpy" in v and "quaternion" in v:
                raise self.err(path, show(v), "give rpy or quaternion, not both")
            if isinstance(v, dict):
                for k in v:
                    if k not in ("rpy", "quaternion"):
                        raise self.err(
                            f"{path}.{k}", show(v[k]), "unknown field (expected one of: rpy, quaternion; see docs/model-format.md)"
                        )
            raise self.err(path, show(v), expected)
        key, x = next(iter(v.items()))
        n = 3 if key == "rpy" else 4
        if not (isinstance(x, list) and len(x) == n and all(_is_float(c) or _is_int(c) for c in x)):
            what = "3 literal numbers [roll, pitch, yaw] (radians)" if n == 3 else "4 literal numbers [w, x, y, z]"
            raise self.err(f"{path}.{key}", show(x), f"expected {what}")
        c = [float(e) for e in x]
        if not all(math.isfinite(e) for e in c):
            raise self.err(f"{path}.{key}", show(x), "must be finite")
        if key == "rpy":
            return rpy_matrix(*c)
        norm = math.sqrt(sum(e * e for e in c))
        if norm < 1e-12:
            raise self.err(f"{path}.{key}", show(x), "quaternion must not be zero")
        return quaternion_matrix(*(e / norm for e in c))

    def one_housing(self, field: str, bodies: list[BodySpec], rotor: int, load: int) -> None:
        """The housing rule of a gear (docs/model-format.md, "Housings"): rotor and load joints turn
        children of one body about parallel (or opposite) axes in its frame."""

        def parent_name(b: BodySpec) -> str:
            return "base" if b.parent is None else bodies[b.parent].name

        r, l = bodies[rotor], bodies[load]
        if r.parent != l.parent:
            raise self.err(
                field,
                _debug_str(l.coordinate),
                f"the load turns body {l.name}, a child of {parent_name(l)}, but the rotor turns body {r.name}, "
                f"a child of {parent_name(r)}: a gear's rotor and load must be children of the same body (its housing)",
            )
        a, b = r.axis_in_parent(), l.axis_in_parent()
        cross = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
        if math.sqrt(sum(c * c for c in cross)) > PARALLEL_AXES_SLACK:
            shown = lambda v: "[" + ", ".join(rust_float(c) for c in v) + "]"  # noqa: E731
            raise self.err(
                field,
                _debug_str(l.coordinate),
                f"the load axis {shown(b)} is not parallel to the rotor axis {shown(a)} in the frame of the "
                f"housing {parent_name(r)}: a gear's rotor and load axes must be parallel (or opposite)",
            )

    def model(self, table: dict) -> Model:
        top = _Fields("", table)
        self.known(
            top, ["name", "description", "strategy", "derivatives", "parameters", "base", "bodies", "motors", "gears",
             "friction", "springs", "load_points"]
        )
        name = self.required_string(top, "name")
        valid = bool(name) and name[0].isascii() and name[0].islower() and all(
            (c.isascii() and (c.islower() or c.isdigit())) or c == "_" for c in name
        )
        if not valid:
            raise self.err("name", _debug_str(name), "must match [a-z][a-z0-9_]* (it names a Rust module)")
        description = self.string(top, "description") or ""
        strategy = self.string(top, "strategy")
        strategy = "auto" if strategy is None else strategy
        if strategy not in STRATEGIES:
            raise self.err("strategy", _debug_str(strategy), 'must be "lagrange", "newton-euler" or "auto"')
        derivatives = False
        if "derivatives" in top.table:
            derivatives = top.table.pop("derivatives")
            if not isinstance(derivatives, bool):
                raise self.err("derivatives", show(derivatives), "expected true or false")

        # [parameters]
        parameters: list[ParameterSpec] = []
        if "parameters" in top.table:
            t = top.table.pop("parameters")
            if not isinstance(t, dict):
                raise self.err("parameters", show(t), "expected a table of name = number")
            for k, v in t.items():
                fld = f"parameters.{k}"
                valid = (
                    bool(k)
                    and (k[0].isascii() and (k[0].isalpha() or k[0] == "_"))
                    and all(c.isascii() and (c.isalnum() or c == "_") for c in k)
                )
                if not valid:
                    raise self.err(fld, show(v), "parameter names must match [A-Za-z_][A-Za-z0-9_]*")
                if _is_float(v) and math.isfinite(v):
                    default = v
                elif _is_int(v):
                    default = float(v)
                else:
                    raise self.err(fld, show(v), "expected a finite number")
                parameters.append(ParameterSpec(k, default))

        # [base]
        bf = self.fields("base", self.required(top, "base"))
        self.known(bf, ["sequence", "angles", "gravity"])
        sequence = (0, 2, 1)
        if "sequence" in bf.table:
            v = bf.table.pop("sequence")
            parsed = None
            if isinstance(v, list) and len(v) == 3 and all(x in ("x", "y", "z") for x in v):
                parsed = tuple("xyz".index(x) for x in v)
            if parsed is None:
                raise self.err("base.sequence", show(v), 'expected 3 axis names out of "x", "y", "z"')
            if parsed[0] == parsed[1] or parsed[1] == parsed[2]:
                raise self.err("base.sequence", show(v), "adjacent axes must differ")
            sequence = parsed
        angles = ("delta", "psi", "gamma")
        if "angles" in bf.table:
            v = bf.table.pop("angles")
            if not (isinstance(v, list) and len(v) == 3 and all(isinstance(x, str) for x in v)):
                raise self.err("base.angles", show(v), "expected 3 names")
            angles = tuple(v)
        gravity = self.scalar(bf, "gravity", parameters)
        gravity = Literal(9.81) if gravity is None else gravity
        self.finish(bf)
        base = BaseSpec(sequence, angles, gravity)

        # [[bodies]]
        bodies: list[BodySpec] = []
        raw_bodies = self.array_of_tables(top, "bodies")
        if not raw_bodies:
            raise self.err("bodies", "(missing)", "at least one [[bodies]] entry is required")
        for path, f in raw_bodies:
            self.known(f, ["name", "parent", "massless", "mass", "com", "inertia", "joint"])
            bname = self.required_string(f, "name")
            if bname == "base" or any(b.name == bname for b in bodies):
                raise self.err(f"{path}.name", _debug_str(bname), 'body names must be unique and not "base"')
            parent_name = self.required_string(f, "parent")
            parent = None
            if parent_name != "base":
                matches = [i for i, b in enumerate(bodies) if b.name == parent_name]
                if not matches:
                    raise self.err(
                        f"{path}.parent", _debug_str(parent_name), "no body of that name is listed before this one"
                    )
                parent = matches[0]
            massless = False
            if "massless" in f.table:
                v = f.table.pop("massless")
                if not isinstance(v, bool):
                    raise self.err(f"{path}.massless", show(v), "expected true or false")
                massless = v
            if massless:
                for key in ("mass", "com", "inertia"):
                    if key in f.table:
                        raise self.err(
                            f"{path}.{key}", show(f.table[key]), "a massless body has no mass, com or inertia"
                        )
                mass, com, inertia = ZERO, (ZERO,) * 3, (ZERO,) * 6
            else:
                mass = self.required_scalar(f, "mass", parameters)
                com = self.vec3(f, "com", parameters) or (ZERO,) * 3
                inf = self.fields(f"{path}.inertia", self.required(f, "inertia"))
                keys = ["xx", "yy", "zz", "xy", "xz", "yz"]
                self.known(inf, keys)
                inertia = tuple(self.scalar(inf, k, parameters) or ZERO for k in keys)
                self.finish(inf)
            jf = self.fields(f"{path}.joint", self.required(f, "joint"))
            self.known(jf, ["type", "coordinate", "axis", "origin", "rotation"])
            joint_type = self.string(jf, "type") or "revolute"
            if joint_type not in JOINT_TYPES:
                raise self.err(
                    f"{path}.joint.type",
                    _debug_str(joint_type),
                    'unknown joint type (expected "revolute", "prismatic" or "fixed")',
                )
            if joint_type == "fixed":
                for key in ("coordinate", "axis"):
                    if key in jf.table:
                        raise self.err(
                            f"{path}.joint.{key}", show(jf.table[key]), f"a fixed joint has no {key}"
                        )
                coordinate, axis = None, (0.0, 0.0, 0.0)
            else:
                coordinate = self.required_string(jf, "coordinate")
                if any(b.coordinate == coordinate for b in bodies) or any(
                    p.name == coordinate for p in parameters
                ):
                    raise self.err(
                        f"{path}.joint.coordinate",
                        _debug_str(coordinate),
                        "coordinate names must be unique and differ from parameter names",
                    )
                axis = self.axis(f"{path}.joint.axis", self.required(jf, "axis"))
            origin = self.vec3(jf, "origin", parameters) or (ZERO,) * 3
            rotation = None
            if "rotation" in jf.table:
                rotation = self.rotation(f"{path}.joint.rotation", jf.table.pop("rotation"))
            self.finish(jf)
            self.finish(f)
            bodies.append(
                BodySpec(
                    bname, parent, massless, mass, com, inertia, coordinate, axis, origin, joint_type, rotation
                )
            )
        massless_reason = "a massless body must carry at least one child (else its coordinate has no inertia)"
        for k, b in enumerate(bodies):
            if b.massless and b.joint_type != "fixed" and not any(c.parent == k for c in bodies):
                raise self.err(f"bodies[{k}].massless", "true", massless_reason)
        carries_mass = [not b.massless for b in bodies]
        for k in reversed(range(len(bodies))):
            if carries_mass[k] and bodies[k].parent is not None:
                carries_mass[bodies[k].parent] = True
        for k, b in enumerate(bodies):
            if b.massless and b.joint_type != "fixed" and not carries_mass[k]:
                raise self.err(f"bodies[{k}].massless", "true", massless_reason)
        coordinates = [b.coordinate for b in bodies if b.coordinate is not None]
        coordinate_bodies = [k for k, b in enumerate(bodies) if b.coordinate is not None]

        # drivetrain (validated here, used by the runtime only)
        motors = []
        for path, f in self.array_of_tables(top, "motors"):
            self.known(
                f,
                ["name", "joint", "resistance", "inductance", "torque_constant", "back_emf_constant",
                 "current_limit", "voltage_limit"],
            )
            mname = self.required_string(f, "name")
            if any(m["name"] == mname for m in motors):
                raise self.err(f"{path}.name", _debug_str(mname), "motor names must be unique")
            m = {"name": mname, "joint": self.coordinate(f, "joint", coordinates)}
            for key in ("resistance", "inductance", "torque_constant", "back_emf_constant"):
                m[key] = self.required_scalar(f, key, parameters)
            for key in ("current_limit", "voltage_limit"):
                m[key] = self.scalar(f, key, parameters)
            if any(o["joint"] == m["joint"] for o in motors):
                raise self.err(
                    f"{path}.joint", _debug_str(coordinates[m["joint"]]), "another motor already drives this joint"
                )
            self.finish(f)
            motors.append(m)
        gears = []
        for path, f in self.array_of_tables(top, "gears"):
            self.known(f, ["name", "rotor", "load", "ratio", "stiffness", "damping", "backlash"])
            gname = self.required_string(f, "name")
            if any(g["name"] == gname for g in gears):
                raise self.err(f"{path}.name", _debug_str(gname), "gear names must be unique")
            rotor = self.coordinate(f, "rotor", coordinates)
            load = self.coordinate(f, "load", coordinates)
            if rotor == load:
                raise self.err(f"{path}.load", _debug_str(coordinates[load]), "load must differ from rotor")
            for key, j in (("rotor", rotor), ("load", load)):
                if bodies[coordinate_bodies[j]].joint_type != "revolute":
                    raise self.err(
                        f"{path}.{key}",
                        _debug_str(coordinates[j]),
                        "a gear couples revolute joints; this joint is prismatic",
                    )
            self.one_housing(f"{path}.load", bodies, coordinate_bodies[rotor], coordinate_bodies[load])
            g = {"name": gname, "rotor": rotor, "load": load}
            g["ratio"] = self.required_scalar(f, "ratio", parameters)
            g["stiffness"] = self.required_scalar(f, "stiffness", parameters)
            g["damping"] = self.scalar(f, "damping", parameters) or ZERO
            g["backlash"] = self.scalar(f, "backlash", parameters) or ZERO
            self.finish(f)
            gears.append(g)
        friction = []
        for path, f in self.array_of_tables(top, "friction"):
            self.known(f, ["joint", "viscous", "dynamic", "static_max", "stick_velocity", "numerical_damping"])
            joint = self.coordinate(f, "joint", coordinates)
            if any(o["joint"] == joint for o in friction):
                raise self.err(
                    f"{path}.joint", _debug_str(coordinates[joint]), "at most one [[friction]] entry per joint"
                )
            fr = {"joint": joint}
            for key in ("viscous", "dynamic", "static_max"):
                fr[key] = self.scalar(f, key, parameters) or ZERO
            fr["stick_velocity"] = self.scalar(f, "stick_velocity", parameters)
            fr["numerical_damping"] = self.scalar(f, "numerical_damping", parameters) or Literal(
                DEFAULT_NUMERICAL_DAMPING
            )
            self.finish(f)
            friction.append(fr)
        springs = []
        for path, f in self.array_of_tables(top, "springs"):
            self.known(f, ["joint", "stiffness", "rest"])
            joint = self.coordinate(f, "joint", coordinates)
            if any(o["joint"] == joint for o in springs):
                raise self.err(
                    f"{path}.joint", _debug_str(coordinates[joint]), "at most one [[springs]] entry per joint"
                )
            s = {"joint": joint, "stiffness": self.required_scalar(f, "stiffness", parameters)}
            s["rest"] = self.scalar(f, "rest", parameters) or ZERO
            self.finish(f)
            springs.append(s)
        load_points = []
        for path, f in self.array_of_tables(top, "load_points"):
            self.known(f, ["name", "body", "position"])
            pname = self.required_string(f, "name")
            if not _is_identifier(pname):
                raise self.err(f"{path}.name", _debug_str(pname), "load point names must match [A-Za-z_][A-Za-z0-9_]*")
            if any(o.name == pname for o in load_points):
                raise self.err(f"{path}.name", _debug_str(pname), "load point names must be unique")
            bname = self.required_string(f, "body")
            matches = [i for i, b in enumerate(bodies) if b.name == bname]
            if not matches:
                raise self.err(f"{path}.body", _debug_str(bname), "no body of that name")
            welded = matches[0]
            while welded is not None and bodies[welded].joint_type == "fixed":
                welded = bodies[welded].parent
            if welded is None:
                raise self.err(
                    f"{path}.body",
                    _debug_str(bname),
                    "the body is welded to the base (fixed joints only): a load on it does no work",
                )
            position = self.vec3(f, "position", parameters) or (ZERO,) * 3
            self.finish(f)
            load_points.append(LoadPointSpec(pname, matches[0], position))
        self.finish(top)
        return Model(
            name, description, strategy, self.file, "", parameters, base, bodies, motors, gears, friction, springs,
            load_points, derivatives,
        )


def load_model_text(text: str, path: str) -> Model:
    """Parses and validates model text; `path` is used in messages and recorded as the source."""
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ModelError(path, "(syntax)", "-", str(e).strip().replace("\n", " ")) from None
    model = _Parser(path).model(table)
    model.sha256 = hashlib.sha256(text.encode("utf-8")).hexdigest()
    values = model.default_values()
    model.check_mechanism(values)
    model.check_drivetrain(values)
    return model


def load_model(path: str | Path, shown_as: str | None = None) -> Model:
    """Reads, parses and validates a model file (parameters at their defaults).

    `shown_as` is the name used in messages (default: the path as given)."""
    shown = str(path) if shown_as is None else shown_as
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise ModelError(shown, "(file)", "-", f"cannot read: {e.strerror or e}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ModelError(shown, "(file)", "-", "not UTF-8 text") from None
    model = load_model_text(text, shown)
    model.sha256 = hashlib.sha256(data).hexdigest()
    return model
