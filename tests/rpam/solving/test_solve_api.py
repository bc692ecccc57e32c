"""The Python API: validation, immutability, batch = loop, CSV round trip, doctests."""

import doctest
import importlib
import math

import numpy as np
import pytest

import rpam
from rpam import ParameterError

BAD = [
    # (kwargs, parameter named in the error)
    (dict(model="double-shearing", phi=-5), "phi"),
    (dict(model="double-shearing", phi=0), "phi"),
    (dict(model="double-shearing", phi=90.5), "phi"),
    (dict(model="double-shearing", phi=float("nan")), "phi"),
    (dict(model="double-shearing", phi="35"), "phi"),
    (dict(model="double-shearing", phi=True), "phi"),
    (dict(model="double-shearing"), "phi"),
    (dict(model="cosserat", phi=-1), "phi"),
    (dict(model="free-rotating", phi=91), "phi"),
    (dict(model="revised-double-shearing", phi=35), "h"),
    (dict(model="revised-double-shearing", phi=35, h=-0.5), "h"),
    (dict(model="revised-double-shearing", phi=35, h=1e4), "h"),
    (dict(model="revised-double-shearing", phi=35, h=float("inf")), "h"),
    (dict(model="double-shearing", phi=35, h=2), "h"),
    (dict(model="double-shearing", phi=35, theta0=1e9), "theta0"),
    (dict(model="double-shearing", phi=35, A=0), "A"),
    (dict(model="double-shearing", phi=35, A=-1), "A"),
    (dict(model="double-shearing", phi=35, A=1e6), "A"),
    (dict(model="double-shearing", phi=35, omega=1e3), "omega"),
    (dict(model="double-shearing", phi=35, t_end=0), "t_end"),
    (dict(model="double-shearing", phi=35, t_end=-3), "t_end"),
    (dict(model="double-shearing", phi=35, t_end=1e7), "t_end"),
    (dict(model="double-shearing", phi=35, n_points=1), "n_points"),
    (dict(model="double-shearing", phi=35, n_points=10**7), "n_points"),
    (dict(model="double-shearing", phi=35, n_points=10.5), "n_points"),
    (dict(model="double-shearing", phi=35, method="rk4"), "method"),
    (dict(model="double-shearing", phi=35, method="euler"), "dt"),
    (dict(model="double-shearing", phi=35, method="euler", dt=0), "dt"),
    (dict(model="double-shearing", phi=35, method="euler", dt=0.3), "dt"),  # 20 / 0.3 not whole
    (dict(model="double-shearing", phi=35, method="euler", dt=1e-8), "dt"),  # 2e9 steps
    (dict(model="double-shearing", phi=35, method="euler", dt=2e-3, n_points=7), "n_points"),
    (dict(model="double-shearing", phi=35, dt=2e-5), "dt"),
    (dict(model="cosserat", phi=20, method="euler", dt=1e-3), "method"),
    (dict(model="double-shearing", phi=35, flow="pure shear"), "flow"),  # pure-shear is a flow now
    (dict(model="double-shearing", phi=35, flow="simple-shear"), "gamma_dot"),
    (dict(model="double-shearing", phi=35, flow="simple-shear", gamma_dot=1, A=1), "A"),
    (dict(model="double-shearing", phi=35, gamma_dot=1), "gamma_dot"),
    (dict(model="revised-double-shearing", phi=1, h=1000, A=100, t_end=100), "t_end"),  # work cap
    (dict(model="spencer", phi=35), "model"),
]


@pytest.mark.parametrize("kw,name", BAD)
def test_every_validation_rule_names_the_parameter(kw, name):
    kw = dict(kw)
    model = kw.pop("model")
    with pytest.raises(ParameterError) as exc:
        rpam.solve(model, **kw)
    assert exc.value.name == name
    assert str(exc.value).startswith(f"{name} = ")
    assert "\n" not in str(exc.value)


def test_error_message_names_value_and_range():
    with pytest.raises(ParameterError, match=r"^phi = -5 is not allowed: 1e-06 <= phi <= 90 \[deg\]$"):
        rpam.solve("double-shearing", phi=-5)
    with pytest.raises(ParameterError, match=r"or exactly -1"):
        rpam.solve("revised-double-shearing", phi=35, h=-2)


def test_batch_rejects_any_bad_element():
    with pytest.raises(ParameterError) as exc:
        rpam.solve_batch("double-shearing", phi=[10, 20, float("nan")])
    assert exc.value.name == "phi"


def test_result_is_immutable():
    r = rpam.solve("double-shearing", phi=35, n_points=11)
    with pytest.raises(AttributeError):
        r.theta_T = None
    with pytest.raises(ValueError):
        r.t[0] = 1.0
    with pytest.raises(ValueError):
        r.theta_T.data[0] = 1.0
    with pytest.raises(TypeError):
        r.params["phi"] = 1.0
    assert r.params["phi"] == 35.0 and r.params["A"] == 0.04 * math.pi
    assert r.stats.method == "adaptive" and r.stats.nfev > 0 and r.stats.rtol == 1e-12


@pytest.mark.parametrize("method,kw", [("euler", {"dt": 1e-3}), ("adaptive", {})])
@pytest.mark.parametrize("model,extra", [("double-shearing", {}),
                                         ("revised-double-shearing", {"h": [0.5, 1.5, 2, 7]})])
def test_batch_equals_a_loop_of_single_solves(method, kw, model, extra):
    phis = np.array([[10.0], [35.0], [60.0]])
    th0 = [0.0, 45.0, 90.0, 130.0]
    batch = rpam.solve_batch(model, phi=phis, theta0=th0, method=method, **kw, **extra)
    assert batch.theta_T.shape == (12, 2001) and len(batch) == 12
    k = 0
    for p in phis.ravel():
        for j, t0 in enumerate(th0):
            h = extra.get("h", [None] * 4)[j]
            one = rpam.solve(model, phi=p, theta0=t0, h=h, method=method, **kw)
            assert batch[k].params["phi"] == p and batch[k].params["theta0"] == t0
            # each trajectory has its own steps (adaptive too): the same numbers bit for bit
            np.testing.assert_array_equal(batch.theta_T[k], one.theta_T)
            k += 1


def test_batch_of_explicit_models():
    b = rpam.solve_batch("cosserat", phi=[10, 20, 30, 40])
    assert [r.success for r in b] == [True, True, True, False]
    band = rpam.solve_batch("free-rotating", phi=[10, 35])
    np.testing.assert_allclose(band.theta_T_upper - band.theta_T_lower,
                                  np.array([[10.0], [35.0]]) * np.ones((1, 2001)), rtol=1e-14)


@pytest.mark.parametrize("model,kw", [
    ("double-shearing", dict(phi=35, method="euler", dt=2e-4)),
    ("revised-double-shearing", dict(phi=35, h=2.0)),
    ("cosserat", dict(phi=35)),
    ("free-rotating", dict(phi=35)),
    ("coaxial", {}),
    ("double-shearing", dict(phi=35, flow="simple-shear", gamma_dot=0.3)),
])
def test_csv_round_trip_is_exact(model, kw, tmp_path):
    r = rpam.solve(model, **kw)
    path = tmp_path / "out.csv"
    text = r.to_csv(path)
    assert path.read_text() == text
    meta, cols = rpam.read_csv(path)
    assert meta["model"] == model and meta["rpam"] == rpam.__version__
    assert meta["phi_deg"] == r.params["phi"] and meta["A_per_s"] == r.params["A"]
    assert meta["commands"] == [r.command()]
    for name, arr in r.columns().items():
        got = cols[name]
        if isinstance(arr, np.ma.MaskedArray):
            np.testing.assert_array_equal(np.ma.getmaskarray(got), np.ma.getmaskarray(arr))
            ok = ~np.ma.getmaskarray(arr)
            assert np.array_equal(np.asarray(got)[ok], arr.data[ok])  # bit-exact doubles
        else:
            assert np.array_equal(got, arr)
    header = text.splitlines()[len([ln for ln in text.splitlines() if ln.startswith("#")])]
    if model == "free-rotating":
        assert header == "t_s,theta_D_deg,theta_E_deg,E_alpha,E_beta,theta_T_lower_deg,theta_T_upper_deg"
    else:
        assert header == "t_s,theta_D_deg,theta_E_deg,E_alpha,E_beta,theta_T_deg,i_deg"


def test_family_csv_has_a_leading_column_and_one_command_per_curve():
    b = rpam.solve_batch("revised-double-shearing", phi=35, h=[1.0, 2.0], n_points=5)
    text = b.to_csv()
    meta, cols = rpam.read_csv(text)
    np.testing.assert_array_equal(cols["h"], [1.0] * 5 + [2.0] * 5)
    np.testing.assert_array_equal(cols["theta_T_deg"][5:], b.theta_T[1])
    assert len(meta["commands"]) == 2 and "--h 2.0" in meta["commands"][1]
    assert meta["varied"] == "h" and meta["phi_deg"] == 35.0


def test_metadata_names_every_parameter_with_its_unit():
    text = rpam.solve("double-shearing", phi=35, method="euler", dt=2e-5).to_csv()
    for key in ("model", "flow", "phi_deg", "theta0_deg", "A_per_s", "omega_rad_per_s",
                "t_end_s", "n_points", "method", "dt_s", "equations"):
        assert f"# {key}: " in text
    assert "# equations: (18b) -> (28); integrator: Euler (32)" in text


@pytest.mark.parametrize("name", ["rpam._solving.models", "rpam._solving.solve"])
def test_docstring_examples_run(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, extraglobs={"math": math})
    assert res.attempted > 0 and res.failed == 0


def test_public_surface_is_one_list_and_pulls_in_no_gui_package():
    import subprocess
    import sys

    assert set(rpam.__all__) <= set(dir(rpam))
    code = ("import sys, rpam; rpam.solve('double-shearing', phi=35, method='euler', dt=1e-3); "
            "print(sorted(m for m in ('panel', 'param', 'holoviews', 'bokeh') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
