"""Section properties and segment mass/inertia against independent numeric integration."""

import math

import numpy as np
import pytest

from eomgen_manipulator.section import Rectangle, Tube
from eomgen_manipulator.segment import segment_inertia


def rectangle_grid(b, h, n=400):
    """Midpoint-rule cells of a b (along y) x h (along z) rectangle centred at 0: y, z, dA."""
    y = (np.arange(n) + 0.5) / n * b - b / 2
    z = (np.arange(n) + 0.5) / n * h - h / 2
    yy, zz = np.meshgrid(y, z, indexing="ij")
    return yy.ravel(), zz.ravel(), np.full(yy.size, b * h / n**2)


def tube_grid(d_out, d_in, nr=400, nt=720):
    """Midpoint-rule cells of an annulus in polar coordinates: y, z, dA = r dr dθ."""
    r0, r1 = d_in / 2, d_out / 2
    r = r0 + (np.arange(nr) + 0.5) / nr * (r1 - r0)
    t = (np.arange(nt) + 0.5) / nt * 2 * math.pi
    rr, tt = np.meshgrid(r, t, indexing="ij")
    da = rr * (r1 - r0) / nr * 2 * math.pi / nt
    return (rr * np.cos(tt)).ravel(), (rr * np.sin(tt)).ravel(), da.ravel()


@pytest.mark.parametrize("b,h", [(0.002, 0.025), (0.03, 0.01), (0.02, 0.02)])
def test_rectangle_moments_match_integration(b, h):
    s = Rectangle(b, h)
    y, z, da = rectangle_grid(b, h)
    assert s.area() == pytest.approx(da.sum(), rel=1e-12)
    # midpoint rule on x² has relative error 1/(2 n²) -> 3e-6 for n = 400
    assert s.second_moment_y() == pytest.approx((z**2 * da).sum(), rel=1e-5)
    assert s.second_moment_z() == pytest.approx((y**2 * da).sum(), rel=1e-5)
    assert s.polar_moment() == pytest.approx(((y**2 + z**2) * da).sum(), rel=1e-5)


@pytest.mark.parametrize("d_out,d_in", [(0.03, 0.026), (0.02, 0.0), (0.05, 0.01)])
def test_tube_moments_match_integration(d_out, d_in):
    s = Tube(d_out, d_in)
    y, z, da = tube_grid(d_out, d_in)
    assert s.area() == pytest.approx(da.sum(), rel=1e-5)
    assert s.second_moment_y() == pytest.approx((z**2 * da).sum(), rel=1e-5)
    assert s.second_moment_z() == pytest.approx((y**2 * da).sum(), rel=1e-5)
    assert s.torsion_constant() == pytest.approx(((y**2 + z**2) * da).sum(), rel=1e-5)


# Timoshenko & Goodier, Theory of Elasticity, Table 6: J = k1 a t³ for a/t = 1, 2, 3, 5, 10
# (k1 = 0.141, 0.229, 0.263, 0.291, 0.312; tabulated to three digits).
@pytest.mark.parametrize("ratio,k1", [(1, 0.141), (2, 0.229), (3, 0.263), (5, 0.291), (10, 0.312)])
def test_rectangle_torsion_constant_table(ratio, k1):
    t = 0.002
    s = Rectangle(t, ratio * t)
    assert s.torsion_constant() / (ratio * t * t**3) == pytest.approx(k1, abs=6e-4)
    # the sides may be given either way round
    assert Rectangle(ratio * t, t).torsion_constant() == pytest.approx(s.torsion_constant(), rel=1e-14)


@pytest.mark.parametrize("ratio", [1, 1.5, 2, 4, 12.5, 50])
def test_rectangle_torsion_constant_against_roark(ratio):
    """Roark's approximation (Young & Budynas, Roark's Formulas for Stress and Strain, 7th ed.,
    Table 10.7 case 4, written with full sides): J ≈ a t³ [1/3 − 0.21 (t/a)(1 − t⁴/(12 a⁴))],
    accurate to about 0.1 %: an independent check of the series."""
    a, t = ratio * 0.003, 0.003
    roark = a * t**3 * (1 / 3 - 0.21 * (t / a) * (1 - t**4 / (12 * a**4)))
    assert Rectangle(t, a).torsion_constant() == pytest.approx(roark, rel=2e-3)


def test_thin_strip_torsion_limit():
    """a/t → ∞: J → a t³ / 3 (1 − 0.630 t/a)."""
    s = Rectangle(0.001, 1.0)
    assert s.torsion_constant() == pytest.approx(1.0 * 1e-9 / 3 * (1 - 0.6302 * 1e-3), rel=1e-6)


def prism_inertia_numeric(y, z, da, density, length, nx=200):
    """Central inertia of the prism by summing the cells of the section over nx slices along x."""
    x = (np.arange(nx) + 0.5) / nx * length - length / 2
    dm = density * np.outer(np.full(nx, length / nx), da)  # (nx, cells)
    X = x[:, None]
    Y, Z = y[None, :], z[None, :]
    mass = dm.sum()
    return mass, (dm * (Y**2 + Z**2)).sum(), (dm * (X**2 + Z**2)).sum(), (dm * (X**2 + Y**2)).sum()


@pytest.mark.parametrize("section,grid", [
    (Rectangle(0.002, 0.025), rectangle_grid(0.002, 0.025, 120)),
    (Rectangle(0.04, 0.01), rectangle_grid(0.04, 0.01, 120)),
    (Tube(0.03, 0.024), tube_grid(0.03, 0.024, 60, 240)),
])
def test_segment_inertia_matches_integration(section, grid):
    density, length = 2700.0, 0.125
    mass, ix, iy, iz = prism_inertia_numeric(*grid, density, length)
    seg = segment_inertia(section, density, length)
    assert seg.mass == pytest.approx(mass, rel=1e-4)
    assert seg.about_x == pytest.approx(ix, rel=1e-4)
    assert seg.about_y == pytest.approx(iy, rel=1e-4)
    assert seg.about_z == pytest.approx(iz, rel=1e-4)


def test_segment_inertia_closed_forms():
    """The textbook forms quoted in segment.py: box m(b²+h²)/12 etc., tube m(D²+d²)/8."""
    seg = segment_inertia(Rectangle(0.02, 0.05), 7850.0, 0.3)
    m = 7850.0 * 0.02 * 0.05 * 0.3
    assert seg.mass == pytest.approx(m, rel=1e-14)
    assert seg.about_x == pytest.approx(m * (0.02**2 + 0.05**2) / 12, rel=1e-13)
    assert seg.about_y == pytest.approx(m * (0.05**2 + 0.3**2) / 12, rel=1e-13)
    assert seg.about_z == pytest.approx(m * (0.02**2 + 0.3**2) / 12, rel=1e-13)
    seg = segment_inertia(Tube(0.04, 0.03), 2700.0, 0.2)
    m = 2700.0 * math.pi / 4 * (0.04**2 - 0.03**2) * 0.2
    assert seg.about_x == pytest.approx(m * (0.04**2 + 0.03**2) / 8, rel=1e-13)
    assert seg.about_y == pytest.approx(m * (0.04**2 + 0.03**2) / 16 + m * 0.2**2 / 12, rel=1e-13)
