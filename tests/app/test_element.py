"""The element view of the explorer (app/rpam_explorer/element_view.py), in-process: what it
hands the browser is rpam's numbers, packed so that the browser only indexes them."""

import sys
from pathlib import Path

import numpy as np
import pytest

import rpam

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "app"))
pytest.importorskip("panel")
from rpam_explorer import Explorer  # noqa: E402
from rpam_explorer.views.element import CROSS_MODELS  # noqa: E402
from rpam_explorer.state import CURSOR_STEPS  # noqa: E402


def _frame(view, k):
    """Decode frame k of the flat array the way the browser does (_SHOW_FRAME)."""
    f = view.figures
    args = f.show_frame.args
    width, v = args["width"], np.asarray(f.frames.data["v"])
    out = {}
    for src, cols in args["targets"]:
        out[src.name] = {name: v[k * width + off: k * width + off + w] for name, off, w in cols}
    return out


@pytest.fixture
def ex():
    e = Explorer()
    e.__panel__()
    e._tabs.active = 1  # the element tab
    return e


def test_the_element_tab_draws_rpams_frames(ex):
    el = ex.element
    assert el is not None
    view = ex.view
    t = np.linspace(0, view.params["t_end"], CURSOR_STEPS + 1)
    fr = rpam.element_frames({m: view.result(m) for m in view.models}, t)
    for k in (0, 37, CURSOR_STEPS):
        got = _frame(el, k)
        np.testing.assert_array_equal(got["element-square"]["x"], fr.square_x[k])
        np.testing.assert_array_equal(got["element-square"]["y"], fr.square_y[k])
        F = rpam.deformation_gradient(view.result("double-shearing"), [fr.t[k]])
        X, Y = rpam.SQUARE
        np.testing.assert_allclose(got["element-square"]["x"], F.F11[0] * X + F.F12[0] * Y, atol=1e-12)
        # the crosses: strain rate first, then each model shown, two axes each
        x0, y0 = got["element-crosses"]["x0"], got["element-crosses"]["y0"]
        x1, y1 = got["element-crosses"]["x1"], got["element-crosses"]["y1"]
        ang = np.degrees(np.arctan2(y1 - y0, x1 - x0))
        want = [fr.theta_D[k], fr.theta_D[k] + 90]
        for m in CROSS_MODELS:
            if m in fr.theta_T:
                want += [fr.theta_T[m][k], fr.theta_T[m][k] + 90]
        want = np.array(want)  # NaN where a model has no real solution (the Cosserat-type at 35 deg)
        np.testing.assert_array_equal(np.isnan(ang), np.isnan(want))
        ok = ~np.isnan(want)
        np.testing.assert_allclose((ang[ok] - want[ok] + 90) % 180 - 90, 0, atol=1e-9)
        # the free-rotating wedge theta_D +/- phi/2 (and its opposite)
        np.testing.assert_allclose(got["element-wedge"]["start"][0], fr.theta_D[k] - 17.5)
        np.testing.assert_allclose(got["element-wedge"]["end"][0], fr.theta_D[k] + 17.5)
        # the picked model's pole on the stress circle
        pole = fr.stress["double-shearing"]
        assert got["mohr-stress-points"]["x"][0] == pole.pole_normal[k]
        assert got["mohr-stress-points"]["y"][0] == pole.pole_shear[k]
    cross = el.figures.src_cross.data
    assert len(cross["color"]) == len(cross["x0"]) == 2 + 2 * 4  # four single-curve models shown
    assert el.figures.texts.data["info"][0].startswith("t = 0.00 s")


def test_pick_moves_the_slip_lines_and_the_frames_follow_each_solve(ex):
    el = ex.element
    el.pick = "revised-double-shearing"
    view = ex.view
    r = view.result("revised-double-shearing")
    got = _frame(el, 50)
    t50 = view.params["t_end"] * 50 / CURSOR_STEPS
    th = rpam.state_at(r, t50)["theta_T"]
    S1, S2 = rpam.characteristics(th, 35.0)
    d = got["element-slip"]
    ang = np.degrees(np.arctan2(d["y1"] - d["y0"], d["x1"] - d["x0"]))
    np.testing.assert_allclose((ang - [S1, S2] + 90) % 180 - 90, 0, atol=1e-9)
    ex.state.phi = 20.0  # a solve while the tab is shown: new frames at once
    r2 = ex.view.result("revised-double-shearing")
    th2 = rpam.state_at(r2, t50)["theta_T"]
    assert el._frames.theta_T["revised-double-shearing"][50] == pytest.approx(th2)
    ex._tabs.active = 0  # hidden: the next solve marks the frames stale ...
    ex.state.phi = 25.0
    assert ex._element_stale
    assert el._frames.theta_T["revised-double-shearing"][50] == pytest.approx(th2)
    ex._tabs.active = 1  # ... and they follow when the tab is shown again
    th3 = rpam.state_at(ex.view.result("revised-double-shearing"), t50)["theta_T"]
    assert not ex._element_stale
    assert el._frames.theta_T["revised-double-shearing"][50] == pytest.approx(th3)


def test_only_the_band_or_no_solution_is_said_so(ex):
    ex.state.models = ["free-rotating"]
    el = ex.element
    assert len(el.figures.src_cross.data["x0"]) == 2  # the strain-rate cross only
    assert "Not drawn" not in el.note.object
    ex.state.param.update(models=["cosserat"], phi=40.0)  # no real solution in places
    info = el.figures.texts.data["info"]
    assert any("no real solution" in s for s in info)


def test_the_browser_writes_are_not_synced_back(ex):
    f = ex.element.figures
    assert not f.slider.syncable and not f.play.syncable and not f.caption.syncable
    for src, _ in f.show_frame.args["targets"]:
        assert not src.syncable, src.name


def test_make_gif_renders_in_a_worker_process_with_progress(ex, tmp_path):
    """The GIF of the session's settings is made by rpam.animate in another process (not on
    the server's event loop), within the caps, with its progress readable meanwhile."""
    from PIL import Image
    from rpam_explorer.views import gif

    ex.state.param.update(models=["double-shearing", "free-rotating"], t_end=10.0, chi=3.0)
    for m, kw in gif.solve_settings(ex.view).items():  # the worker solves exactly what is shown
        again, shown = rpam.solve(m, **kw), ex.view.result(m)
        for name in ("theta_T", "theta_T_lower", "eps_v"):
            a, b = getattr(again, name), getattr(shown, name)
            assert (a is None) == (b is None) and (a is None or np.array_equal(np.ma.filled(a, 0), np.ma.filled(b, 0)))
    maker = ex.element.gif
    try:
        assert maker.start(ex.view)
        assert not maker.start(ex.view)  # one at a time per session
        import time
        deadline = time.monotonic() + 120
        while not maker.poll():
            assert time.monotonic() < deadline
            time.sleep(0.2)
        assert maker.data and not maker.download.disabled and "GIF ready" in maker.status.object
        path = tmp_path / "a.gif"
        path.write_bytes(maker._file().read())
        with Image.open(path) as im:
            assert im.n_frames == gif.MAX_FRAMES and im.size == gif.GIF_SIZE
        assert maker.future.result() == maker.data
    finally:
        gif.shutdown()


def test_the_stress_circle_and_coulomb_lines_are_rpams(ex):
    """The yield circle is rpam.stress_state's (centre and radius over p) and each Coulomb
    line runs from the origin through the point rpam.coulomb_points gives."""
    ex.state.phi = 27.5
    f = ex.element.figures
    st = rpam.stress_state(0.0, 27.5)
    assert f.src_s_circle.data["x"] == [float(st.centre)] and f.src_s_circle.data["r"] == [float(st.radius)]
    d = f.src_coulomb.data
    for k, (n, t) in enumerate(rpam.coulomb_points(27.5)):
        assert d["x0"][k] == 0.0 and d["y0"][k] == 0.0
        assert d["y1"][k] * n == pytest.approx(d["x1"][k] * t, rel=1e-12)  # through (n, t)
        assert d["x1"][k] > float(st.centre + st.radius)  # drawn out past the circle
