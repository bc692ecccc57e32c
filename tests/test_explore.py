"""rpam._explore: what the explorer shows, checked against the solver itself."""

import math

import numpy as np
import pytest

import rpam
from rpam import ParameterError, explore, state_at, t_end_for_rotation

ALL = ("double-shearing", "revised-double-shearing", "cosserat", "coaxial", "free-rotating")


def test_t_end_for_rotation_one_turn_is_the_papers_20_s():
    assert t_end_for_rotation(360.0) == pytest.approx(20.0, rel=1e-14)
    assert t_end_for_rotation(720.0, omega=-0.1 * math.pi) == pytest.approx(40.0, rel=1e-14)
    r = rpam.solve("coaxial", t_end=t_end_for_rotation(720.0))
    assert float(rpam.rotation_of(r)[-1]) == pytest.approx(720.0, rel=1e-12)


@pytest.mark.parametrize("bad", [0.0, -5.0, float("nan"), float("inf"), "90"])
def test_t_end_for_rotation_refuses(bad):
    with pytest.raises(ParameterError) as e:
        t_end_for_rotation(bad)
    assert e.value.name == "rotation"


def test_t_end_for_rotation_needs_a_turning_field():
    with pytest.raises(ParameterError) as e:
        t_end_for_rotation(90.0, omega=0.0)
    assert e.value.name == "omega"


def test_explore_single_curves_equal_solve():
    x = explore(ALL, phi=35.0, h=2.0, theta0=45.0)
    assert x.models == ALL
    ds = rpam.solve("double-shearing", phi=35.0, theta0=45.0)
    rv = rpam.solve("revised-double-shearing", phi=35.0, h=2.0, theta0=45.0)
    assert np.array_equal(x.result("double-shearing").theta_T, ds.theta_T)
    assert np.array_equal(x.result("revised-double-shearing").theta_T, rv.theta_T)
    assert x.to_csv("double-shearing") == ds.to_csv()
    assert x.to_csv("revised-double-shearing") == rv.to_csv()
    assert x.to_csv("cosserat") == rpam.solve("cosserat", phi=35.0).to_csv()
    assert x.to_csv("free-rotating") == rpam.solve("free-rotating", phi=35.0).to_csv()
    # Cosserat has no real solution over part of the run at phi = 35 deg: said, not hidden.
    assert any("Cosserat" in n and "no real solution" in n for n in x.notes)
    # the readout is window_mean_i of the same curve
    (v, mean, msg), = x.mean_i["revised-double-shearing"]
    assert msg == "ok" and mean == rpam.window_mean_i(rv, (120.0, 360.0))
    assert x.mean_i["cosserat"][0][1] is None


def test_explore_family_is_one_batch_per_model():
    vals = [0.0, 22.5, 45.0]
    x = explore(ALL, phi=35.0, family="theta0", values=vals)
    assert len(x.curves["double-shearing"]) == 3
    assert len(x.curves["cosserat"]) == 1  # independent of theta0
    assert len(x.curves["coaxial"]) == 1
    b = rpam.solve_batch("double-shearing", phi=35.0, theta0=vals)
    assert x.to_csv("double-shearing") == b.to_csv(vary="theta0")
    x = explore(["revised-double-shearing", "double-shearing"], family="h", values=[1.0, 2.0])
    assert len(x.curves["revised-double-shearing"]) == 2
    assert len(x.curves["double-shearing"]) == 1
    x = explore(["free-rotating"], family="phi", values=[10.0, 20.0])
    assert len(x.bounds) == 2


def test_explore_errors_are_the_solvers():
    with pytest.raises(ParameterError) as e:
        explore(["double-shearing"], phi=95.0)
    assert e.value.name == "phi"
    with pytest.raises(rpam.ParameterError) as e2:
        rpam.solve("double-shearing", phi=95.0)
    assert str(e.value) == str(e2.value)
    with pytest.raises(ParameterError) as e:
        explore(["revised-double-shearing"], family="h", values=[1.0, -3.0])
    assert e.value.name == "h"
    with pytest.raises(ParameterError) as e:
        explore(["double-shearing"], phi=float("nan"))
    assert e.value.name == "phi"


def test_explore_keeps_the_server_interactive():
    with pytest.raises(ParameterError) as e:
        explore(["double-shearing"], method="euler", dt=1e-7)
    assert e.value.name == "dt"
    with pytest.raises(ParameterError) as e:
        explore(["coaxial"], t_end=1e5)
    assert e.value.name == "t_end"
    import time

    t = time.perf_counter()
    with pytest.raises(ParameterError) as e:  # refused before any solve
        explore(["double-shearing", "revised-double-shearing"], phi=1.5, t_end=1000.0,
                family="theta0", values=list(range(0, 120, 10)))
    assert e.value.name == "t_end" and "explorer" in str(e.value)
    assert time.perf_counter() - t < 0.5
    # the paper's settings are far inside the bound, and the solver still names bad inputs
    explore(["double-shearing", "revised-double-shearing"], family="h", values=[0.5, 10.0])
    with pytest.raises(ParameterError) as e:
        explore(["double-shearing"], phi=0.0)
    assert e.value.name == "phi"


def test_explore_without_models_still_has_the_strain_path():
    x = explore([])
    assert x.curves == {}
    assert np.array_equal(x.flow.E_alpha, rpam.solve("coaxial").E_alpha)


def test_state_at_is_the_nearest_sample():
    r = rpam.solve("cosserat", phi=35.0)
    s = state_at(r, 3.3004)
    k = s["index"]
    assert r.t[k] == pytest.approx(3.3)
    assert s["E_alpha"] == r.E_alpha[k] and s["theta_D"] == r.theta_D[k]
    masked = int(np.flatnonzero(~r.valid)[0])
    assert state_at(r, r.t[masked])["theta_T"] is None
    assert state_at(r, -1.0)["index"] == 0 and state_at(r, 1e9)["index"] == r.t.size - 1


def test_band_deviation_is_plus_minus_half_phi():
    lo, hi = rpam.band_deviation(rpam.solve("free-rotating", phi=35.0))
    assert np.allclose(lo, -17.5) and np.allclose(hi, 17.5)
