"""Writes a model file (docs/model-format.md) for a flexible manipulator design.

Tree conventions (docs/flexible-manipulators.md): every body frame is parallel to the base frame
at q = 0 (the format has no fixed rotations); members hang along −z of their frames, so q = 0 is
the straight, hanging configuration. The paper's segment axes map to model axes as

    paper x (along the member, distal)  -> model "-z"   (torsion,              θ_{i,j,1})
    paper y (across, in the plane)      -> model "-x"   (out-of-plane bending, θ_{i,j,2})
    paper z (the active-joint axis)     -> model "y"    (in-plane bending,     θ_{i,j,3})

(right-handed: (−z) × (−x) = y), so the pendulum swings in the base's x-z plane, a vertical plane.
"""

from __future__ import annotations

from .segment import segment_inertia
from .spec import Design
from .stiffness import passive_stiffness

MODEL_AXIS = {"x": "-z", "y": "-x", "z": "y"}
"""Model-file axis of each paper segment axis."""


def num(x: float) -> str:
    """A TOML float with 12 significant digits (always a float, never an integer literal)."""
    s = f"{x:.12g}"
    if not any(c in s for c in ".en"):
        s += ".0"
    return s


def coordinate_names(design: Design) -> list[str]:
    """Generalized coordinates in model order (4.3a): a_i, then p{i}_{j}{k} for j = 1…nseg−1."""
    names = []
    for i in range(1, len(design.members) + 1):
        names.append(f"a{i}")
        for j in range(1, design.segments):
            names.extend(f"p{i}_{j}{k}" for k in design.passive_axes)
    return names


def member_numbers(design: Design, i: int) -> dict[str, float]:
    """Derived per-segment numbers of member i (1-based) keyed by parameter name."""
    m = design.members[i - 1]
    l_seg = m.length / design.segments
    inertia = segment_inertia(m.section, m.density, l_seg)
    k = passive_stiffness(m.section, m.youngs_modulus, m.shear_modulus, l_seg)
    out = {
        f"m{i}": inertia.mass,
        f"I{i}_xx": inertia.about_y,   # model x = paper −y
        f"I{i}_yy": inertia.about_z,   # model y = paper z
        f"I{i}_zz": inertia.about_x,   # model z = paper −x (member axis)
        f"c{i}_z": -l_seg / 2.0,
        f"l{i}_z": -l_seg,
        f"k{i}_x": k.torsion_x,
        f"k{i}_y": k.bending_y,
        f"k{i}_z": k.bending_z,
    }
    return out


def _used_parameters(design: Design, i: int) -> list[str]:
    # l{i}_z: the next joint, and the member's end frame (its load point)
    used = [f"m{i}", f"I{i}_xx", f"I{i}_yy", f"I{i}_zz", f"c{i}_z", f"l{i}_z"]
    if design.segments > 1:
        used.extend(f"k{i}_{a}" for a in design.passive_axes)
    return used


def short(x: float) -> str:
    """A number for comments, 6 significant digits."""
    return f"{x:.6g}"


def _section_text(section) -> str:
    if hasattr(section, "b"):
        return f"rectangle b = {short(section.b)} m (paper y, in the plane of motion) x h = {short(section.h)} m (paper z)"
    return f"tube d_out = {short(section.d_out)} m, d_in = {short(section.d_in)} m"


def write_model(design: Design, command: str) -> str:
    """The model file text of `design`; `command` is recorded in the header."""
    lines: list[str] = []
    add = lines.append
    n = len(design.members)
    add(f"# Written by `{command}`.")
    add("# Regenerate rather than edit: conventions in docs/flexible-manipulators.md; format in docs/model-format.md.")
    add("#")
    add(f"# Flexible manipulator (flexible-manipulator paper, section 4): {n} member(s) of {design.segments} rigid")
    add(f"# segment(s); analysis {design.analysis}: passive joints about the paper's segment axes "
        f"{', '.join(design.passive_axes)} (4.3), stiffness (4.5e).")
    add("# q = 0: every member straight, hanging along -z of the base; the active joints turn about y, so")
    add("# the structure swings in the base's x-z plane (vertical; gravity -z).")
    for i, m in enumerate(design.members, start=1):
        add(f"# member {i}: length {short(m.length)} m; {_section_text(m.section)};")
        add(f"#   density {short(m.density)} kg/m3, E = {short(m.youngs_modulus)} Pa, G = {short(m.shear_modulus)} Pa;"
            f" segment length {short(m.length / design.segments)} m;")
        add(f"#   active-joint friction: viscous {short(m.viscous)} N m s/rad, Coulomb {short(m.coulomb)} N m.")
    add("")
    add(f'name = "{design.name}"')
    add(f'description = "{design.description}"')
    add("# a chain of many joints: let the deriver keep the cheaper route (Newton-Euler on long chains)")
    add('strategy = "auto"')
    add("")
    add("[parameters]")
    add("# per member i, all its segments alike: m{i} segment mass, kg; I{i}_* inertia about the segment's")
    add("# centre of mass, segment frame, kg m2; c{i}_z centre of mass and l{i}_z next joint, m, along z")
    add("# (negative: the member hangs down); k{i}_x/y/z passive stiffness about the paper's x/y/z, N m/rad.")
    add(f"g = {num(design.gravity)}")
    for i in range(1, n + 1):
        values = member_numbers(design, i)
        for key in _used_parameters(design, i):
            add(f"{key} = {num(values[key])}")
    add("")
    add("[base]")
    add('sequence = ["x", "z", "y"]')
    add('angles = ["delta", "psi", "gamma"]')
    add('gravity = "g"')

    def body(name: str, parent: str, coordinate: str, axis: str, origin: str, member: int | None) -> None:
        add("")
        add("[[bodies]]")
        add(f'name = "{name}"')
        add(f'parent = "{parent}"')
        if member is None:
            add("massless = true")
        else:
            add(f'mass = "m{member}"')
            add(f'com = [0, 0, "c{member}_z"]')
            add(f'inertia = {{ xx = "I{member}_xx", yy = "I{member}_yy", zz = "I{member}_zz" }}')
        add(f'joint = {{ coordinate = "{coordinate}", axis = "{axis}", origin = {origin} }}')

    parent = "base"
    parent_end = "[0, 0, 0]"
    springs: list[tuple[str, str]] = []
    for i in range(1, n + 1):
        add("")
        add(f"# ---- member {i} ----")
        name = f"m{i}s0"
        body(name, parent, f"a{i}", MODEL_AXIS["z"], parent_end, i)
        parent = name
        for j in range(1, design.segments):
            origin = f'[0, 0, "l{i}_z"]'
            axes = design.passive_axes
            for idx, k in enumerate(axes):
                last = idx == len(axes) - 1
                name = f"m{i}s{j}" if last else f"m{i}s{j}_{k}"
                coordinate = f"p{i}_{j}{k}"
                body(name, parent, coordinate, MODEL_AXIS[k], origin, i if last else None)
                springs.append((coordinate, f"k{i}_{k}"))
                parent = name
                origin = "[0, 0, 0]"
        parent_end = f'[0, 0, "l{i}_z"]'

    add("")
    add("# ---- load points: the end frame of each member, where a scenario's [end_loads] apply ----")
    for i in range(1, n + 1):
        add("")
        add("[[load_points]]")
        add(f'name = "end_m{i}"')
        add(f'body = "m{i}s{design.segments - 1}"')
        add(f'position = [0, 0, "l{i}_z"]')

    friction = [(i, m) for i, m in enumerate(design.members, start=1) if m.viscous > 0 or (m.static_max or 0) > 0]
    if springs or friction:
        add("")
        add("# ---- drivetrain: read by the runtime only ----")
    for coordinate, k in springs:
        add("")
        add("[[springs]]")
        add(f'joint = "{coordinate}"')
        add(f'stiffness = "{k}"')
    for i, m in friction:
        add("")
        add(f"# active joint {i}: viscous and Coulomb friction (4.6b)-(4.6d)")
        add("[[friction]]")
        add(f'joint = "a{i}"')
        add(f"viscous = {num(m.viscous)}")
        if (m.static_max or 0) > 0:
            add(f"dynamic = {num(m.coulomb)}")
            add(f"static_max = {num(m.static_max)}")
            add(f"stick_velocity = {num(m.stick_velocity)}")
    return "\n".join(lines) + "\n"
