"""The averaged deviation and the response classifier, on both sides of each threshold the
paper names (sections 4.2, 4.4, 4.5)."""

import math

import numpy as np
import pytest

import rpam
from rpam import ParameterError, classify, mean_deviation, solve

N = 801  # samples over 20 s: enough for the classifier (one per 0.45 deg of rotation)


def ds(phi, t_end=20.0):
    return solve("double-shearing", phi=phi, t_end=t_end, n_points=N)


def rds(h, phi=35.0, t_end=20.0, theta0=45.0):
    return solve("revised-double-shearing", phi=phi, h=h, theta0=theta0, t_end=t_end, n_points=N)


# --- section 4.2: double-shearing, phi <= 20 locked ("stable delayed"), phi >= 30 slipping ---
@pytest.mark.parametrize("phi", [1.0, 10.0, 20.0])
def test_double_shearing_small_phi_locked_beyond_minus_90(phi):
    c = classify(ds(phi))
    assert c.state == "locked"
    assert c.slips == 0 and c.max_period_change < 10.0
    assert -135.0 < c.mean_i < -90.0  # "the predicted magnitude of i is larger than 90 deg"


@pytest.mark.parametrize("phi", [30.0, 35.0, 40.0, 60.0, 90.0])
def test_double_shearing_large_phi_slips(phi):
    c = classify(ds(phi))
    assert c.state == "slipping"
    assert c.max_period_change > 120.0 and c.slips >= 1
    assert c.drift_deg_per_turn < -200.0  # theta_T lags by most of a turn per turn of theta_D


def test_double_shearing_i_tends_to_minus_90_as_phi_to_0():
    means = [classify(ds(p)).mean_i for p in (20.0, 10.0, 5.0, 1.0)]
    assert np.all(np.diff(means) > 0)  # |i| shrinks as phi falls
    assert means[-1] == pytest.approx(-90.0, abs=1.5)


def test_double_shearing_phi20_window_mean():
    assert mean_deviation("double-shearing", phi=20.0) == pytest.approx(-120.70, abs=0.01)


# --- section 4.4: revised, phi = 35: h <= 1 slipping, h >= 1.5 locked, |i| -> 0 as h grows ---
@pytest.mark.parametrize("h", [0.5, 1.0])
def test_revised_small_h_slips(h):
    c = classify(rds(h))
    assert c.state == "slipping" and c.slips >= 1


@pytest.mark.parametrize("h", [1.5, 2.0, 3.0, 10.0])
def test_revised_large_h_locked_between_0_and_minus_45(h):
    c = classify(rds(h))
    assert c.state == "locked" and c.slips == 0
    assert -45.0 < c.mean_i < 0.0


def test_revised_i_shrinks_to_zero_as_h_grows():
    hs = np.array([1.5, 2.0, 3.0, 5.0, 10.0, 50.0, 200.0])
    m = mean_deviation(phi=35.0, h=hs)
    assert m.shape == hs.shape
    assert np.all(np.diff(m) > 0) and np.all(m < 0)
    assert abs(m[-1]) < 0.3


def test_revised_h2_about_minus_25():
    # "The predicted deviation angle i ... is about -25 deg" (section 4.4)
    assert mean_deviation(phi=35.0, h=2.0) == pytest.approx(-23.734, abs=0.005)


def test_revised_h2_initial_angle_forgotten_after_75_deg():
    # Fig 4a: theta_T^0 matters only until about 75 deg of rotation
    b = rpam.solve_batch("revised-double-shearing", phi=35.0, h=2.0,
                         theta0=[0.0, 22.5, 45.0, 67.5, 90.0], n_points=N)
    rot = rpam.rotation_of(b[0])
    spread = np.ptp(np.asarray(b.theta_T), axis=0)
    at = lambda k: spread[np.searchsorted(rot, k)]  # noqa: E731
    assert at(0.0) == pytest.approx(90.0)
    assert 3.0 < at(75.0) < 7.0  # the curves have all but merged by 75 deg
    assert at(180.0) < 0.5 and at(355.0) < 0.01


def test_double_shearing_initial_angle_matters_throughout():
    # Fig 2a: in the double-shearing model theta_T^0 "affects the whole variation"
    b = rpam.solve_batch("double-shearing", phi=35.0, theta0=[0.0, 22.5, 45.0, 67.5, 90.0], n_points=N)
    rot = rpam.rotation_of(b[0])
    spread = np.ptp(np.asarray(b.theta_T), axis=0)
    assert spread[rot > 120.0].min() > 60.0


def test_mean_deviation_broadcasts_and_matches_window_mean():
    m = mean_deviation(phi=[30.0, 35.0], h=[[2.0], [3.0]])
    assert m.shape == (2, 2)
    r = solve("revised-double-shearing", phi=30.0, h=3.0, t_end=40.0, n_points=2401)
    assert m[1, 0] == pytest.approx(rpam.window_mean_i(r), abs=1e-9)


def test_mean_deviation_euler_agrees_with_adaptive():
    e = mean_deviation(phi=35.0, h=2.0, method="euler", dt=2e-4)
    assert e == pytest.approx(mean_deviation(phi=35.0, h=2.0), abs=0.02)


# --- section 4.5: Cosserat-type, phi = 30: piecewise linear, i = 0 at 45, 135, ... deg ---
def test_cosserat_phi30_piecewise_linear_and_coaxial_at_odd_45():
    r = solve("cosserat", phi=30.0, n_points=1441)  # samples every 0.25 deg of rotation
    rot = rpam.rotation_of(r)
    th, thD = np.asarray(r.theta_T), np.asarray(r.theta_D)
    for k in (45.0, 135.0, 225.0, 315.0):
        j = int(np.argmin(np.abs(rot - k)))
        assert rot[j] == pytest.approx(k)
        assert float(r.i[j]) == pytest.approx(0.0, abs=1e-6)
    # theta_T = 2 theta_D (mod 180) where i changes, or constant -90, -270 deg (eqs 39, 40)
    slope = np.gradient(th, thD)
    inner = np.abs(np.mod(rot + 45.0, 90.0) - 45.0) > 2.0  # away from the corners
    assert np.all(np.isclose(slope[inner], 2.0, atol=1e-6) | np.isclose(slope[inner], 0.0, atol=1e-6))
    flat = np.isclose(slope, 0.0, atol=1e-6) & inner
    assert set(np.round(th[flat]).astype(int)) == {-90, -270}
    c = classify(r)
    assert c.state == "locked" and c.spread_i == pytest.approx(90.0, abs=1e-3)


@pytest.mark.parametrize("phi", [10.0, 20.0, 30.0])
def test_cosserat_mean_i_zero_over_whole_periods(phi):
    # "the averaged deviation angle ... tends to be zero at each full period of 180 deg"
    assert mean_deviation("cosserat", phi=phi, window=(0.0, 360.0)) == pytest.approx(0.0, abs=1e-3)


def test_cosserat_no_solution_beyond_30():
    r = solve("cosserat", phi=35.0, n_points=N)
    with pytest.raises(ParameterError, match="real"):
        classify(r)


# --- the classifier's own contract -----------------------------------------------------
def test_response_fields_and_threshold_meaning():
    c = classify(rds(2.0, t_end=40.0))
    assert isinstance(c, rpam.Response) and c.locked
    assert c.periods == 3 and c.rotation_deg == (120.0, pytest.approx(720.0))
    assert c.last_period_change < 0.1 and abs(c.drift_deg_per_turn) < 0.1
    with pytest.raises(Exception):
        c.state = "slipping"  # frozen


def test_classifier_threshold_is_a_parameter():
    r = rds(1.5)  # locked, still converging: i changes by ~5 deg over a period
    assert classify(r).state == "locked"
    assert classify(r, threshold_deg=1.0).state == "slipping"


def test_classifier_needs_a_period_after_the_transient():
    with pytest.raises(ParameterError, match="forcing period"):
        classify(rds(2.0, t_end=15.0))  # 270 deg < 120 + 180
    assert classify(rds(2.0, t_end=15.0), transient_deg=60.0).state == "locked"


def test_classifier_refuses_band_and_simple_shear():
    with pytest.raises(ParameterError, match="band"):
        classify(solve("free-rotating", phi=35.0, n_points=N))
    with pytest.raises(ParameterError, match="flow"):
        classify(solve("revised-double-shearing", phi=35.0, h=2.0, flow="simple-shear",
                       gamma_dot=1.0, n_points=N))


def test_window_errors():
    with pytest.raises(ParameterError, match="window"):
        mean_deviation(phi=35.0, h=2.0, window=(300.0, 100.0))
    with pytest.raises(ParameterError, match="omega"):
        mean_deviation(phi=35.0, h=2.0, omega=0.0)


def test_duration_follows_the_window():
    # 720 deg at omega = 0.1 pi is 40 s; 360 deg at 0.2 pi is 10 s: the same i(rotation) when
    # A / omega is kept (docs/theory.md: i depends on b = A / omega, not on A and omega apart)
    m1 = mean_deviation(phi=35.0, h=2.0, window=(120.0, 360.0))
    m2 = mean_deviation(phi=35.0, h=2.0, window=(120.0, 360.0), A=0.08 * math.pi, omega=0.2 * math.pi)
    assert m1 == pytest.approx(m2, abs=1e-6)


def test_strain_at_the_coaxial_points_of_fig5():
    # eq (37), E11 = -E22 = E12 = A / 2 omega where i = 0, holds at 45, 225 deg of rotation;
    # at 135, 315 deg E12 = -A / 2 omega (REPRODUCTION.md, Fig 5)
    r = solve("coaxial", t_end=20.0, n_points=1441)
    rot = rpam.rotation_of(r)
    half = r.params["A"] / (2 * r.params["omega"])
    for k, sign in ((45.0, 1), (135.0, -1), (225.0, 1), (315.0, -1)):
        j = int(np.argmin(np.abs(rot - k)))
        assert r.E_alpha[j] / 2 == pytest.approx(half, abs=1e-12)
        assert r.E_beta[j] / 2 == pytest.approx(sign * half, abs=1e-12)
