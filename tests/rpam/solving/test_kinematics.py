"""Identities of the designed velocity field, eqs (8)-(15), and of simple shear."""

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from rpam import Flow, RPAMFlow, SimpleShearFlow

RNG = np.random.default_rng(20261212)
CASES = [(float(A), float(w)) for A, w in zip(RNG.uniform(0.01, 2.0, 6), RNG.uniform(0.05, 3.0, 6))]


def velocity(A, w, X1, X2, t):
    """Eq (8), written out independently of rpam."""
    return 2 * A * X2 * np.cos(2 * w * t) + A * X1 * np.sin(2 * w * t), -A * X2 * np.sin(2 * w * t)


@pytest.mark.parametrize("A,w", CASES)
def test_rates_are_the_symmetric_and_skew_parts_of_the_velocity_gradient(A, w):
    # eq (3) by central differences of eq (8); the field is linear, so differences are exact
    t = np.linspace(0, 7, 29)
    eps = 1e-3
    dV1_dX1 = (velocity(A, w, eps, 0, t)[0] - velocity(A, w, -eps, 0, t)[0]) / (2 * eps)
    dV1_dX2 = (velocity(A, w, 0, eps, t)[0] - velocity(A, w, 0, -eps, t)[0]) / (2 * eps)
    dV2_dX1 = (velocity(A, w, eps, 0, t)[1] - velocity(A, w, -eps, 0, t)[1]) / (2 * eps)
    dV2_dX2 = (velocity(A, w, 0, eps, t)[1] - velocity(A, w, 0, -eps, t)[1]) / (2 * eps)
    D11, D22, D12, W12 = RPAMFlow(A, w).rates(t)
    np.testing.assert_allclose(D11, dV1_dX1, atol=1e-12)
    np.testing.assert_allclose(D22, dV2_dX2, atol=1e-12)
    np.testing.assert_allclose(D12, 0.5 * (dV1_dX2 + dV2_dX1), atol=1e-12)
    np.testing.assert_allclose(W12, 0.5 * (dV1_dX2 - dV2_dX1), atol=1e-12)
    np.testing.assert_array_equal(D11 + D22, 0.0)  # isochoric, eq (11)


@pytest.mark.parametrize("A,w", CASES)
def test_strain_is_the_time_integral_of_the_rate_and_both_paths_are_circles(A, w):
    flow = RPAMFlow(A, w)
    t = np.linspace(0, 2 * math.pi / w, 20001)
    D11, D22, D12, _ = flow.rates(t)
    E11, E22, E12 = flow.strain(t)
    for E, D in ((E11, D11), (E22, D22), (E12, D12)):  # eq (2)/(10)
        np.testing.assert_allclose(E, cumulative_trapezoid(D, t, initial=0), atol=1e-6 * A / w)
    np.testing.assert_allclose(E11 + E22, 0.0, atol=1e-15)
    Ea, Eb, Da, Db = flow.deviators(t)
    np.testing.assert_allclose((Ea - A / w) ** 2 + Eb**2, (A / w) ** 2, rtol=1e-12)  # (13a)
    np.testing.assert_allclose(Da**2 + Db**2, 4 * A**2, rtol=1e-12)  # (13b)


@pytest.mark.parametrize("A,w", CASES)
def test_principal_angles_rotate_linearly(A, w):
    flow = RPAMFlow(A, w)
    t = np.linspace(1e-3, 3 * math.pi / w, 777)  # t > 0: at t = 0, E = 0 and theta_E is (15d)
    # the generic definition (7b) from the tensors against the closed form (14b)
    np.testing.assert_allclose(Flow.theta_D(flow, t), math.pi / 4 - w * t, atol=1e-12)
    np.testing.assert_array_equal(flow.theta_D(t), math.pi / 4 - w * t)
    np.testing.assert_array_equal(flow.theta_E(t), math.pi / 4 - w * t / 2)
    # (7a, b) as written, tan 2 theta = beta / alpha, hold for the closed forms (14a, b).
    # (theta_E is only defined modulo 90 deg by (7a): where E passes through 0, at
    # wt = n pi, the major and minor strain axes swap; (14a) follows the axis continuously.)
    Ea, Eb, Da, Db = flow.deviators(t)
    thE, thD = flow.theta_E(t), flow.theta_D(t)
    np.testing.assert_allclose(np.sin(2 * thE) * Ea - np.cos(2 * thE) * Eb, 0, atol=1e-12 * A / w)
    np.testing.assert_allclose(np.sin(2 * thD) * Da - np.cos(2 * thD) * Db, 0, atol=1e-12 * A)
    # and (14b) is the major axis: D projected on it is +A
    np.testing.assert_allclose(np.cos(2 * thD) * Da + np.sin(2 * thD) * Db, 2 * A, rtol=1e-12)


def test_initial_state_eq15():
    flow = RPAMFlow(0.04 * math.pi, 0.1 * math.pi)
    D11, D22, D12, W12 = flow.rates(0.0)
    assert (D11, D22) == (0.0, -0.0) and D12 == W12 == 0.04 * math.pi
    assert all(float(e) == 0.0 for e in flow.strain(0.0))
    assert flow.theta_D(0.0) == flow.theta_E(0.0) == math.pi / 4


def test_steady_pure_shear_is_the_omega_to_zero_limit():
    t = np.linspace(0, 5, 11)
    E11, _, E12 = RPAMFlow(0.3, 0.0).strain(t)
    np.testing.assert_allclose(E11, 0.0, atol=0)
    np.testing.assert_allclose(E12, 0.3 * t, rtol=1e-15)
    E11s, _, E12s = RPAMFlow(0.3, 1e-9).strain(t)
    np.testing.assert_allclose(E12s, E12, rtol=1e-12)
    np.testing.assert_allclose(E11s, 0.0, atol=1e-8)


def test_simple_shear_kinematics():
    g = 0.7
    flow = SimpleShearFlow(g)
    t = np.linspace(0, 3, 7)
    D11, D22, D12, W12 = flow.rates(t)
    np.testing.assert_array_equal(D11, 0.0)
    np.testing.assert_array_equal(D22, 0.0)
    np.testing.assert_array_equal(D12, g / 2)
    np.testing.assert_array_equal(W12, g / 2)
    np.testing.assert_allclose(flow.strain(t)[2], g * t / 2)
    np.testing.assert_allclose(Flow.theta_D(flow, t), math.pi / 4)
    np.testing.assert_allclose(flow.theta_D(t), math.pi / 4)
    np.testing.assert_allclose(SimpleShearFlow(-g).theta_D(t), -math.pi / 4)
