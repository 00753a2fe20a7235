"""Mass and inertia of one rigid segment: a prism (or tube) of length L along the member axis.

Axes are the paper's segment axes (x along the member, y and z across). The section lies in the
y-z plane, centred on the x axis; the centre of mass is at x = L/2 from the proximal joint.
"""

from __future__ import annotations

from dataclasses import dataclass

from .section import Section


@dataclass(frozen=True)
class SegmentInertia:
    """Mass (kg) and principal moments about the centre of mass (kg m²), paper axes."""

    mass: float
    about_x: float  # axial (torsion axis)
    about_y: float
    about_z: float


def segment_inertia(section: Section, density: float, length: float) -> SegmentInertia:
    """Mass and central inertia of a uniform prism of length `length` and cross section `section`.

    With ρ the density, A the area and L the length, m = ρ A L. For the x axis (along the member):
        I_x = ∫ ρ (y² + z²) dV = ρ L ∫ (y² + z²) dA = ρ L I_p                  (I_p = I_y + I_z)
    For the y axis, with x measured from the centre of mass, x ∈ [−L/2, L/2]:
        I_y = ∫ ρ (x² + z²) dV = ρ A ∫ x² dx + ρ L ∫ z² dA = m L² / 12 + ρ L I_y,area
    and likewise I_z = m L² / 12 + ρ L I_z,area. Products of inertia vanish: the section is
    symmetric about y and z and the prism about x = 0. For a b × h rectangle this gives
    I_x = m (b² + h²) / 12, I_y = m (h² + L²) / 12, I_z = m (b² + L²) / 12; for a tube
    I_x = m (D² + d²) / 8, I_y = I_z = m (D² + d²) / 16 + m L² / 12.
    """
    mass = density * section.area() * length
    slender = mass * length**2 / 12.0
    return SegmentInertia(
        mass=mass,
        about_x=density * length * section.polar_moment(),
        about_y=slender + density * length * section.second_moment_y(),
        about_z=slender + density * length * section.second_moment_z(),
    )
