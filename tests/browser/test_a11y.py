"""Accessibility of the served explorer (issue 32 item 4): axe-core, from the local npm
package in tests/browser/node/ (``npm ci`` there; never a CDN), finds no violation of impact
serious or critical on any tab of the full, projector and phone layouts.

``python tests/browser/test_a11y.py`` prints axe's counts per tab and layout (what the
issue's record of before and after was made with)."""

from __future__ import annotations

from pathlib import Path

import pytest

from pagekit import Watch

#: the theta_T curves drawn (the strain circle is not in the projector layout)
READY = """() => window.Bokeh && Bokeh.documents.length &&
  !!Bokeh.documents[0].get_model_by_name('theta-double-shearing') &&
  Bokeh.documents[0].get_model_by_name('theta-double-shearing').data.ys.length > 0"""

pytestmark = pytest.mark.browser

AXE = Path(__file__).with_name("node") / "node_modules" / "axe-core" / "axe.min.js"
TABS = ("Explorer", "Element", "Lock map", "Calibrate h", "Data")
#: layout -> (query, viewport, touch)
LAYOUTS = {
    "full": ("", {"width": 1500, "height": 1100}, False),
    "presentation": ("?layout=presentation", {"width": 1280, "height": 720}, False),
    "phone": ("?layout=phone", {"width": 390, "height": 844}, True),
}
SERIOUS = ("serious", "critical")

RUN = """async () => {
  const r = await axe.run(document, {resultTypes: ['violations']});
  return r.violations.map((v) => ({id: v.id, impact: v.impact, n: v.nodes.length,
                                   where: v.nodes.slice(0, 3).map((n) => n.target.join(' '))}));
}"""


def axe_file():
    if not AXE.exists():
        pytest.skip(f"{AXE} missing: run npm ci in tests/browser/node (tests/run.sh does)")
    return AXE


def open_tab(page, title):
    """Show tab ``title`` and wait for its view (the lazy tabs are built when first shown)."""
    if title != "Explorer":
        page.get_by_role("tab", name=title, exact=True).first.click()
        page.wait_for_function(
            """() => !document.querySelector('.pn-loading') ||
                     !document.querySelector('.pn-loading').checkVisibility()""", timeout=30000)
    page.wait_for_timeout(800)
    # and the page's script (views/a11y.py) has walked what was added: no walk pending
    page.wait_for_function("() => window.rpamA11y && window.rpamA11y.timer === null", timeout=30000)


def violations(page):
    if not page.evaluate("() => !!window.axe"):
        page.add_script_tag(path=str(axe_file()))
    return page.evaluate(RUN)


def counts(browser, server, layout):
    """{tab: [violations]} of one layout."""
    query, viewport, touch = LAYOUTS[layout]
    ctx = browser.new_context(viewport=viewport, has_touch=touch, is_mobile=touch,
                              device_scale_factor=2 if touch else 1)
    try:
        page = ctx.new_page()
        Watch(page, server)
        page.goto(server.url + query)
        page.wait_for_function(READY, timeout=30000)
        out = {}
        for tab in TABS:
            open_tab(page, tab)
            out[tab] = violations(page)
        return out
    finally:
        ctx.close()


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_no_serious_or_critical_axe_violation_on_any_tab(browser, server, layout):
    axe_file()
    found = counts(browser, server, layout)
    bad = {tab: [v for v in vs if v["impact"] in SERIOUS] for tab, vs in found.items()}
    assert not any(bad.values()), bad


if __name__ == "__main__":  # the counts per tab and layout, for the record
    import sys

    from playwright.sync_api import sync_playwright

    sys.path.insert(0, str(Path(__file__).parent))
    import conftest  # noqa: F401  (served.py, loaded by path)

    s = conftest.served.start_server()
    try:
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=conftest.CHROMIUM, args=conftest.CHROMIUM_ARGS)
            for layout in (sys.argv[1:] or LAYOUTS):
                for tab, vs in counts(b, s, layout).items():  # noqa: B007
                    total = {i: sum(v["n"] for v in vs if v["impact"] == i)
                             for i in ("critical", "serious", "moderate", "minor")}
                    print(layout, tab, total, "; ".join(f"{v['id']}({v['impact']}) x{v['n']}" for v in vs))
            b.close()
    finally:
        conftest.served.stop_server(s)
