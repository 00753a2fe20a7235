"""The moving tree of a model: its fixed joints welded away, and each joint's frame at its
coordinate (docs/model-format.md, "Joints").

A body on a fixed joint has no coordinate: it is merged into the nearest ancestor that moves (its
mass, centre of mass and inertia added to that body's, by the parallel-axis theorem, in that
body's frame), and a moving child of it hangs on that ancestor with the fixed transforms
composed into its joint origin and rotation. A body welded to the base (fixed joints all the way)
adds nothing to the equations (the base's motion is prescribed). The Rust runtime does the same
numerically (`runtime/src/model/numeric.rs`); a model without fixed joints is its own moving tree
(the very `BodySpec` objects, so its equations are built exactly as before).

Every route (`kinematics.py`, `newton_euler.py`, `load.py`) walks the links of [`moving_tree`]:
one per coordinate, in coordinate order, each with the `BodySpec` fields the routes read. A
link's numeric fields are model scalars or, when merged, CasADi expressions (which `resolve`
passes through).
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .rotations import axis_rotation


@dataclass
class Link:
    """A moving body after welding: the fields of `BodySpec` the routes read."""

    name: str
    parent: int | None  # index of the parent link, None: the base
    massless: bool
    mass: object
    com: tuple
    inertia: tuple  # xx, yy, zz, xy, xz, yz about the centre of mass, link frame
    coordinate: str
    axis: tuple[float, float, float]
    origin: tuple  # joint point in the parent link's frame
    joint_type: str
    rotation: tuple | None


@dataclass
class Tree:
    links: list  # BodySpec or Link, one per coordinate
    # per body of the model: (link index or None for the base, rotation body frame -> link frame
    # (numpy, or None for the identity), the body-frame origin in the link frame (SX or None: 0))
    anchors: list[tuple]


def _matrix(rotation) -> np.ndarray | None:
    return None if rotation is None else np.array(rotation, dtype=float)


def _compose(a: np.ndarray | None, b: np.ndarray | None) -> np.ndarray | None:
    if a is None:
        return b
    if b is None:
        return a
    return a @ b


def _rows(m: np.ndarray | None):
    return None if m is None else tuple(tuple(float(x) for x in row) for row in m)


def _vec(resolve, v) -> ca.SX:
    return ca.vertcat(*[resolve(s) for s in v])


def _inertia_matrix(resolve, inertia) -> ca.SX:
    xx, yy, zz, xy, xz, yz = (resolve(s) for s in inertia)
    return ca.vertcat(ca.horzcat(xx, xy, xz), ca.horzcat(xy, yy, yz), ca.horzcat(xz, yz, zz))


def _place(resolve, rotation, offset, v) -> ca.SX:
    """`offset + R v` (a point of a body in its link's frame)."""
    x = _vec(resolve, v)
    if rotation is not None:
        x = ca.mtimes(ca.DM(rotation), x)
    return x if offset is None else offset + x


def moving_tree(model, resolve) -> Tree:
    """The links of `model` (one per coordinate) with fixed joints welded away."""
    bodies = model.bodies
    if all(b.joint_type != "fixed" for b in bodies):
        return Tree(list(bodies), [(k, None, None) for k in range(len(bodies))])
    links: list = []
    anchors: list[tuple] = []
    parts: list[list] = []  # per link: (mass, com, inertia) in the link frame, SX; the link's own first
    for b in bodies:
        if b.parent is None:
            parent, rot, off = None, None, None
        else:
            parent, rot, off = anchors[b.parent]
        if b.joint_type == "fixed":
            here_rot = _compose(rot, _matrix(b.rotation))
            here_off = _place(resolve, rot, off, b.origin)
            anchors.append((parent, here_rot, here_off))
            if not b.massless and parent is not None:
                c = _place(resolve, here_rot, here_off, b.com)
                inertia = _inertia_matrix(resolve, b.inertia)
                if here_rot is not None:
                    inertia = ca.mtimes([ca.DM(here_rot), inertia, ca.DM(here_rot).T])
                parts[parent].append((resolve(b.mass), c, inertia))
            continue
        if rot is None and off is None and b.parent == parent:
            link = b
        else:
            origin = b.origin if rot is None and off is None else tuple(
                _place(resolve, rot, off, b.origin)[k] for k in range(3)
            )
            link = Link(
                b.name, parent, b.massless, b.mass, b.com, b.inertia, b.coordinate, b.axis, origin,
                b.joint_type, _rows(_compose(rot, _matrix(b.rotation))),
            )
        anchors.append((len(links), None, None))
        own = [] if b.massless else [(resolve(b.mass), _vec(resolve, b.com), _inertia_matrix(resolve, b.inertia))]
        parts.append(own)
        links.append(link)
    for k, link in enumerate(links):
        own = 0 if link.massless else 1
        if len(parts[k]) == own:
            continue
        links[k] = _merged(link, parts[k])
    return Tree(links, anchors)


def _merged(link, parts) -> Link:
    """`link` carrying the mass `parts` (its own included): total mass, centre of mass, inertia
    about it (parallel-axis theorem)."""
    mass = sum((m for m, _, _ in parts), ca.SX(0))
    com = sum((m * c for m, c, _ in parts), ca.SX.zeros(3, 1)) / mass
    eye = ca.DM.eye(3)
    inertia = ca.SX.zeros(3, 3)
    for m, c, i in parts:
        d = c - com
        inertia = inertia + i + m * (ca.dot(d, d) * eye - ca.mtimes(d, d.T))
    entries = (inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2])
    return Link(
        link.name, link.parent, False, mass, tuple(com[k] for k in range(3)), entries, link.coordinate,
        link.axis, link.origin, link.joint_type, link.rotation,
    )


def joint_rotation(link, coordinate) -> ca.SX:
    """`ᵖR_i`: the link frame in parent-link components at the coordinate's value (the fixed
    rotation, then the joint's own turn about its axis; a prismatic joint does not turn)."""
    if link.joint_type == "prismatic":
        return ca.SX.eye(3) if link.rotation is None else ca.SX(ca.DM(link.rotation))
    r = axis_rotation(link.axis, coordinate)
    if link.rotation is not None:
        r = ca.mtimes(ca.DM(link.rotation), r)
    return r


def joint_origin(link, coordinate, resolve) -> ca.SX:
    """The link frame's origin in parent-link components: the joint point, moved along the axis
    by the coordinate for a prismatic joint."""
    o = _vec(resolve, link.origin)
    if link.joint_type == "prismatic":
        o = o + ca.DM(list(axis_in_parent(link))) * coordinate
    return o


def axis_in_parent(link) -> tuple[float, float, float]:
    """The joint axis in parent-link components (`ᵖR_joint e`)."""
    if link.rotation is None:
        return link.axis
    r = np.array(link.rotation) @ np.array(link.axis)
    return tuple(float(x) for x in r)
