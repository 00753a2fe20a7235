"""The generator's inputs: command-line choices and an optional spec file, validated.

A spec file (TOML) may hold, all optional:

    description = "..."
    gravity = 9.81                      # m/s²
    [member]                            # overrides the built-in member for every member
    length = 0.5                        # m, whole member
    density = 2700.0                    # kg/m³
    youngs_modulus = 70e9               # E, Pa
    shear_modulus = 26e9                # G, Pa
    section = { shape = "rectangle", b = 0.002, h = 0.025 }   # or { shape = "tube", d_out = …, d_in = … }
    viscous = 0.0                       # γ_v of (4.6b), N m s/rad, active joint
    coulomb = 0.0                       # γ_c of (4.6b), N m, active joint
    static_max = …                      # N m, default = coulomb
    stick_velocity = …                  # rad/s, default 1e-3 when coulomb > 0
    [[members]]                         # per-member overrides of [member]; exactly --members entries
    length = 0.4
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

from .section import Rectangle, Section, Tube

ANALYSIS_TYPES = {"T1": ("z",), "T2": ("y", "z"), "T3": ("x", "y", "z")}
"""Passive axes per analysis type, paper segment axes, in the order of (4.3b)-(4.3d)."""

NAME_PATTERN = re.compile(r"[a-z][a-z0-9_]*\Z")
DEFAULT_STICK_VELOCITY = 1e-3


class SpecError(Exception):
    """A bad input: `FILE: field = VALUE: REASON`, like docs/model-format.md."""

    def __init__(self, file: str, field: str, value: object, reason: str):
        super().__init__(f"{file}: {field} = {value}: {reason}")


@dataclass(frozen=True)
class Member:
    """Geometry, material and active-joint friction of one member."""

    length: float
    section: Section
    density: float
    youngs_modulus: float
    shear_modulus: float
    viscous: float = 0.0
    coulomb: float = 0.0
    static_max: float | None = None
    stick_velocity: float | None = None


# The built-in member (the section-5 example of docs/flexible-manipulators.md): an aluminium
# flat bar 25 mm x 2 mm (a stock size), 0.5 m long, 2 mm thick in the plane of motion (side b,
# paper y) and 25 mm wide along the active axis (side h, paper z).
# E, G: typical values for 6061 aluminium (ASM Aerospace Specification Metals data sheet:
# E = 68.9 GPa, G = 26 GPa, ρ = 2700 kg/m³), rounded.
DEFAULT_MEMBER = Member(
    length=0.5,
    section=Rectangle(b=0.002, h=0.025),
    density=2700.0,
    youngs_modulus=69e9,
    shear_modulus=26e9,
)
DEFAULT_GRAVITY = 9.81


@dataclass(frozen=True)
class Design:
    """Everything the writer needs: validated."""

    name: str
    description: str
    members: tuple[Member, ...]
    segments: int
    analysis: str
    gravity: float

    @property
    def passive_axes(self) -> tuple[str, ...]:
        return ANALYSIS_TYPES[self.analysis]


MEMBER_KEYS = {"length", "density", "youngs_modulus", "shear_modulus", "section", "viscous", "coulomb",
               "static_max", "stick_velocity"}


def _number(file: str, field: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SpecError(file, field, repr(value), "expected a number")
    if not math.isfinite(value):
        raise SpecError(file, field, value, "must be finite")
    return float(value)


def _section(file: str, field: str, value: object) -> Section:
    if not isinstance(value, dict):
        raise SpecError(file, field, repr(value), "expected a table { shape = ..., ... }")
    shape = value.get("shape")
    keys = {"rectangle": ("b", "h"), "tube": ("d_out", "d_in")}
    if shape not in keys:
        raise SpecError(file, f"{field}.shape", repr(shape), 'expected "rectangle" or "tube"')
    for k in value:
        if k != "shape" and k not in keys[shape]:
            raise SpecError(file, f"{field}.{k}", repr(value[k]), f"unknown field for a {shape}")
    nums = {}
    for k in keys[shape]:
        if k not in value:
            if shape == "tube" and k == "d_in":
                nums[k] = 0.0
                continue
            raise SpecError(file, f"{field}.{k}", "(missing)", f"a {shape} needs {' and '.join(keys[shape])}")
        nums[k] = _number(file, f"{field}.{k}", value[k])
    if shape == "rectangle":
        for k in ("b", "h"):
            if nums[k] <= 0:
                raise SpecError(file, f"{field}.{k}", nums[k], "side must be > 0")
        return Rectangle(**nums)
    if nums["d_out"] <= 0:
        raise SpecError(file, f"{field}.d_out", nums["d_out"], "outer diameter must be > 0")
    if nums["d_in"] < 0:
        raise SpecError(file, f"{field}.d_in", nums["d_in"], "inner diameter must be >= 0")
    if nums["d_in"] >= nums["d_out"]:
        raise SpecError(file, f"{field}.d_in", nums["d_in"], f"inner diameter must be < d_out = {nums['d_out']}")
    return Tube(**nums)


def _override(file: str, field: str, base: Member, table: object) -> Member:
    if not isinstance(table, dict):
        raise SpecError(file, field, repr(table), "expected a table")
    changes: dict[str, object] = {}
    for key, value in table.items():
        if key not in MEMBER_KEYS:
            raise SpecError(file, f"{field}.{key}", repr(value), f"unknown field (known: {', '.join(sorted(MEMBER_KEYS))})")
        if key == "section":
            changes[key] = _section(file, f"{field}.section", value)
        else:
            changes[key] = _number(file, f"{field}.{key}", value)
    return replace(base, **changes)


def check_member(file: str, field: str, m: Member) -> Member:
    """Physical checks of one member; fills the friction defaults."""
    for key, reason in (("length", "length must be > 0"), ("density", "density must be > 0"),
                        ("youngs_modulus", "Young's modulus E must be > 0"),
                        ("shear_modulus", "shear modulus G must be > 0")):
        if getattr(m, key) <= 0:
            raise SpecError(file, f"{field}.{key}", getattr(m, key), reason)
    for key in ("viscous", "coulomb"):
        if getattr(m, key) < 0:
            raise SpecError(file, f"{field}.{key}", getattr(m, key), "friction coefficient must be >= 0")
    static_max = m.coulomb if m.static_max is None else m.static_max
    if static_max < m.coulomb:
        raise SpecError(file, f"{field}.static_max", static_max, f"must be >= coulomb = {m.coulomb}")
    stick = m.stick_velocity
    if stick is None:
        stick = DEFAULT_STICK_VELOCITY if static_max > 0 else None
    elif stick <= 0:
        raise SpecError(file, f"{field}.stick_velocity", stick, "must be > 0")
    return replace(m, static_max=static_max, stick_velocity=stick)


def build_design(*, name: str, members: int, segments: int, analysis: str, spec_path: str | Path | None,
                 name_field: str = "--name") -> Design:
    """Validates the command-line choices and the spec file; raises SpecError.

    `name_field` says where the name came from (for the message)."""
    cli = "command line"
    if not NAME_PATTERN.match(name):
        raise SpecError(cli, name_field, repr(name), "model name must match [a-z][a-z0-9_]*")
    if members < 1:
        raise SpecError(cli, "--members", members, "need at least one member")
    if segments < 1:
        raise SpecError(cli, "--segments", segments, "need at least one segment per member")
    kind = analysis.upper()
    if kind not in ANALYSIS_TYPES:
        raise SpecError(cli, "--type", repr(analysis), "known analysis types: T1, T2, T3")

    description = ""
    gravity = DEFAULT_GRAVITY
    base = DEFAULT_MEMBER
    per_member: list[object] = []
    file = cli
    if spec_path is not None:
        file = str(spec_path)
        try:
            with open(spec_path, "rb") as fh:
                data = tomllib.load(fh)
        except OSError as e:
            raise SpecError(file, "(file)", "-", f"cannot read: {e.strerror}") from None
        except tomllib.TOMLDecodeError as e:
            raise SpecError(file, "(syntax)", "-", str(e)) from None
        for key, value in data.items():
            if key == "description":
                if not isinstance(value, str):
                    raise SpecError(file, key, repr(value), "expected a string")
                description = value
            elif key == "gravity":
                gravity = _number(file, key, value)
                if gravity < 0:
                    raise SpecError(file, key, gravity, "gravity must be >= 0")
            elif key == "member":
                base = _override(file, "member", base, value)
            elif key == "members":
                if not isinstance(value, list):
                    raise SpecError(file, key, repr(value), "expected an array of tables [[members]]")
                per_member = value
            else:
                raise SpecError(file, key, repr(value), "unknown field (known: description, gravity, member, members)")
        if per_member and len(per_member) != members:
            raise SpecError(file, "members", f"{len(per_member)} entries", f"--members is {members}")
    if not per_member:
        per_member = [{}] * members
    built = []
    for i, table in enumerate(per_member):
        field = f"members[{i}]" if table else "member"
        m = _override(file, f"members[{i}]", base, table)
        built.append(check_member(file, field, m))
    if not description:
        description = f"Flexible manipulator: {members} member(s), {segments} segment(s) per member, analysis {kind}"
    return Design(name=name, description=description, members=tuple(built), segments=segments,
                  analysis=kind, gravity=gravity)
