"""The explorer inline in JupyterLab: the quickstart notebook (docs/examples/quickstart.ipynb,
whose last cell is ``pn.extension(...)``, then ``Explorer()`` as the cell's value) run cell
by cell in a JupyterLab served on localhost without a token, in a temporary folder; moving the inline explorer's phi slider
changes the plotted data, solved by rpam in the notebook's kernel.

Offline: Panel loads BokehJS and its own scripts into the notebook from the kernel
(PANEL_INLINE=1, what a notebook without network needs too) instead of from a CDN, and
every request that is not to the local JupyterLab is refused: none may be for a script."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import rpam

pytest.importorskip("jupyterlab")
pytest.importorskip("panel")

from conftest import ARTIFACTS, served  # noqa: E402
from pagekit import drawn  # noqa: E402

pytestmark = pytest.mark.browser
NOTEBOOK = Path(__file__).resolve().parents[2] / "docs" / "examples" / "quickstart.ipynb"
#: JupyterLab settings for the run: no news or update checks (no request leaves the machine).
LAB_SETTINGS = {"@jupyterlab/apputils-extension/notification.jupyterlab-settings":
                {"fetchNews": "false", "checkForUpdates": False}}

DATA = """(name) => {
  if (!window.Bokeh || !Bokeh.documents) return null;
  for (const doc of Bokeh.documents) {
    const m = doc.get_model_by_name(name);
    if (m && m.data && m.data.ys && m.data.ys.length > 0) return Array.from(m.data.ys[0]);
  }
  return null;
}"""

CHANGED = """([name, first]) => {
  for (const doc of Bokeh.documents) {
    const m = doc.get_model_by_name(name);
    if (m && m.data.ys.length > 0 && m.data.ys[0][5] !== first) return true;
  }
  return false;
}"""

SLIDERS = """() => {
  const out = {};
  for (const doc of Bokeh.documents)
    for (const m of doc.all_models) if (m.type === 'Slider') out[m.id] = m.value;
  return out;
}"""

KERNEL_IDLE = """() => {
  const status = document.querySelector('.jp-Notebook-ExecutionIndicator');
  const kernel = document.querySelector('.jp-KernelName');
  const name = kernel ? kernel.textContent.trim() : '';
  return !!status && status.dataset.status === 'idle' && name.startsWith('Python 3');
}"""

RAN = """(k) => {
  const cell = document.querySelectorAll('.jp-Notebook .jp-CodeCell')[k];
  return !!cell && /\\[\\d+\\]/.test(cell.querySelector('.jp-InputPrompt').textContent);
}"""


def wait(page, what, js, arg=None, timeout=60000):
    """Wait until ``js(arg)`` is true; on a timeout, a screenshot and one line saying for what."""
    try:
        page.wait_for_function(js, arg=arg, timeout=timeout)
    except Exception as exc:  # playwright's TimeoutError
        shot = ARTIFACTS / "jupyter-timeout.png"
        page.screenshot(path=str(shot), full_page=True)
        pytest.fail(f"JupyterLab: no {what} within {timeout / 1000:g} s ({type(exc).__name__}; see {shot})")


@pytest.fixture(scope="module")
def jupyterlab(tmp_path_factory):
    """JupyterLab on 127.0.0.1 (no token), its root, config, data and runtime in a temporary
    folder, with the notebook copied in; stopped with its kernels at the end."""
    root = tmp_path_factory.mktemp("jupyter")
    home = root / ".jupyter-home"
    for rel, settings in LAB_SETTINGS.items():
        path = home / "lab-settings" / rel
        path.parent.mkdir(parents=True)
        path.write_text(json.dumps(settings))
    shutil.copy(NOTEBOOK, root / NOTEBOOK.name)
    port = served.free_port()
    env = dict(os.environ, JUPYTER_CONFIG_DIR=str(home / "config"), JUPYTER_DATA_DIR=str(home / "data"),
               JUPYTER_RUNTIME_DIR=str(home / "runtime"), IPYTHONDIR=str(home / "ipython"),
               JUPYTERLAB_SETTINGS_DIR=str(home / "lab-settings"),
               JUPYTERLAB_WORKSPACES_DIR=str(home / "lab-workspaces"), PANEL_INLINE="1", PYTHONUNBUFFERED="1")
    ARTIFACTS.mkdir(exist_ok=True)
    log_path = ARTIFACTS / f"jupyterlab-{port}.log"
    with open(log_path, "w") as log:
        proc = subprocess.Popen(
            [sys.executable, "-m", "jupyterlab", "--no-browser", "--ip=127.0.0.1", f"--port={port}",
             "--port-retries=0", f"--ServerApp.root_dir={root}", "--IdentityProvider.token=",
             "--ServerApp.password=", "--ServerApp.allow_root=True", "--LabApp.extension_manager=readonly",
             "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate", "--LabApp.news_url=None"],
            cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    url = f"http://127.0.0.1:{port}/"
    try:
        deadline = time.monotonic() + 60
        while True:
            assert proc.poll() is None, f"JupyterLab exited: {log_path.read_text()}"
            try:
                with urllib.request.urlopen(url + "api/status", timeout=2) as r:
                    if r.status == 200:
                        break
            except OSError:
                assert time.monotonic() < deadline, f"JupyterLab did not come up: {log_path.read_text()}"
                time.sleep(0.3)
        yield url
    finally:
        proc.send_signal(signal.SIGTERM)  # the server shuts its kernels down
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # a kernel the server left: this test's own group only
        except ProcessLookupError:
            pass


def test_the_inline_explorers_phi_slider_changes_the_plotted_data(page, jupyterlab, artifacts):
    external, errors = [], []

    def route(r):
        u = r.request.url
        if u.startswith((jupyterlab, jupyterlab.replace("http", "ws", 1), "data:", "blob:")):
            r.continue_()
        else:
            external.append(u)
            r.abort()

    page.route("**/*", route)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{jupyterlab}lab/tree/{NOTEBOOK.name}")
    nb = json.loads(NOTEBOOK.read_text())
    n_code = sum(c["cell_type"] == "code" for c in nb["cells"])
    wait(page, "notebook with its code cells",
         "(n) => document.querySelectorAll('.jp-Notebook .jp-CodeCell').length === n", n_code)
    # its kernel connected and idle (the indicator reads idle with "No Kernel" first)
    wait(page, "idle kernel", KERNEL_IDLE)  # a Python 3 kernel named, not "No Kernel"
    cells = page.locator(".jp-Notebook .jp-CodeCell")
    for k in range(cells.count()):  # as a user runs them: select, Shift+Enter, wait for its [n]
        cells.nth(k).locator(".jp-InputPrompt").click()
        page.keyboard.press("Shift+Enter")
        wait(page, f"execution count on code cell {k}", RAN, k)
    wait(page, "inline explorer with its plots", DATA, "theta-double-shearing")
    before = np.array(page.evaluate(DATA, "theta-double-shearing"), dtype=float)
    r = rpam.solve("double-shearing", phi=35.0)  # drawn thinned for display (views/thinning.py)
    assert np.array_equal(before, drawn(r.theta_D, r.theta_T)[1])
    sliders = page.evaluate(SLIDERS)

    handle = page.locator(".jp-OutputArea .rpam-phi .noUi-handle")
    assert handle.count() == 1
    handle.focus()
    handle.press("ArrowLeft")  # one step of the slider: phi 35 -> 34.5, through the kernel's comm
    wait(page, "new plot data after the slider moved", CHANGED, ["theta-double-shearing", float(before[5])], 30000)
    after = np.array(page.evaluate(DATA, "theta-double-shearing"), dtype=float)
    moved = {k: v for k, v in page.evaluate(SLIDERS).items() if v != sliders[k]}
    assert len(moved) == 1, moved  # the phi slider, one step down (as the browser rounds it)
    (phi,) = moved.values()
    assert phi == pytest.approx(34.5, abs=1e-9)
    r = rpam.solve("double-shearing", phi=phi)
    assert np.array_equal(after, drawn(r.theta_D, r.theta_T)[1])
    page.screenshot(path=str(artifacts / "jupyter-explorer.png"), full_page=True)
    # every script and stylesheet came from the local JupyterLab: with PANEL_INLINE=1 the
    # explorer's document names Panel's Jupyter server extension for its stylesheets
    # (rpam_explorer/notebook.py), also for the models built after the first render
    page.get_by_text("Lock map", exact=True).first.click()  # a tab built now, in the kernel
    wait(page, "the lock map tab built", "() => !!document.querySelector('.jp-OutputArea') && "
         "Bokeh.documents.some((d) => !!d.get_model_by_name('fig-lockmap'))")
    page.wait_for_timeout(500)
    assert not external, external[:5]
    assert not errors, errors[:5]
