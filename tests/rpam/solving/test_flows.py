"""The flows beyond the paper's field (issue 15): pure shear, cyclic simple shear, a table of
L(t), and the Python flow protocol. Kinematics against closed forms; the double-shearing
model (18b) under each against solutions derived by hand here; the table against the
analytic RPAM run and its order of convergence; hostile table files."""

import hashlib
import io
import math
import os
import shlex
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

import rpam
from rpam import CyclicSimpleShearFlow, Flow, ParameterError, PureShearFlow, TableFlow
from rpam._solving import flows as _flows
from rpam._solving import solve as _solve
from rpam._cli.main import main

HEADER = "t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s"
A, W = 0.04 * math.pi, 0.1 * math.pi


def write_table(path, t, L11, L12, L21, L22, comment="# a table of L(t)\n"):
    with open(path, "w") as fh:
        fh.write(comment + HEADER + "\n")
        for row in zip(t, L11, L12, L21, L22):
            fh.write(",".join(repr(float(x)) for x in row) + "\n")
    return str(path)


def rpam_table(path, n_rows, t_end=20.0):
    """The designed field (8) sampled at n_rows: L11 = -L22 = A sin 2wt, L12 = 2A cos 2wt, L21 = 0."""
    t = np.linspace(0.0, t_end, n_rows)
    s, c = A * np.sin(2 * W * t), A * np.cos(2 * W * t)
    return write_table(path, t, s, 2 * c, 0 * c, -s)


def run_cli(argv):
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue(), err.getvalue().strip().splitlines()


# --- kinematics against closed forms ---------------------------------------------------------
@pytest.mark.parametrize("rate,angle", [(0.3, 0.0), (1.7, 30.0), (0.05, -75.0), (2.0, 135.0)])
def test_pure_shear_kinematics(rate, angle):
    fl = PureShearFlow(rate, angle)
    t = np.linspace(0.0, 9.0, 37)
    a = math.radians(angle)
    D11, D22, D12, W12 = fl.rates(t)
    np.testing.assert_allclose(D11, rate * math.cos(2 * a), rtol=1e-15)
    np.testing.assert_array_equal(D22, -D11)
    np.testing.assert_allclose(D12, rate * math.sin(2 * a), rtol=1e-15, atol=1e-16)
    np.testing.assert_array_equal(W12, 0.0)
    # eigenvalue +rate along (cos a, sin a), -rate across it: the major stretching axis
    D = np.array([[D11[0], D12[0]], [D12[0], D22[0]]])
    np.testing.assert_allclose(D @ [math.cos(a), math.sin(a)], rate * np.array([math.cos(a), math.sin(a)]),
                               atol=1e-15)
    np.testing.assert_allclose(np.linalg.eigvalsh(D), [-rate, rate], rtol=1e-14)
    E11, E22, E12 = fl.strain(t)
    for E, Dc in ((E11, D11), (E22, D22), (E12, D12)):
        np.testing.assert_allclose(E, Dc * t, rtol=1e-15, atol=1e-300)
    np.testing.assert_array_equal(fl.theta_D(t), a)
    np.testing.assert_array_equal(fl.theta_E(t), a)
    generic = Flow.theta_D(fl, t)  # eq (7b) from the tensors: the same axis modulo 180 deg
    assert np.allclose(np.sin(generic - a), 0.0, atol=1e-14)
    assert fl.rate_scale() == rate and fl.deviator_radius_max() == 2 * rate and fl.forcing_rate() == 0.0


def triangle_by_hand(t, gd, ga):
    """gamma(t) of the triangle wave: (2/pi) arcsin(sin(pi s/2)) is the unit triangle of period
    4 rising through 0; and its rate, +gd on (4k-1, 4k+1) gamma_a/gd, -gd between."""
    s = gd * np.asarray(t) / ga
    gamma = ga * (2 / np.pi) * np.arcsin(np.sin(np.pi * s / 2))
    m = np.mod(s, 4.0)
    rate = np.where((m >= 1) & (m < 3), -gd, gd)
    return gamma, rate


@pytest.mark.parametrize("gd,ga", [(0.01, 0.05), (1.3, 0.2), (5.0, 3.0)])
def test_cyclic_triangle_kinematics(gd, ga):
    fl = CyclicSimpleShearFlow(gd, ga)
    T = ga / gd
    t = np.linspace(0.0, 9.3 * T, 4001)
    gamma, rate = triangle_by_hand(t, gd, ga)
    np.testing.assert_allclose(fl.shear(t), gamma, atol=1e-12 * ga)
    away = np.abs(np.mod(gd * t / ga, 2.0) - 1.0) > 1e-9  # off the reversals
    np.testing.assert_array_equal(fl.shear_rate(t)[away], rate[away])
    D11, D22, D12, W12 = fl.rates(t)
    np.testing.assert_array_equal(D11, 0.0)
    np.testing.assert_array_equal(D22, 0.0)
    np.testing.assert_array_equal(D12, W12)
    np.testing.assert_array_equal(D12[away], rate[away] / 2)
    E11, E22, E12 = fl.strain(t)
    np.testing.assert_allclose(E12, gamma / 2, atol=1e-12 * ga)
    # E = integral of D: exact by the trapezoid on a grid holding the reversals
    tr = fl.reversal_times(9.3 * T)
    np.testing.assert_allclose(tr, np.array([1, 3, 5, 7, 9]) * T, rtol=1e-15)
    grid = np.union1d(np.linspace(0, 9.3 * T, 500), tr)
    left = np.union1d(grid, np.nextafter(tr, 0))  # the rate just before each reversal
    Eint = cumulative_trapezoid(fl.rates(left)[2], left, initial=0)
    np.testing.assert_allclose(np.interp(grid, left, Eint), fl.strain(grid)[2], atol=1e-12 * ga)
    # theta_D: +45 while gamma rises, -45 while it falls; at a reversal the axes jump by 90 deg
    thD = np.degrees(fl.theta_D(t))
    np.testing.assert_array_equal(thD[away], np.where(rate[away] > 0, 45.0, -45.0))
    jumps = np.diff(thD)[np.diff(thD) != 0]
    assert set(np.abs(jumps)) == {90.0} and abs(jumps.sum()) <= 90.0  # alternates, never drifts
    assert fl.theta_D(tr)[0] == -math.pi / 4 and fl.theta_D(np.nextafter(tr[0], 0)) == math.pi / 4
    # the generic eq (7b) with np.unwrap gives the same: a jump of exactly 180 deg in 2 theta_D
    # is left as it is
    np.testing.assert_array_equal(np.degrees(Flow.theta_D(fl, t)), thD)
    thE = np.degrees(fl.theta_E(t[1:]))
    g = gamma[1:]
    ok = np.abs(g) > 1e-9 * ga
    np.testing.assert_array_equal(thE[ok], np.where(g[ok] > 0, 45.0, -45.0))
    assert fl.theta_E(0.0) == math.pi / 4
    assert fl.rate_scale() == gd and fl.deviator_radius_max() == gd
    assert fl.forcing_rate() == pytest.approx(2 * math.pi / (4 * T), rel=1e-15)  # 2 pi / period


def test_cyclic_sine_kinematics():
    gd, ga = 0.7, 0.4
    fl = CyclicSimpleShearFlow(gd, ga, "sine")
    t = np.linspace(0.0, 30.0, 3001)
    # (the phase is t (gd/ga), as the kernel has it: a few ulps from gd t / ga)
    np.testing.assert_allclose(fl.shear(t), ga * np.sin(gd * t / ga), rtol=0, atol=1e-14)
    D11, D22, D12, W12 = fl.rates(t)
    np.testing.assert_allclose(D12, 0.5 * gd * np.cos(gd * t / ga), rtol=0, atol=1e-14)
    np.testing.assert_array_equal(W12, D12)
    np.testing.assert_allclose(fl.strain(t)[2], cumulative_trapezoid(D12, t, initial=0), atol=1e-5)
    thD = np.degrees(fl.theta_D(t))
    np.testing.assert_array_equal(thD, np.where(np.cos(gd * t / ga) < 0, -45.0, 45.0))
    assert fl.pieces(30.0) is None and fl.breakpoints_until(30.0).size == 0  # smooth
    assert fl.forcing_rate() == gd / ga and fl.code == 4 and CyclicSimpleShearFlow(1, 1).code == 3


def test_table_kinematics_closed_form(tmp_path):
    """Three rows; D, W linear between rows, E the exact integral (quadratic inside a row)."""
    t = [0.0, 2.0, 3.0]
    L11, L12, L21, L22 = [0.1, -0.3, 0.2], [0.4, 0.0, -0.2], [0.0, 0.2, 0.6], [-0.1, 0.3, -0.2]
    fl = rpam.read_table(write_table(tmp_path / "L.csv", t, L11, L12, L21, L22))
    tt = np.array([0.0, 0.5, 2.0, 2.25, 3.0])
    D11, D22, D12, W12 = fl.rates(tt)
    # by hand: at t = 0.5 a quarter of the way from row 0 to row 1
    np.testing.assert_allclose(D11, [0.1, 0.0, -0.3, -0.175, 0.2], atol=1e-15)
    np.testing.assert_allclose(D22, -D11, atol=1e-15)
    np.testing.assert_allclose(D12, [0.2, 0.175, 0.1, 0.125, 0.2], atol=1e-15)
    np.testing.assert_allclose(W12, [0.2, 0.125, -0.1, -0.175, -0.4], atol=1e-15)
    E11, _, E12 = fl.strain(tt)
    # E11(0.5) = 0.1*0.5 - 0.4*0.5^2/(2*2) = 0.025; E11(2) = (0.1 - 0.3)/2*2 = -0.2;
    # E11(2.25) = -0.2 - 0.3*0.25 + 0.5*0.25^2/2 = -0.259375; E11(3) = -0.2 + (-0.3 + 0.2)/2 = -0.25
    np.testing.assert_allclose(E11, [0.0, 0.025, -0.2, -0.259375, -0.25], atol=1e-15)
    # E12(0.5) = 0.2*0.5 - 0.1*0.25/4 = 0.09375; E12(2) = 0.3; E12(3) = 0.3 + 0.15 = 0.45
    np.testing.assert_allclose(E12[[0, 1, 2, 4]], [0.0, 0.09375, 0.3, 0.45], atol=1e-15)
    # theta_D from D (eq 7b): tan 2 theta_D = 2 D12 / (D11 - D22), i.e. the major axis is
    # where D projects to its largest value: (D_alpha, D_beta) points along 2 theta_D
    th = fl.theta_D(tt)
    np.testing.assert_allclose(np.sin(2 * th) * (D11 - D22) - np.cos(2 * th) * 2 * D12, 0.0, atol=1e-15)
    assert np.all(np.cos(2 * th) * (D11 - D22) + np.sin(2 * th) * 2 * D12 > 0)
    assert fl.rate_scale() == 0.6
    assert fl.deviator_radius_max() == pytest.approx(max(math.hypot(2 * a, b + c) for a, b, c in zip(L11, L12, L21)))
    assert list(fl.breakpoints_until(3.0)) == [2.0] and fl.sha256 == hashlib.sha256(
        (tmp_path / "L.csv").read_bytes()).hexdigest()


def test_compiled_kernel_branches_against_a_python_loop():
    """Euler (32) through rpam (codes 2, 3, 4 of rpam._solving.kernels._flow_rates) against eq (32)
    written out with this module's own rates."""
    phi = math.radians(35.0)
    c = 1 / (2 * math.sin(phi))
    cases = [
        (dict(flow="pure-shear", rate=0.4, angle=20.0), lambda t: (0.4 * math.cos(math.radians(40)), -0.4 * math.cos(math.radians(40)), 0.4 * math.sin(math.radians(40)), 0.0)),
        (dict(flow="cyclic-simple-shear", gamma_dot=0.5, gamma_amplitude=0.3),
         lambda t: (0, 0, *(2 * [0.5 * float(triangle_by_hand(t, 0.5, 0.3)[1])]))),
        (dict(flow="cyclic-simple-shear", gamma_dot=0.5, gamma_amplitude=0.3, shape="sine"),
         lambda t: (0, 0, *(2 * [0.25 * math.cos(t * 0.5 / 0.3)]))),
    ]
    dt, n = 1e-3, 3000
    for kw, rates in cases:
        th = math.radians(45.0)
        for j in range(n):
            D11, D22, D12, W12 = rates(j * dt)
            th += (c * ((D11 - D22) * math.sin(2 * th) - 2 * D12 * math.cos(2 * th)) - W12) * dt
        r = rpam.solve("double-shearing", phi=35, t_end=n * dt, method="euler", dt=dt, n_points=2, **kw)
        assert math.radians(float(r.theta_T[-1])) == pytest.approx(th, abs=1e-11), kw


# --- the table flow against the analytic RPAM run ---------------------------------------------
def test_table_of_the_rpam_field_converges_at_second_order(tmp_path):
    ref = rpam.solve("double-shearing", phi=35, t_end=20, n_points=2001)
    rows = [1251, 2501, 5001, 10001]  # 3 refinements, each halving the row spacing
    errs = []
    for n in rows:
        r = rpam.solve("double-shearing", phi=35, flow="table", flow_file=rpam_table(tmp_path / f"L{n}.csv", n),
                       t_end=20, n_points=2001)
        assert r.success and r.flow == "table" and f"{n - 1} pieces" in r.stats.message
        errs.append(float(np.max(np.abs(r.theta_T - ref.theta_T))))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    msg = f"max|theta_T(table) - theta_T(analytic)| [deg] at {rows} rows: {errs}; orders {orders}"
    assert np.all(np.abs(orders - 2.0) < 0.01), msg
    # at 10**4 intervals the difference is the interpolation error: linear interpolation of L
    # errs by at most dt^2/8 max|L''| (L'' = -(2w)^2 L: 2A (2w)^2 for L12), so the right-hand
    # side of (18b), c (D_alpha sin 2 theta - D_beta cos 2 theta) - W12, by at most
    # (|c| (2 + 2) + 1) x that (|dD11 - dD22| <= 2 eps, |dD_beta| <= 2 eps, |dW12| <= eps);
    # over 20 s that bounds the drift while the model contracts (a locked double-shearing
    # solution does at phi = 35: its trajectories converge)
    h = 20.0 / (rows[-1] - 1)
    eps = h**2 / 8 * 2 * A * (2 * W) ** 2
    c = 1 / (2 * math.sin(math.radians(35)))
    bound = math.degrees(20.0 * (4 * c + 1) * eps)
    assert errs[-1] < bound, f"{msg}; a-priori bound {bound:.3g} deg"
    assert errs[-1] > bound / 100, msg  # and it is the interpolation error, not round-off
    # the flow's samples: theta_D and the strain path to the same interpolation error
    r = rpam.solve("double-shearing", phi=35, flow="table", flow_file=str(tmp_path / "L10001.csv"), t_end=20)
    np.testing.assert_allclose(r.theta_D, ref.theta_D, atol=1e-9)
    np.testing.assert_allclose(r.E_alpha, ref.E_alpha, atol=2 * h**2 * A * W)
    np.testing.assert_allclose(r.E_beta, ref.E_beta, atol=2 * h**2 * A * W)
    # Euler on the table samples its piecewise-linear rates at t^j: the same difference
    e_tab = rpam.solve("double-shearing", phi=35, flow="table", flow_file=str(tmp_path / "L10001.csv"),
                       t_end=20, method="euler", dt=1e-3)
    e_ref = rpam.solve("double-shearing", phi=35, t_end=20, method="euler", dt=1e-3)
    e_err = float(np.max(np.abs(e_tab.theta_T - e_ref.theta_T)))
    assert bound / 100 < e_err < bound, f"Euler: {e_err:.3g} deg; {msg}"


def test_the_adaptive_table_steps_onto_every_row(tmp_path):
    """Rows at random times, none on the output grid, with a kink at each (a zigzag of
    shear rates and stretchings): against scipy's DOP853 run row interval by row interval on
    the same piecewise-linear rates, written out here."""
    from scipy.integrate import solve_ivp

    rng = np.random.default_rng(3)
    t = np.concatenate(([0.0], np.sort(rng.uniform(0, 10, 40)), [10.0]))
    L12 = np.where(np.arange(t.size) % 2 == 0, 0.8, -0.3)
    L11 = rng.uniform(-0.2, 0.2, t.size)
    L21 = rng.uniform(-0.1, 0.1, t.size)
    path = write_table(tmp_path / "z.csv", t, L11, L12, L21, -L11)
    r = rpam.solve("double-shearing", phi=30, flow="table", flow_file=path, t_end=10, n_points=7)
    assert r.stats.n_steps >= t.size - 1 and f"{t.size - 1} pieces" in r.stats.message
    c = 1 / (2 * math.sin(math.radians(30)))

    def rhs(tt, y):
        l11, l12, l21 = (np.interp(tt, t, x) for x in (L11, L12, L21))
        D11, D12, W12 = l11, 0.5 * (l12 + l21), 0.5 * (l12 - l21)
        return [c * (2 * D11 * math.sin(2 * y[0]) - 2 * D12 * math.cos(2 * y[0])) - W12]

    y = [math.radians(45.0)]
    ends = {}
    for a, b in zip(t[:-1], t[1:]):
        want = [x for x in r.t if a < x <= b]
        sol = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-13, atol=1e-13, t_eval=sorted(set(want) | {b}))
        ends.update(zip(sol.t, sol.y[0]))
        y = [sol.y[0, -1]]
    np.testing.assert_allclose(r.theta_T[1:], np.degrees([ends[x] for x in r.t[1:]]), atol=1e-9)


# --- cyclic simple shear under the double-shearing model ---------------------------------------
def theta_of_gamma(gamma, phi_deg, theta0_deg=45.0):
    """Double-shearing (18b) under simple shear with D11 = D22 = 0, D12 = W12 = gamma_dot(t)/2,
    derived by hand: 2 (theta' + gamma_dot/2) sin phi = -gamma_dot cos 2 theta, so
    d theta / d gamma = -(sin phi + cos 2 theta) / (2 sin phi): theta depends on gamma alone,
    not on the rate or the wave form. With u = tan theta, cos 2 theta = (1 - u^2)/(1 + u^2):
    int du / ((1 + s) - (1 - s) u^2) = artanh(k u) / cos phi with s = sin phi,
    k = sqrt((1 - s)/(1 + s)) = tan(45 deg - phi/2), so
    artanh(k tan theta) = artanh(k tan theta0) - (gamma/2) cot phi  (|k tan theta| < 1)."""
    p = math.radians(phi_deg)
    k = math.tan(math.pi / 4 - p / 2)
    x = np.arctanh(k * math.tan(math.radians(theta0_deg))) - 0.5 * np.asarray(gamma) / math.tan(p)
    return np.degrees(np.arctan(np.tanh(x) / k))


def steady_angles(phi_deg):
    """The steady solutions of (18b) under simple shear of each sense, by hand: theta' = 0 at
    cos 2 theta = -sin phi, i.e. theta = +-(45 deg + phi/2) (mod 180); their stability from
    d theta'/d theta = sgn(gamma_dot) |gamma_dot| sin 2 theta / sin phi < 0: for gamma_dot > 0
    the stable one is -(45 + phi/2), for gamma_dot < 0 it is +(45 + phi/2)."""
    return -(45.0 + phi_deg / 2), 45.0 + phi_deg / 2


@pytest.mark.parametrize("shape", ["triangle", "sine"])
@pytest.mark.parametrize("gd,ga,phi", [(0.01, 0.05, 35.0), (0.5, 2.0, 35.0), (2.0, 3.0, 20.0)])
def test_cyclic_double_shearing_is_a_function_of_gamma(shape, gd, ga, phi):
    """(Near a steady angle a reversal makes it unstable: an error there grows by
    exp(gamma_a cot phi) on the way back, here at most e^8; at gamma_a cot phi = 27 the
    problem itself, not the solver, would leave 1e-2 deg.)"""
    t_end = 9.7 * ga / gd  # several reversals, none on the output grid
    r = rpam.solve("double-shearing", phi=phi, flow="cyclic-simple-shear", gamma_dot=gd,
                   gamma_amplitude=ga, shape=shape, t_end=t_end, n_points=1777)
    fl = CyclicSimpleShearFlow(gd, ga, shape)
    np.testing.assert_allclose(r.theta_T, theta_of_gamma(fl.shear(r.t), phi), atol=1e-8)
    if shape == "triangle":
        assert "pieces" in r.stats.message  # stepped onto each reversal


def test_cyclic_after_each_reversal_theta_T_moves_toward_its_new_steady_angle():
    phi, gd, ga = 35.0, 0.5, 10.0
    fwd, bwd = steady_angles(phi)  # -62.5 and +62.5 deg
    r = rpam.solve("double-shearing", phi=phi, flow="cyclic-simple-shear", gamma_dot=gd,
                   gamma_amplitude=ga, t_end=9 * ga / gd, n_points=9001)
    fl = CyclicSimpleShearFlow(gd, ga)
    rate = fl.shear_rate(r.t)
    th = np.asarray(r.theta_T)
    tr = fl.reversal_times(r.t[-1])
    edges = np.concatenate(([0.0], tr, [r.t[-1]]))
    ends = []
    for a, b in zip(edges[:-1], edges[1:]):
        inside = (r.t > a) & (r.t < b)
        target = fwd if rate[inside][0] > 0 else bwd
        seg = th[inside]
        # on the circle of axes (period 180 deg) theta_T runs from the unstable angle to the
        # stable one, never past it: it moves monotonically toward the first copy of the
        # steady angle ahead of it
        way = np.sign(seg[-1] - seg[0])
        ahead = target + 180.0 * np.ceil((way * (seg[0] - target)) / 180.0) * way
        assert np.all(way * np.diff(seg) > 0), (a, b)
        dist = np.abs(seg - ahead)
        assert np.all(np.diff(dist) < 0) and dist[-1] < dist[0] / 10, (a, b, ahead)
        ends.append((target, float(seg[-1])))
    # at the end of each long half-cycle (gamma changes by 2 gamma_a = 20) theta_T has reached
    # the steady angle of its sense: e^(-cot(phi) 10) ~ 1e-6 of the distance remains
    for target, got in ends[1:]:
        assert abs((got - target + 90.0) % 180.0 - 90.0) < 1e-3, (target, got)
    # the sense of shear sets theta_D and the steady deviation i = theta_D - theta_T
    assert {round(target) for target, _ in ends} == {-62, 62}


def test_the_issue_command_line_runs(tmp_path):
    out = tmp_path / "c.csv"
    code, stdout, err = run_cli(["solve", "double-shearing", "--flow", "cyclic-simple-shear",
                                 "--gamma-amplitude", "0.05", "--gamma-dot", "0.01", "--phi", "35",
                                 "--t-end", "40", "-o", str(out)])
    assert code == 0 and err == [] and stdout == ""
    meta, cols = rpam.read_csv(str(out))
    assert meta["flow"] == "cyclic-simple-shear" and meta["shape"] == "triangle"
    assert meta["gamma_amplitude"] == 0.05 and meta["gamma_dot_per_s"] == 0.01
    gamma = CyclicSimpleShearFlow(0.01, 0.05).shear(cols["t_s"])
    np.testing.assert_allclose(cols["theta_T_deg"], theta_of_gamma(gamma, 35.0), atol=1e-8)
    np.testing.assert_allclose(cols["E_beta"], gamma, atol=1e-15)
    assert set(np.unique(cols["theta_D_deg"])) == {-45.0, 45.0}


# --- pure shear under the double-shearing model: steady solutions and their stability ---------
def pure_shear_linearisation(rate, angle_deg, phi_deg):
    """By hand: with D11 = -D22 = r cos 2a, D12 = r sin 2a, W12 = 0, eq (18b) reads
    2 theta' sin phi = 2 r (cos 2a sin 2 theta - sin 2a cos 2 theta) = 2 r sin 2(theta - a),
    so theta' = (r / sin phi) sin 2(theta - a). Steady: theta* = a + n 90 deg. Linearised,
    d(delta)/dt = lambda delta with lambda = (2 r / sin phi) cos 2(theta* - a):
    +2r/sin phi at theta* = a (the major stretching axis: unstable), -2r/sin phi at
    theta* = a + 90 deg (stable: i = theta_D - theta_T = -90 deg)."""
    lam = 2 * rate / math.sin(math.radians(phi_deg))
    return {angle_deg: lam, angle_deg + 90.0: -lam}


@pytest.mark.parametrize("rate,angle,phi", [(0.1, 30.0, 35.0), (1.5, -20.0, 20.0), (0.02, 0.0, 60.0)])
def test_pure_shear_steady_solutions_and_their_stability(rate, angle, phi):
    lin = pure_shear_linearisation(rate, angle, phi)
    eps = 1e-3  # deg
    lines = []
    for star, lam in lin.items():
        # steady: theta_T stays where it starts (to round-off)
        r0 = rpam.solve("double-shearing", phi=phi, flow="pure-shear", rate=rate, angle=angle,
                        theta0=star, t_end=3 / abs(lam), n_points=11)
        assert np.max(np.abs(r0.theta_T - star)) < 1e-9
        # a small perturbation grows or decays at exp(lambda t): over 3 e-foldings
        t_end = 3.0 / abs(lam)
        for sign in (1, -1):
            r = rpam.solve("double-shearing", phi=phi, flow="pure-shear", rate=rate, angle=angle,
                           theta0=star + sign * eps, t_end=t_end, n_points=301)
            d = np.radians(np.asarray(r.theta_T) - star)
            assert np.all(np.sign(d) == sign)
            measured = float(np.polyfit(r.t, np.log(np.abs(d)), 1)[0])
            lines.append(f"theta* = {star:g} deg, delta0 = {sign * eps:+g} deg: lambda measured {measured:.10g} 1/s, hand "
                         f"2r/sin(phi) cos 2(theta*-a) = {lam:.10g} 1/s")
            assert measured == pytest.approx(lam, rel=1e-5), "; ".join(lines)
    # the nonlinear solution, also by hand: tan(theta - a) = tan(theta0 - a) exp(2 r t / sin phi)
    lam = lin[angle]
    r = rpam.solve("double-shearing", phi=phi, flow="pure-shear", rate=rate, angle=angle, theta0=angle + 40,
                   t_end=10 / lam, n_points=101)
    exact = angle + np.degrees(np.arctan2(math.tan(math.radians(40)) * np.exp(lam * r.t), 1.0))
    np.testing.assert_allclose(r.theta_T, exact, atol=1e-8, err_msg="; ".join(lines))
    assert np.asarray(r.theta_T)[-1] == pytest.approx(angle + 90, abs=0.01)  # the stable one
    print("; ".join(lines))


# --- the Python flow protocol ----------------------------------------------------------------
class HandRPAM:
    """The designed field (9), written by a user: rates only (the strain is integrated)."""

    def __init__(self, A, w):
        self.A, self.w = A, w

    def rates(self, t):
        s, c = self.A * np.sin(2 * self.w * t), self.A * np.cos(2 * self.w * t)
        return s, -s, c, c


class ReversedShear:
    """Simple shear at +0.3/s, reversed at t = 5 s (a jump: a breakpoint), with its strain."""

    breakpoints = (5.0,)

    def rates(self, t):
        g = np.where(np.asarray(t) < 5.0, 0.15, -0.15)
        return 0 * g, 0 * g, g, g

    def strain(self, t):
        t = np.asarray(t, dtype=float)
        gamma = np.where(t < 5.0, 0.3 * t, 1.5 - 0.3 * (t - 5.0))
        return 0 * t, 0 * t, gamma / 2


def test_a_user_written_flow_class_plugs_into_solve():
    ref = rpam.solve("double-shearing", phi=35, n_points=401)
    r = rpam.solve("double-shearing", phi=35, flow=HandRPAM(A, W), n_points=401)
    assert r.flow == "python:HandRPAM" and "scipy DOP853" in r.stats.message and r.success
    np.testing.assert_allclose(r.theta_T, ref.theta_T, atol=1e-8)
    np.testing.assert_allclose(r.theta_D, ref.theta_D, atol=1e-12)
    np.testing.assert_allclose(r.E_alpha, ref.E_alpha, atol=1e-11)  # integrated numerically
    np.testing.assert_allclose(r.E_beta, ref.E_beta, atol=1e-11)
    assert "scipy DOP853" in r.equations
    assert r.command().startswith("none: the flow is a Python object (HandRPAM)")
    # Euler in Python: eq (32) as the compiled kernel, to round-off
    e = rpam.solve("double-shearing", phi=35, flow=HandRPAM(A, W), method="euler", dt=1e-3, t_end=5)
    ec = rpam.solve("double-shearing", phi=35, method="euler", dt=1e-3, t_end=5)
    np.testing.assert_allclose(e.theta_T, ec.theta_T, atol=1e-11)
    assert e.euler_stability == pytest.approx(ec.euler_stability, rel=1e-9)
    # a batch is a loop of single solves (one solve_ivp per set)
    b = rpam.solve_batch("double-shearing", phi=[20.0, 35.0], flow=HandRPAM(A, W), n_points=51, t_end=4)
    one = rpam.solve("double-shearing", phi=20.0, flow=HandRPAM(A, W), n_points=51, t_end=4)
    np.testing.assert_array_equal(b[0].theta_T, one.theta_T)
    text = b.to_csv()
    assert "# flow: python:HandRPAM" in text


def test_breakpoints_and_strain_of_a_user_flow():
    r = rpam.solve("double-shearing", phi=35, flow=ReversedShear(), t_end=10, n_points=101)
    c = rpam.solve("double-shearing", phi=35, flow="cyclic-simple-shear", gamma_dot=0.3,
                   gamma_amplitude=1.5, t_end=10, n_points=101)
    np.testing.assert_allclose(r.theta_T, c.theta_T, atol=1e-9)
    np.testing.assert_array_equal(r.E_beta, ReversedShear().strain(r.t)[2] * 2)
    assert "2 pieces" in r.stats.message


def test_rpams_own_flow_objects_are_solved_as_by_name(tmp_path):
    pairs = [
        (PureShearFlow(0.2, 15.0), dict(flow="pure-shear", rate=0.2, angle=15.0)),
        (CyclicSimpleShearFlow(0.4, 0.3, "sine"), dict(flow="cyclic-simple-shear", gamma_dot=0.4,
                                                      gamma_amplitude=0.3, shape="sine")),
        (rpam.RPAMFlow(0.1, 0.2), dict(A=0.1, omega=0.2)),
        (rpam.read_table(rpam_table(tmp_path / "L.csv", 101)), dict(flow="table", flow_file=str(tmp_path / "L.csv"))),
    ]
    for obj, kw in pairs:
        a = rpam.solve("double-shearing", phi=30, flow=obj, t_end=5)
        b = rpam.solve("double-shearing", phi=30, t_end=5, **kw)
        np.testing.assert_array_equal(a.theta_T, b.theta_T)
        assert a.params == b.params and a.to_csv() == b.to_csv()
    with pytest.raises(ParameterError, match=r"^rate = 0\.3 is not allowed: only with a flow name"):
        rpam.solve("double-shearing", phi=30, flow=PureShearFlow(0.2, 15.0), rate=0.3)
    with pytest.raises(ParameterError) as e:  # an object's parameters are validated as by name
        rpam.solve("double-shearing", phi=30, flow=PureShearFlow(1e3, 15.0))
    assert e.value.name == "rate"


class NoRates:
    pass


class ThreeRates:
    def rates(self, t):
        return t, t, t


class NaNRates:
    def rates(self, t):
        return 0 * t, 0 * t, np.where(np.asarray(t) > 1, np.nan, 0.1), 0 * t


class Dilating:
    def rates(self, t):
        return 0.1 + 0 * t, 0 * t, 0 * t, 0 * t


@pytest.mark.parametrize("obj,text", [
    (NoRates(), "a flow name, or an object with rates(t)"),
    (ThreeRates(), "rates(t) returning 4 arrays of t's shape"),
    (NaNRates(), "rates(t) finite at every time"),
    (Dilating(), "isochoric"),
    ("pure", "one of rpam, simple-shear, pure-shear, cyclic-simple-shear, table"),
])
def test_bad_flow_objects_are_refused_in_one_line(obj, text):
    with pytest.raises(ParameterError) as e:
        rpam.solve("double-shearing", phi=35, flow=obj, t_end=2)
    assert e.value.name == "flow" and text in str(e.value) and "\n" not in str(e.value)


def test_python_euler_has_its_own_lower_cap():
    from rpam._solving.integrate import MAX_PYTHON_EULER_STEPS

    with pytest.raises(ParameterError, match="Euler steps for a Python flow") as e:
        rpam.solve("double-shearing", phi=35, flow=HandRPAM(A, W), method="euler", dt=1e-5, t_end=20)
    assert e.value.name == "dt" and f"{MAX_PYTHON_EULER_STEPS:.0e}" in str(e.value)
    # the compiled flow takes the same run
    assert rpam.solve("double-shearing", phi=35, method="euler", dt=1e-5, t_end=20).success


# --- the new parameters: validation, refusal elsewhere, CSV metadata and the command line -----
BAD = [
    (dict(flow="pure-shear"), "rate"),
    (dict(flow="pure-shear", rate=0), "rate"),
    (dict(flow="pure-shear", rate=-1), "rate"),
    (dict(flow="pure-shear", rate=1e3), "rate"),
    (dict(flow="pure-shear", rate=1, angle=400), "angle"),
    (dict(flow="pure-shear", rate=1, angle=float("nan")), "angle"),
    (dict(flow="pure-shear", rate=1, gamma_dot=1), "gamma_dot"),
    (dict(flow="pure-shear", rate=1, A=1), "A"),
    (dict(rate=1), "rate"),
    (dict(angle=1), "angle"),
    (dict(gamma_amplitude=1), "gamma_amplitude"),
    (dict(shape="sine"), "shape"),
    (dict(flow_file="L.csv"), "flow_file"),
    (dict(flow="simple-shear", gamma_dot=1, gamma_amplitude=1), "gamma_amplitude"),
    (dict(flow="cyclic-simple-shear", gamma_amplitude=0.1), "gamma_dot"),
    (dict(flow="cyclic-simple-shear", gamma_dot=1), "gamma_amplitude"),
    (dict(flow="cyclic-simple-shear", gamma_dot=0, gamma_amplitude=0.1), "gamma_dot"),
    (dict(flow="cyclic-simple-shear", gamma_dot=-1, gamma_amplitude=0.1), "gamma_dot"),
    (dict(flow="cyclic-simple-shear", gamma_dot=1, gamma_amplitude=0), "gamma_amplitude"),
    (dict(flow="cyclic-simple-shear", gamma_dot=1, gamma_amplitude=1e-9), "gamma_amplitude"),
    (dict(flow="cyclic-simple-shear", gamma_dot=1, gamma_amplitude=0.1, shape="square"), "shape"),
    (dict(flow="cyclic-simple-shear", gamma_dot=1, gamma_amplitude=0.1, rate=1), "rate"),
    (dict(flow="cyclic-simple-shear", gamma_dot=100, gamma_amplitude=1e-4, t_end=100), "t_end"),  # work
    (dict(flow="table"), "flow_file"),
    (dict(flow="table", flow_file=3), "flow_file"),
    (dict(flow="table", flow_file=""), "flow_file"),
    (dict(flow="table", flow_file="no/such/file.csv"), "flow_file"),
    (dict(flow="table", flow_file="a\nb.csv"), "flow_file"),
]


@pytest.mark.parametrize("kw,name", BAD)
def test_every_new_parameter_is_validated_and_named(kw, name):
    with pytest.raises(ParameterError) as exc:
        rpam.solve("double-shearing", phi=35, **kw)
    assert exc.value.name == name and str(exc.value).startswith(f"{name} = ")
    assert "\n" not in str(exc.value).split(" is not allowed")[1]


def test_messages_name_the_range_and_the_flows():
    with pytest.raises(ParameterError, match=r"^rate = 0 is not allowed: 0 < rate <= 100 \[1/s\]$"):
        rpam.solve("double-shearing", phi=35, flow="pure-shear", rate=0)
    with pytest.raises(ParameterError, match=r"^gamma_dot = -1 is not allowed: 0 < gamma_dot <= 100 \[1/s\]$"):
        rpam.solve("double-shearing", phi=35, flow="cyclic-simple-shear", gamma_dot=-1, gamma_amplitude=1)
    with pytest.raises(ParameterError, match=r"^gamma_dot = 1 is not allowed: only with flow='simple-shear' "
                                             r"or flow='cyclic-simple-shear'$"):
        rpam.solve("double-shearing", phi=35, gamma_dot=1)
    with pytest.raises(ParameterError, match=r"^angle = 400 is not allowed: -360 <= angle <= 360 \[deg\]$"):
        rpam.solve("double-shearing", phi=35, flow="pure-shear", rate=1, angle=400)


def test_t_end_must_lie_within_the_table(tmp_path):
    path = rpam_table(tmp_path / "L.csv", 11, t_end=4.0)
    with pytest.raises(ParameterError) as e:
        rpam.solve("double-shearing", phi=35, flow="table", flow_file=path, t_end=4.5)
    assert e.value.name == "t_end" and "t_end <= 4.0 s, the last time of flow_file" in str(e.value)
    assert rpam.solve("double-shearing", phi=35, flow="table", flow_file=path, t_end=4.0).success


@pytest.mark.parametrize("argv", [
    ["--flow", "pure-shear", "--rate", "0.2", "--angle", "30"],
    ["--flow", "cyclic-simple-shear", "--gamma-amplitude", "0.05", "--gamma-dot", "0.01", "--shape", "sine"],
    ["--flow", "table", "--flow-file", "TABLE"],
])
def test_the_metadata_command_line_regenerates_the_file(argv, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rpam_table(tmp_path / "L table.csv", 201, t_end=10.0)  # a space: the command quotes it
    argv = [a if a != "TABLE" else "L table.csv" for a in argv]
    code, _, err = run_cli(["solve", "double-shearing", "--phi", "35", "--t-end", "10", *argv,
                            "-o", "first.csv"])
    assert code == 0 and err == []
    text = (tmp_path / "first.csv").read_text()
    meta, _ = rpam.read_csv(text)
    if "table" in argv:
        assert meta["flow_file"] == "L table.csv"
        assert meta["flow_file_sha256"] == hashlib.sha256((tmp_path / "L table.csv").read_bytes()).hexdigest()
        assert "'L table.csv'" in meta["commands"][0]
    cmd = shlex.split(meta["commands"][0])
    assert cmd[:2] == ["rpam", "solve"]
    code, out, err = run_cli(cmd[1:])
    assert code == 0 and out == text


def test_the_regenerating_command_runs_as_a_program(tmp_path):
    path = rpam_table(tmp_path / "L.csv", 51, t_end=5.0)
    r = rpam.solve("revised-double-shearing", phi=35, h=2, flow="table", flow_file=path, t_end=5, n_points=26)
    cmd = shlex.split(r.command())
    p = subprocess.run([sys.executable, "-m", "rpam", *cmd[1:]], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout == r.to_csv()


def test_other_flows_csv_holds_no_new_keys():
    text = rpam.solve("double-shearing", phi=35, n_points=11).to_csv()
    for key in ("rate_per_s", "angle_deg", "gamma_amplitude", "shape", "flow_file"):
        assert f"# {key}:" not in text
    r = rpam.solve("double-shearing", phi=35, flow="pure-shear", rate=0.5, angle=10, n_points=11)
    meta, _ = rpam.read_csv(r.to_csv())
    assert meta["rate_per_s"] == 0.5 and meta["angle_deg"] == 10.0 and "flow_file" not in meta
    assert r.params["rate"] == 0.5 and r.params["angle"] == 10.0 and r.params["A"] is None


def test_flow_samples_are_kept_per_flow(tmp_path):
    _solve._samples.clear()
    tri = rpam.solve("coaxial", flow="cyclic-simple-shear", gamma_dot=1, gamma_amplitude=1, t_end=5)
    sin = rpam.solve("coaxial", flow="cyclic-simple-shear", gamma_dot=1, gamma_amplitude=1, shape="sine", t_end=5)
    assert not np.array_equal(tri.E_beta, sin.E_beta)
    p1 = rpam_table(tmp_path / "a.csv", 11, t_end=5.0)
    p2 = tmp_path / "b.csv"
    p2.write_bytes((tmp_path / "a.csv").read_bytes())
    a = rpam.solve("coaxial", flow="table", flow_file=p1, t_end=5)
    b = rpam.solve("coaxial", flow="table", flow_file=str(p2), t_end=5)
    assert a.theta_D is b.theta_D  # the same contents (SHA-256): the same samples
    rpam.solve("double-shearing", phi=35, flow=HandRPAM(A, W), t_end=1)
    assert len(_solve._samples) == 3  # a Python flow's samples are not kept
    _solve._samples.clear()


def test_work_bounds_of_each_new_flow(tmp_path):
    tri = CyclicSimpleShearFlow(2.0, 0.5)
    assert tri.rate_scale() == 2.0 and tri.deviator_radius_max() == 2.0
    assert tri.forcing_rate() == pytest.approx(math.pi / 2 * 4.0)
    fl = rpam.read_table(rpam_table(tmp_path / "L.csv", 2001))
    assert fl.rate_scale() == pytest.approx(2 * A)
    assert fl.deviator_radius_max() == pytest.approx(2 * A, rel=1e-12)
    assert fl.forcing_rate() == pytest.approx(2 * W, rel=1e-9)  # 2 theta_D turns at 2 omega
    # Euler's stability ratio uses the largest radius of the strain-rate circle of the flow
    r = rpam.solve("double-shearing", phi=35, flow="pure-shear", rate=0.5, t_end=1, method="euler", dt=0.1)
    assert r.euler_stability == pytest.approx(0.1 * 2 * (1 / (2 * math.sin(math.radians(35)))) * 1.0)


# --- hostile table files: one clear ParameterError line each, and exit 2 from the CLI ----------
def _body(rows):
    return "\n".join([HEADER, *rows]) + "\n"


def hostile(tmp_path, kind):
    p = tmp_path / f"{kind}.csv"
    if kind == "text":
        p.write_text("Dear user,\nthis is a letter, not a table.\n")
    elif kind == "nan":
        p.write_text(_body(["0,0,0.1,0,0", "1,0,nan,0,0", "2,0,0.1,0,0"]))
    elif kind == "decreasing":
        p.write_text(_body(["0,0,0.1,0,0", "2,0,0.1,0,0", "1,0,0.1,0,0"]))
    elif kind == "word":
        p.write_text(_body(["0,0,0.1,0,0", "1,0,abc,0,0"]))
    elif kind == "fields":
        p.write_text(_body(["0,0,0.1,0,0", "1,0,0.1,0"]))
    elif kind == "start":
        p.write_text(_body(["0.5,0,0.1,0,0", "1,0,0.1,0,0"]))
    elif kind == "one-row":
        p.write_text(_body(["0,0,0.1,0,0"]))
    elif kind == "trace":
        p.write_text(_body(["0,0.1,0,0,-0.1", "1,0.1,0,0,-0.09"]))
    elif kind == "large":
        p.write_text(_body(["0,0,0.1,0,0", "1,0,1000,0,0"]))
    elif kind == "big-file":  # 50 MB + 1 byte, sparse: nothing is written to disk
        with open(p, "wb") as fh:
            fh.truncate(50 * 10**6 + 1)
    elif kind == "binary":
        p.write_bytes(b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR" + bytes(range(256)))
    elif kind == "latin1":
        p.write_bytes((HEADER + "\n# caf\xe9\n0,0,0,0,0\n").encode("latin-1"))
    elif kind == "directory":
        p.mkdir()
    elif kind == "missing":
        pass
    return str(p)


HOSTILE = {
    "text": ("the header t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s", "line 1 reads 'Dear user,'"),
    "nan": ("finite numbers", "row 2 (line 3): L12_per_s = nan"),
    "decreasing": ("t_s strictly increasing [s]", "row 3 (line 4): t_s = 1.0 after 2.0"),
    "word": ("numbers in every row", "row 2 (line 3): 'abc' is not a number"),
    "fields": ("5 comma-separated numbers per row", "row 2 (line 3) has 4 fields"),
    "start": ("t_s starting at 0 [s]", "row 1 (line 2): t_s = 0.5"),
    "one-row": ("at least 2 rows", "it has 1"),
    "trace": ("|L11 + L22| <= 1e-09 x max|L|", "row 2 (line 3): L11 + L22 = 0.010000000000000009"),
    "large": ("|L_ij| <= 100 [1/s]", "row 2 (line 3): L12_per_s = 1000.0"),
    "big-file": ("a file of at most 50 MB (50000000 bytes)", "it has 50000001 bytes"),
    "binary": ("a text file, not binary", "line 3 holds a NUL byte"),
    "latin1": ("a text file (UTF-8), not binary", "line 2: byte"),
    "directory": ("a file, not a directory", ""),
    "missing": ("an existing file", "no such file"),
}


@pytest.mark.parametrize("kind", list(HOSTILE))
def test_hostile_table_files_give_one_clear_line(kind, tmp_path):
    path = hostile(tmp_path, kind)
    allowed, detail = HOSTILE[kind]
    with pytest.raises(ParameterError) as e:
        rpam.solve("double-shearing", phi=35, flow="table", flow_file=path, t_end=1)
    msg = str(e.value)
    assert e.value.name == "flow_file" and msg.startswith(f"flow_file = {path!r} is not allowed: ")
    assert allowed in msg and detail in msg and "\n" not in msg, msg
    code, out, err = run_cli(["solve", "double-shearing", "--phi", "35", "--flow", "table",
                              "--flow-file", path, "--t-end", "1"])
    assert code == 2 and out == "" and err == [f"rpam: error: {msg}"]


def test_more_rows_than_the_cap(tmp_path, monkeypatch):
    """10**7 rows would be over 50 MB (the size check comes first); the row cap itself is
    checked with a smaller cap: the first row beyond it is named."""
    monkeypatch.setattr(_flows, "MAX_TABLE_ROWS", 1000)
    rows = [f"{k},0,0.1,0,0" for k in range(1001)]
    path = tmp_path / "long.csv"
    path.write_text(_body(rows))
    with pytest.raises(ParameterError, match=r"at most 1000 rows \(row 1001 \(line 1002\) is one more\)$"):
        rpam.read_table(path)
    path.write_text(_body(rows[:1000]))
    assert rpam.read_table(path).t.size == 1000
    # and a real 10**7-row table is refused by its size before a byte is read
    big = tmp_path / "ten-million.csv"
    with open(big, "wb") as fh:
        fh.write((HEADER + "\n").encode())
        fh.truncate(10**7 * len("0,0,0,0,0\n"))
    with pytest.raises(ParameterError, match="a file of at most 50 MB"):
        rpam.read_table(big)


def test_a_table_rejects_a_fifo_and_a_device(tmp_path):
    with pytest.raises(ParameterError, match="a regular file"):
        rpam.read_table("/dev/zero")  # would never end
    if hasattr(os, "mkfifo"):
        fifo = tmp_path / "pipe"
        os.mkfifo(fifo)
        with pytest.raises(ParameterError, match="a regular file"):
            rpam.read_table(fifo)


def test_a_dilatant_model_takes_a_table_with_a_trace(tmp_path):
    """The trace check is for the incompressible models: with chi > 0 the flow prescribes
    the deviatoric rate and the spin, and (17a) gives the volumetric rate."""
    path = hostile(tmp_path, "trace")
    r = rpam.solve("double-shearing", phi=35, chi=5, flow="table", flow_file=path, t_end=1, n_points=11)
    assert r.success and r.D_v is not None
    with pytest.raises(ParameterError, match="isochoric"):
        rpam.solve("double-shearing", phi=35, chi=0, flow="table", flow_file=path, t_end=1)


def test_a_table_header_may_have_spaces_comments_and_a_bom(tmp_path):
    p = tmp_path / "ok.csv"
    p.write_bytes(("\ufeff# made by hand\n\n t_s , L11_per_s,L12_per_s,L21_per_s,L22_per_s\r\n"
                   "0,0,0.2,0,0\r\n# a comment between rows\n1.5, 0, 0.2, 0, 0\r\n").encode("utf-8"))
    fl = rpam.read_table(p)
    np.testing.assert_array_equal(fl.t, [0.0, 1.5])
    assert isinstance(fl, TableFlow) and fl.path == str(p)
