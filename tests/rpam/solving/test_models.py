"""The five models against the paper's equations, closed forms and Table 1."""

import math

import numpy as np
import pytest

import rpam
from rpam import RPAMFlow

A4, W = 0.04 * math.pi, 0.1 * math.pi
TABLE1_DT = [2e-2, 2e-3, 2e-4, 2e-5, 2e-6, 2e-7]
TABLE1_PAPER = [52.020569, 52.119651, 52.129535, 52.130523, 52.130622, 52.130632]


def f28(theta, t, A, w, phi):
    """Eq (28) written out [rad/s]."""
    return -(A / math.sin(phi)) * np.cos(2 * (w * t + theta)) - A * np.cos(2 * w * t)


def f30(theta, t, A, w, phi, h):
    """Eq (30) written out [rad/s]."""
    return (A * h / math.sin(phi)) * np.cos(2 * (w * t + theta)) - A * np.cos(2 * w * t)


def test_rate_functions_take_tensors_and_reduce_to_eqs_28_and_30():
    rng = np.random.default_rng(1)
    theta = rng.uniform(-4, 4, 50)
    t = rng.uniform(0, 30, 50)
    A, w, phi, h = 0.37, 0.21, math.radians(33.0), 1.7
    rates = RPAMFlow(A, w).rates(t)
    ds = rpam.double_shearing(np.degrees(theta), *rates, phi=33.0)
    rv = rpam.revised_double_shearing(np.degrees(theta), *rates, phi=33.0, h=h)
    np.testing.assert_allclose(ds, np.degrees(f28(theta, t, A, w, phi)), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rv, np.degrees(f30(theta, t, A, w, phi, h)), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("dt,paper", list(zip(TABLE1_DT, TABLE1_PAPER)))
def test_table1_euler_digits(dt, paper):
    # Table 1 reproduces with A = 0.02 pi (section 4 states 0.04 pi; see EQUATIONS.md)
    r = rpam.solve("double-shearing", phi=35, theta0=45, A=0.02 * math.pi, omega=W, t_end=3,
                   method="euler", dt=dt, n_points=2)
    assert r.t[-1] == round(3 / dt) * dt  # samples at t = j dt exactly
    assert r.t[-1] == pytest.approx(3.0, rel=1e-14)
    assert abs(float(r.theta_T[-1]) - paper) < 5e-6


def test_table1_relative_errors_against_the_finest_step():
    vals = [float(rpam.solve("double-shearing", phi=35, A=0.02 * math.pi, t_end=3, method="euler",
                             dt=dt, n_points=2).theta_T[-1]) for dt in TABLE1_DT]
    rel = [100 * abs(v - vals[-1]) / vals[-1] for v in vals[:-1]]
    paper = [0.211129, 0.021064, 0.002104, 2.1e-4, 1.9e-5]
    for ours, theirs in zip(rel[:3], paper[:3]):
        assert ours == pytest.approx(theirs, abs=1.5e-6)
    assert rel[3] == pytest.approx(2.1e-4, abs=0.05e-4)
    assert rel[4] == pytest.approx(1.9e-5, abs=0.05e-5)


def test_euler_is_first_order_and_adaptive_agrees_with_fine_euler():
    kw = dict(phi=35, A=0.02 * math.pi, t_end=3, n_points=2)
    ref = float(rpam.solve("double-shearing", **kw).theta_T[-1])
    err = {dt: float(rpam.solve("double-shearing", method="euler", dt=dt, **kw).theta_T[-1]) - ref
           for dt in (2e-3, 1e-3, 5e-4, 2e-7)}
    assert err[2e-3] / err[1e-3] == pytest.approx(2.0, rel=0.01)  # halving dt halves the error
    assert err[1e-3] / err[5e-4] == pytest.approx(2.0, rel=0.01)
    assert abs(err[2e-7]) < 1e-5


@pytest.mark.parametrize("model,h", [("double-shearing", None), ("revised-double-shearing", 0.5),
                                     ("revised-double-shearing", 2.0), ("revised-double-shearing", 300.0)])
@pytest.mark.parametrize("flow", ["rpam", "simple-shear"])
def test_adaptive_agrees_with_scipy_dop853(model, h, flow):
    from rpam._solving.flows import make_flow
    from rpam._solving.integrate import integrate_scipy
    from rpam._solving.models import _shearing_coefficient

    kw = dict(A=None, omega=None) if flow == "rpam" else dict(gamma_dot=0.4)
    r = rpam.solve(model, phi=30, h=h, theta0=10, flow=flow, **kw)
    fl = make_flow(flow, A=A4, omega=W, gamma_dot=0.4)
    _, y = integrate_scipy(fl, np.atleast_1d(_shearing_coefficient(math.radians(30), h)),
                           [math.radians(10)], t_end=20, n_points=2001)
    np.testing.assert_allclose(r.theta_T, np.degrees(y[0]), rtol=0, atol=5e-8)
    assert r.stats.n_steps > 0 and r.stats.nfev >= 6 * r.stats.n_steps


def test_adaptive_solution_satisfies_eq28():
    r = rpam.solve("double-shearing", phi=35, n_points=4001)
    th = np.radians(np.asarray(r.theta_T))
    dth = np.gradient(th, r.t, edge_order=2)
    np.testing.assert_allclose(dth[5:-5], f28(th, r.t, A4, W, math.radians(35))[5:-5], atol=2e-4)


@pytest.mark.parametrize("method,kw", [("adaptive", {}), ("euler", {"dt": 2e-4})])
def test_revised_with_h_minus_one_is_double_shearing(method, kw):
    a = rpam.solve("double-shearing", phi=35, method=method, **kw)
    b = rpam.solve("revised-double-shearing", phi=35, h=-1, method=method, **kw)
    np.testing.assert_array_equal(a.theta_T, b.theta_T)


def test_revised_h_zero_corotates_with_the_spin():
    # h = 0: d theta_T/dt = -W12 = -A cos 2wt, so theta_T = theta0 - (A/2w) sin 2wt
    r = rpam.solve("revised-double-shearing", phi=35, h=0)
    expected = 45 - np.degrees(A4 / (2 * W) * np.sin(2 * W * r.t))
    np.testing.assert_allclose(r.theta_T, expected, atol=1e-9)


@pytest.mark.parametrize("phi", [5.0, 10.0, 20.0, 29.0, 30.0])
def test_cosserat_satisfies_eq35_and_eq36(phi):
    r = rpam.solve("cosserat", phi=phi)
    assert r.success and r.message == "ok"
    th, t, p = np.radians(np.asarray(r.theta_T)), r.t, math.radians(phi)
    lhs = 2 * A4 * np.cos(2 * W * t) * math.sin(p)
    rhs = A4 * np.sin(2 * W * t) * np.sin(2 * th) - A4 * np.cos(2 * W * t) * np.cos(2 * th)
    np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-12)  # (35)
    eq36 = 0.5 * np.arccos(np.clip(-2 * math.sin(p) * np.cos(2 * W * t), -1, 1)) - W * t
    np.testing.assert_allclose(th, eq36, atol=1e-7 if phi == 30.0 else 1e-12)


def test_cosserat_without_real_solution_is_masked_with_a_reason():
    r = rpam.solve("cosserat", phi=35)
    x = 2 * math.sin(math.radians(35)) * np.cos(2 * W * r.t)
    np.testing.assert_array_equal(np.ma.getmaskarray(r.theta_T), np.abs(x) > 1)
    np.testing.assert_array_equal(np.ma.getmaskarray(r.i), np.abs(x) > 1)
    assert not r.success and "no real solution" in r.message and "(36)" in r.message
    ok = ~np.ma.getmaskarray(r.theta_T)
    assert np.isfinite(r.theta_T.data[ok]).all()
    th = np.radians(r.theta_T.data[ok])
    t = r.t[ok]
    lhs = 2 * A4 * np.cos(2 * W * t) * math.sin(math.radians(35))
    rhs = A4 * np.sin(2 * W * t) * np.sin(2 * th) - A4 * np.cos(2 * W * t) * np.cos(2 * th)
    np.testing.assert_allclose(lhs, rhs, atol=1e-12)
    assert rpam.solve("cosserat", phi=60, flow="simple-shear", gamma_dot=1.0, A=None).theta_T.mask.all()


def test_cosserat_at_30_degrees_is_piecewise_linear_eqs_39_40():
    r = rpam.solve("cosserat", phi=30, n_points=4001)
    tau = np.mod(2 * W * r.t, 2 * math.pi)
    th, thD = np.asarray(r.theta_T), np.asarray(r.theta_D)
    flat = (tau > math.pi + 1e-6) & (tau < 2 * math.pi - 1e-6)
    ramp = (tau > 1e-6) & (tau < math.pi - 1e-6)
    n39a = (th[flat] - 90.0) / 180.0  # (39a): theta_T = (2n + 1) 90 deg
    np.testing.assert_allclose(n39a, np.round(n39a), atol=1e-6)
    assert set(np.round(th[flat]).astype(int)) <= {-90, -270}
    n40 = (th[ramp] - 2 * thD[ramp]) / 180.0  # (40): theta_T = n 180 + 2 theta_D
    np.testing.assert_allclose(n40, np.round(n40), atol=1e-6)
    # i = 0 where the rotation is 45, 135, 225, 315 deg (section 4.5)
    for rot in (45, 135, 225, 315):
        k = int(round(rot / 0.09))  # 0.09 deg of rotation per sample at 4001 points
        assert abs(r.theta_D[0] - r.theta_D[k] - rot) < 1e-9
        assert abs(float(r.i[k])) < 1e-6


def test_free_rotating_band_is_theta_D_plus_minus_half_phi():
    r = rpam.solve("free-rotating", phi=35)
    assert r.theta_T is None and r.i is None and r.is_band
    np.testing.assert_array_equal(r.theta_T_lower, np.asarray(r.theta_D) - 17.5)
    np.testing.assert_array_equal(r.theta_T_upper, np.asarray(r.theta_D) + 17.5)


def test_coaxial_follows_theta_D():
    r = rpam.solve("coaxial")
    np.testing.assert_array_equal(r.theta_T, r.theta_D)
    np.testing.assert_array_equal(r.i, 0.0)
    np.testing.assert_allclose(r.theta_D[-1], 45 - 360, atol=1e-12)


@pytest.mark.parametrize("phi", [20.0, 35.0])
@pytest.mark.parametrize("gamma_dot", [0.5, 2.0])
def test_double_shearing_in_simple_shear_settles_to_its_steady_angle(phi, gamma_dot):
    # (18b) with D11 = D22 = 0, D12 = W12 = g/2:
    #   2 (theta' + g/2) sin phi = -g cos 2 theta  ->  theta' = -(g/2)(cos 2 theta / sin phi + 1).
    # Steady where cos 2 theta = -sin phi, i.e. 2 theta = +-(90 deg + phi) (mod 360).
    # d theta'/d theta = (g / sin phi) sin 2 theta < 0 only at 2 theta = -(90 + phi):
    # the stable angle is theta = -45 - phi/2 (mod 180), reached from theta0 = 45 deg.
    r = rpam.solve("double-shearing", phi=phi, flow="simple-shear", gamma_dot=gamma_dot,
                   t_end=60 / gamma_dot)
    assert float(r.theta_T[-1]) == pytest.approx(-45 - phi / 2, abs=1e-6)
    assert np.all(np.diff(np.asarray(r.theta_T)) <= 1e-9)  # monotone approach from 45 deg


def test_model_registry():
    assert list(rpam.MODELS) == ["coaxial", "double-shearing", "revised-double-shearing",
                                 "free-rotating", "cosserat"]
    assert rpam.get_model("cosserat").rpam_equations == "(35), (36)"
    with pytest.raises(rpam.ParameterError, match="one of coaxial, double-shearing"):
        rpam.get_model("spencer")


@pytest.mark.parametrize("name", sorted(rpam.MODELS))
def test_registry_says_which_models_can_lack_a_real_solution(name):
    # always_real: every valid setting solves everywhere; otherwise some valid setting does not
    spec = rpam.MODELS[name]
    h = {"h": 1.5} if spec.uses_h else {}
    ok = [rpam.solve(name, phi=phi, **h).success for phi in (5, 30, 35, 60, 90)]
    assert all(ok) == spec.always_real
    assert spec.always_real == (name != "cosserat")
