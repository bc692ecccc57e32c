"""The explorer on a phone and a tablet (issue 32 items 1 and 5): the layout chosen from the
viewport, no sideways scrolling, the θ_T–θ_D plot on screen after one scroll, φ changed by a
finger, a finger's drag over a plot scrolls the page; and the page driven by keyboard alone."""

from __future__ import annotations

import numpy as np
import pytest

import rpam
from pagekit import Watch, drawn, url_params

pytestmark = pytest.mark.browser

READY = """() => window.Bokeh && Bokeh.documents.length &&
  !!Bokeh.documents[0].get_model_by_name('theta-double-shearing') &&
  Bokeh.documents[0].get_model_by_name('theta-double-shearing').data.ys.length > 0"""
SIZES = """() => [document.documentElement.scrollWidth, window.innerWidth, window.innerHeight,
                  document.documentElement.clientWidth]"""
#: (width, height) -> the layout the page opens in
VIEWPORTS = {(390, 844): "phone", (844, 390): "phone", (820, 1180): "tablet", (1180, 820): "tablet"}


#: Phones' User-Agents (Safari on an iPhone, Chrome on an Android phone): "Mobile" in each.
IPHONE = ("Mozilla/5.0 (iPhone; CPU iPhone OS 18_1 like Mac OS X) AppleWebKit/605.1.15 "
          "(KHTML, like Gecko) Version/18.1 Mobile/15E148 Safari/604.1")
ANDROID = ("Mozilla/5.0 (Linux; Android 10; K) AppleWebKit/537.36 (KHTML, like Gecko) "
           "Chrome/131.0.0.0 Mobile Safari/537.36")


def touch_page(browser, server, width, height, query="", user_agent=None):
    ctx = browser.new_context(viewport={"width": width, "height": height}, has_touch=True,
                              is_mobile=True, device_scale_factor=2, accept_downloads=True,
                              **({"user_agent": user_agent} if user_agent else {}))
    page = ctx.new_page()
    watch = Watch(page, server)
    watch.documents = []
    page.on("request", lambda r: r.is_navigation_request() and r.frame is page.main_frame
            and watch.documents.append(r.url))
    page.goto(server.url + query)
    page.wait_for_function(READY, timeout=30000)
    page.wait_for_function("() => location.search.includes('layout=')", timeout=10000)
    page.wait_for_timeout(800)
    return ctx, page, watch


def swipe(page, x, y, dy):
    """A finger's drag from (x, y) by dy px (CDP touch events, as a touch screen sends them)."""
    cdp = page.context.new_cdp_session(page)
    cdp.send("Input.dispatchTouchEvent", {"type": "touchStart", "touchPoints": [{"x": x, "y": y}]})
    for k in range(1, 11):
        cdp.send("Input.dispatchTouchEvent",
                 {"type": "touchMove", "touchPoints": [{"x": x, "y": y + dy * k / 10}]})
        page.wait_for_timeout(16)
    cdp.send("Input.dispatchTouchEvent", {"type": "touchEnd", "touchPoints": []})
    page.wait_for_timeout(400)


@pytest.mark.parametrize("size", list(VIEWPORTS), ids=lambda s: f"{s[0]}x{s[1]}")
def test_phone_and_tablet_fit_their_width_and_show_the_plot(browser, server, size, artifacts):
    width, height = size
    ctx, page, watch = touch_page(browser, server, width, height)
    try:
        assert url_params(page)["layout"] == VIEWPORTS[size]  # chosen from the viewport, in the link
        sw, w, h, cw = page.evaluate(SIZES)
        assert (w, h) == (width, height) and cw == width
        assert sw <= width, f"the page scrolls sideways: {sw} px wide in {width}"
        # the theta_T-theta_D plot fully on screen after one vertical scroll
        plot = page.locator(".rpam-plot-theta").first
        plot.evaluate("(el) => el.scrollIntoView({block: 'start'})")
        page.wait_for_timeout(300)
        box = plot.bounding_box()
        assert box["x"] >= 0 and box["x"] + box["width"] <= width + 0.5
        assert box["y"] >= -0.5 and box["y"] + box["height"] <= height + 0.5, box
        assert page.evaluate(SIZES)[0] <= width
        page.screenshot(path=str(artifacts / f"explorer-{VIEWPORTS[size]}-{width}x{height}.png"))
        assert not watch.errors and not watch.failed
        # the page the link opened first was replaced before it ran a script: it had asked for
        # nothing but the scripts of its head (no style sheet, no compiled module, no websocket)
        assert all(u.split("?")[0].endswith(".js") and "/static/" in u for u, _ in watch.superseded), \
            watch.superseded
    finally:
        ctx.close()


@pytest.mark.parametrize("agent", [IPHONE, ANDROID], ids=["iphone", "android"])
def test_a_phones_link_is_opened_once_in_the_phone_layout(browser, server, agent):
    """A phone's User-Agent: the session is built in the phone layout from the link that
    names none, and the page is not opened a second time (views/a11y.py); its plots are
    rpam's."""
    ctx, page, watch = touch_page(browser, server, 390, 844, user_agent=agent)
    try:
        assert watch.documents == [server.url] and not watch.superseded
        assert url_params(page)["layout"] == "phone"
        sw, w, _, _ = page.evaluate(SIZES)
        assert sw <= w == 390  # laid out as a phone, not the full layout shrunk
        r = rpam.solve("double-shearing", phi=35.0, theta0=45.0, t_end=20.0)
        x, y = drawn(r.theta_D, r.theta_T)
        got = page.evaluate("""() => { const m = Bokeh.documents[0].get_model_by_name('theta-double-shearing');
                                       return [Array.from(m.data.xs[0]), Array.from(m.data.ys[0])]; }""")
        assert np.allclose(got[0], x) and np.allclose(got[1], y, atol=1e-9)
        assert not watch.errors and not watch.failed
    finally:
        ctx.close()


@pytest.mark.parametrize("size, layout", [((820, 1180), "tablet"), ((1500, 1000), "full")],
                         ids=["tablet", "wide"])
def test_a_phones_agent_in_another_viewport_opens_the_page_again_in_its_layout(browser, server, size, layout):
    """A User-Agent that says "Mobile" where the viewport is a tablet's or wider (an old
    iPad's Safari, a phone's browser asked for the desktop site): the session built in the
    phone layout is not kept; the page opens itself again with the viewport's layout."""
    ctx, page, watch = touch_page(browser, server, *size, user_agent=IPHONE)
    try:
        assert watch.documents == [server.url, server.url + "?layout=" + layout]
        assert url_params(page)["layout"] == layout
        assert page.evaluate(SIZES)[0] <= size[0]
        assert not watch.errors and not watch.failed
    finally:
        ctx.close()


def test_a_tap_on_the_phi_slider_plots_rpams_solution(browser, server):
    ctx, page, _ = touch_page(browser, server, 390, 844)
    try:
        slider = page.locator(".rpam-phi .noUi-target").first
        slider.scroll_into_view_if_needed()
        box = slider.bounding_box()
        before = np.array(page.evaluate(
            "() => Array.from(Bokeh.documents[0].get_model_by_name('theta-revised-double-shearing').data.ys[0])"))
        page.touchscreen.tap(box["x"] + box["width"] * 0.2, box["y"] + box["height"] / 2)
        page.wait_for_function("""(first) => {
            const m = Bokeh.documents[0].get_model_by_name('theta-revised-double-shearing');
            return m.data.ys.length > 0 && m.data.ys[0][m.data.ys[0].length - 1] !== first; }""",
                               arg=float(before[-1]), timeout=15000)
        page.wait_for_function("() => location.search.includes('phi=') && !location.search.includes('phi=35.0')",
                               timeout=10000)
        phi = float(url_params(page)["phi"])
        assert 0.5 <= phi < 35.0  # a fifth of the way along 0.5 ... 90
        r = rpam.solve("revised-double-shearing", phi=phi, h=2.0, theta0=45.0, t_end=20.0)
        x, y = drawn(r.theta_D, r.theta_T)
        got = page.evaluate("""() => { const m = Bokeh.documents[0].get_model_by_name('theta-revised-double-shearing');
                                       return [Array.from(m.data.xs[0]), Array.from(m.data.ys[0])]; }""")
        assert np.allclose(got[0], x) and np.allclose(got[1], y, atol=1e-9)
    finally:
        ctx.close()


def test_a_drag_over_a_plot_scrolls_the_page(browser, server):
    ctx, page, _ = touch_page(browser, server, 390, 844)
    try:
        page.evaluate("() => window.scrollTo(0, 0)")
        plot = page.locator(".rpam-plot-theta").first
        plot.evaluate("(el) => el.scrollIntoView({block: 'center'})")
        page.wait_for_timeout(300)
        rng = """() => { const f = Bokeh.documents[0].get_model_by_name('fig-theta');
                         return [f.x_range.start, f.x_range.end, f.y_range.start, f.y_range.end]; }"""
        before_range = page.evaluate(rng)
        y0 = page.evaluate("() => window.scrollY")
        box = plot.bounding_box()
        swipe(page, box["x"] + box["width"] / 2, box["y"] + box["height"] * 0.6, -250)
        assert page.evaluate("() => window.scrollY") > y0 + 50  # the page scrolled
        assert page.evaluate(rng) == before_range  # the plot did not pan
    finally:
        ctx.close()


DEEP_FOCUS = """() => {
  let a = document.activeElement;
  while (a && a.shadowRoot && a.shadowRoot.activeElement) a = a.shadowRoot.activeElement;
  if (!a) return null;
  const classes = [];
  for (let n = a; n; ) {
    classes.push(String(n.className || ''));
    const host = n.getRootNode && n.getRootNode().host;
    if (!host) break;
    n = host;
  }
  const style = getComputedStyle(a);
  return {tag: a.tagName, cls: classes.join(' | '), text: (a.textContent || '').trim().slice(0, 40),
          outline: style.outlineStyle + ' ' + style.outlineWidth};
}"""


def tab_to(page, test, limit=120, back=False):
    """Press Tab (Shift+Tab) until the focused element passes ``test``; returns it."""
    for _ in range(limit):
        page.keyboard.press("Shift+Tab" if back else "Tab")
        f = page.evaluate(DEEP_FOCUS)
        if f and test(f):
            return f
    raise AssertionError("never reached by the keyboard")


def test_keyboard_only_phi_play_csv_and_the_element_tab(page, server):
    page.goto(server.url)
    page.wait_for_function(READY, timeout=30000)
    page.wait_for_timeout(800)
    before = page.evaluate(
        "() => Array.from(Bokeh.documents[0].get_model_by_name('theta-revised-double-shearing').data.ys[0])")
    # phi: its box, by Tab in layout order; the arrow key steps it (the focus ring is drawn)
    f = tab_to(page, lambda f: f["tag"] == "INPUT" and "rpam-phi" in f["cls"])
    assert f["outline"].split()[0] != "none"
    page.keyboard.press("ArrowUp")
    page.keyboard.press("Enter")
    page.wait_for_function("() => location.search.includes('phi=35.5')", timeout=15000)
    page.wait_for_function("""(first) => {
        const m = Bokeh.documents[0].get_model_by_name('theta-revised-double-shearing');
        return m.data.ys[0][m.data.ys[0].length - 1] !== first; }""", arg=float(before[-1]), timeout=15000)
    # play: the player's play button, by Tab, pressed with the space bar
    tab_to(page, lambda f: f["tag"] == "BUTTON" and "play" in f["cls"].split(" | ")[0].split())
    x0 = page.evaluate("() => Bokeh.documents[0].get_model_by_name('strain-cursor').data.x[0]")
    page.keyboard.press("Space")
    page.wait_for_function("""(x0) => { const m = Bokeh.documents[0].get_model_by_name('strain-cursor');
                                        return m.data.x.length > 0 && m.data.x[0] !== x0; }""", arg=x0, timeout=15000)
    tab_to(page, lambda f: f["tag"] == "BUTTON" and "pause" in f["cls"].split(" | ")[0].split(), back=True)
    page.keyboard.press("Space")
    # the CSV: the download button, by Tab, with Enter
    tab_to(page, lambda f: "rpam-download" in f["cls"])
    with page.expect_download(timeout=30000) as dl:
        page.keyboard.press("Enter")
    text = open(dl.value.path()).read()
    assert text.count("\n") > 100 and "theta_T" in text
    # the Element tab: back to the tab headers, the arrow key, Enter
    tab_to(page, lambda f: "bk-tab" in f["cls"].split(" | ")[0], back=True, limit=200)
    page.keyboard.press("ArrowRight")
    page.keyboard.press("Enter")
    page.wait_for_function("""() => { const m = Bokeh.documents[0].get_model_by_name('element-frames');
                                      return m && m.data.v.length > 0; }""", timeout=30000)


def _open_tab(page, title):
    page.get_by_role("tab", name=title, exact=True).first.click()
    page.wait_for_function("""() => !document.querySelector('.pn-loading') ||
                                    !document.querySelector('.pn-loading').checkVisibility()""", timeout=30000)
    page.wait_for_timeout(1000)


STRAIN = "() => Bokeh.documents[0].get_model_by_name('strain-cursor')"
#: every figure of the page drawn (its view has finished), the strain path's among them
ALL_DRAWN = """() => {
  const views = [];
  const walk = (v) => { views.push(v); for (const c of (v.child_views || [])) walk(c); };
  for (const r of (Bokeh.index.roots || Object.values(Bokeh.index))) walk(r);
  const figs = views.filter((v) => v.model.type === 'Figure' || v.model.constructor.__name__ === 'Figure');
  const strain = figs.filter((v) => v.model.renderers.some((r) => r.data_source.name === 'strain-cursor'));
  return strain.length === 1 && figs.every((v) => v.has_finished());
}"""


@pytest.mark.parametrize("size", [(390, 844), (820, 1180)], ids=lambda s: f"{s[0]}x{s[1]}")
def test_the_strain_path_is_drawn_as_the_page_is_scrolled_to_it(browser, server, size):
    """views/curves.py: on a phone or a tablet the strain path, below the fold, is left out of
    the page that opens and drawn once the page is scrolled near it, here by a jump to the
    end of the page (which no frame sees pass over it)."""
    width, height = size
    ctx, page, watch = touch_page(browser, server, width, height)
    try:
        assert page.evaluate(f"() => !({STRAIN[6:]})")  # not in the page that opened
        slot = page.locator(".rpam-strain-later").first
        assert slot.bounding_box()["y"] > height  # below the fold
        page.evaluate("() => window.scrollTo(0, document.documentElement.scrollHeight)")
        page.wait_for_function(f"() => !!({STRAIN[6:]}) && {STRAIN[6:]}.data.x.length > 0", timeout=15000)
        page.wait_for_function(ALL_DRAWN, timeout=15000)
        assert page.locator(".rpam-strain-later").count() == 0
        assert not watch.errors and not watch.failed
    finally:
        ctx.close()
    # the layout changed to the full one before the page was scrolled: the figure there at
    # once, and scrolling afterwards presses nothing
    ctx, page, watch = touch_page(browser, server, width, height)
    try:
        page.locator(".rpam-layout button", has_text="Full").first.click()
        page.wait_for_function(f"() => !!({STRAIN[6:]})", timeout=15000)
        page.wait_for_function(ALL_DRAWN, timeout=15000)
        page.evaluate("() => window.scrollTo(0, document.documentElement.scrollHeight)")
        page.wait_for_timeout(500)
        assert page.locator(".rpam-strain-later").count() == 0
        assert not watch.errors and not watch.failed
    finally:
        ctx.close()


#: Browser-side: the page's scrollWidth at every frame until ``stop`` is set.
FRAMES = """() => { window.__widths = []; window.__stop = false;
  const step = () => { window.__widths.push(document.documentElement.scrollWidth);
                       if (!window.__stop) requestAnimationFrame(step); };
  requestAnimationFrame(step); }"""


def test_a_tab_built_on_a_phone_is_never_drawn_wider_than_the_screen(browser, server):
    """views/a11y.py: each shadow root has the page's style sheet (its rows wrapping on a
    narrow screen) from when it is made, so a tab built when first shown is laid out at the
    phone's width from its first frame; the document-ready walk added it later (the Calibrate
    h tab's row was 920 px wide until then)."""
    ctx, page, watch = touch_page(browser, server, 390, 844)
    try:
        fresh = page.evaluate("""() => document.createElement('div').attachShadow({mode: 'open'})
                                        .adoptedStyleSheets.includes(window.rpamA11y.sheet)""")
        assert fresh
        page.evaluate(FRAMES)
        page.get_by_role("tab", name="Calibrate h", exact=True).first.click()
        page.locator(".rpam-calibration").first.wait_for(state="attached", timeout=30000)
        page.wait_for_timeout(1000)
        widths = page.evaluate("() => { window.__stop = true; return window.__widths; }")
        assert len(widths) > 10 and max(widths) <= 390, sorted(set(widths))
        assert not watch.errors and not watch.failed
    finally:
        ctx.close()


@pytest.mark.parametrize("size", [(390, 844), (844, 390), (820, 1180)], ids=lambda s: f"{s[0]}x{s[1]}")
def test_the_data_and_element_tabs_fit_the_width_and_the_square_the_screen(browser, server, size, artifacts):
    """The Data tab's columns one under another and the Element tab's square scaled to the
    screen: no sideways scrolling, the whole square on screen after one scroll."""
    width, height = size
    ctx, page, watch = touch_page(browser, server, width, height)
    try:
        _open_tab(page, "Data")
        page.locator(".rpam-fit").first.wait_for(timeout=30000)
        sw = page.evaluate(SIZES)[0]
        print(f"{width}x{height} Data: scrollWidth {sw}")
        assert sw <= width, f"the Data tab scrolls sideways: {sw} px wide in {width}"
        for cls in (".rpam-fit", ".rpam-data-upload", ".rpam-compare"):
            box = page.locator(cls).first.bounding_box()
            assert box["x"] >= 0 and box["x"] + box["width"] <= width + 0.5, (cls, box)
        _open_tab(page, "Element")
        square = page.locator(".rpam-element").first
        square.wait_for(timeout=30000)
        page.wait_for_timeout(500)
        sw = page.evaluate(SIZES)[0]
        print(f"{width}x{height} Element: scrollWidth {sw}")
        assert sw <= width, f"the Element tab scrolls sideways: {sw} px wide in {width}"
        square.evaluate("(el) => el.scrollIntoView({block: 'start'})")
        page.wait_for_timeout(300)
        box = square.bounding_box()
        print(f"{width}x{height} Element square: {box}")
        assert box["x"] >= 0 and box["x"] + box["width"] <= width + 0.5, box
        assert box["y"] >= -0.5 and box["y"] + box["height"] <= height + 0.5, box
        assert abs(box["width"] - box["height"]) <= 2 and box["width"] >= 300  # square, not shrunk away
        page.screenshot(path=str(artifacts / f"element-{width}x{height}.png"))
        assert not watch.errors and not watch.failed
    finally:
        ctx.close()
