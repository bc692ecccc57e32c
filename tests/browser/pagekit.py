"""What the browser tests do to a page of the served explorer: wait for it, read a plot's
data source, type into a box, watch every request. Shared by the test modules here."""

from __future__ import annotations

import numpy as np

READY = """() => {
  if (!window.Bokeh || !Bokeh.documents.length) return false;
  const m = Bokeh.documents[0].get_model_by_name('strain-E');
  return !!m && m.data.x && m.data.x.length > 0;
}"""

DATA = """(name) => {
  const m = Bokeh.documents[0].get_model_by_name(name);
  if (!m) return null;
  const out = {};
  for (const [k, v] of Object.entries(m.data)) {
    out[k] = Array.from(v, (a) => (a && typeof a === 'object' && a.length !== undefined) ? Array.from(a) : a);
  }
  return out;
}"""


class Watch:
    """Every request of a page, to check that nothing leaves the server or fails.

    A request the browser aborted because its document was replaced (a link that names no
    layout, opened on a phone, is opened again with one: views/a11y.py's PAGE_TEMPLATE) did
    not fail: it is kept in ``superseded``, not in ``failed``."""

    def __init__(self, page, server):
        self.server, self.requests, self.failed, self.errors = server, [], [], []
        self.superseded, self._page, self._document, self._issued = [], page, 0, {}
        page.on("request", self._request)
        page.on("requestfailed", self._request_failed)
        page.on("response", lambda r: r.status >= 400 and self.failed.append((r.url, r.status)))
        page.on("pageerror", lambda e: self.errors.append(str(e)))

    def _request(self, r):
        self.requests.append(r.url)
        if r.is_navigation_request() and r.frame is self._page.main_frame:
            self._document += 1  # what the page asked for until now was its former document's
        self._issued[id(r)] = (r, self._document)

    def _request_failed(self, r):
        _, document = self._issued.get(id(r), (r, self._document))
        gone = document < self._document and r.failure == "net::ERR_ABORTED"
        (self.superseded if gone else self.failed).append((r.url, r.failure))

    def external(self):
        local = (f"http://127.0.0.1:{self.server.port}", f"ws://127.0.0.1:{self.server.port}",
                 "data:", "blob:http://127.0.0.1")
        return [u for u in self.requests if not u.startswith(local)]


def open_page(page, server, query=""):
    watch = Watch(page, server)
    page.goto(server.url + query)
    page.wait_for_function(READY, timeout=30000)
    return watch


DEEP_TEXT = """(el) => {
  const out = [];
  const walk = (n) => {
    if (n.shadowRoot) walk(n.shadowRoot);
    for (const c of n.childNodes) {
      if (c.nodeType === 3) out.push(c.textContent);
      else if (c.nodeType === 1 && c.tagName !== 'STYLE' && c.tagName !== 'SCRIPT') walk(c);
    }
  };
  walk(el);
  return out.join(' ').replace(/\\s+/g, ' ').trim();
}"""


def texts(locator):
    """The visible text of each element, shadow roots included (Panel renders into them)."""
    return [locator.nth(k).evaluate(DEEP_TEXT) for k in range(locator.count())]


def data(page, name):
    return page.evaluate(DATA, name)


def ys(page, name, k=0):
    return np.array(data(page, name)["ys"][k], dtype=float)


def drawn(x, y):
    """The samples of rpam's curve ``(x, y)`` the plots draw (the explorer's thinning for
    display, views/thinning.py; the CSV has every sample): (x, y) as float arrays."""
    from rpam_explorer.views.thinning import thin

    return thin(np.asarray(x, dtype=float), np.ma.filled(np.ma.asarray(y, dtype=float), np.nan))


def wait_changed(page, name, before, timeout=15000):
    page.wait_for_function(
        """([name, first]) => {
          const m = Bokeh.documents[0].get_model_by_name(name);
          return m.data.ys.length > 0 && m.data.ys[0][5] !== first;
        }""", arg=[name, float(before[5])], timeout=timeout)


def url_params(page):
    """The settings as the page's link holds them (every parameter, exact reprs)."""
    from urllib.parse import parse_qs, urlparse

    return {k: v[-1] for k, v in parse_qs(urlparse(page.url).query).items()}


def open_more(page):
    """Show the sidebar's "more" settings (duration, integration, family, window: built when
    first opened), unless they are shown already (a link's message for one opens them)."""
    toggle = page.locator(".rpam-more button").first
    if "bk-active" not in (toggle.get_attribute("class") or ""):
        toggle.click()
    page.locator(".rpam-t_end input").first.wait_for(state="visible", timeout=15000)


def widget_value(page, cls):
    return float(page.locator(f".{cls} input").first.input_value())


def set_number(page, cls, value):
    box = page.locator(f".{cls} input").first
    box.fill(str(value))
    box.press("Enter")
