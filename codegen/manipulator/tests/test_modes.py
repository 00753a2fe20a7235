"""The linearized planar chain of `modes.py` against closed-form frequencies."""

import math

import pytest

from eomgen_manipulator.modes import cantilever_first_frequency, in_plane_frequencies
from eomgen_manipulator.section import Rectangle
from eomgen_manipulator.spec import build_design


def design(members, segments, kind="T1"):
    return build_design(name="m", members=members, segments=segments, analysis=kind, spec_path=None)


def test_rigid_member_is_a_compound_pendulum():
    """One rigid segment (nseg = 1) pivoted at its end: ω² = m g c / (I_c + m c²) (compound
    pendulum, e.g. any mechanics text: T = 2π sqrt(I_pivot / (m g c)))."""
    L, b, h, rho = 0.5, 0.002, 0.025, 2700.0
    m = rho * b * h * L
    I_c = m * (b**2 + L**2) / 12
    c = L / 2
    expected = math.sqrt(m * 9.81 * c / (I_c + m * c * c)) / (2 * math.pi)
    (f,) = in_plane_frequencies(design(1, 1))
    assert f == pytest.approx(expected, rel=1e-12)


def test_lumped_cantilever_converges_to_euler_bernoulli():
    """Active joint clamped, no gravity: the lumped member's first frequency tends to the
    continuous cantilever's (β₁L)²/(2π) sqrt(EI/(ρAL⁴)) as the segments shrink, from above
    (the first segment is rigid, so the lumped member is stiffer)."""
    s = Rectangle(0.002, 0.025)
    exact = cantilever_first_frequency(0.5, 69e9, s.second_moment_z(), 2700.0, s.area())
    freqs = [in_plane_frequencies(design(1, n), clamp_active=True, gravity=0.0)[0] for n in (4, 8, 16, 32)]
    assert all(f > exact for f in freqs)
    assert freqs == sorted(freqs, reverse=True)
    errors = [f / exact - 1 for f in freqs]
    assert errors[-1] < 0.035  # 3.2 % at 32 segments
    # first-order convergence: halving the segment roughly halves the error
    for e1, e2 in zip(errors, errors[1:]):
        assert 0.4 < e2 / e1 < 0.65


def test_two_segment_member_single_mode():
    """nseg = 2 clamped, no gravity: one flexible segment on one spring: ω² = k / (I_c + m c²)."""
    d = design(1, 2)
    l, b, h = 0.25, 0.002, 0.025
    m = 2700.0 * b * h * l
    k = 69e9 * h * b**3 / 12 / l
    (f,) = in_plane_frequencies(d, clamp_active=True, gravity=0.0)
    assert f == pytest.approx(math.sqrt(k / (m * (b**2 + l**2) / 12 + m * l * l / 4)) / (2 * math.pi), rel=1e-12)
