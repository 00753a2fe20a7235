"""Cross sections of a member: area, second moments of area, torsion constant.

Axes are the paper's segment axes: x along the member (torsion), y and z across it (bending).
A rectangle has side `b` along y and side `h` along z; a tube has outer and inner diameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Rectangle:
    """Solid rectangle, side `b` along the paper's y axis, side `h` along its z axis (m)."""

    b: float
    h: float

    def area(self) -> float:
        return self.b * self.h

    def second_moment_y(self) -> float:
        """I_y = ∫ z² dA = b h³ / 12 (MIY of (4.5e)), m⁴."""
        return self.b * self.h**3 / 12.0

    def second_moment_z(self) -> float:
        """I_z = ∫ y² dA = h b³ / 12 (MIZ of (4.5e)), m⁴."""
        return self.h * self.b**3 / 12.0

    def polar_moment(self) -> float:
        """I_p = I_y + I_z = ∫ (y² + z²) dA, m⁴ (the mass-inertia integrand, not the torsion constant)."""
        return self.second_moment_y() + self.second_moment_z()

    def torsion_constant(self) -> float:
        """Saint-Venant torsion constant J_p of a solid rectangle, m⁴.

        The paper's (4.5e) writes the polar moment MPX; for a non-circular section the stiffness
        G·I_p/L is wrong (a thin strip would be ~ (a/t)²/4 times too stiff), so the torsion
        constant is used instead. Exact series of Saint-Venant (Timoshenko & Goodier, Theory of
        Elasticity, 3rd ed., §109, eq. (167)), with a ≥ t the long and short sides:

            J = (a t³ / 3) [1 − (192 / π⁵) (t / a) Σ_{n = 1, 3, 5, …} tanh(n π a / (2 t)) / n⁵]

        The series is summed until its terms fall below 1e-17 of the first (it converges as n⁻⁵,
        so "approximation" here is only this truncation). Checks: square (a = t) gives
        0.1406 a⁴, a/t → ∞ gives a t³ / 3 (both tabulated in Timoshenko & Goodier, Table 6).
        """
        a, t = max(self.b, self.h), min(self.b, self.h)
        total = 0.0
        n = 1
        while True:
            term = math.tanh(n * math.pi * a / (2.0 * t)) / n**5
            total += term
            if term < 1e-17:
                break
            n += 2
        return a * t**3 / 3.0 * (1.0 - 192.0 / math.pi**5 * (t / a) * total)


@dataclass(frozen=True)
class Tube:
    """Circular tube of outer diameter `d_out` and inner diameter `d_in` (0 for a solid rod), m."""

    d_out: float
    d_in: float

    def area(self) -> float:
        return math.pi / 4.0 * (self.d_out**2 - self.d_in**2)

    def second_moment_y(self) -> float:
        """I_y = I_z = π (D⁴ − d⁴) / 64, m⁴."""
        return math.pi / 64.0 * (self.d_out**4 - self.d_in**4)

    def second_moment_z(self) -> float:
        return self.second_moment_y()

    def polar_moment(self) -> float:
        """I_p = π (D⁴ − d⁴) / 32, m⁴."""
        return math.pi / 32.0 * (self.d_out**4 - self.d_in**4)

    def torsion_constant(self) -> float:
        """For a circular tube the torsion constant is the polar moment: J_p = π (D⁴ − d⁴) / 32."""
        return self.polar_moment()


Section = Rectangle | Tube
