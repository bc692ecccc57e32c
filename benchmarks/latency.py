"""Slider -> new data in the page: the explorer against two bare Bokeh-server floors.

    python benchmarks/latency.py [--changes 30] [--warmup 5] [--cpu-throttle 4] [--phone]

Serves, each on a free port and in the same run:
  (a) a bare Bokeh server page whose slider changes only a figure title, stock;
  (b) the same page with TCP_NODELAY set on the server's websockets;
  (c) the explorer, started as the README starts it (python -m app.serve, which applies
      the TCP_NODELAY hook and drops Panel's 50 ms debounce on its sliders).
Each page is driven in headless Chromium (Debian's /usr/bin/chromium): the φ slider's model
value is set from inside the page, back to back, and the time is taken from setting it to
the new data having arrived *and* the next animation frame (the repaint): for the floors,
the title text; for the explorer, the θ_T–θ_D and i sources of every model shown (the strain
path does not depend on φ, so the strain plot gets no new data). Prints p50/p95 of each and
the ratios to the floors (targets: p50 <= 1.5x (a), p95 <= 2x (a), p50 <= 4x (b)).
``--skip-patch NAME [--rounds 4]`` measures only the explorer, with every patch in use
against ``RPAM_PATCHES_SKIP=NAME``, in alternating rounds (a fresh page each), and prints
each one's p50/p95, its main-thread task time per change and the ratios: a browser-side
patch's measured worth (rpam_explorer/patches).
``--cpu-throttle N`` slows each page's CPU N times (Chromium's CDP
``Emulation.setCPUThrottlingRate``, a phone: issue 32's target with 4 is p50 <= 100 ms,
p95 <= 150 ms for the explorer); the floors are throttled alike.
``--phone`` drives every page as a phone (:data:`PHONE`: 390×844, touch, device scale 2, a
phone's User-Agent), the explorer in its phone layout (``layout=phone``); without it, a
1500×1100 desktop's.
Never run by the test suite.
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = os.environ.get("RPAM_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]

BARE_APP = textwrap.dedent("""
    from bokeh.io import curdoc
    from bokeh.layouts import column
    from bokeh.models import Slider
    from bokeh.plotting import figure

    p = figure(title="value 35", height=200, width=300)
    p.title.name = "bench-title"
    p.line([0, 1], [0, 1])
    s = Slider(start=0.5, end=90, value=35, step=0.5, title="phi", name="bench-slider")
    s.on_change("value", lambda attr, old, new: setattr(p.title, "text", f"value {new}"))
    curdoc().add_root(column(s, p))
""")

# Bokeh server with TCP_NODELAY: the explorer's own hook, applied before bokeh serve starts.
NODELAY_BOKEH = textwrap.dedent("""
    import sys
    sys.path[:0] = [{app!r}, {root!r}]  # the explorer's package, and rpam next to it
    from rpam_explorer.patches.nodelay import apply_nodelay
    apply_nodelay()
    from bokeh.command.bootstrap import main
    main(["bokeh", *sys.argv[1:]])
""")

# In-page timing, shared with benchmarks/load.py: find the slider and the watched models
# (SETUP), then for one value set the slider model's value and resolve on the first
# animation frame after every watched model has changed the watched property (CHANGE).
SETUP = """
  const doc = Bokeh.documents[0];
  const models = [...doc.all_models];
  let slider;
  if (sliderSel.name) slider = doc.get_model_by_name(sliderSel.name);
  else slider = models.find((m) => m.start === sliderSel.start && m.end === sliderSel.end
                                   && 'value_throttled' in m.properties && m.step !== undefined);
  const targets = watch.map(([name, prop]) => [doc.get_model_by_name(name), prop]);
  const change = (v, timeoutMs) => new Promise((resolve) => {
    let pending = targets.length;
    const slots = [];
    const t0 = performance.now();
    for (const [m, prop] of targets) {
      const slot = () => {
        m.properties[prop].change.disconnect(slot);
        if (--pending === 0) requestAnimationFrame(() => resolve(performance.now() - t0));
      };
      m.properties[prop].change.connect(slot);
      slots.push([m, prop, slot]);
    }
    slider.value = v;
    setTimeout(() => { for (const [m, p, s] of slots) m.properties[p].change.disconnect(s); resolve(NaN); }, timeoutMs);
  });
"""

DRIVE = """async ([sliderSel, watch, values]) => {""" + SETUP + """
  const out = [];
  for (const v of values) out.push(await change(v, 10000));
  return out;
}"""


#: The explorer's φ slider, found by its range (SETUP).
EXPLORER_SLIDER = {"start": 0.5, "end": 90}


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_http(url, proc, timeout=60):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited ({url})")
        try:
            with urllib.request.urlopen(url, timeout=2) as r:
                if r.status == 200:
                    return
        except OSError:
            time.sleep(0.3)
    raise RuntimeError(f"no answer from {url}")


def start_bare(tmp, nodelay):
    port = free_port()
    script = Path(tmp) / "bare.py"
    script.write_text(BARE_APP)
    serve = ["serve", str(script), "--port", str(port), "--address", "127.0.0.1",
             "--allow-websocket-origin", f"127.0.0.1:{port}"]
    if nodelay:
        launcher = Path(tmp) / "nodelay_bokeh.py"
        launcher.write_text(NODELAY_BOKEH.format(app=str(ROOT / "app"), root=str(ROOT)))
        cmd = [sys.executable, str(launcher), *serve]
    else:
        cmd = [sys.executable, "-m", "bokeh", *serve]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}/bare"
    wait_http(url, proc)
    return proc, url


def start_explorer(extra_env=None):
    port = free_port()
    env = dict(os.environ, RPAM_PORT=str(port), **(extra_env or {}))
    proc = subprocess.Popen([sys.executable, "-m", "app.serve"], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_http(f"http://127.0.0.1:{port}/liveness", proc)
    return proc, f"http://127.0.0.1:{port}/"


def stop(procs):
    """End the servers this benchmark started (each by its own handle)."""
    for p in procs:
        p.terminate()
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)


#: A phone's page (``--phone``): its viewport, touch, pixel ratio and User-Agent (Chrome on
#: an Android phone, as Chrome's reduced agent string reads).
PHONE = dict(viewport={"width": 390, "height": 844}, has_touch=True, is_mobile=True, device_scale_factor=2,
             user_agent="Mozilla/5.0 (Linux; Android 10; K) AppleWebKit/537.36 (KHTML, like Gecko) "
                        "Chrome/131.0.0.0 Mobile Safari/537.36")


def measure(browser, url, slider, watch, values, ready, cpu_throttle=1.0, viewport=None, tasks=None, warmup=0,
            device=None):
    """The times of ``values`` set one after another (after ``warmup`` of them). With a list
    ``tasks``, the page's main-thread task time per measured change [ms] is appended to it
    (CDP ``Performance.getMetrics`` TaskDuration, throttled time as the page lived it).
    ``device``: the page's context options (:data:`PHONE`); else a desktop's ``viewport``."""
    page = browser.new_page(**(device or {"viewport": viewport or {"width": 1500, "height": 1100}}))
    try:
        cdp = page.context.new_cdp_session(page)
        if cpu_throttle and cpu_throttle != 1:
            cdp.send("Emulation.setCPUThrottlingRate", {"rate": float(cpu_throttle)})
        cdp.send("Performance.enable")
        page.goto(url)
        page.wait_for_function(ready, timeout=120000)
        page.wait_for_timeout(1000)
        if warmup:
            page.evaluate(DRIVE, [slider, watch, values[:warmup]])
        before = _task_s(cdp)
        out = page.evaluate(DRIVE, [slider, watch, values[warmup:]])
        if tasks is not None and out:
            tasks.append((_task_s(cdp) - before) / len(out) * 1000)
        return out
    finally:
        page.close()


def _task_s(cdp):
    return next(m["value"] for m in cdp.send("Performance.getMetrics")["metrics"] if m["name"] == "TaskDuration")


def compare_patch(browser, name, rounds, values, warmup, watch, ready, cpu_throttle, device=None, query=""):
    """The explorer with every patch in use against RPAM_PATCHES_SKIP=name, in ``rounds``
    alternating rounds (a fresh page each): prints p50/p95 over all the rounds' changes and
    the median main-thread task time per change, and the ratio."""
    procs = []
    try:
        servers = []
        for label, env in (("all patches in use", {}), (f"RPAM_PATCHES_SKIP={name}", {"RPAM_PATCHES_SKIP": name})):
            proc, url = start_explorer(env)
            procs.append(proc)
            servers.append((label, url))
        times = {label: [] for label, _ in servers}
        tasks = {label: [] for label, _ in servers}
        for r in range(rounds):
            for label, url in (servers if r % 2 == 0 else servers[::-1]):
                times[label] += measure(browser, url + query, EXPLORER_SLIDER, watch, values, ready,
                                        cpu_throttle, tasks=tasks[label], warmup=warmup, device=device)
    finally:
        stop(procs)
    print(f"slider -> new data repainted, the explorer with and without the {name} patch: "
          f"{rounds} alternating rounds of {len(values) - warmup} changes (after {warmup} warm-up"
          + (f", CPU throttled {cpu_throttle:g}x" if cpu_throttle != 1 else "") + "), ms")
    rows = {}
    for label, _ in servers:
        p50, p95 = stats(times[label])
        task = statistics.median(tasks[label])
        rows[label] = (p50, p95, task)
        print(f"  {label:40s} p50 {p50:7.1f}   p95 {p95:7.1f}   main-thread tasks {task:6.1f} per change")
    (on, off) = (rows[label] for label, _ in servers)
    print(f"  with / without the patch: p50 {on[0] / off[0]:.2f}, p95 {on[1] / off[1]:.2f}, tasks {on[2] / off[2]:.2f}")
    return 0


def _shown(source, query):
    """Whether a source gets new data for a link's model selection (all models by default)."""
    if "models=" not in query or source == "i-bounds":
        return True
    models = query.split("models=")[1].split("&")[0].split(",")
    return source.split("-", 1)[1] in models


def stats(xs):
    xs = sorted(x for x in xs if x == x)
    p50 = statistics.median(xs)
    p95 = xs[min(len(xs) - 1, int(round(0.95 * (len(xs) - 1))))]
    return p50, p95


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--changes", type=int, default=30, help="slider changes measured (default 30)")
    ap.add_argument("--warmup", type=int, default=5, help="changes before measuring (default 5)")
    ap.add_argument("--query", default="", help="explorer link query, e.g. '?models=double-shearing'")
    ap.add_argument("--only-explorer", action="store_true", help="skip the floors (quick checks)")
    ap.add_argument("--cpu-throttle", type=float, default=1.0,
                    help="slow the pages' CPU N times (CDP Emulation.setCPUThrottlingRate; default 1: none)")
    ap.add_argument("--skip-patch", metavar="NAME",
                    help="measure only the explorer, with every patch against RPAM_PATCHES_SKIP=NAME, alternating")
    ap.add_argument("--rounds", type=int, default=4, help="alternating rounds of --skip-patch (default 4)")
    ap.add_argument("--phone", action="store_true",
                    help="a phone's page (390x844, touch, device scale 2), the explorer in its phone layout")
    args = ap.parse_args(argv)
    device = PHONE if args.phone else None
    if args.phone:
        args.query = (args.query + "&" if args.query else "?") + "layout=phone"
    from playwright.sync_api import sync_playwright

    n = args.warmup + args.changes
    values = [35.0 - 0.5 * (k + 1) for k in range(n)]  # 34.5, 34, ... : each a new solve
    explorer_watch = [[f"{plot}-{m}", "data"] for plot in ("theta", "i")
                      for m in ("double-shearing", "revised-double-shearing", "cosserat",
                                "free-rotating")] + [["i-bounds", "data"]]
    explorer_ready = ("() => window.Bokeh && Bokeh.documents.length && "
                      "Bokeh.documents[0].get_model_by_name('theta-double-shearing').data.ys.length > 0")
    if args.skip_patch:
        sys.path.insert(0, str(ROOT / "app"))
        from rpam_explorer import patches

        if args.skip_patch not in patches.BY_NAME:
            print(f"--skip-patch = {args.skip_patch!r}: no such patch; the patches are {', '.join(patches.BY_NAME)}",
                  file=sys.stderr)
            return 2
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            try:
                return compare_patch(browser, args.skip_patch, args.rounds, values, args.warmup,
                                     explorer_watch, explorer_ready, args.cpu_throttle, device, args.query)
            finally:
                browser.close()
    procs = []
    results = {}
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            floors = () if args.only_explorer else (("floor (a) bare Bokeh, stock", False),
                                                    ("floor (b) bare Bokeh, TCP_NODELAY", True))
            for key, nodelay in floors:
                proc, url = start_bare(tmp, nodelay)
                procs.append(proc)
                ready = "() => window.Bokeh && Bokeh.documents.length && Bokeh.documents[0].get_model_by_name('bench-slider')"
                results[key] = measure(browser, url, {"name": "bench-slider"},
                                       [["bench-title", "text"]], values, ready,
                                       args.cpu_throttle, device=device)[args.warmup:]
            proc, url = start_explorer()
            procs.append(proc)
            results["explorer (python -m app.serve)"] = measure(
                browser, url + args.query, EXPLORER_SLIDER,
                [w for w in explorer_watch if _shown(w[0], args.query)], values, explorer_ready,
                args.cpu_throttle, device=device)[args.warmup:]
        finally:
            browser.close()
            stop(procs)

    throttle = f", CPU throttled {args.cpu_throttle:g}x" if args.cpu_throttle != 1 else ""
    print(f"slider -> new data repainted, {args.changes} back-to-back changes "
          f"(after {args.warmup} warm-up{throttle}), {'a phone (390x844)' if args.phone else 'a desktop (1500x1100)'}, ms")
    figures = {}
    for key, xs in results.items():
        lost = sum(1 for x in xs if x != x)
        p50, p95 = stats(xs)
        figures[key] = (p50, p95)
        print(f"  {key:40s} p50 {p50:7.1f}   p95 {p95:7.1f}" + (f"   ({lost} timed out)" if lost else ""))
    if args.only_explorer:
        return 0
    a = figures["floor (a) bare Bokeh, stock"]
    b = figures["floor (b) bare Bokeh, TCP_NODELAY"]
    e = figures["explorer (python -m app.serve)"]
    print(f"  explorer p50 / floor (a) p50 = {e[0] / a[0]:.2f}   (target <= 1.5)")
    print(f"  explorer p95 / floor (a) p50 = {e[1] / a[0]:.2f}   (target <= 2)")
    print(f"  explorer p50 / floor (b) p50 = {e[0] / b[0]:.2f}   (target <= 4)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
