"""The flow's samples are computed once per flow and time grid and shared (rpam._solving.solve)."""

import numpy as np
import pytest

import rpam
from rpam._solving import solve as _solve

FIELDS = ("theta_D", "theta_E", "E_alpha", "E_beta", "D_alpha", "D_beta")


@pytest.fixture(autouse=True)
def _empty():
    _solve._samples.clear()
    yield
    _solve._samples.clear()


def test_models_and_parameters_share_one_set_of_read_only_samples():
    a = rpam.solve("double-shearing", phi=30, theta0=10)
    b = rpam.solve("revised-double-shearing", phi=40, h=2, theta0=0)
    c = rpam.solve("cosserat", phi=35, theta0=0)
    for name in FIELDS:
        arr = getattr(a, name)
        assert getattr(b, name) is arr and getattr(c, name) is arr
        assert not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[0] = 1.0
    assert len(_solve._samples) == 1


def test_shared_samples_equal_a_fresh_computation_and_the_closed_form():
    first = rpam.solve("double-shearing", phi=30)
    _solve._samples.clear()
    fresh = rpam.solve("double-shearing", phi=35)
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(first, name), getattr(fresh, name))
    A, w, t = first.params["A"], first.params["omega"], first.t
    np.testing.assert_allclose(first.theta_D, np.degrees(np.pi / 4 - w * t), atol=1e-12)  # eq 14
    np.testing.assert_allclose(first.D_alpha, 2 * A * np.sin(2 * w * t), atol=1e-15)  # eq 9
    np.testing.assert_allclose(first.E_beta, A / w * np.sin(2 * w * t), atol=1e-15)  # eq 10


def test_a_different_flow_or_grid_gets_its_own_samples():
    base = rpam.solve("double-shearing", phi=30)
    other_A = rpam.solve("double-shearing", phi=30, A=2 * base.params["A"])
    other_t = rpam.solve("double-shearing", phi=30, t_end=10)
    other_n = rpam.solve("double-shearing", phi=30, n_points=501)
    shear = rpam.solve("double-shearing", phi=30, flow="simple-shear", gamma_dot=1.0)
    assert len(_solve._samples) == 5
    np.testing.assert_allclose(other_A.D_beta, 2 * base.D_beta)
    assert other_t.theta_D[-1] == pytest.approx(45 - np.degrees(base.params["omega"] * 10))
    assert other_n.theta_D.size == 501
    np.testing.assert_array_equal(shear.theta_D, np.full(base.t.size, 45.0))


def test_minus_zero_is_not_zero():
    """Keys are the parameters' bits: a flow given omega = -0.0 is not served 0.0's arrays."""
    from rpam._solving.flows import RPAMFlow

    t = np.linspace(0, 1, 5)
    p = _solve._flow_samples(RPAMFlow(A=1.0, omega=0.0), t)
    m = _solve._flow_samples(RPAMFlow(A=1.0, omega=-0.0), t)
    assert p is not m and len(_solve._samples) == 2


def test_the_cache_is_bounded_and_long_grids_are_not_kept():
    for k in range(_solve.FLOW_SAMPLES_KEPT + 4):
        rpam.solve("coaxial", t_end=1.0 + k)
    assert len(_solve._samples) == _solve.FLOW_SAMPLES_KEPT
    _solve._samples.clear()
    long = rpam.solve("coaxial", n_points=_solve.FLOW_SAMPLES_MAX_POINTS + 1)
    assert len(_solve._samples) == 0 and not long.theta_D.flags.writeable


def test_a_view_of_the_explorer_solves_the_flow_once():
    x = rpam.explore(["double-shearing", "revised-double-shearing", "cosserat", "coaxial",
                      "free-rotating"])
    arrays = {id(r.theta_D) for rows in x.curves.values() for r in rows}
    assert len(arrays) == 1 and len(_solve._samples) == 1


def test_kept_holds_the_last_few_by_exact_key():
    """rpam._solving.kept.Kept, the store of the flow samples, F(t) and parsed tables: the least
    recently used goes first, and a hit makes an entry the most recent."""
    from rpam._solving.kept import Kept

    k = Kept(2)
    a, b, c = object(), object(), object()
    k.put("a", a)
    k.put("b", b)
    assert k.get("a") is a  # a is now the most recent
    k.put("c", c)
    assert k.get("b") is None and k.get("a") is a and k.get("c") is c and len(k) == 2
