"""The compatibility smoke (issue 31, item 6): the explorer served by ``rpam explore`` from a
given Python, driven in Chromium, its numbers checked against rpam in that same Python.

Two Pythons, one server and one page each:

- ``lock``: this interpreter (the lock, constraints.txt) with ``RPAM_PATCHES=off``: stock
  Panel and Bokeh, none of the explorer's patches;
- ``oldest``: the venv that tests/run.sh builds from the package registry with the oldest
  supported Panel/Bokeh/param/HoloViews and no lock, the package installed into it from the
  checkout (``RPAM_COMPAT_PYTHON`` names its python; without it this case is skipped). Its
  patches are in ``auto`` mode (none is checked on those versions, so none is installed);
  ``RPAM_COMPAT_PATCHES`` overrides the mode.

On each: the explorer renders in-process (``Explorer()``, its Bokeh document to JSON); the
page gets its plots; moving φ with the keyboard changes the plotted θ_T to ``rpam.solve``'s
for the φ the page then holds; the CSV download is ``rpam.solve``'s CSV for the parameters of
the page's link; the Element tab's cursor moves the element to rpam's F(t)·square with no
websocket message; the Data tab opens; the lock map shows ``rpam.where``'s points and the
Calibrate tab ``rpam.calibrate_h``'s h; no error in the page or the server's log, and the
server's line on the patches says none is active. Expected numbers come from ``rpam`` run by
the serving Python, so each Python is compared with itself.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from urllib.parse import parse_qs, urlparse

import numpy as np
import pytest
from ._kit import pagekit, served

pytestmark = [pytest.mark.browser, pytest.mark.server]

ROOT = Path(__file__).resolve().parents[2]
#: How long a server may take to answer /liveness, and a page to get its plots [ms].
START_S, READY_MS = 120, 90_000


def _python(which):
    """The python to serve with, and the RPAM_PATCHES mode to serve in."""
    if which == "lock":
        return sys.executable, "off"
    python = os.environ.get("RPAM_COMPAT_PYTHON", "").strip()
    if not python and os.environ.get("RPAM_COMPAT_REQUIRED") == "1":
        pytest.fail("tests/run.sh could not build the venv with the oldest supported Panel/Bokeh "
                    "(RPAM_COMPAT_PYTHON unset): see the error above pytest's output")
    if not python:
        pytest.skip("RPAM_COMPAT_PYTHON is not set: no venv with the oldest supported Panel/Bokeh "
                    "(tests/run.sh builds one and sets it)")
    if not Path(python).exists():
        pytest.fail(f"RPAM_COMPAT_PYTHON = {python!r} does not exist")
    return python, os.environ.get("RPAM_COMPAT_PATCHES", "auto")


def _env(which, mode):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "RPAM_PATCHES")}
    env.update(RPAM_PATCHES=mode, PYTHONUNBUFFERED="1")
    if which == "lock":  # the checkout's code, whatever the lock's editable install points at
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(ROOT / "app")])
    return env


#: Run by the serving python: the versions, the explorer rendered in-process, and rpam's
#: answers to the requests given as JSON on stdin.
_IN_PYTHON = r"""
import json, sys
import numpy as np
import rpam
req = json.load(sys.stdin)
out = {}
if req.get("render"):
    import bokeh, panel as pn, param
    from bokeh.document import Document
    pn.extension("filedropper")  # the README's notebook cell
    from rpam_explorer import Explorer
    out["versions"] = {"panel": pn.__version__, "bokeh": bokeh.__version__, "param": param.__version__}
    explorer = Explorer()
    root = pn.panel(explorer).get_root()
    doc = root.document
    if doc is None:
        doc = Document()
        doc.add_root(root)
    for attr in ("element", "lockmap", "calibration", "data"):
        explorer.build(attr)
    names = {m.name: m for m in doc.models if getattr(m, "name", None)}
    out["theta"] = np.asarray(names["theta-double-shearing"].data["ys"][0], dtype=float).tolist()
    out["n_models"] = len(doc.models)
    out["json_bytes"] = len(json.dumps(doc.to_json(), default=str))
for key, kw in req.get("solve", {}).items():
    r = rpam.solve("double-shearing", **kw)
    # what the plots draw: rpam's curve thinned for display (views/thinning.py; the CSV has every sample)
    from rpam_explorer.views.thinning import thin
    drawn = thin(np.asarray(r.theta_D, dtype=float), np.ma.filled(np.ma.asarray(r.theta_T, dtype=float), np.nan))[1]
    out[key] = {"theta_T": r.theta_T.tolist(), "drawn": np.asarray(drawn, dtype=float).tolist(), "csv": r.to_csv()}
if "element" in req:
    t, kw = req["element"]
    r = rpam.solve("double-shearing", **kw)
    s = rpam.state_at(r, t)
    F = rpam.deformation_gradient(r, [s["t"]])
    X, Y = rpam.SQUARE
    out["element"] = {"x": (F.F11[0] * np.asarray(X) + F.F12[0] * np.asarray(Y)).tolist(),
                      "y": (F.F21[0] * np.asarray(X) + F.F22[0] * np.asarray(Y)).tolist()}
if "where" in req:
    out["where"] = rpam.where("revised-double-shearing", **req["where"]).a
    out["calibrate_h"] = f"h = {rpam.calibrate_h(req['where']['phi'], -25.0).h:.5g}"
print(json.dumps(out))
"""


def in_python(smoke, **request):
    """rpam's answers (and the in-process render) from the serving python."""
    proc = subprocess.run([smoke.python, "-c", _IN_PYTHON], input=json.dumps(request), env=smoke.env,
                          cwd=smoke.cwd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"{smoke.python}: {proc.stderr[-3000:]}"
    return json.loads(proc.stdout.strip().splitlines()[-1])


class Smoke:
    def __init__(self, which, python, mode, env, cwd):
        self.which, self.python, self.mode, self.env, self.cwd = which, python, mode, env, cwd
        self.proc = self.log_path = self.url = self.page = None
        self.errors, self.sent = [], []

    def log(self):
        return Path(self.log_path).read_text(errors="replace")[-4000:] if self.log_path else ""


def _rpam_command(python):
    script = Path(python).parent / "rpam"
    return [str(script)] if script.exists() else [python, "-m", "rpam"]


def _start(smoke):
    """``rpam explore --port P`` of the smoke's python; returns once /liveness answers."""
    port = served.free_port()
    served.ARTIFACTS.mkdir(exist_ok=True)
    smoke.log_path = served.ARTIFACTS / f"compat-{smoke.which}-{port}.log"
    fh = open(smoke.log_path, "w")
    smoke.proc = subprocess.Popen([*_rpam_command(smoke.python), "explore", "--port", str(port)],
                                  cwd=smoke.cwd, env=smoke.env, stdout=fh, stderr=subprocess.STDOUT)
    smoke.url = f"http://127.0.0.1:{port}/"
    deadline = time.monotonic() + START_S
    while time.monotonic() < deadline:
        if smoke.proc.poll() is not None:
            pytest.fail(f"rpam explore ({smoke.which}) exited with {smoke.proc.returncode}: {smoke.log()}")
        try:
            with urllib.request.urlopen(f"{smoke.url}liveness", timeout=2) as r:
                if r.status == 200:
                    return
        except OSError:
            time.sleep(0.3)
    pytest.fail(f"rpam explore ({smoke.which}) did not answer /liveness in {START_S} s: {smoke.log()}")


@pytest.fixture(scope="module", params=["lock", "oldest"])
def smoke(request, browser):
    python, mode = _python(request.param)
    with tempfile.TemporaryDirectory() as cwd:  # no checkout on the path but what _env puts there
        s = Smoke(request.param, python, mode, _env(request.param, mode), cwd)
        context = browser.new_context(viewport={"width": 1500, "height": 1100}, accept_downloads=True)
        try:
            _start(s)
            s.page = context.new_page()
            s.page.on("pageerror", lambda e: s.errors.append(str(e)))
            s.page.on("websocket", lambda ws: ws.on("framesent", lambda payload: s.sent.append(payload)))
            yield s
        finally:
            context.close()
            if s.proc is not None:
                served.stop_server(s)


def _link(page):
    return {k: v[-1] for k, v in parse_qs(urlparse(page.url).query).items()}


def test_explorer_renders_in_process(smoke):
    got = in_python(smoke, render=True, solve={"at35": {"phi": 35.0}})
    assert got["n_models"] > 100 and got["json_bytes"] > 10_000
    np.testing.assert_array_equal(got["theta"], got["at35"]["drawn"])
    print(smoke.which, got["versions"])


def test_the_page_gets_its_plots(smoke):
    page = smoke.page
    page.goto(smoke.url)
    try:
        page.wait_for_function(pagekit.READY, timeout=READY_MS)
    except Exception:
        pytest.fail(f"no plots in {READY_MS / 1000:.0f} s ({smoke.which}); page errors {smoke.errors}; "
                    f"server log: {smoke.log()}")
    want = in_python(smoke, solve={"at35": {"phi": 35.0}})["at35"]["drawn"]
    np.testing.assert_array_equal(pagekit.ys(page, "theta-double-shearing"), want)


def test_moving_phi_plots_rpams_theta_T(smoke):
    page = smoke.page
    before = pagekit.ys(page, "theta-double-shearing")
    handle = page.locator(".rpam-phi .noUi-handle").first
    handle.focus()
    handle.press("ArrowLeft")
    pagekit.wait_changed(page, "theta-double-shearing", before)
    page.wait_for_function("() => location.search.includes('phi=') && !location.search.includes('phi=35.0')",
                           timeout=15000)
    phi = float(_link(page)["phi"])
    assert phi == pytest.approx(34.5, abs=1e-9)  # one step of 0.5 down (to round-off without the patch)
    want = in_python(smoke, solve={"moved": {"phi": phi}})["moved"]["drawn"]
    np.testing.assert_array_equal(pagekit.ys(page, "theta-double-shearing"), want)


def test_the_csv_download_is_rpam_solves(smoke, tmp_path):
    page = smoke.page
    link = {k: float(v) for k, v in _link(page).items() if k in ("phi", "theta0", "A", "omega", "t_end")}
    assert set(link) == {"phi", "theta0", "A", "omega", "t_end"}, page.url
    with page.expect_download(timeout=30000) as dl:
        page.locator(".rpam-download").first.click()
    path = tmp_path / "download.csv"
    dl.value.save_as(path)
    assert path.read_text() == in_python(smoke, solve={"csv": link})["csv"]["csv"]


def test_the_element_cursor_moves_without_a_websocket_message(smoke):
    page = smoke.page
    page.get_by_text("Element", exact=True).first.click()
    page.wait_for_function("""() => { const m = Bokeh.documents[0].get_model_by_name('element-frames');
                                      return !!m && m.data.v.length > 0; }""", timeout=30000)
    page.wait_for_timeout(300)
    link = {k: float(v) for k, v in _link(page).items() if k in ("phi", "theta0", "A", "omega", "t_end", "h")}
    link.pop("h", None)
    square0 = pagekit.data(page, "element-square")["x"]
    n_before = len(smoke.sent)
    k = 73
    page.evaluate("(k) => { Bokeh.documents[0].get_model_by_name('element-cursor').value = k; }", k)
    page.wait_for_function("(k) => Bokeh.documents[0].get_model_by_name('element-cursor').value === k",
                           arg=k, timeout=5000)
    page.wait_for_timeout(300)
    sq = pagekit.data(page, "element-square")
    assert sq["x"] != square0, f"the element did not move; page errors: {smoke.errors}"
    want = in_python(smoke, element=[link["t_end"] * k / 200, link])["element"]  # 200: state.CURSOR_STEPS
    np.testing.assert_allclose(sq["x"], want["x"], atol=1e-9)
    np.testing.assert_allclose(sq["y"], want["y"], atol=1e-9)
    assert smoke.sent[n_before:] == [], f"{len(smoke.sent) - n_before} websocket frames sent by the cursor"


def test_the_data_tab_opens(smoke):
    page = smoke.page
    page.get_by_text("Data", exact=True).first.click()
    page.locator(".rpam-data-upload input[type=file]").first.wait_for(state="attached", timeout=30000)
    page.locator(".rpam-fit button").first.wait_for(state="visible", timeout=10000)


def test_the_lock_map_and_calibrate_tabs(smoke):
    page = smoke.page
    phi = float(_link(page)["phi"])
    want = in_python(smoke, where={"phi": phi, "h": 2.0})
    page.get_by_text("Lock map", exact=True).first.click()
    try:
        page.wait_for_function("""() => { const m = Bokeh.documents[0].get_model_by_name('lockmap-points');
                                          return m && m.data.a.length === 2; }""", timeout=30000)
    except Exception:
        pytest.fail(f"no lock map points in 30 s; page errors: {smoke.errors}")
    assert want["where"] in pagekit.data(page, "lockmap-points")["a"]
    page.get_by_text("Calibrate h", exact=True).first.click()
    page.locator(".rpam-calibrate button").first.click()
    page.locator(".rpam-calibration").get_by_text("gives").wait_for(timeout=30000)
    assert want["calibrate_h"] in pagekit.texts(page.locator(".rpam-calibration"))[0]


def test_no_error_in_the_page_or_the_server(smoke):
    assert smoke.errors == []
    log = smoke.log()
    assert "Traceback" not in log, log


def test_the_server_served_stock_panel_and_bokeh(smoke):
    """Its one line on the patches (patches/__init__.py): none active, off (the lock, with
    RPAM_PATCHES=off) or not checked on these versions (the oldest pair, auto mode)."""
    why = {"off": "off (RPAM_PATCHES=off", "auto": "not checked on these versions"}.get(smoke.mode)
    if why is None:
        pytest.skip(f"RPAM_PATCHES={smoke.mode}")
    line = next((x for x in smoke.log().splitlines() if "patches active" in x), None)
    assert line is not None and re.search(r": 0 of \d+ patches active; \d+ ", line) and why in line, line
