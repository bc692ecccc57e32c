"""The soil element (rpam._analysis.element): F(t), the stress state at yield, the slip lines and the
Mohr circles, against closed forms and the identities of the construction."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

import rpam
from rpam import ParameterError

PAPER = dict(A=0.04 * math.pi, omega=0.1 * math.pi)


def test_simple_shear_F_is_the_closed_form():
    r = rpam.solve("coaxial", flow="simple-shear", gamma_dot=0.7, t_end=5.0, phi=30.0)
    F = rpam.deformation_gradient(r)
    np.testing.assert_allclose(F.F11, 1.0, atol=1e-13)
    np.testing.assert_allclose(F.F12, 0.7 * r.t, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(F.F21, 0.0, atol=1e-13)
    np.testing.assert_allclose(F.F22, 1.0, atol=1e-13)


@pytest.mark.parametrize("A,omega,t_end", [(PAPER["A"], PAPER["omega"], 20.0), (0.3, 0.05, 60.0),
                                           (0.2, 0.9, 15.0)])
def test_rpam_F_is_isochoric_and_matches_an_independent_integration(A, omega, t_end):
    """det F = 1 to 1e-12; with L21 = 0 (eq 8) F is upper triangular: F11 = exp(E11),
    F22 = exp(-E11) and F12 = F11 * int_0^t L12 exp(-2 E11) ds, here by adaptive quadrature."""
    r = rpam.solve("coaxial", phi=35.0, A=A, omega=omega, t_end=t_end, n_points=401)
    F = rpam.deformation_gradient(r)
    assert np.max(np.abs(F.det() - 1.0)) < 1e-12
    flow = rpam.RPAMFlow(A=A, omega=omega)
    E11 = flow.strain(r.t)[0]
    np.testing.assert_allclose(F.F11, np.exp(E11), rtol=1e-12)
    np.testing.assert_allclose(F.F22, np.exp(-E11), rtol=1e-12)
    np.testing.assert_array_equal(F.F21, 0.0)

    def g(s):
        D11, _, D12, W12 = flow.rates(s)
        return float((D12 + W12) * np.exp(-2.0 * flow.strain(s)[0]))

    for k in (0, 57, 200, 400):
        want = math.exp(E11[k]) * quad(g, 0.0, r.t[k], epsabs=1e-14, epsrel=1e-13, limit=400)[0]
        assert F.F12[k] == pytest.approx(want, rel=1e-10, abs=1e-12)


def test_F_of_a_flow_needs_times():
    flow = rpam.RPAMFlow(**PAPER)
    F = rpam.deformation_gradient(flow, [0.0, 1.0])
    assert F.F11[0] == 1.0 and F.F12[0] == 0.0
    with pytest.raises(ParameterError, match="t"):
        rpam.deformation_gradient(flow)
    with pytest.raises(ParameterError, match="t"):
        rpam.deformation_gradient(flow, [1.0, 0.5])


@pytest.mark.parametrize("phi", [10.0, 35.0, 60.0])
def test_stress_state_major_axis_circle_and_coulomb(phi):
    """The paper's theta_T is the least compressive axis (tension positive major stress):
    sigma_3 = p (1 - sin phi) along theta_T, sigma_1 along theta_T + 90; the circle (centre p,
    radius p sin phi) touches the Coulomb lines."""
    th = np.linspace(-300.0, 200.0, 37)
    s = rpam.stress_state(th, phi, p=2.0)
    for k in range(th.size):
        S = np.array([[s.sigma11[k], s.sigma12[k]], [s.sigma12[k], s.sigma22[k]]])
        w, v = np.linalg.eigh(S)
        minor = v[:, 0]  # eigh sorts ascending: the least compression first
        angle = math.degrees(math.atan2(minor[1], minor[0]))
        assert (angle - th[k] + 90.0) % 180.0 == pytest.approx(90.0, abs=1e-9)
        assert w[0] == pytest.approx(2.0 * (1 - math.sin(math.radians(phi))), rel=1e-12)
        assert w[1] == pytest.approx(2.0 * (1 + math.sin(math.radians(phi))), rel=1e-12)
    m = rpam.mohr_circle(s.sigma11, s.sigma22, s.sigma12)
    np.testing.assert_allclose(m.centre, 2.0, rtol=1e-14)
    np.testing.assert_allclose(m.radius, 2.0 * math.sin(math.radians(phi)), rtol=1e-12)
    # distance of the centre from the line tau = sigma tan phi equals the radius: tangent
    ph = math.radians(phi)
    assert 2.0 * math.sin(ph) == pytest.approx(abs(2.0 * math.tan(ph)) / math.hypot(1, math.tan(ph)))


@pytest.mark.parametrize("phi", [5.0, 30.0, 35.0, 50.0])
@pytest.mark.parametrize("theta_T", [-123.0, 0.0, 45.0, 77.7])
def test_characteristics_are_the_faces_on_the_coulomb_lines(phi, theta_T):
    """S1, S2 at theta_T -/+ (45 + phi/2) make +/-(45 + phi/2) with theta_T, and their faces'
    points are where the circle touches tau = -/+ sigma tan phi: the paper's formula holds
    with its theta_T the least compressive axis. Read as the most compressive axis it fails."""
    S1, S2 = rpam.characteristics(theta_T, phi)
    assert S1 == pytest.approx(theta_T - 45.0 - phi / 2) and S2 == pytest.approx(theta_T + 45.0 + phi / 2)
    s = rpam.stress_state(theta_T, phi)
    touch = rpam.coulomb_points(phi)
    for line, point in zip((S1, S2), touch):
        n, t = rpam.face_point(s.sigma11, s.sigma22, s.sigma12, line)
        assert (float(n), float(t)) == pytest.approx(point, abs=1e-12)
        assert abs(float(t)) == pytest.approx(float(n) * math.tan(math.radians(phi)), rel=1e-11)
    wrong = rpam.stress_state(theta_T + 90.0, phi)  # theta_T taken as sigma_1's axis
    n, t = rpam.face_point(wrong.sigma11, wrong.sigma22, wrong.sigma12, S1)
    assert abs(float(t)) < float(n) * math.tan(math.radians(phi)) * (1 - 1e-3)


def test_pole_construction_holds_on_both_circles():
    """The line through the pole at alpha meets the circle again at the point of the face at
    alpha, for the stress and the strain-rate circle; the X-face point is (S11, -S12)."""
    rng = np.random.default_rng(3)
    flow = rpam.RPAMFlow(**PAPER)
    D11, D22, D12, _ = flow.rates(np.array(2.3))
    st = rpam.stress_state(71.0, 35.0)
    for S in ((st.sigma11, st.sigma22, st.sigma12), (D11, D22, D12)):
        m = rpam.mohr_circle(*S)
        assert (float(m.x_normal), float(m.x_shear)) == pytest.approx(
            tuple(float(v) for v in rpam.face_point(*S, 90.0)), abs=1e-14)
        for alpha in rng.uniform(-180, 180, 25):
            n, t = (float(v) for v in rpam.face_point(*S, alpha))
            assert math.hypot(n - m.centre, t) == pytest.approx(float(m.radius), rel=1e-12)
            dn, dt = n - float(m.pole_normal), t - float(m.pole_shear)
            if math.hypot(dn, dt) < 1e-9 * float(m.radius):
                continue  # the face through the pole itself
            a = math.radians(alpha)
            assert dn * math.sin(a) - dt * math.cos(a) == pytest.approx(0.0, abs=1e-12)


def test_strain_rate_circle_radius_is_half_the_eigenvalue_difference():
    flow = rpam.RPAMFlow(A=0.2, omega=0.3)
    t = np.linspace(0, 10, 11)
    D11, D22, D12, _ = flow.rates(t)
    m = rpam.mohr_circle(D11, D22, D12)
    for k in range(t.size):
        w = np.linalg.eigvalsh([[D11[k], D12[k]], [D12[k], D22[k]]])
        assert m.radius[k] == pytest.approx((w[1] - w[0]) / 2, rel=1e-12)
        assert m.centre[k] == pytest.approx(0.0, abs=1e-15)  # isochoric
    np.testing.assert_allclose(m.radius, 0.2, rtol=1e-12)  # sqrt(D_alpha^2 + D_beta^2)/2 = A, eq (13)


def test_element_frames_sample_the_solution():
    ex = rpam.explore(["double-shearing", "revised-double-shearing", "free-rotating"], phi=35.0, h=2.0)
    res = {m: ex.result(m) for m in ex.models}
    t = np.linspace(0.0, ex.params["t_end"], 51)
    fr = rpam.element_frames(res, t)
    assert len(fr) == 51
    r = res["double-shearing"]
    for j in (0, 17, 50):
        v = rpam.state_at(r, t[j])
        assert fr.t[j] == pytest.approx(v["t"]) and fr.theta_D[j] == pytest.approx(v["theta_D"])
        assert fr.theta_T["double-shearing"][j] == pytest.approx(v["theta_T"])
        assert fr.i["double-shearing"][j] == pytest.approx(v["i"])
        F = rpam.deformation_gradient(r, [v["t"]])
        X, Y = rpam.SQUARE
        np.testing.assert_allclose(fr.square_x[j], F.F11[0] * X + F.F12[0] * Y, atol=1e-12)
        np.testing.assert_allclose(fr.square_y[j], F.F21[0] * X + F.F22[0] * Y, atol=1e-12)
        np.testing.assert_allclose(fr.wedge[j], [v["theta_D"] - 17.5, v["theta_D"] + 17.5])
        S1, S2 = rpam.characteristics(v["theta_T"], 35.0)
        assert fr.slip["double-shearing"][0][j] == pytest.approx(S1)
    assert "free-rotating" not in fr.theta_T and set(fr.stress) == {"double-shearing", "revised-double-shearing"}
    # the arrows are v = L x at fixed points, scaled by arrow_scale
    L = rpam._analysis.element.velocity_gradient(rpam.RPAMFlow(**PAPER), fr.t[17])
    x0, y0, x1, y1 = fr.arrows[17]
    np.testing.assert_allclose((x1 - x0) / fr.arrow_scale, L[0] * x0 + L[1] * y0, atol=1e-12)
    with pytest.raises(ParameterError, match="t"):
        rpam.element_frames(res, [0.0, 2 * ex.params["t_end"]])
    # a frame is the same whichever frames are asked for (the arrows' scale too)
    one = rpam.element_frames(res, [t[17]])
    assert one.arrow_scale == fr.arrow_scale
    np.testing.assert_array_equal(one.arrows[0], fr.arrows[17])
    # the coaxial model alone has no phi: the circles need one
    co = {"coaxial": rpam.solve("coaxial")}
    with pytest.raises(ParameterError, match="phi"):
        rpam.element_frames(co, [0.0])
    assert rpam.element_frames(co, [0.0], phi=30.0).phi == 30.0


def test_bad_phi_is_refused_with_its_range():
    with pytest.raises(ParameterError, match="phi"):
        rpam.stress_state(10.0, -5.0)
    with pytest.raises(ParameterError, match="p"):
        rpam.stress_state(10.0, 30.0, p=0.0)


def test_F_is_integrated_once_per_flow_and_times():
    """The element view asks for F at every solve; only the flow and the times decide it, so a
    second model or another phi reuses it (read-only), and another flow does not."""
    a = rpam.solve("double-shearing", phi=30.0, n_points=101)
    b = rpam.solve("revised-double-shearing", phi=35.0, h=2.0, n_points=101)
    Fa, Fb = rpam.deformation_gradient(a), rpam.deformation_gradient(b)
    assert Fa is Fb and not Fa.F12.flags.writeable
    c = rpam.solve("double-shearing", phi=30.0, n_points=101, A=0.2)
    Fc = rpam.deformation_gradient(c)
    assert Fc is not Fa and not np.array_equal(Fc.F12, Fa.F12)
