"""The elastic joint against Euler-Bernoulli beam theory.

A cantilever of length L, bending stiffness E I, loaded by a moment M at its tip: the bending
moment is M all along, E I w''(x) = M, w'(0) = 0, so the tip rotation is w'(L) = M L / (E I).
In the lumped model a member of two segments has a rigid first segment (the active one, held
fixed here: the clamp) and one flexible segment of length L joined to it by a passive joint of
stiffness k; a tip moment M turns that segment rigidly by θ = M / k. The two agree iff
k = E I / L, which is (4.5e). The same holds for torsion: a tip torque T twists a shaft of length
L by T L / (G J_p), so the torsion joint's stiffness must be G J_p / L.
"""

import math

import pytest

from helpers import generate


@pytest.mark.parametrize("section,I_z,I_y,J", [
    ('{ shape = "rectangle", b = 0.002, h = 0.025 }', 0.025 * 0.002**3 / 12, 0.002 * 0.025**3 / 12, None),
    ('{ shape = "tube", d_out = 0.02, d_in = 0.016 }', math.pi * (0.02**4 - 0.016**4) / 64,
     math.pi * (0.02**4 - 0.016**4) / 64, math.pi * (0.02**4 - 0.016**4) / 32),
])
def test_one_flexible_segment_matches_beam(tmp_path, section, I_z, I_y, J):
    L, E, G, M = 0.3, 200e9, 77e9, 0.7
    spec = tmp_path / "s.toml"
    spec.write_text(f"[member]\nlength = {2 * L}\nyoungs_modulus = {E}\nshear_modulus = {G}\nsection = {section}\n")
    model, _ = generate(tmp_path, "--members", "1", "--segments", "2", "--type", "T3", "--spec", str(spec))
    springs = {s["joint"]: model["parameters"][s["stiffness"]] for s in model["springs"]}
    assert set(springs) == {"p1_1x", "p1_1y", "p1_1z"}
    # the flexible segment is L long: the joint to it sits l1_z = -L below the active joint
    assert model["parameters"]["l1_z"] == pytest.approx(-L, rel=1e-12)
    for joint, inertia in (("p1_1z", I_z), ("p1_1y", I_y)):
        tip_rotation_beam = M * L / (E * inertia)
        tip_rotation_lumped = M / springs[joint]
        assert tip_rotation_lumped == pytest.approx(tip_rotation_beam, rel=1e-10), joint
    if J is not None:
        assert M / springs["p1_1x"] == pytest.approx(M * L / (G * J), rel=1e-10)


def test_passive_compliance_of_a_member_adds_up(tmp_path):
    """nseg segments: nseg - 1 springs of E I / l in series: tip-moment compliance (L - l) / (E I),
    the rigid active segment being the difference from the continuous beam's L / (E I)."""
    model, _ = generate(tmp_path, "--members", "1", "--segments", "5", "--type", "T1")
    p = model["parameters"]
    compliance = sum(1 / p[s["stiffness"]] for s in model["springs"])
    L, l, EI = 0.5, 0.1, 69e9 * 0.025 * 0.002**3 / 12
    assert compliance == pytest.approx((L - l) / EI, rel=1e-10)
