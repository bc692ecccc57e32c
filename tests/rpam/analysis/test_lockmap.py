"""The dimensionless lock map (issue 5): reduction, rotation number, lock boundary,
locked mean i and calibration, the map object, where(), and the CLI."""

import math
import subprocess
import sys

import numpy as np
import pytest

import rpam
from rpam._cli.main import main

B4 = 0.4  # A/omega at the section 4 settings
PI = math.pi


# --- 1. the reduction --------------------------------------------------------------------------
def _i_of_rotation(model, *, phi, h=None, A, omega, theta0, turns=1.0):
    """i [deg] sampled at the same rotations 0 ... 360 turns deg, whatever omega is."""
    t_end = turns * 2 * PI / omega
    r = rpam.solve(model, phi=phi, h=h, A=A, omega=omega, theta0=theta0, t_end=t_end, n_points=721)
    rot = rpam.rotation_of(r)
    assert abs(rot[-1] - 360.0 * turns) < 1e-9
    return np.asarray(r.i)


def test_equal_a_b_theta0_give_the_same_i_of_theta_D_revised():
    A1, w1, phi1, h1 = 0.04 * PI, 0.1 * PI, 35.0, 2.0
    a, b = rpam.reduction("revised-double-shearing", phi=phi1, h=h1, A=A1, omega=w1)
    assert b == pytest.approx(0.4, abs=1e-15) and a == pytest.approx(0.8 / math.sin(math.radians(35)))
    # another parameter set with the same (a, b): other omega, A, phi and h
    w2, phi2 = 0.7, 52.0
    A2 = b * w2
    h2 = rpam.h_from_a(a, phi=phi2, b=b)
    assert rpam.reduction("revised-double-shearing", phi=phi2, h=h2, A=A2, omega=w2) == pytest.approx((a, b))
    for theta0 in (45.0, 10.0):
        i1 = _i_of_rotation("revised-double-shearing", phi=phi1, h=h1, A=A1, omega=w1, theta0=theta0)
        i2 = _i_of_rotation("revised-double-shearing", phi=phi2, h=h2, A=A2, omega=w2, theta0=theta0)
        assert np.max(np.abs(i1 - i2)) < 1e-8


def test_equal_a_b_give_the_same_i_of_theta_D_double_shearing():
    # double-shearing: a = -b / sin(phi), so equal (a, b) means equal phi and A/omega
    # (what is left is the adaptive solver's tolerance, rtol = atol = 1e-12 rad)
    for phi in (20.0, 30.0):  # locked, slipping
        i1 = _i_of_rotation("double-shearing", phi=phi, A=0.04 * PI, omega=0.1 * PI, theta0=45.0)
        i2 = _i_of_rotation("double-shearing", phi=phi, A=0.4 * 0.5, omega=0.5, theta0=45.0)
        assert np.max(np.abs(i1 - i2)) < 1e-8
    # ... and the revised model at h = -1 is the double-shearing one, with the same a
    a_ds = rpam.reduction("double-shearing", phi=30.0)
    a_rev = rpam.reduction("revised-double-shearing", phi=30.0, h=-1.0)
    assert a_ds == pytest.approx(a_rev) and a_ds[0] == pytest.approx(-0.8)


def test_mean_i_ab_equals_window_mean_i_of_the_solution():
    for model, kw in (("revised-double-shearing", dict(phi=35.0, h=2.0)),
                      ("double-shearing", dict(phi=20.0))):
        a, b = rpam.reduction(model, **kw)
        r = rpam.solve(model, **kw, t_end=40.0, n_points=40001)
        assert rpam.mean_i_ab(a, b) == pytest.approx(rpam.window_mean_i(r), abs=2e-4)
        assert rpam.where(model, **kw).mean_i == pytest.approx(rpam.mean_i_ab(a, b), abs=1e-12)


def test_mean_i_by_the_linear_system_equals_direct_rk4_of_the_phase_equation():
    from rpam._analysis import lockmap_kernels as K

    tau1, tau2 = 2 * math.radians(120), 2 * math.radians(720)
    for a, b in ((1.3, 0.4), (-2.0, 0.4), (0.5, 0.4), (1.5, 1.2), (0.2, 1.9), (6.0, 0.1)):
        direct = K.window_mean_u(a, b, math.pi / 2, tau1, tau2, 512)
        mean_i = 45.0 - math.degrees(direct) / 2
        assert rpam.mean_i_ab(a, b) == pytest.approx(mean_i, abs=1e-6)


def test_h_from_a_inverts_the_reduction():
    phi = np.array([10.0, 35.0, 70.0])
    h = np.array([0.5, 1.5, 4.0])
    a = np.array([rpam.reduction("revised-double-shearing", phi=p, h=x)[0] for p, x in zip(phi, h)])
    assert rpam.h_from_a(a, phi=phi, b=B4) == pytest.approx(h, rel=1e-14)


# --- 2. rotation number ------------------------------------------------------------------------
@pytest.mark.parametrize("a", [0.0, 0.3, 0.6, 0.9, 0.99, -0.5, -0.95])
def test_adler_unforced_slipping(a):
    rho, err = rpam.rotation_number(a, 0.0)
    assert rho == pytest.approx(math.sqrt(1 - a * a), abs=2e-6)
    assert err < 1e-4


@pytest.mark.parametrize("a", [1.0, 1.01, 1.5, -1.2, 5.0, 300.0])
def test_adler_unforced_locked(a):
    rho, err = rpam.rotation_number(a, 0.0)
    assert abs(rho) <= 1e-6 and err <= 1e-6


@pytest.mark.parametrize("a,b", [(0.5, 0.4), (1.03, 0.4), (-0.7, 0.8), (0.3, 1.5), (1.5, 1.2), (1.2, 2.0)])
def test_monodromy_agrees_with_direct_birkhoff_average(a, b):
    mono = rpam.rotation_number(a, b)
    birk = rpam.rotation_number(a, b, method="birkhoff", periods=300)
    assert mono.error < 1e-4 and birk.error < 1e-4
    assert mono.rho == pytest.approx(birk.rho, abs=1e-6)


@pytest.mark.parametrize("a,b", [(0.5, 0.4), (1.03, 0.4), (1.1, 0.4), (0.3, 1.5)])
def test_rho_does_not_depend_on_theta0(a, b):
    # direct integration from each theta_T^0 (near a_c the slip is slow: 1000 periods)
    runs = [rpam.rotation_number(a, b, method="birkhoff", theta0=t0, periods=1000)
            for t0 in (-60.0, 0.0, 45.0, 80.0)]
    assert all(r.error < 1e-6 for r in runs)
    rhos = [r.rho for r in runs]
    assert max(rhos) - min(rhos) < 1e-6
    assert rhos[0] == pytest.approx(rpam.rotation_number(a, b).rho, abs=1e-6)


def test_rho_is_even_in_a():
    for a in (0.2, 0.7, 1.02, 1.3, 2.5):
        for b in (0.0, 0.4, 1.1, 2.0):
            assert rpam.rotation_number(-a, b).rho == pytest.approx(rpam.rotation_number(a, b).rho, abs=1e-9)
    m = rpam.lock_map((-2.0, 2.0), (0.0, 2.0), n=(9, 5))
    assert np.allclose(m.rho, m.rho[:, ::-1], atol=1e-9)
    assert (m.locked == m.locked[:, ::-1]).all()


# --- 3. lock boundary ------------------------------------------------------------------------
def test_lock_boundary_at_zero_forcing_is_one():
    assert rpam.lock_boundary(0.0) == pytest.approx(1.0, abs=1e-6)


def test_lock_boundary_rises_with_b_and_separates_locked_from_slipping():
    b = np.array([0.0, 0.1, 0.2, 0.4, 0.8, 1.2, 2.0])
    ac = rpam.lock_boundary(b)
    assert (np.diff(ac) > 0).all()
    assert (ac <= 1 + b + 1e-12).all()
    for bj, acj in zip(b[1:], ac[1:]):
        assert rpam.rotation_number(acj + 1e-4, bj).rho == 0.0
        assert rpam.rotation_number(acj - 1e-4, bj).rho > 0.0
    assert ac[3] == pytest.approx(1.04048, abs=1e-4)
    assert ac[-1] == pytest.approx(2.0359, abs=1e-3)


def test_double_shearing_locks_up_to_phi_22_6_at_section4_settings():
    ac = rpam.lock_boundary(B4)
    phi_c = math.degrees(math.asin(B4 / ac))
    assert abs(phi_c - 22.6) <= 0.1
    assert rpam.where("double-shearing", phi=22.5).locked
    assert not rpam.where("double-shearing", phi=22.7).locked
    # independently, by solving the model: i stays bounded at 22.5, drifts at 22.7
    for phi, bounded in ((22.5, True), (22.7, False)):
        r = rpam.solve("double-shearing", phi=phi, t_end=200.0, n_points=4001)
        late = np.asarray(r.i)[2000:]
        assert (np.ptp(late) < 90.0) == bounded


def test_revised_locks_at_phi_35_from_h_1_492():
    ac = rpam.lock_boundary(B4)
    h_c = float(rpam.h_from_a(ac, phi=35.0, b=B4))
    assert abs(h_c - 1.492) <= 0.005
    assert rpam.where("revised-double-shearing", phi=35, h=1.5).locked
    assert not rpam.where("revised-double-shearing", phi=35, h=1.49).locked
    assert not rpam.where("revised-double-shearing", phi=35, h=1.45).locked


# --- 4. locked mean i and calibration --------------------------------------------------------
def test_calibration_by_one_root_in_a_matches_direct_calibration():
    i_target = -25.0
    phis = np.array([20.0, 35.0])
    h = rpam.h_for_mean_i(i_target, phi=phis)
    for phi, hk in zip(phis, h):
        direct = rpam.calibrate_h(phi, i_target)
        assert hk == pytest.approx(direct.h, rel=1e-3)
    # h / sin(phi) is one number for every phi (Fig 6)
    ratio = h / np.sin(np.radians(phis))
    assert np.ptp(ratio) < 1e-12 * ratio[0]
    a = rpam.a_for_mean_i(i_target, B4)
    assert ratio[0] == pytest.approx(a / B4, rel=1e-12)
    assert rpam.mean_i_ab(a, B4) == pytest.approx(i_target, abs=1e-9)


def test_locked_mean_i_rises_to_zero_with_a_and_unforced_limit():
    a = np.array([1.05, 1.3, 2.0, 4.0, 10.0])
    mi = rpam.mean_i_ab(a, B4)
    assert (np.diff(mi) > 0).all() and (mi < 0).all() and mi[-1] > -6.0
    # b = 0: the locked angle is cos u* = -1/a, i = 45 deg - u*/2 (late window: transient gone)
    for ak in (1.5, 3.0):
        u = math.acos(-1.0 / ak)
        assert rpam.mean_i_ab(ak, 0.0, window=(3600, 7200)) == pytest.approx(45.0 - math.degrees(u) / 2, abs=1e-6)


def test_a_for_mean_i_refuses_unreachable_targets():
    for target in (5.0, -80.0):
        with pytest.raises(rpam.ParameterError) as e:
            rpam.a_for_mean_i(target, B4)
        assert e.value.name == "i_target"


# --- the map -----------------------------------------------------------------------------------
def test_lock_map_object():
    m = rpam.lock_map((-1.5, 2.5), (0.0, 1.0), n=(9, 3))
    assert m.shape == (3, 9) and m.a.shape == (9,) and m.b.shape == (3,) and m.a_c.shape == (3,)
    assert rpam.lock_map((-1.5, 2.5), (0.0, 1.0), n=(9, 3)) is m  # cached
    for arr in (m.a, m.b, m.rho, m.rho_err, m.mean_i, m.mean_i_err, m.locked, m.a_c):
        assert not arr.flags.writeable
    with pytest.raises(Exception):
        m.rho = None
    assert (m.locked == (m.rho == 0.0)).all()
    assert (m.rho_err < 1e-4).all() and (m.mean_i_err <= 1e-3).all()
    for j, k in ((0, 0), (1, 4), (2, 7), (1, 8)):
        assert m.rho[j, k] == pytest.approx(rpam.rotation_number(m.a[k], m.b[j]).rho, abs=1e-9)
        assert m.mean_i[j, k] == pytest.approx(rpam.mean_i_ab(m.a[k], m.b[j]), abs=2e-4)
    assert np.allclose(m.a_c, rpam.lock_boundary(m.b), atol=1e-9)
    assert np.isnan(m.mean_i_locked[~m.locked]).all()
    assert m.cell(2.5, 0.0) == (0.0, pytest.approx(m.mean_i[0, 8]), True)
    text = m.to_csv()
    rows = [ln for ln in text.splitlines() if not ln.startswith("#")]
    assert rows[0] == "a,b,rho,rho_err,mean_i_deg,mean_i_err_deg,locked" and len(rows) == 1 + 27
    a0, b0, rho0, _, mi0, _, lk0 = rows[1].split(",")
    assert float(a0) == -1.5 and float(b0) == 0.0 and float(mi0) == m.mean_i[0, 0] and int(lk0) == 1


def test_default_lock_map_is_computed_once():
    m = rpam.default_lock_map()
    assert rpam.default_lock_map() is m
    assert m.a[0] == -4.0 and m.a[-1] == 4.0 and m.b[0] == 0.0 and m.b[-1] == 2.0
    assert m.theta0 == 45.0 and m.window == (120.0, 720.0)
    p = rpam.where("revised-double-shearing", phi=35, h=2.0)
    rho, mi, locked = m.cell(p.a, p.b)
    assert locked and p.locked and mi == pytest.approx(p.mean_i, abs=0.5)


def test_where_point():
    p = rpam.where("revised-double-shearing", phi=35, h=1.45)
    assert p.state == "slipping" and p.rho > 0.2 and p.b == pytest.approx(0.4)
    assert (p.a, p.b) == rpam.reduction("revised-double-shearing", phi=35, h=1.45)
    assert p.a_c == rpam.lock_boundary(p.b) and p.A == pytest.approx(0.04 * PI)


# --- bad input ----------------------------------------------------------------------------------
@pytest.mark.parametrize("call,name", [
    (lambda: rpam.reduction("cosserat", phi=20), "model"),
    (lambda: rpam.reduction("double-shearing", phi=0), "phi"),
    (lambda: rpam.reduction("double-shearing", phi=30, h=2), "h"),
    (lambda: rpam.reduction("revised-double-shearing", phi=30), "h"),
    (lambda: rpam.reduction("double-shearing", phi=30, omega=-1), "omega"),
    (lambda: rpam.reduction("double-shearing", phi=30, A=100, omega=0.1), "A"),
    (lambda: rpam.rotation_number(float("nan"), 0.4), "a"),
    (lambda: rpam.rotation_number(0.5, -0.1), "b"),
    (lambda: rpam.rotation_number(0.5, 0.4, method="euler"), "method"),
    (lambda: rpam.rotation_number(0.5, 0.4, method="birkhoff", periods=3), "periods"),
    (lambda: rpam.lock_boundary(1e3), "b"),
    (lambda: rpam.mean_i_ab(1.0, 0.4, window=(720, 120)), "window"),
    (lambda: rpam.mean_i_ab(1.0, 0.4, theta0=float("inf")), "theta0"),
    (lambda: rpam.lock_map((1.0, 1.0), (0.0, 1.0), n=5), "a_range"),
    (lambda: rpam.lock_map((0.0, 1.0), (-1.0, 1.0), n=5), "b_range"),
    (lambda: rpam.lock_map((0.0, 1.0), (0.0, 1.0), n=1), "n"),
    (lambda: rpam.lock_map((0.0, 1.0), (0.0, 1.0), n=2.5), "n"),
    (lambda: rpam.h_from_a(1.0, phi=30, b=0.0), "b"),
    (lambda: rpam.where("double-shearing", phi=1e-9), "phi"),
])
def test_bad_input_names_the_parameter(call, name):
    with pytest.raises(rpam.ParameterError) as e:
        call()
    assert e.value.name == name
    assert name in str(e.value) and "\n" not in str(e.value)


# --- 6. CLI ------------------------------------------------------------------------------------
@pytest.mark.parametrize("args,state", [
    (["--where", "revised-double-shearing", "--phi", "35", "--h", "1.5"], "locked"),
    (["--where", "revised-double-shearing", "--phi", "35", "--h", "1.45"], "slipping"),
    (["--where", "double-shearing", "--phi", "22.5"], "locked"),
    (["--where", "double-shearing", "--phi", "22.7"], "slipping"),
])
def test_cli_where_acceptance(args, state, capsys):
    assert main(["lockmap", *args]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert state in lines and ({"locked", "slipping"} - {state}).isdisjoint(lines)
    keys = {ln.split(" = ")[0] for ln in lines if " = " in ln}
    assert {"a", "b", "rho", "mean i"} <= keys
    b = float(next(ln for ln in lines if ln.startswith("b = ")).split(" = ")[1])
    assert b == pytest.approx(0.4, abs=1e-6)


def test_cli_where_subprocess():
    p = subprocess.run([sys.executable, "-m", "rpam", "lockmap", "--where", "double-shearing",
                        "--phi", "22.7"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "slipping" in p.stdout.splitlines()


def test_cli_map_csv_and_png(tmp_path):
    out, png = tmp_path / "map.csv", tmp_path / "map.png"
    assert main(["lockmap", "--a-range", "-2", "2", "--b-range", "0", "1", "--n", "5",
                 "-o", str(out), "--png", str(png)]) == 0
    rows = [ln for ln in out.read_text().splitlines() if not ln.startswith("#")]
    assert len(rows) == 26 and rows[0].startswith("a,b,rho")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.csv", "map.png"]


@pytest.mark.parametrize("args,name", [
    (["--where", "double-shearing", "--phi", "95"], "phi"),
    (["--where", "double-shearing"], "phi"),
    (["--where", "revised-double-shearing", "--phi", "35"], "h"),
    (["--where", "double-shearing", "--phi", "30", "--omega", "0"], "omega"),
    (["--where", "double-shearing", "--phi", "30", "--A", "-1"], "A"),
    (["--where", "cosserat", "--phi", "30"], "where"),
    (["--a-range", "2", "1"], "a_range"),
    (["--b-range", "-1", "1"], "b_range"),
    (["--n", "1"], "n"),
    (["--n", "5", "5", "5"], "n"),
    (["--phi", "30"], "phi"),
])
def test_cli_bad_input_exits_2_with_one_line(args, name, capsys):
    try:
        code = main(["lockmap", *args])
    except SystemExit as exc:  # argparse's own choice errors
        code = exc.code
    assert code == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and name in err[0] and err[0].startswith("rpam: error:")
    assert captured.out == ""


def test_plot_lock_map_with_markers(tmp_path):
    from rpam._plotting.figures import save_png
    from rpam._plotting.lockmap import plot_lock_map

    m = rpam.lock_map((-2.0, 2.0), (0.0, 1.0), n=(21, 6))
    pts = [rpam.where("revised-double-shearing", phi=35, h=2.0), rpam.where("double-shearing", phi=20)]
    fig = plot_lock_map(m, points=pts)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("revised" in s and "locked" in s for s in labels)
    assert save_png(fig, tmp_path / "m.png").endswith("m.png")


def test_docstring_examples_run():
    import doctest

    from rpam._analysis import lockmap as _lockmap

    res = doctest.testmod(_lockmap)
    assert res.attempted > 0 and res.failed == 0
