"""The post-processing of a DEM run on synthetic raw records (no YADE needed): theta_T is the
principal direction of the recorded stress in rpam's convention, the CSV reads back with
rpam.read_measured and its metadata rebuilds the flow, the velGrad check catches a wrong L."""

import math

import numpy as np
import pytest

import rpam
from rpam._dem import post
from rpam._dem.cli import add_arguments, main
from rpam._dem.run import DemOptions, build_flow, command_line, flow_job

COLS = (["t_s", "tL_s"] + [f"L{a}{b}" for a in (1, 2, 3) for b in (1, 2, 3)]
        + [f"S{a}{b}" for a in (1, 2, 3) for b in (1, 2, 3)]
        + [f"F{a}{b}" for a in (1, 2, 3) for b in (1, 2, 3)]
        + [f"Fab{a}{b}" for a in (1, 2, 3) for b in (1, 2, 3)]
        + ["Z", "Zm", "unbalanced", "I", "V_over_V0", "step"])


def synthetic_raw(fl, theta_T_deg, *, t=None, dt=1e-4, p=1e5, sin_phi=0.5, L_error=None):
    """A raw record as yade_driver.py writes it: the flow's L at t + dt/2, a tension-positive
    stress whose least compressive in-plane axis is theta_T_deg."""
    t = np.linspace(0.0, 10.0, 101) if t is None else t
    tL = t + 0.5 * dt
    D11, D22, D12, W12 = fl.rates(tL)
    L = np.zeros((t.size, 3, 3))
    L[:, 0, 0], L[:, 0, 1], L[:, 1, 0], L[:, 1, 1] = D11, D12 + W12, D12 - W12, D22
    L[:, 2, 2] = 1e-3 * np.sin(t)
    if L_error is not None:
        L_error(L)
    th = np.radians(theta_T_deg)
    # rpam.stress_state's form, compression positive, turned to tension positive
    s11 = -(p * (1 - sin_phi * np.cos(2 * th)))
    s22 = -(p * (1 + sin_phi * np.cos(2 * th)))
    s12 = p * sin_phi * np.sin(2 * th)
    S = np.zeros((t.size, 3, 3))
    S[:, 0, 0], S[:, 1, 1], S[:, 0, 1], S[:, 1, 0], S[:, 2, 2] = s11, s22, s12, s12, -p
    F = np.tile(np.eye(3), (t.size, 1, 1))
    fab = np.zeros((t.size, 3, 3))
    a = th + np.pi / 2  # contact normals along the major compression
    fab[:, 0, 0] = 1 / 3 + 0.1 * np.cos(2 * a)
    fab[:, 1, 1] = 1 / 3 - 0.1 * np.cos(2 * a)
    fab[:, 0, 1] = fab[:, 1, 0] = 0.1 * np.sin(2 * a)
    fab[:, 2, 2] = 1 / 3
    rows = np.column_stack([t, tL, L.reshape(-1, 9), S.reshape(-1, 9), F.reshape(-1, 9), fab.reshape(-1, 9),
                            np.full(t.size, 4.5), np.full(t.size, 4.6), np.full(t.size, 1e-3),
                            np.full(t.size, 5e-4), 1 + 1e-3 * t, np.arange(t.size) * 100])
    head = "# yade_version: synthetic\n# particles: 10\n# particle_steps_per_s: 1e6\n" + ",".join(COLS) + "\n"
    return head + "\n".join(",".join(repr(float(x)) for x in r) for r in rows) + "\n"


@pytest.fixture(scope="module")
def rpam_flow():
    return build_flow("rpam", A=0.1257, omega=0.3142, t_end=10.0)


def test_theta_T_is_the_least_compressive_axis_of_the_recorded_stress(rpam_flow):
    t = np.linspace(0, 10, 101)
    want = 45.0 - 25.0 * t  # turns through several half-turns: unwrapped continuously
    text = post.postprocess(synthetic_raw(rpam_flow, want, t=t), rpam_flow)
    m = rpam.read_measured(text)
    assert m.n == t.size
    np.testing.assert_allclose(m.theta_T, want, atol=1e-9)
    # the eigenvector of the algebraically greatest eigenvalue of the recorded stress
    _, cols = post.read_raw(synthetic_raw(rpam_flow, want, t=t))
    for k in (0, 37, 100):
        S = np.array([[cols["S11"][k], cols["S12"][k]], [cols["S21"][k], cols["S22"][k]]])
        w, v = np.linalg.eigh(S)
        ang = math.degrees(math.atan2(v[1, 1], v[0, 1]))
        assert (ang - m.theta_T[k] + 90) % 180 - 90 == pytest.approx(0, abs=1e-9)
    out = {k: np.array(v) for k, v in rpam.read_csv(text)[1].items()}
    # the fabric's major direction is the major compression, theta_T + 90
    np.testing.assert_allclose(out["fabric_deg"], want + 90, atol=1e-9)
    np.testing.assert_allclose(out["i_deg"], out["theta_D_deg"] - out["theta_T_deg"], atol=1e-12)
    np.testing.assert_allclose(out["p_kpa"], 100.0, rtol=1e-12)
    np.testing.assert_allclose(out["sin_phi_m"], 0.5, rtol=1e-12)


@pytest.mark.parametrize("flow, kw", [
    ("rpam", {"A": 0.1257, "omega": 0.3142}),
    ("simple-shear", {"gamma_dot": 0.1}),
    ("pure-shear", {"rate": 0.05, "angle": 30.0}),
    ("cyclic-simple-shear", {"gamma_dot": 0.1, "gamma_amplitude": 0.05}),
    ("cyclic-simple-shear", {"gamma_dot": 0.1, "gamma_amplitude": 0.05, "shape": "sine"}),
])
def test_the_csv_reads_back_and_its_metadata_rebuilds_the_flow(flow, kw, tmp_path):
    fl = build_flow(flow, t_end=10.0, **kw)
    text = post.postprocess(synthetic_raw(fl, 30.0 + 0 * np.linspace(0, 10, 101)), fl,
                            options=DemOptions(), t_end=10.0, n_points=101, command="rpam dem ...")
    path = tmp_path / "r.csv"
    path.write_text(text)
    m = rpam.read_measured(path)
    assert m.loading["flow"] == flow
    for k, v in kw.items():
        assert m.loading[k] == v
    np.testing.assert_array_equal(m.theta_D, np.degrees(fl.theta_D(m.t)))
    assert m.settings["phi"] == pytest.approx(30.0, abs=1e-3)  # asin(0.5)
    assert m.settings["theta0"] == pytest.approx(float(np.degrees(fl.theta_D(np.zeros(1)))[0]))
    c = rpam.compare(m)  # ranks without other arguments
    assert c.best is not None


def test_table_flow_round_trip(tmp_path):
    tab = tmp_path / "L.csv"
    tt = np.linspace(0, 10, 11)
    tab.write_text("t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s\n" + "\n".join(
        f"{float(x)!r},{float(0.01 * x)!r},0.1,0.0,{float(-0.01 * x)!r}" for x in tt) + "\n")
    fl = build_flow("table", flow_file=str(tab), t_end=10.0)
    job = flow_job(fl)
    assert job["flow"] == "table" and len(job["table_t"]) == 11
    text = post.postprocess(synthetic_raw(fl, np.full(101, 20.0)), fl)
    (tmp_path / "r.csv").write_text(text)
    m = rpam.read_measured(tmp_path / "r.csv")
    assert m.loading["flow"] == "table"


def test_the_velgrad_check_catches_a_wrong_velgrad(rpam_flow):
    good = synthetic_raw(rpam_flow, np.full(101, 30.0))
    _, cols = post.read_raw(good)
    assert post.check_velgrad(cols, rpam_flow) <= 1e-15

    def one_part_in_1e10(L):
        L[50, 0, 1] *= 1 + 1e-10

    with pytest.raises(ValueError, match=r"velGrad L12 .*relative difference 1e-10"):
        post.postprocess(synthetic_raw(rpam_flow, np.full(101, 30.0), L_error=one_part_in_1e10), rpam_flow)

    def late_by_a_step(L):  # evaluated at t + 3 dt/2 instead of t + dt/2
        fl = rpam_flow
        t = np.linspace(0, 10, 101) + 1.5e-4
        D11, D22, D12, W12 = fl.rates(t)
        L[:, 0, 0], L[:, 1, 1] = D11, D22

    with pytest.raises(ValueError, match="velGrad L11"):
        post.postprocess(synthetic_raw(rpam_flow, np.full(101, 30.0), L_error=late_by_a_step), rpam_flow)

    def out_of_plane(L):
        L[3, 0, 2] = 1e-20

    with pytest.raises(ValueError, match="L13 .* not 0"):
        post.postprocess(synthetic_raw(rpam_flow, np.full(101, 30.0), L_error=out_of_plane), rpam_flow)


def test_the_driver_formulas_equal_rpam_flows_bit_for_bit():
    """yade_driver.flow_rates (pure math, YADE's Python) gives rpam's rates(t) floats."""
    import importlib.util
    import os
    import sys
    import types

    spec = importlib.util.spec_from_file_location(
        "yade_driver_under_test", os.path.join(os.path.dirname(post.__file__), "yade_driver.py"))
    fake = types.ModuleType("yade")
    fake.pack, fake.utils = object(), object()
    sys.modules.setdefault("yade", fake)
    try:
        drv = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(drv)
    finally:
        if sys.modules.get("yade") is fake:
            del sys.modules["yade"]
    t = np.concatenate([np.linspace(0, 30, 1001), [0.5, 1.5, 2.5, 3.5, 4.999999999]])
    for flow, kw in [("rpam", {"A": 0.1257, "omega": 0.3142}), ("simple-shear", {"gamma_dot": 0.1}),
                     ("pure-shear", {"rate": 0.05, "angle": 30.0}),
                     ("cyclic-simple-shear", {"gamma_dot": 0.1, "gamma_amplitude": 0.05}),
                     ("cyclic-simple-shear", {"gamma_dot": 0.1, "gamma_amplitude": 0.05, "shape": "sine"})]:
        fl = build_flow(flow, t_end=30.0, **kw)
        job = flow_job(fl)
        want = np.stack(fl.rates(t))
        got = np.array([drv.flow_rates(job, float(x)) for x in t]).T
        np.testing.assert_array_equal(got, want, err_msg=flow)


def test_bad_options_are_one_line(capsys):
    assert main(["rpam", "--particles", "3", "--out", "x.csv"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "particles" in err and "3" in err
    assert main(["rpam", "--A", "-1", "--out", "x.csv"]) == 2
    assert "A = -1.0" in capsys.readouterr().err


def test_missing_yade_is_one_line_naming_apt_get(monkeypatch, capsys, tmp_path):
    monkeypatch.setenv("RPAM_YADE", "")
    monkeypatch.setenv("PATH", str(tmp_path))
    assert main(["rpam", "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "apt-get install yade" in err
    assert not (tmp_path / "x.csv").exists()


def test_the_recorded_command_parses_back_to_the_run():
    import argparse

    opts = DemOptions(particles=123, packing="loose", seed=7, inertial_number=8e-4)
    cmd = command_line({"flow": "rpam", "A": 0.1, "omega": 0.2}, 5.0, 51, opts, "r.csv")
    p = argparse.ArgumentParser()
    add_arguments(p)
    import shlex

    args = p.parse_args(shlex.split(cmd)[2:])
    assert (args.flow, args.A, args.omega, args.t_end, args.n_points, args.out) == ("rpam", 0.1, 0.2, 5.0, 51, "r.csv")
    assert DemOptions(**{k: getattr(args, k) for k in DemOptions.__dataclass_fields__}) == opts


def test_quasi_static_warning_names_I_and_the_fix():
    assert post.quasi_static_warning({"dem_inertial_number_max": "5e-4"}) is None
    w = post.quasi_static_warning({"dem_inertial_number_max": "2.5e-3"})
    assert "2.5e-03" in w or "0.0025" in w
    assert "smaller rate" in w and "density" in w
