"""The explorer on a lecture-room projector (1280×720): the projector layout fits the screen,
and numbers read as a person writes them while the link keeps the exact values."""

from __future__ import annotations

import math

import pytest
from playwright.sync_api import expect

import rpam
from pagekit import Watch, open_page, texts, url_params, widget_value

pytestmark = pytest.mark.browser

FITS = """() => [document.documentElement.scrollWidth, document.documentElement.scrollHeight,
                 window.innerWidth, window.innerHeight]"""
PLOTS = (".rpam-plot-theta", ".rpam-plot-i")


@pytest.fixture
def projector(browser):
    ctx = browser.new_context(viewport={"width": 1280, "height": 720})
    page = ctx.new_page()
    yield page
    ctx.close()


def on_screen(page, selector):
    box = page.locator(selector).first.bounding_box()
    return box is not None and box["x"] >= 0 and box["y"] >= 0 and \
        box["x"] + box["width"] <= 1280 + 0.5 and box["y"] + box["height"] <= 720 + 0.5


def test_projector_layout_fits_1280_by_720(projector, server, artifacts):
    page = projector
    Watch(page, server)
    page.goto(server.url + "?layout=presentation")
    # the strain circle is not in this layout: wait for the theta_T curves instead
    page.wait_for_function("""() => window.Bokeh && Bokeh.documents.length &&
        Bokeh.documents[0].get_model_by_name('theta-double-shearing') &&
        Bokeh.documents[0].get_model_by_name('theta-double-shearing').data.ys.length > 0""", timeout=30000)
    page.wait_for_timeout(500)
    sw, sh, w, h = page.evaluate(FITS)
    assert (w, h) == (1280, 720)
    assert sw <= w, f"the page scrolls sideways: {sw} px wide"
    assert sh <= h, f"the page scrolls down: {sh} px high"
    for sel in PLOTS:
        assert on_screen(page, sel), (sel, page.locator(sel).first.bounding_box())
    page.screenshot(path=str(artifacts / "explorer-projector-1280x720.png"))
    # the controls fold out and back
    assert not page.locator(".rpam-phi").first.is_visible()
    page.locator(".rpam-show-controls button").first.click()
    page.locator(".rpam-phi").first.wait_for(state="visible", timeout=10000)
    assert page.evaluate(FITS)[0] <= 1280
    page.locator(".rpam-show-controls button").first.click()
    page.locator(".rpam-phi").first.wait_for(state="hidden", timeout=10000)
    # back to the full layout, and the link says so
    page.locator(".rpam-layout button", has_text="Full").first.click()
    page.wait_for_function("() => location.search.includes('layout=full')", timeout=10000)
    page.locator(".rpam-phi").first.wait_for(state="visible", timeout=10000)


def test_numbers_read_as_a_person_writes_them_and_the_link_keeps_them_exact(projector, server):
    page = projector
    open_page(page, server)
    page.wait_for_function("() => location.search.includes('A=')", timeout=10000)
    A, omega = rpam.DEFAULTS["A"], rpam.DEFAULTS["omega"]
    expect(page.locator(".rpam-A input").first).to_have_value("0.1257", timeout=10000)
    expect(page.locator(".rpam-omega input").first).to_have_value("0.3142", timeout=10000)
    assert widget_value(page, "rpam-A") == pytest.approx(A, abs=5e-5)
    expect(page.locator(".rpam-pi-A").first).to_contain_text("= 0.04π 1/s", timeout=10000)
    assert texts(page.locator(".rpam-pi-A"))[0] == "= 0.04π 1/s"
    assert texts(page.locator(".rpam-pi-omega"))[0] == "= 0.1π rad/s"
    q = url_params(page)
    assert float(q["A"]) == A and float(q["omega"]) == omega  # exact in the link
    assert math.isclose(float(q["A"]) / math.pi, 0.04)
