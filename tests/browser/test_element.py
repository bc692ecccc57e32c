"""The element view in the served explorer: what the page draws at a cursor frame is rpam's
F(t)·square, θ_T and Mohr points; moving its cursor or playing sends nothing to the server."""

from __future__ import annotations

import numpy as np
import pytest
from playwright.sync_api import expect

import rpam
from pagekit import data, open_page

pytestmark = pytest.mark.browser

STEPS = 200  # the explorer's cursor positions (app state.CURSOR_STEPS)

SET_FRAME = """(k) => {
  const s = Bokeh.documents[0].get_model_by_name('element-cursor');
  s.value = k;
}"""

FRAMES_READY = """() => {
  const m = Bokeh.documents[0].get_model_by_name('element-frames');
  return !!m && m.data.v.length > 0;
}"""


def open_element(page, server, query=""):
    watch = open_page(page, server, query)
    page.get_by_text("Element", exact=True).first.click()
    page.wait_for_function(FRAMES_READY, timeout=30000)
    return watch


def _angles(d):
    x0, y0, x1, y1 = (np.array(d[c], dtype=float) for c in ("x0", "y0", "x1", "y1"))
    return np.degrees(np.arctan2(y1 - y0, x1 - x0))


def _same_axis(a, b):
    return np.abs((np.asarray(a) - np.asarray(b) + 90.0) % 180.0 - 90.0)


def test_the_element_view_draws_rpams_element_and_moves_without_the_server(page, server, artifacts):
    sent = []
    page.on("websocket", lambda ws: ws.on("framesent", lambda payload: sent.append(payload)))
    watch = open_element(page, server, "?models=double-shearing,revised-double-shearing,free-rotating")
    page.wait_for_timeout(300)
    # the same solve in rpam
    models = ["double-shearing", "revised-double-shearing", "free-rotating"]
    ex = rpam.explore(models, phi=35.0, h=2.0, theta0=45.0)
    t_end = ex.params["t_end"]
    n_before = len(sent)
    for k in (0, 73, 200):
        page.evaluate(SET_FRAME, k)
        page.wait_for_function("(k) => Bokeh.documents[0].get_model_by_name('element-cursor').value === k",
                               arg=k, timeout=5000)
        t = t_end * k / STEPS
        sq = data(page, "element-square")
        r = ex.result("double-shearing")
        s = rpam.state_at(r, t)
        F = rpam.deformation_gradient(r, [s["t"]])
        X, Y = rpam.SQUARE
        np.testing.assert_allclose(sq["x"], F.F11[0] * X + F.F12[0] * Y, atol=1e-9)
        np.testing.assert_allclose(sq["y"], F.F21[0] * X + F.F22[0] * Y, atol=1e-9)
        ang = _angles(data(page, "element-crosses"))
        want = [s["theta_D"], s["theta_D"] + 90]
        for m in ("double-shearing", "revised-double-shearing"):
            th = rpam.state_at(ex.result(m), t)["theta_T"]
            want += [th, th + 90]
        assert np.all(_same_axis(ang, want) < 1e-9), (k, ang, want)
        pts = data(page, "mohr-stress-points")
        st = rpam.stress_state(s["theta_T"], 35.0)
        m = rpam.mohr_circle(st.sigma11, st.sigma22, st.sigma12)
        assert pts["x"][0] == pytest.approx(float(m.pole_normal), abs=1e-9)
        assert pts["y"][0] == pytest.approx(float(m.pole_shear), abs=1e-9)
        assert pts["x"][-1] == pytest.approx(float(m.x_normal), abs=1e-9)  # the picked model's X-face
        wedge = data(page, "element-wedge")
        assert wedge["start"][0] == pytest.approx(s["theta_D"] - 17.5, abs=1e-9)
    # play: the cursor advances and the element repaints, and nothing went to the server
    square0 = data(page, "element-square")["x"]
    page.locator(".bk-btn", has_text="Play").first.click()
    page.wait_for_function("() => Bokeh.documents[0].get_model_by_name('element-cursor').value >= 5",
                           timeout=10000)
    page.locator(".bk-btn", has_text="Play").first.click()
    assert data(page, "element-square")["x"] != square0
    page.wait_for_timeout(300)
    assert sent[n_before:] == [], f"{len(sent) - n_before} websocket frames sent while the cursor moved"
    # the explorer's own time cursor moves the element's (a link in the page)
    page.evaluate("""() => { const d = Bokeh.documents[0];
        [...d.all_models].find((m) => 'loop_policy' in m.properties).value = 120; }""")
    page.wait_for_function("() => Bokeh.documents[0].get_model_by_name('element-cursor').value === 120",
                           timeout=5000)
    page.screenshot(path=str(artifacts / "element-view.png"), full_page=True)
    assert watch.errors == [] and watch.external() == []


def test_make_and_download_the_gif_of_the_element(page, server, tmp_path):
    from PIL import Image

    watch = open_element(page, server, "?models=revised-double-shearing&t_end=10")
    page.locator(".rpam-gif-make button").first.click()
    page.locator(".rpam-gif-progress").first.wait_for(state="visible", timeout=10000)
    expect(page.locator(".rpam-gif-status").first).to_contain_text("GIF ready", timeout=120000)
    with page.expect_download(timeout=30000) as dl:
        page.locator(".rpam-gif-download a, .rpam-gif-download button").first.click()
    path = tmp_path / "element.gif"
    dl.value.save_as(path)
    with Image.open(path) as im:
        assert im.n_frames == 120
    assert watch.errors == [] and watch.external() == []
