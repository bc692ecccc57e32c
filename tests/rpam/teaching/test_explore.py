"""rpam._teaching.explore: what the explorer shows, checked against the solver itself."""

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


# --- the explorer's view under every flow ---------------------------------------------------
FLOW_CASES = {
    "simple-shear": dict(gamma_dot=0.1),
    "pure-shear": dict(rate=0.1, angle=10.0),
    "cyclic-simple-shear": dict(gamma_amplitude=0.05, gamma_dot=0.01, shape="sine"),
}


@pytest.mark.parametrize("flow", sorted(FLOW_CASES))
def test_explore_under_a_flow_equals_solve(flow):
    """Each curve of a view under a flow is solve's under the same flow, bit for bit, and
    the strain path is that flow's (not the RPAM circle)."""
    kw = FLOW_CASES[flow]
    x = explore(["double-shearing", "revised-double-shearing", "coaxial"], flow=flow, t_end=30.0, **kw)
    for m in x.models:
        want = rpam.solve(m, phi=35.0 if m != "coaxial" else None, h=2.0 if m.startswith("revised") else None,
                          t_end=30.0, flow=flow, **kw)
        got = x.result(m)
        assert got.flow == flow
        assert np.array_equal(got.theta_T.filled(np.nan), want.theta_T.filled(np.nan), equal_nan=True)
    assert x.params["flow"] == flow and all(x.params[k] == v for k, v in kw.items())
    assert x.flow.flow == flow
    ref = rpam.solve("coaxial", t_end=30.0, flow=flow, **kw)
    assert np.array_equal(x.flow.E_alpha, ref.E_alpha) and np.array_equal(x.flow.E_beta, ref.E_beta)
    assert x.bounds[0].flow == flow


def test_explore_table_flow_is_read_once_per_content(tmp_path):
    """A view of a table flow solves every model with the table (checked once per content:
    the same bytes are parsed once), and its strain path is the table's."""
    t = np.linspace(0.0, 10.0, 101)
    L = np.zeros((t.size, 4))
    L[:, 1] = 0.1  # simple shear, L12 = gamma_dot
    path = tmp_path / "L.csv"
    rows = "\n".join(",".join(repr(float(v)) for v in (a, *row)) for a, row in zip(t, L))
    path.write_text("t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s\n" + rows + "\n")
    x = explore(["double-shearing", "coaxial"], flow="table", flow_file=str(path), t_end=10.0)
    ss = explore(["double-shearing", "coaxial"], flow="simple-shear", gamma_dot=0.1, t_end=10.0)
    assert np.allclose(x.result("double-shearing").theta_T, ss.result("double-shearing").theta_T, atol=1e-8)
    assert np.allclose(x.flow.E_beta, ss.flow.E_beta, atol=1e-12)
    assert x.params["flow_file"] == str(path) and len(x.params["flow_file_sha256"]) == 64
    assert rpam.read_table(path) is rpam.read_table(path)  # parsed once for the same bytes
    with pytest.raises(ParameterError, match="t_end <= 10.0 s, the last time of flow_file"):
        explore(["coaxial"], flow="table", flow_file=str(path), t_end=11.0)


@pytest.mark.parametrize("kwargs, name, text", [
    (dict(flow="pure-shear", rate=0.1, rotation=360.0), "rotation", "only with flow='rpam'"),
    (dict(flow="pure-shear"), "rate", "required with flow='pure-shear'"),
    (dict(flow="simple-shear", gamma_dot=0.1, rate=0.2), "rate", "only with flow='pure-shear'"),
    (dict(flow="no-such-flow"), "flow", "rpam"),
    (dict(flow="cyclic-simple-shear", gamma_dot=0.01, gamma_amplitude=0.05, shape="square"), "shape", "triangle"),
    (dict(flow="table", flow_file="/nonexistent/L.csv"), "flow_file", "no such file"),
    (dict(flow="simple-shear", gamma_dot=100.0, t_end=200.0), "t_end", "gamma_dot or h"),
])
def test_explore_refuses_a_bad_flow_naming_the_parameter(kwargs, name, text):
    with pytest.raises(ParameterError) as err:
        explore(["double-shearing"], **kwargs)
    assert err.value.name == name and text in str(err.value)


def test_explore_a_table_that_changes_volume_draws_the_dilatant_models_only(tmp_path):
    path = tmp_path / "dil.csv"
    path.write_text("t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s\n0,0.002,0.05,0,0\n20,0.002,0.05,0,0\n")
    x = explore(["double-shearing", "coaxial", "free-rotating"], flow="table", flow_file=str(path), chi=5.0)
    assert x.models == ("double-shearing",) and tuple(x.bounds) == ()
    assert sum("not drawn: the table changes volume" in n for n in x.notes) == 2
    r = rpam.solve("double-shearing", phi=35.0, chi=5.0, flow="table", flow_file=str(path))
    assert np.array_equal(x.result("double-shearing").eps_v, r.eps_v)
    with pytest.raises(ParameterError, match="a model with a dilatant form"):
        explore(["coaxial"], flow="table", flow_file=str(path), chi=5.0)
    with pytest.raises(ParameterError, match="isochoric"):
        explore(["double-shearing"], flow="table", flow_file=str(path))


def test_a_view_of_a_table_reads_the_file_once(tmp_path, monkeypatch):
    """The view builds the flow once and hands the same table to every model's solve (the
    file is not read again for each model, nor for the band's bounds)."""
    import rpam._solving.flows as F

    path = tmp_path / "L.csv"
    path.write_text("t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s\n0,0,0.05,0,0\n20,0,0.05,0,0\n")
    calls = []
    real = F.read_table
    monkeypatch.setattr(F, "read_table", lambda *a, **k: calls.append(a) or real(*a, **k))
    x = explore(["double-shearing", "revised-double-shearing", "coaxial"], flow="table", flow_file=str(path))
    assert len(calls) == 1 and len(x.curves) == 3 and len(x.bounds) == 1
    assert x.result("coaxial").params["flow_file_sha256"] == real(path).sha256


def test_a_table_with_a_trace_passed_as_an_object_is_refused_by_row(tmp_path):
    path = tmp_path / "dil.csv"
    path.write_text("t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s\n0,0,0.05,0,0\n20,0.002,0.05,0,0\n")
    fl = rpam.read_table(path, isochoric=False)
    assert not fl.isochoric and rpam.read_table(tmp_path / "dil.csv", isochoric=False) is fl
    with pytest.raises(ParameterError, match=r"row 2 \(line 3\)"):
        rpam.solve("coaxial", flow=fl, t_end=10)
    r = rpam.solve("double-shearing", phi=35, chi=5, flow=fl, t_end=10)
    assert r.flow == "table" and r.params["flow_file_sha256"] == fl.sha256
