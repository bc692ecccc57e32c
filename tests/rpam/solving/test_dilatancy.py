"""The dilatant forms of the models (chi, eqs 17, 25, and 34 with chi): chi = 0 is the
incompressible model bit for bit, eps_v against an independent integration, the sign of
the dilatancy, and the lock boundary with chi against direct runs."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import rpam
from rpam import ParameterError
from rpam._cli.main import main as cli

A, W = 0.04 * math.pi, 0.1 * math.pi


@pytest.mark.parametrize("model,kw", [
    ("double-shearing", dict(phi=35.0)),
    ("revised-double-shearing", dict(phi=35.0, h=2.0)),
    ("cosserat", dict(phi=25.0)),
    ("double-shearing", dict(phi=30.0, flow="simple-shear", gamma_dot=0.4, A=None, omega=None)),
    ("double-shearing", dict(phi=35.0, A=0.02 * math.pi, t_end=3.0, method="euler", dt=2e-5)),
])
def test_chi_zero_is_the_incompressible_model_bit_for_bit(model, kw):
    kw = {k: v for k, v in kw.items() if v is not None}
    plain = rpam.solve(model, **kw)
    zero = rpam.solve(model, chi=0.0, **kw)
    np.testing.assert_array_equal(zero.theta_T.data, plain.theta_T.data)
    np.testing.assert_array_equal(np.ma.getmaskarray(zero.theta_T), np.ma.getmaskarray(plain.theta_T))
    np.testing.assert_array_equal(zero.eps_v.filled(0.0), 0.0)
    assert plain.D_v is None and plain.eps_v is None and "D_v_per_s" not in plain.to_csv()
    if kw.get("method") == "euler":  # Table 1's row at dt = 2e-5, as the paper prints it
        assert round(float(zero.theta_T[-1]), 6) == 52.130525


def _independent(model, phi, chi, h=None, theta0=45.0, t_end=20.0, n=401):
    """(17b)/(25b) and (17a) written out here, integrated together by scipy."""
    p, c = math.radians(phi), math.radians(chi)
    k_rot = (1.0 if h is None else -h) * math.cos(c) / (2.0 * math.sin(p - c))
    k_vol = math.sin(c) / math.cos(p - c)

    def rhs(t, y):
        th = y[0]
        D11, D22, D12, W12 = A * math.sin(2 * W * t), -A * math.sin(2 * W * t), A * math.cos(2 * W * t), A * math.cos(2 * W * t)
        dth = k_rot * ((D11 - D22) * math.sin(2 * th) - 2 * D12 * math.cos(2 * th)) - W12
        dv = k_vol * ((D11 - D22) * math.cos(2 * th) + 2 * D12 * math.sin(2 * th))
        return [dth, dv]

    t = np.linspace(0.0, t_end, n)
    sol = solve_ivp(rhs, (0.0, t_end), [math.radians(theta0), 0.0], method="DOP853", t_eval=t,
                    rtol=1e-12, atol=1e-14)
    return t, np.degrees(sol.y[0]), sol.y[1]


@pytest.mark.parametrize("model,h,phi,chi", [("revised-double-shearing", 2.0, 35.0, 5.0),
                                             ("double-shearing", None, 35.0, 10.0),
                                             ("double-shearing", None, 15.0, 3.0)])
def test_eps_v_against_an_independent_integration(model, h, phi, chi):
    r = rpam.solve(model, phi=phi, h=h, chi=chi, n_points=4001)
    t, th, ev = _independent(model, phi, chi, h, n=4001)
    np.testing.assert_allclose(r.theta_T, th, atol=1e-8)
    np.testing.assert_allclose(r.eps_v, ev, atol=1e-9)
    # and D_v is eq (17a) at theta_T (rpam.volumetric_rate)
    Dv = rpam.volumetric_rate(r.theta_T, *rpam.RPAMFlow(A=A, omega=W).rates(r.t)[:3], phi, chi)
    np.testing.assert_allclose(r.D_v, Dv, rtol=1e-12, atol=1e-15)


def test_chi_positive_dilates_while_the_stress_axes_stay_near_the_strain_rate_axes():
    """The paper's D is extension positive (eq 3): with chi > 0 eq (17a) gives D11 + D22 > 0
    (dilation) exactly where |i| < 45 deg, the Mehrabadi & Cowin sense of dilatancy; the
    revised model at the paper's settings (i about -14 deg) dilates throughout, Spencer's at
    small phi (i beyond -90 deg's neighbourhood) contracts."""
    r = rpam.solve("revised-double-shearing", phi=35.0, h=2.0, chi=5.0)
    i = np.asarray(r.i)
    Dv = np.asarray(r.D_v)
    near = np.abs(((i + 90) % 180) - 90) < 44.9
    far = np.abs(((i + 90) % 180) - 90) > 45.1
    assert np.all(Dv[near] > 0) and np.all(Dv[far] < 0)
    assert np.all(Dv > 0) and np.all(np.diff(np.asarray(r.eps_v)) > 0)
    ds = rpam.solve("double-shearing", phi=5.0, chi=2.0, t_end=40.0)
    late = ds.t > 20
    assert np.all(np.asarray(ds.D_v)[late] < 0)  # i near -90 deg: contraction
    # simple shear, stress axes coaxial at the start (theta_T0 = 45 = theta_D): dilation
    ss = rpam.solve("revised-double-shearing", flow="simple-shear", gamma_dot=1.0, phi=35.0, h=2.0,
                    chi=5.0, t_end=0.01)
    assert float(ss.D_v[0]) == pytest.approx(math.sin(math.radians(5)) / math.cos(math.radians(30)), rel=1e-12)


@pytest.mark.parametrize("chi", [0.0, 5.0, 10.0])
def test_the_lock_boundary_with_chi_against_direct_runs(chi):
    """Double-shearing locks iff b cos(chi) / sin(phi - chi) >= a_c(b) (docs/theory.md §5):
    phi_c(chi) = chi + asin(b cos chi / a_c). Direct solves 0.3 deg either side of it:
    locked below, slipping above."""
    b = A / W
    ac = rpam.lock_boundary(b)
    phi_c = chi + math.degrees(math.asin(b * math.cos(math.radians(chi)) / ac))
    for phi, want in ((phi_c - 0.3, "locked"), (phi_c + 0.3, "slipping")):
        p = rpam.where("double-shearing", phi=phi, chi=chi)
        assert p.state == want, (chi, phi_c, phi, p)
        r = rpam.solve("double-shearing", phi=phi, chi=chi, t_end=120.0, n_points=6001)
        got = rpam.classify(r).state
        assert got == want, (chi, phi_c, phi, got)
    if chi == 0.0:
        assert phi_c == pytest.approx(22.61, abs=0.01)  # the paper's Fig 2b threshold


def test_cosserat_with_chi_is_real_where_its_effective_friction_allows():
    """(34b) with chi: 4 W12 sin(phi - chi)/cos(chi) = [...] : real for all t under the RPAM
    field iff 2 sin(phi - chi)/cos(chi) <= 1."""
    ok = rpam.solve("cosserat", phi=33.0, chi=5.0)  # 2 sin 28 / cos 5 = 0.942
    assert ok.success and np.all(np.isfinite(ok.eps_v))
    bad = rpam.solve("cosserat", phi=33.0, chi=1.0)  # 2 sin 32 / cos 1 = 1.06
    assert not bad.success and np.ma.getmaskarray(bad.eps_v).any()


def test_chi_is_refused_outside_its_range_and_for_models_without_a_dilatant_form():
    with pytest.raises(ParameterError, match=r"chi = 35.0 is not allowed: 0 <= chi < phi"):
        rpam.solve("double-shearing", phi=35.0, chi=35.0)
    with pytest.raises(ParameterError, match="chi"):
        rpam.solve("double-shearing", phi=35.0, chi=-1.0)
    for model in ("free-rotating", "coaxial"):
        with pytest.raises(ParameterError, match="only with models"):
            rpam.solve(model, phi=35.0, chi=2.0)
    with pytest.raises(ParameterError, match="chi"):
        rpam.where("double-shearing", phi=20.0, chi=25.0)


def test_cli_and_csv_carry_chi(tmp_path, capsys):
    out = tmp_path / "d.csv"
    assert cli(["solve", "revised-double-shearing", "--phi", "35", "--h", "2", "--chi", "5", "-o", str(out)]) == 0
    meta, cols = rpam.read_csv(out)
    assert meta["chi_deg"] == 5.0
    r = rpam.solve("revised-double-shearing", phi=35.0, h=2.0, chi=5.0)
    np.testing.assert_array_equal(cols["eps_v"], np.asarray(r.eps_v))
    np.testing.assert_array_equal(cols["D_v_per_s"], np.asarray(r.D_v))
    assert "--chi 5.0" in meta["commands"][0]
    assert cli(["solve", "revised-double-shearing", "--phi", "35", "--h", "2", "--chi", "40"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "chi = 40.0 is not allowed" in err[0]
    assert cli(["lockmap", "--where", "double-shearing", "--phi", "30", "--chi", "5"]) == 0
    assert "chi = 5 deg" in capsys.readouterr().out
    assert cli(["lockmap", "--chi", "5"]) == 2


def test_explore_gives_chi_to_the_dilatant_models_and_says_which_are_not():
    x = rpam.explore(["double-shearing", "revised-double-shearing", "free-rotating", "coaxial"], chi=5.0)
    r = x.result("revised-double-shearing")
    want = rpam.solve("revised-double-shearing", phi=35.0, h=2.0, chi=5.0)
    np.testing.assert_array_equal(np.asarray(r.eps_v), np.asarray(want.eps_v))
    assert x.result("free-rotating").eps_v is None and x.result("coaxial").eps_v is None
    assert any("free-rotating" in n.lower() and "incompressible" in n for n in x.notes)
    assert x.params["chi"] == 5.0
    with pytest.raises(ParameterError, match="chi = 40"):
        rpam.explore(["double-shearing"], chi=40.0)


def test_chi_with_a_subnormal_duration_is_not_a_traceback():
    """benchmarks/fuzz.py, seed 1172509418: t_end = 5e-324 gives samples that round to equal
    times, and the cumulative Simpson rule raised ValueError; now eps_v is 0 there."""
    r = rpam.solve("double-shearing", phi=1.0, theta0=0.0, chi=0.0, t_end=5e-324)
    assert np.all(np.asarray(r.eps_v) == 0.0)
    assert cli(["solve", "double-shearing", "--phi", "1", "--chi", "0", "--t-end", "5e-324"]) == 0
