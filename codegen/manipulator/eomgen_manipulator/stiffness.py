"""Stiffness of the passive joints of a segment, flexible-manipulator paper (4.5e).

fl_{i,j,1} = G J_p / L · θ_{i,j,1} (torsion about x), fl_{i,j,2} = E I_y / L · θ_{i,j,2},
fl_{i,j,3} = E I_z / L · θ_{i,j,3} (bending about y and z); L is the segment length CSEG_{ij}.
The paper writes the polar moment MPX for torsion; the Saint-Venant torsion constant J_p is used
(equal to the polar moment for a circular tube), see `section.Rectangle.torsion_constant`.
"""

from __future__ import annotations

from dataclasses import dataclass

from .section import Section


@dataclass(frozen=True)
class JointStiffness:
    """Elastic stiffness (N m/rad) of the passive joint about each paper axis of a segment."""

    torsion_x: float
    bending_y: float
    bending_z: float


def passive_stiffness(section: Section, youngs_modulus: float, shear_modulus: float, length: float) -> JointStiffness:
    """Stiffnesses of (4.5e): G J_p / L, E I_y / L, E I_z / L."""
    return JointStiffness(
        torsion_x=shear_modulus * section.torsion_constant() / length,
        bending_y=youngs_modulus * section.second_moment_y() / length,
        bending_z=youngs_modulus * section.second_moment_z() / length,
    )
