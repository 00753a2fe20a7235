"""J and f of small mechanisms against their closed forms.

Frame convention (docs/model-format.md): the body turns by θ about the joint axis x, so a point
`(0, 0, −l)` of the body is at `R_x(θ) (0, 0, −l) = (0, l sin θ, −l cos θ)` in the parent frame:
hanging straight down at θ = 0, height `z = −l cos θ`.
"""

import numpy as np
import pytest
from conftest import call, derive, model_from_text

M, L1, C1, I1 = 0.7, 0.5, 0.3, 0.02
M2, C2, I2 = 0.4, 0.25, 0.01
G = 9.81

PENDULUM = f"""
name = "pendulum"
[parameters]
m = {M}
c = {C1}
I = {I1}
[base]
gravity = {G}
[[bodies]]
name = "link"
parent = "base"
mass = "m"
com = [0, 0, "-c"]
inertia = {{ xx = "I", yy = "I", zz = 0.005 }}
joint = {{ coordinate = "theta", axis = "x", origin = [0.1, 0.2, 0.3] }}
""".replace('"-c"', str(-C1))

DOUBLE = f"""
name = "double"
[base]
gravity = {G}
[[bodies]]
name = "link1"
parent = "base"
mass = {M}
com = [0, 0, {-C1}]
inertia = {{ xx = {I1}, yy = {I1}, zz = 0.005 }}
joint = {{ coordinate = "theta1", axis = "x" }}
[[bodies]]
name = "link2"
parent = "link1"
mass = {M2}
com = [0, 0, {-C2}]
inertia = {{ xx = {I2}, yy = {I2}, zz = 0.004 }}
joint = {{ coordinate = "theta2", axis = "x", origin = [0, 0, {-L1}] }}
"""


@pytest.fixture(scope="module", params=["parametric", "fixed"])
def pendulum(request):
    m = model_from_text(PENDULUM)
    mod = derive(m, request.param)
    return mod, np.array([d for _, d in mod.parameters])


def base_inputs(angles=(0, 0, 0), rates=(0, 0, 0), accelerations=(0, 0, 0), v_a=(0, 0, 0), a_a=(0, 0, 0)):
    return np.concatenate([angles, rates, accelerations, v_a, a_a]).astype(float)


def test_single_pendulum_fixed_base(pendulum):
    # Compound pendulum (e.g. Marion & Thornton, "Classical Dynamics", the physical pendulum):
    # K = ½ (m c² + I) θ̇², U = −m g c cos θ, so J = m c² + I and f = ∂L/∂θ = −m g c sin θ.
    mod, p = pendulum
    for theta, rate in [(0.3, 1.1), (-2.0, -0.4), (3.0, 2.5)]:
        J, f = call(mod.functions[0], [theta], [rate], base_inputs(), p)
        K, U = call(mod.functions[1], [theta], [rate], base_inputs(), p)
        assert J[0, 0] == pytest.approx(M * C1**2 + I1, rel=1e-14)
        assert f[0, 0] == pytest.approx(-M * G * C1 * np.sin(theta), rel=1e-13)
        assert K[0, 0] == pytest.approx(0.5 * (M * C1**2 + I1) * rate**2, rel=1e-13)
        assert U[0, 0] == pytest.approx(-M * G * C1 * np.cos(theta), rel=1e-13)


def test_single_pendulum_on_an_accelerating_support(pendulum):
    # Support point moving with velocity v_a, acceleration a_a (G components), as Landau & Lifshitz,
    # Mechanics §5 problem 3: r = p_a + (0, c sin θ, −c cos θ), so
    # K = ½ m |v_a|² + m c θ̇ (v_ay cos θ + v_az sin θ) + ½ (m c² + I) θ̇²,
    # ∂L/∂θ̇ = m c (v_ay cos θ + v_az sin θ) + (m c² + I) θ̇,
    # d/dt ∂L/∂θ̇ |θ̈=0 = m c (a_y cos θ + a_z sin θ) + m c θ̇ (−v_ay sin θ + v_az cos θ),
    # ∂L/∂θ = m c θ̇ (−v_ay sin θ + v_az cos θ) − m g c sin θ,
    # f = −m c ((g + a_z) sin θ + a_y cos θ): the support's acceleration acts as extra gravity.
    mod, p = pendulum
    theta, rate = 0.7, -1.3
    v_a, a_a = (0.4, -1.2, 0.8), (2.0, 1.5, -3.0)
    J, f = call(mod.functions[0], [theta], [rate], base_inputs(v_a=v_a, a_a=a_a), p)
    assert J[0, 0] == pytest.approx(M * C1**2 + I1, rel=1e-14)
    expected = -M * C1 * ((G + a_a[2]) * np.sin(theta) + a_a[1] * np.cos(theta))
    assert f[0, 0] == pytest.approx(expected, rel=1e-12)


def test_single_pendulum_on_a_base_turning_about_its_joint_axis(pendulum):
    # With sequence x, z, y and ψ = γ = 0 the base turns about x by δ. The joint point (0.1, 0, 0)
    # lies on that axis through a, so it does not move; the pendulum's absolute angle is δ + θ:
    # L = ½ (m c² + I)(δ̇ + θ̇)² + m g c cos(δ + θ), ∂L/∂θ̇ = (m c² + I)(δ̇ + θ̇), and
    # f = ∂L/∂θ − d/dt ∂L/∂θ̇ |θ̈=0 = −m g c sin(δ + θ) − (m c² + I) δ̈.
    m = model_from_text(PENDULUM.replace("origin = [0.1, 0.2, 0.3]", "origin = [0.1, 0, 0]"))
    mod = derive(m, "fixed")
    theta, rate, delta, delta_dot, delta_ddot = 0.4, 0.9, -0.6, 1.7, 2.3
    b = base_inputs(angles=(delta, 0, 0), rates=(delta_dot, 0, 0), accelerations=(delta_ddot, 0, 0))
    J, f = call(mod.functions[0], [theta], [rate], b, [])
    jj = M * C1**2 + I1
    assert J[0, 0] == pytest.approx(jj, rel=1e-14)
    assert f[0, 0] == pytest.approx(-M * G * C1 * np.sin(delta + theta) - jj * delta_ddot, rel=1e-12)


@pytest.mark.parametrize("mode", ["parametric", "fixed"])
def test_planar_double_pendulum(mode):
    # Two-link planar arm with relative angles (Spong, Hutchinson & Vidyasagar, "Robot Modeling and
    # Control", 2006, §7.4.1), here hanging down: with s1 = sin θ1, s12 = sin(θ1 + θ2), c2 = cos θ2,
    #   J11 = m1 c1² + m2 (l1² + c2'² + 2 l1 c2' cos θ2) + I1 + I2   (c2' = centre of mass of link 2)
    #   J12 = m2 (c2'² + l1 c2' cos θ2) + I2,   J22 = m2 c2'² + I2,
    # Coriolis/centrifugal with h = −m2 l1 c2' sin θ2:  C q̇ = [h (2 θ̇1 θ̇2 + θ̇2²), −h θ̇1²],
    # gravity from U = −m1 g c1 cos θ1 − m2 g (l1 cos θ1 + c2' cos(θ1 + θ2)):
    #   g1 = (m1 c1 + m2 l1) g sin θ1 + m2 g c2' sin(θ1 + θ2),   g2 = m2 g c2' sin(θ1 + θ2),
    # and f = −C q̇ − g (the book's J q̈ + C q̇ + g = τ).
    mod = derive(model_from_text(DOUBLE), mode)
    rng = np.random.default_rng(7)
    for _ in range(5):
        t1, t2 = rng.uniform(-np.pi, np.pi, 2)
        d1, d2 = rng.uniform(-3, 3, 2)
        J, f = call(mod.functions[0], [t1, t2], [d1, d2], base_inputs(), [])
        J11 = M * C1**2 + M2 * (L1**2 + C2**2 + 2 * L1 * C2 * np.cos(t2)) + I1 + I2
        J12 = M2 * (C2**2 + L1 * C2 * np.cos(t2)) + I2
        J22 = M2 * C2**2 + I2
        np.testing.assert_allclose(J, [[J11, J12], [J12, J22]], rtol=1e-13)
        h = -M2 * L1 * C2 * np.sin(t2)
        cqd = np.array([h * (2 * d1 * d2 + d2**2), -h * d1**2])
        grav = np.array([(M * C1 + M2 * L1) * G * np.sin(t1) + M2 * G * C2 * np.sin(t1 + t2), M2 * G * C2 * np.sin(t1 + t2)])
        np.testing.assert_allclose(f[:, 0], -cqd - grav, rtol=1e-12, atol=1e-14)


def test_massless_frame_stacks_two_joints():
    # A massless frame turning by φ about z carries the pendulum about x (two joint axes at one
    # point). At θ = 0 (any φ), fixed base: the com (0, 0, −c) lies on the z axis, so J_φφ = I_zz
    # of the link alone, J_θθ = m c² + I_xx as the single pendulum, J_φθ = 0 (diagonal inertia),
    # the massless frame adds nothing, and f = 0 (hanging straight down, at rest).
    text = f"""
name = "stacked"
[base]
[[bodies]]
name = "frame"
parent = "base"
massless = true
joint = {{ coordinate = "phi", axis = "z" }}
[[bodies]]
name = "link"
parent = "frame"
mass = {M}
com = [0, 0, {-C1}]
inertia = {{ xx = {I1}, yy = {I1}, zz = 0.005 }}
joint = {{ coordinate = "theta", axis = "x" }}
"""
    mod = derive(model_from_text(text), "fixed")
    J, f = call(mod.functions[0], [0.3, 0.0], [0.0, 0.0], base_inputs(), [])
    np.testing.assert_allclose(J, [[0.005, 0.0], [0.0, M * C1**2 + I1]], rtol=1e-14)
    np.testing.assert_allclose(f[:, 0], [0.0, 0.0], atol=1e-15)


TIP = f"""
name = "tip_pendulum"
[parameters]
l = {L1}
[base]
gravity = {G}
[[bodies]]
name = "link"
parent = "base"
mass = {M}
com = [0, 0, {-C1}]
inertia = {{ xx = {I1}, yy = {I1}, zz = 0.005 }}
joint = {{ coordinate = "theta", axis = "y" }}
[[load_points]]
name = "tip"
body = "link"
position = [0, 0, {-L1}]
"""


@pytest.mark.parametrize("mode", ["parametric", "fixed"])
def test_end_load_of_a_pendulum_is_its_closed_form(mode):
    """A force F and moment M (G components) at the tip `(0, 0, −l)` of a pendulum turning about
    y, with the base rolled by γ about y too (ᴳT⁰ = Rx(δ) Rz(ψ) Ry(γ), δ = ψ = 0): the tip is at
    `(−l sin φ, 0, −l cos φ)`, φ = θ + γ, so `Q = −F_x l cos φ + F_z l sin φ + M_y`; F_y, M_x, M_z
    do no work."""
    mod = derive(model_from_text(TIP), mode)
    fn = mod.functions[2]
    assert fn.name() == "load_generalized_force"
    params = np.array([d for _, d in mod.parameters])
    rng = np.random.default_rng(7)
    for _ in range(20):
        theta, gamma = rng.uniform(-3, 3, 2)
        load = rng.uniform(-5, 5, 6)
        base = np.zeros(15)
        base[2] = gamma
        base[3:] = rng.uniform(-2, 2, 12)  # rates, accelerations, v_a, a_a: no effect on Q
        q_out = float(fn(np.array([theta]), rng.uniform(-3, 3, 1), base, params, load))
        phi = theta + gamma
        want = -load[0] * L1 * np.cos(phi) + load[2] * L1 * np.sin(phi) + load[4]
        assert abs(q_out - want) < 1e-14 * max(1.0, abs(want))


def test_models_without_load_points_get_no_load_function():
    # the pendulum's J is 1 × 1: its direct forward dynamics is cheaper than a solve with it
    mod = derive(model_from_text(PENDULUM), "parametric")
    assert [f.name() for f in mod.functions] == ["mass_matrix_and_bias", "energies", "forward_dynamics"]
