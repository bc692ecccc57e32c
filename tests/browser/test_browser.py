"""The served explorer in headless Chromium: what a user does, checked against rpam."""

from __future__ import annotations

import math
import time
import urllib.request
from urllib.parse import urlencode

import numpy as np
import pytest

import rpam
from pagekit import data, drawn, open_more, open_page, set_number, texts, url_params, wait_changed, widget_value, ys

pytestmark = pytest.mark.browser


def test_page_and_liveness_answer(server):
    with urllib.request.urlopen(server.url + "liveness", timeout=10) as r:
        assert r.status == 200
    with urllib.request.urlopen(server.url, timeout=30) as r:
        html = r.read().decode()
    assert r.status == 200 and "bokeh" in html
    assert "cdn." not in html and "fonts.googleapis" not in html and "unpkg" not in html


def test_slider_move_changes_the_plotted_data(page, server, artifacts):
    watch = open_page(page, server)
    before = ys(page, "theta-double-shearing")
    r = rpam.solve("double-shearing", phi=35.0)
    assert np.array_equal(before, drawn(r.theta_D, r.theta_T)[1])
    handle = page.locator(".rpam-phi .noUi-handle").first
    handle.focus()
    handle.press("ArrowLeft")
    wait_changed(page, "theta-double-shearing", before)
    # the link is written once the page is up: wait for one that holds phi, and not 35
    page.wait_for_function("() => location.search.includes('phi=') && !location.search.includes('phi=35.0')")
    phi = float(url_params(page)["phi"])
    # on the slider's step exactly (the page's slider sent 34.49999999999999: slider_on_step)
    assert url_params(page)["phi"] == "34.5" and phi == 34.5
    assert page.locator(".rpam-phi input").first.input_value() == "34.5"
    assert widget_value(page, "rpam-phi") == phi
    after = ys(page, "theta-double-shearing")
    r = rpam.solve("double-shearing", phi=phi)
    assert np.array_equal(after, drawn(r.theta_D, r.theta_T)[1])
    # the three plots read the same solve
    assert np.array_equal(ys(page, "i-double-shearing"), drawn(r.t, r.i)[1])
    band = data(page, "i-bounds")
    assert max(band["ys"][1]) == pytest.approx(phi / 2)
    page.screenshot(path=str(artifacts / "explorer.png"), full_page=True)
    assert not watch.external() and not watch.failed and not watch.errors


def test_csv_download_is_rpam_solve_for_the_parameters_on_screen(page, server, artifacts):
    open_page(page, server)
    before = ys(page, "theta-double-shearing")
    set_number(page, "rpam-theta0", 30)
    wait_changed(page, "theta-double-shearing", before)
    page.wait_for_function("() => location.search.includes('theta0=30.0')")
    open_more(page)  # t_end's box: built when first opened
    on_screen = {c: widget_value(page, f"rpam-{c}") for c in ("phi", "theta0", "A", "omega", "t_end")}
    link = {k: float(v) for k, v in url_params(page).items() if k in on_screen}
    for k, v in on_screen.items():  # the boxes show the link's values (to their display digits:
        shown = 5e-5 if k in ("A", "omega") else 0.0  # A and omega with 4 decimals)
        assert v == pytest.approx(link[k], rel=1e-12, abs=shown), k
    phi, theta0, A, omega, t_end = (link[k] for k in ("phi", "theta0", "A", "omega", "t_end"))
    with page.expect_download() as dl:
        page.locator(".rpam-download").first.click()
    path = artifacts / "download.csv"
    dl.value.save_as(path)
    text = path.read_text()
    meta, cols = rpam.read_csv(text)
    expect = rpam.solve("double-shearing", phi=phi, theta0=theta0, A=A, omega=omega, t_end=t_end)
    assert text == expect.to_csv()
    assert np.array_equal(cols["theta_T_deg"], expect.theta_T)
    assert dl.value.suggested_filename == "rpam-double-shearing.csv"


def test_family_csv_holds_every_curve(page, server, artifacts):
    q = "?" + urlencode({"models": "revised-double-shearing,coaxial", "family": "h", "values": "1,2,4"})
    open_page(page, server, q)
    d = data(page, "theta-revised-double-shearing")
    assert len(d["ys"]) == 3
    with page.expect_download() as dl:
        page.locator(".rpam-download").first.click()
    text = open(dl.value.path()).read()
    assert text == rpam.solve_batch("revised-double-shearing", phi=35.0, h=[1.0, 2.0, 4.0]).to_csv(vary="h")
    meta, cols = rpam.read_csv(text)
    assert sorted(set(cols["h"])) == [1.0, 2.0, 4.0]


def test_url_with_parameters_restores_them(page, server):
    q = "?" + urlencode({"phi": "25", "h": "3", "theta0": "10", "family": "theta0",
                         "values": "0,45", "models": "double-shearing,revised-double-shearing"})
    watch = open_page(page, server, q)
    assert widget_value(page, "rpam-phi") == 25.0
    assert widget_value(page, "rpam-h") == 3.0
    d = data(page, "theta-double-shearing")
    expect = rpam.solve_batch("double-shearing", phi=25.0, theta0=[0.0, 45.0])
    assert len(d["ys"]) == 2
    for k in range(2):
        assert np.array_equal(np.array(d["ys"][k]), drawn(expect[k].theta_D, expect[k].theta_T)[1])
    assert data(page, "theta-cosserat")["ys"] == []  # not asked for
    # every parameter is written back into the link
    for key in ("phi=25.0", "h=3.0", "theta0=10.0", "family=theta0", "A=", "omega=", "t_end=",
                "method=adaptive", "window_lo=", "x_axis="):
        assert key in page.url, key
    assert not page.locator(".rpam-message:visible").count()
    assert not watch.failed and not watch.errors


@pytest.mark.parametrize("query", [
    {"phi": "nan", "theta0": "1e308", "zzz": "1", "A": "abc", "t_end": "-5"},
    {"phi": "1e999", "h": "-3", "omega": "<script>alert(1)</script>", "models": "evil"},
    {"values": "1," * 400, "family": "phi", "dt": "0", "method": "euler"},
])
def test_hostile_url_gives_a_message_and_the_page_works(page, server, query):
    watch = open_page(page, server, "?" + urlencode(query))
    msgs = page.locator(".rpam-message:visible")
    assert msgs.count() >= 1
    text = " ".join(texts(msgs))
    assert "link" in text
    # a message for one of the "more" boxes (t_end, dt) opens them, beside their box
    opened = "bk-active" in (page.locator(".rpam-more button").first.get_attribute("class") or "")
    assert opened == any(k in query for k in ("t_end", "dt"))
    open_more(page)
    for cls in ("rpam-phi", "rpam-theta0", "rpam-A", "rpam-t_end"):
        assert math.isfinite(widget_value(page, cls))
    # and the page still works: a change still solves
    set_number(page, "rpam-phi", 20)
    page.wait_for_function("""() => {
        const m = Bokeh.documents[0].get_model_by_name('i-bounds');
        return m.data.ys.length > 0 && Math.abs(Math.max(...m.data.ys[m.data.ys.length - 1]) - 10) < 1e-9
            || (m.data.ys.length > 2);
    }""", timeout=15000)
    assert not watch.external() and not watch.errors
    with urllib.request.urlopen(server.url + "liveness", timeout=10) as r:
        assert r.status == 200


def test_invalid_entry_keeps_the_last_good_plot(page, server):
    open_page(page, server)
    before = ys(page, "theta-double-shearing")
    set_number(page, "rpam-phi", 120)
    page.locator(".rpam-msg-phi:visible").wait_for(timeout=10000)
    text = texts(page.locator(".rpam-msg-phi"))[0]
    with pytest.raises(rpam.ParameterError) as e:
        rpam.solve("double-shearing", phi=120)  # the box sends a whole number as an int
    assert str(e.value) in text
    assert np.array_equal(ys(page, "theta-double-shearing"), before)


def test_sessions_are_independent(browser, server):
    a, b = browser.new_page(), browser.new_page()
    try:
        open_page(a, server)
        open_page(b, server)
        before = ys(a, "theta-double-shearing")
        set_number(a, "rpam-phi", 25)
        wait_changed(a, "theta-double-shearing", before)
        b.wait_for_timeout(300)
        assert np.array_equal(ys(b, "theta-double-shearing"), before)
        assert widget_value(b, "rpam-phi") == 35.0
    finally:
        a.close()
        b.close()


def test_play_moves_the_cursor(page, server):
    open_page(page, server)
    first = data(page, "strain-cursor")
    page.locator(".rpam-player .pn-player-button, .rpam-player button").nth(5).click()
    page.wait_for_function("""(x0) => {
        const m = Bokeh.documents[0].get_model_by_name('strain-cursor');
        return m.data.x.length > 0 && m.data.x[0] !== x0;
    }""", arg=first["x"][0], timeout=10000)


def test_the_server_sets_tcp_nodelay_on_its_websockets(page, server):
    open_page(page, server)
    assert "websocket TCP_NODELAY=1" in server.log()


def test_the_server_runs_the_gc_policy(page, server):
    open_page(page, server)  # the serve entry point enables it; a session has started
    deadline = time.monotonic() + 15
    while "gc policy: objects frozen" not in server.log() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert "gc policy: objects frozen once a session has started" in server.log()


def test_a_users_zoom_is_kept_across_updates(page, server):
    open_page(page, server)
    box = page.locator(".rpam-plot-theta").first.bounding_box()
    cx, cy = box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.45
    rng = """() => { const f = Bokeh.documents[0].get_model_by_name('fig-theta');
                     return [f.x_range.start, f.x_range.end, f.y_range.start, f.y_range.end]; }"""
    page.wait_for_timeout(500)
    auto = page.evaluate(rng)
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx + 120, cy + 60, steps=8)  # the pan tool, active by default
    page.mouse.up()
    page.wait_for_timeout(300)
    panned = page.evaluate(rng)
    assert panned != auto
    before = ys(page, "theta-double-shearing")
    set_number(page, "rpam-phi", 22)
    wait_changed(page, "theta-double-shearing", before)
    page.wait_for_timeout(300)
    assert page.evaluate(rng) == panned  # new data, same view


def test_lock_map_and_calibrate_views(page, server):
    watch = open_page(page, server)
    page.get_by_text("Lock map", exact=True).first.click()
    page.wait_for_function("""() => { const m = Bokeh.documents[0].get_model_by_name('lockmap-points');
                                      return m && m.data.a.length === 2; }""", timeout=30000)
    pts = data(page, "lockmap-points")
    p = rpam.where("revised-double-shearing", phi=35.0, h=2.0)
    assert p.a in pts["a"]
    page.get_by_text("Calibrate h", exact=True).first.click()
    page.locator(".rpam-calibrate button").first.click()
    page.locator(".rpam-calibration").get_by_text("gives").wait_for(timeout=20000)
    text = texts(page.locator(".rpam-calibration"))[0]
    assert f"h = {rpam.calibrate_h(35.0, -25.0).h:.5g}" in text
    assert not watch.external() and not watch.failed and not watch.errors


def test_lock_map_markers_move_with_phi_and_h(page, server):
    open_page(page, server)
    page.get_by_text("Lock map", exact=True).first.click()
    page.wait_for_function("""() => { const m = Bokeh.documents[0].get_model_by_name('lockmap-points');
                                      return m && m.data.a.length === 2; }""", timeout=30000)

    def points():  # [a, b] of each marker, sorted by a, flattened
        d = data(page, "lockmap-points")
        return [x for ab in sorted(zip(d["a"], d["b"])) for x in ab]

    def expected(phi, h):
        return [x for ab in sorted((p.a, p.b) for p in (rpam.where("double-shearing", phi=phi),
                rpam.where("revised-double-shearing", phi=phi, h=h))) for x in ab]

    assert points() == pytest.approx(expected(35.0, 2.0), rel=1e-12)
    for phi, h, cls, value in ((35.0, 1.5, "rpam-h", 1.5), (22.5, 1.5, "rpam-phi", 22.5)):
        page.get_by_text("Explorer", exact=True).first.click()
        set_number(page, cls, value)
        page.get_by_text("Lock map", exact=True).first.click()
        want = expected(phi, h)
        page.wait_for_function("""(a) => { const m = Bokeh.documents[0].get_model_by_name('lockmap-points');
                                           return [...m.data.a].some((x) => Math.abs(x - a) < 1e-9); }""",
                               arg=max(want[0::2]), timeout=15000)
        assert points() == pytest.approx(want, rel=1e-12)
    # h = 1.5 at phi = 22.5 and the double-shearing model at phi = 22.5 both lock (issue 5)
    text = texts(page.locator(".rpam-lock-text"))[0]
    assert "locked" in text


def test_preset_button_sets_up_the_figure(page, server, artifacts):
    open_page(page, server)
    button = page.locator(".rpam-presets button", has_text="Fig 4b").first
    button.click()
    page.wait_for_function("""() => { const m = Bokeh.documents[0].get_model_by_name('theta-revised-double-shearing');
                                      return m.data.ys.length === 7; }""", timeout=20000)
    p = rpam.get_preset("fig4b")
    expect = rpam.solve_batch("revised-double-shearing", phi=p["phi"], h=p["values"], theta0=p["theta0"])
    d = data(page, "theta-revised-double-shearing")
    for k in range(len(p["values"])):
        assert np.array_equal(np.array(d["ys"][k]), drawn(expect[k].theta_D, expect[k].theta_T)[1])
    assert data(page, "theta-double-shearing")["ys"] == []
    caption = texts(page.locator(".rpam-caption"))[0]
    assert p["caption"] in caption and "see REPRODUCTION.md §4.4" in caption
    assert "bk-active" in button.get_attribute("class")  # pressed while its settings hold
    page.wait_for_function("() => location.search.includes('family=h')")
    # no link in the page leads off this server (e.g. a file name turned into a URL)
    hrefs = page.evaluate("""() => { const out = [];
        const walk = (n) => { if (n.shadowRoot) walk(n.shadowRoot);
          for (const c of n.children || []) { if (c.tagName === 'A' && c.href) out.push(c.href); walk(c); } };
        walk(document.documentElement); return out; }""")
    assert [h for h in hrefs if not h.startswith(server.url)] == []
    page.screenshot(path=str(artifacts / "explorer-fig4b.png"), full_page=True)


# Canvases in the page, shadow roots included: mark=true tags them, then the count of
# untagged ones is how many were made since (a rebuilt legend makes one per item).
NEW_CANVASES = """(mark) => {
  let n = 0;
  const walk = (root) => {
    for (const el of root.querySelectorAll('*')) {
      if (el.tagName === 'CANVAS') {
        if (!el.__rpamSeen) n++;
        if (mark) el.__rpamSeen = true;
      }
      if (el.shadowRoot) walk(el.shadowRoot);
    }
  };
  walk(document);
  return n;
}"""


# Count <style> texts rewritten with the text they already hold (set up after the page loads).
COUNT_SAME_STYLE_WRITES = """() => {
  const d = Object.getOwnPropertyDescriptor(Node.prototype, 'textContent');
  window.__rpamSameStyle = 0;
  window.__rpamStyleWrites = 0;
  Object.defineProperty(Node.prototype, 'textContent', {
    configurable: true, get: d.get,
    set(v) {
      if (this.nodeName === 'STYLE') {
        window.__rpamStyleWrites++;
        if (d.get.call(this) === v) window.__rpamSameStyle++;
      }
      d.set.call(this, v);
    },
  });
}"""


def test_updates_repaint_without_rebuilding_legends_or_styles(page, server):
    # Two browser-side costs of each update, removed (benchmarks/latency.py measures the time):
    # Bokeh rebuilt both legends (one new canvas per item) when any plotted source changed,
    # and rewrote ~90 <style> texts per repaint with the text they already had.
    from rpam_explorer.patches.browser import MARK

    open_page(page, server)
    page.wait_for_timeout(500)
    assert page.evaluate(f"() => Bokeh.require('core/dom').InlineStyleSheet.prototype._update.{MARK}")
    assert page.evaluate(NEW_CANVASES, True) > 10  # plot layers and legend icons, all tagged
    page.evaluate(COUNT_SAME_STYLE_WRITES)
    for phi in (34, 29, 33):  # new curves; the Cosserat strips going and coming back
        before = ys(page, "theta-double-shearing")
        set_number(page, "rpam-phi", phi)
        wait_changed(page, "theta-double-shearing", before)
        page.wait_for_timeout(200)
    assert page.evaluate(NEW_CANVASES, False) == 0
    assert page.evaluate("() => window.__rpamSameStyle") == 0
    assert page.evaluate("() => window.__rpamStyleWrites") > 0  # the counter does see writes


def test_a_legend_click_hides_and_shows_the_curve(page, server):
    open_page(page, server)
    visible = "(name) => Bokeh.documents[0].get_model_by_name(name).visible"
    for plot in ("theta", "i"):
        item = page.locator(f".rpam-key-{plot}").first.get_by_text("Double-shearing (Spencer)", exact=True).first
        name = f"curve-{plot}-double-shearing"
        assert page.evaluate(visible, name) is True
        item.click()
        page.wait_for_function(f"() => !({visible})('{name}')", timeout=5000)
        assert page.evaluate(visible, f"curve-{plot}-revised-double-shearing") is True
        item.click()
        page.wait_for_function(f"() => ({visible})('{name}')", timeout=5000)
