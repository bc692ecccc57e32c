"""What a page costs a phone: bytes of a first and a second visit, and the time until the
plots are on screen on a throttled phone, for the explorer and a bare Bokeh page.

    python benchmarks/page_weight.py [--runs 2] [--cpu-throttle 4] [--down-mbit 9] [--latency-ms 60]
                                     [--phone] [--only-explorer] [--list]

Serves, each on a free port and in the same run: (a) a bare Bokeh server page (a slider and a
figure, stock ``bokeh serve``: the floor) and (b) the explorer as the README starts it
(``python -m app.serve``). Each page in headless Chromium (Debian's /usr/bin/chromium),
measured through the Chrome DevTools Protocol:
  first visit   a fresh browser context (empty cache): the bytes of every HTTP response as
                transferred (``Network.loadingFinished`` encodedDataLength: headers and the
                compressed body), until the plots are drawn and the network has been quiet
                for 1 s; the websocket's frames are counted apart (their payload as
                decoded: CDP does not see permessage-deflate's compressed size);
  second visit  a new page in the same context (the cache of the first);
  throttled     a fresh context with ``Emulation.setCPUThrottlingRate`` (4) and
                ``Network.emulateNetworkConditions`` (9 Mbit/s down, 1.5 up, 60 ms): the
                time from the navigation's start to the first animation frame after every
                plot has been drawn (each figure's view finished; for the explorer, with
                the θ_T-θ_D curves' data in).
Every visit is in a 1500×1100 viewport, the explorer's full layout; with ``--phone`` as a
phone (390×844, touch, device scale 2, a phone's User-Agent: latency.PHONE), from the link a
student is given (no ``layout=``), which the explorer builds in its phone layout from the
User-Agent. The time runs from the first page's request (CDP ``Network.requestWillBeSent``
wallTime) to the frame: where a page is opened again in another layout (views/a11y.py),
both pages' time and bytes count.
Prints each figure (median and range over ``--runs``, alternating the two pages) and the
explorer's against the bare page's (issue 32's targets: first visit <= 1.0 MB, second
<= 0.2 MB, throttled <= 3 s). ``--list`` prints the first visit's responses, largest
first, with their Content-Encoding and Cache-Control. Never run by the test suite.
"""

from __future__ import annotations

import argparse
import functools
import importlib.util
import statistics
import sys
import tempfile
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("rpam_latency_bench", ROOT / "benchmarks" / "latency.py")
latency = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(latency)

MB = 1e6

#: Every Bokeh plot of the document has a view that has finished drawing (BokehJS 3's
#: ``Bokeh.index``: the views of the roots; ``has_finished`` is true once a view and all its
#: children are painted), and the page's own condition (``extra``) holds.
DRAWN = """(extra) => {
  if (!window.Bokeh || !Bokeh.documents || !Bokeh.documents.length || !Bokeh.index) return false;
  const doc = Bokeh.documents[0];
  const plots = [...doc.all_models].filter((m) => m.type === 'Plot' || m.type === 'Figure'
                                                   || (m.constructor && m.constructor.__name__ === 'Figure'));
  if (!plots.length) return false;
  const views = [];
  const walk = (v) => { if (!v) return; views.push(v); if (v.child_views) for (const c of v.child_views) walk(c); };
  for (const v of Bokeh.index.roots ? Bokeh.index.roots : Object.values(Bokeh.index)) walk(v);
  for (const p of plots) {
    if (!p.visible) continue;
    const v = views.find((x) => x.model === p);
    if (!v || !v.has_finished()) return false;
  }
  if (extra) return (new Function('doc', extra))(doc);
  return true;
}"""
EXPLORER_EXTRA = "const m = doc.get_model_by_name('theta-double-shearing'); return !!m && m.data.ys.length > 0;"
BARE_EXTRA = "return !!doc.get_model_by_name('bench-slider');"


@functools.lru_cache(maxsize=None)
def body_bytes(url):
    """The bytes of the body the server sends for ``url`` to a browser that accepts what
    Chromium accepts (gzip, deflate, br, zstd), as sent."""
    req = urllib.request.Request(url, headers={"Accept-Encoding": "gzip, deflate, br, zstd"})
    with urllib.request.urlopen(req, timeout=30) as r:
        return len(r.read())


class Recorder:
    """The HTTP responses and websocket frames of one page, from its CDP session.

    A request of a page that was replaced (the phone's first page) goes on in the browser's
    network service out of this page's sight (its events end with the page) and its response
    reaches the new page from the cache: in a visit that began with an empty cache
    (``fresh``), such a response, asked for by an earlier request that never finished here,
    is counted by the bytes this server sends for it (:func:`body_bytes`: the body as
    compressed for Chromium)."""

    def __init__(self, cdp, fresh=False):
        self.cdp, self.fresh = cdp, fresh
        self.responses = {}  # requestId -> dict(url, encoding, cache, status, bytes)
        self.ws_bytes, self.started = 0, None  # started: the first request's wall time [s]
        self.sent = {}  # requestId -> url
        cdp.on("Network.requestWillBeSent", self._sent)
        cdp.on("Network.responseReceived", self._response)
        cdp.on("Network.loadingFinished", self._finished)
        cdp.on("Network.webSocketFrameReceived", self._frame)
        cdp.send("Network.enable")

    def _sent(self, ev):
        self.sent[ev["requestId"]] = ev["request"]["url"]
        if self.started is None and ev.get("type") == "Document":
            self.started = ev["wallTime"]

    def _response(self, ev):
        r = ev["response"]
        h = {k.lower(): v for k, v in r.get("headers", {}).items()}
        self.responses[ev["requestId"]] = dict(
            url=r["url"], status=r["status"], encoding=h.get("content-encoding", ""),
            cache=h.get("cache-control", ""), cached=bool(r.get("fromDiskCache") or r.get("fromPrefetchCache")),
            bytes=0)

    def _finished(self, ev):
        rec = self.responses.setdefault(ev["requestId"], dict(url="?", status=0, encoding="", cache="",
                                                              cached=False, bytes=0))
        rec["bytes"], rec["finished"] = ev.get("encodedDataLength", 0), True

    def _frame(self, ev):
        self.ws_bytes += len(ev["response"].get("payloadData", ""))

    def total(self):
        unseen = {url for rid, url in self.sent.items()
                  if rid not in self.responses or "finished" not in self.responses[rid]}
        carried = {r["url"]: body_bytes(r["url"]) for r in self.responses.values()
                   if self.fresh and r["cached"] and r["url"] in unseen and not r["bytes"]}
        return sum(r["bytes"] for r in self.responses.values()) + sum(carried.values())


def _quiet(page, recorder, quiet_ms=1000, limit_ms=30000):
    """Wait until no new response has finished for ``quiet_ms``."""
    waited, last = 0, -1
    while waited < limit_ms:
        n = (len(recorder.responses), recorder.total())
        if n == last:
            return
        last = n
        page.wait_for_timeout(quiet_ms)
        waited += quiet_ms


def visit(context, url, extra, throttle=None, fresh=True):
    """One page load in ``context`` (``fresh``: its cache is empty): (recorder, seconds from
    the first request to the plots drawn)."""
    page = context.new_page()
    cdp = context.new_cdp_session(page)
    rec = Recorder(cdp, fresh)
    if throttle:
        cpu, down, up, lat = throttle
        cdp.send("Network.emulateNetworkConditions", {
            "offline": False, "latency": lat, "downloadThroughput": down * 1e6 / 8,
            "uploadThroughput": up * 1e6 / 8})
        cdp.send("Emulation.setCPUThrottlingRate", {"rate": float(cpu)})
    try:
        page.goto(url, wait_until="commit", timeout=120000)
        page.wait_for_function(DRAWN, arg=extra, polling="raf", timeout=180000)
        seconds = page.evaluate("() => new Promise((r) => requestAnimationFrame("
                                "() => r((performance.timeOrigin + performance.now()) / 1000)))") - rec.started
        _quiet(page, rec)
        return rec, seconds
    finally:
        page.close()


#: The browser contexts of the visits: a desktop's (the explorer's full layout) and a phone's.
DESKTOP = dict(viewport={"width": 1500, "height": 1100})
PHONE = latency.PHONE


def measure(browser, url, extra, throttle, device=DESKTOP):
    ctx = browser.new_context(**device)
    try:
        first, _ = visit(ctx, url, extra)
        second, _ = visit(ctx, url, extra, fresh=False)
    finally:
        ctx.close()
    ctx = browser.new_context(**device)
    try:
        _, seconds = visit(ctx, url, extra, throttle)
    finally:
        ctx.close()
    return dict(first=first.total() / MB, second=second.total() / MB, throttled=seconds,
                requests=len(first.responses), ws=first.ws_bytes / MB, listing=first.responses)


def fmt(xs, unit, digits=2):
    med = statistics.median(xs)
    return f"{med:.{digits}f} {unit} ({min(xs):.{digits}f}-{max(xs):.{digits}f})"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=2, help="runs of each page, alternating (default 2)")
    ap.add_argument("--cpu-throttle", type=float, default=4.0, help="CPU slow-down of the throttled visit (4)")
    ap.add_argument("--down-mbit", type=float, default=9.0, help="download of the throttled visit, Mbit/s (9)")
    ap.add_argument("--up-mbit", type=float, default=1.5, help="upload of the throttled visit, Mbit/s (1.5)")
    ap.add_argument("--latency-ms", type=float, default=60.0, help="latency of the throttled visit, ms (60)")
    ap.add_argument("--phone", action="store_true",
                    help="every visit as a phone (390x844, touch, a phone's User-Agent), from the link without layout=")
    ap.add_argument("--only-explorer", action="store_true", help="skip the bare page")
    ap.add_argument("--list", action="store_true", help="list the explorer's first-visit responses")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    throttle = (args.cpu_throttle, args.down_mbit, args.up_mbit, args.latency_ms)
    results = {"bare": [], "explorer": []}
    procs = []
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=latency.CHROMIUM, args=latency.ARGS)
        try:
            pages = []
            if not args.only_explorer:
                proc, url = latency.start_bare(tmp, nodelay=False)
                procs.append(proc)
                pages.append(("bare", url, BARE_EXTRA))
            proc, url = latency.start_explorer()
            procs.append(proc)
            pages.append(("explorer", url, EXPLORER_EXTRA))
            for _ in range(args.runs):
                for key, url, extra in pages:
                    results[key].append(measure(browser, url, extra, throttle, PHONE if args.phone else DESKTOP))
        finally:
            browser.close()
            latency.stop(procs)

    print(f"page weight, {args.runs} run(s) each, median (range), {'a phone (390x844)' if args.phone else 'a desktop (1500x1100)'}; "
          f"throttled: CPU {args.cpu_throttle:g}x, {args.down_mbit:g}/{args.up_mbit:g} Mbit/s, {args.latency_ms:g} ms")
    for key, label in (("bare", "bare Bokeh page (floor)"), ("explorer", "explorer (python -m app.serve)")):
        rs = results[key]
        if not rs:
            continue
        print(f"  {label}")
        print(f"    first visit   {fmt([r['first'] for r in rs], 'MB', 3)} in {rs[0]['requests']} responses "
              f"(+ websocket {fmt([r['ws'] for r in rs], 'MB', 3)} decoded)")
        print(f"    second visit  {fmt([r['second'] for r in rs], 'MB', 3)}")
        print(f"    throttled     {fmt([r['throttled'] for r in rs], 's')} to the plots on screen")
    if results["bare"]:
        e, b = results["explorer"], results["bare"]
        for name in ("first", "second", "throttled"):
            med_e = statistics.median(r[name] for r in e)
            med_b = statistics.median(r[name] for r in b)
            print(f"  explorer / bare, {name:9s} {med_e / med_b:.2f}" if med_b else f"  {name}: bare is 0")
    e = results["explorer"]
    print("  targets: first <= 1.0 MB (%.3f), second <= 0.2 MB (%.3f), throttled <= 3 s (%.2f)" % (
        statistics.median(r["first"] for r in e), statistics.median(r["second"] for r in e),
        statistics.median(r["throttled"] for r in e)))
    if args.list:
        print("  explorer's first visit, by bytes transferred:")
        for r in sorted(e[-1]["listing"].values(), key=lambda r: -r["bytes"]):
            url = r["url"].split("//", 1)[-1].split("/", 1)[-1][:70]
            print(f"    {r['bytes']:9d}  {r['status']}  {r['encoding'] or '-':5s}  {r['cache'][:36] or '-':36s}  /{url}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
