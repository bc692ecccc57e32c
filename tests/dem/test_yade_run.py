"""A small real YADE run (<= 200 particles, well under 60 s here): skipped where YADE is absent."""

import shutil

import numpy as np
import pytest

import rpam
from rpam._dem import post
from rpam._dem.run import DemOptions, build_flow, run_dem

pytestmark = pytest.mark.skipif(shutil.which("yade") is None, reason="YADE not installed (apt-get install yade)")


def test_a_small_rpam_run(tmp_path):
    out, raw = tmp_path / "r.csv", tmp_path / "raw.csv"
    seen = []
    run_dem("rpam", A=0.1257, omega=0.3142, t_end=1.0, n_points=11, options=DemOptions(particles=120, inertial_number=2e-3),
            out=out, keep_raw=raw, progress=lambda *a: seen.append(a))
    assert {a[0] for a in seen} >= {"compress", "relax", "flow"}
    m = rpam.read_measured(out)
    assert m.loading["flow"] == "rpam" and m.loading["A"] == 0.1257 and m.loading["omega"] == 0.3142
    assert 8 <= m.n <= 10  # the isotropic record(s) at t = 0 dropped
    fl = build_flow("rpam", A=0.1257, omega=0.3142, t_end=1.0)
    meta, cols = post.read_raw(raw.read_text())
    # the velocity gradient YADE applied is the flow's at every record, to 1e-12
    assert post.check_velgrad(cols, fl) <= 1e-12
    # theta_T is the least compressive axis of the recorded stress (mod 180 deg)
    k = np.searchsorted(cols["t_s"], m.t)
    for j, kk in enumerate(k):
        s12 = 0.5 * (cols["S12"][kk] + cols["S21"][kk])  # the symmetric part
        S = np.array([[cols["S11"][kk], s12], [s12, cols["S22"][kk]]])
        w, v = np.linalg.eigh(S)
        ang = np.degrees(np.arctan2(v[1, 1], v[0, 1]))
        assert (ang - m.theta_T[j] + 90) % 180 - 90 == pytest.approx(0, abs=1e-7)
    # the servo holds the mean stress near p0 = 100 kPa; the assembly is in contact
    c = {n: np.asarray(v) for n, v in rpam.read_csv(out.read_text())[1].items()}
    assert np.all(np.abs(c["p_kpa"] - 100.0) < 15.0)
    assert np.all(c["Z"] > 3.0)
    assert meta["yade_version"].startswith("20")
    assert float(m.meta["dem_particle_steps_per_s"]) > 0
    assert rpam.compare(m).best is not None
