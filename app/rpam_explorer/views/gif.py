"""The element view's "Make GIF" for slides: :func:`rpam.animate` of the session's settings,
run in a process of its own (gif_worker.py) so that the server's event loop — every other
session — is not held while matplotlib draws; with a progress bar, and capped so that one
click cannot stall the server.

A server process makes one GIF at a time: later requests wait their turn (the page says
so). The worker reports its progress through a small file that the session polls every
POLL_MS; the GIF comes back as bytes held by the session until it is downloaded or the
session ends. (A multiprocessing pool is not used: its "spawn" children re-import the
server's main module, which the served process cannot do.)
"""

from __future__ import annotations

import concurrent.futures
import io
import json
import logging
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import panel as pn

from ..compat_versions import label
from ..patches import panes

log = logging.getLogger(__name__)

#: Caps of a GIF made in the explorer (the CLI allows more).
MAX_FRAMES = 120
GIF_SIZE = (960, 480)
GIF_FPS = 20
#: How often the session looks at the worker's progress [ms].
POLL_MS = 250
#: Longest a GIF may take before it is stopped [s].
TIMEOUT_S = 300
WORKER = Path(__file__).with_name("gif_worker.py")

_lock = threading.Lock()
_executor = None


def executor():
    """This process's one GIF queue: a thread that runs one worker process at a time."""
    global _executor
    with _lock:
        if _executor is None:
            _executor = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="rpam-gif")
        return _executor


def shutdown():
    """Forget the queue (tests; a server's queue ends with the server)."""
    global _executor
    with _lock:
        if _executor is not None:
            _executor.shutdown(wait=False, cancel_futures=True)
            _executor = None


def render(settings, frames, size, fps, progress_path):
    """Run gif_worker.py on one job ({model: rpam.solve settings}) and return the GIF's bytes
    (a RuntimeError with the worker's last line if it fails)."""
    with tempfile.TemporaryDirectory(prefix="rpam-gif-") as tmp:
        job = {"settings": settings, "frames": int(frames), "size": list(size),
               "fps": fps, "progress": progress_path, "out": os.path.join(tmp, "element.gif")}
        path = os.path.join(tmp, "job.json")
        with open(path, "w") as fh:
            json.dump(job, fh)
        proc = subprocess.run([sys.executable, str(WORKER), path], capture_output=True, text=True,
                              timeout=TIMEOUT_S)
        if proc.returncode != 0:
            last = (proc.stderr.strip().splitlines() or ["no message"])[-1]
            raise RuntimeError(f"the GIF worker failed: {last}")
        with open(job["out"], "rb") as fh:
            return fh.read()


def read_progress(path):
    """(k, n) from the worker's progress file, or (0, 0) before its first frame."""
    try:
        with open(path) as fh:
            k, n = fh.read().split()
        return int(k), int(n)
    except (OSError, ValueError):
        return 0, 0


def solve_settings(view):
    """{model: the rpam.solve settings of its first curve} of an exploration: the inputs each
    result records (``Result.params``), with its flow and method; nothing is re-derived."""
    out = {}
    for m in view.models:
        r = view.result(m)
        # the table's SHA-256 is a record, not an input (an upload is never rewritten)
        kw = {k: v for k, v in r.params.items() if v is not None and k != "flow_file_sha256"}
        kw["flow"] = r.flow
        if r.method != "explicit":
            kw["method"] = r.method
        out[m] = kw
    return out


class GifMaker:
    """The "Make GIF" button, its progress and the download of one session."""

    def __init__(self):
        self.button = pn.widgets.Button(**label(f"Make GIF for slides ({MAX_FRAMES} frames)"), width=230,
                                        css_classes=["rpam-gif-make"])
        self.progress = pn.indicators.Progress(value=0, max=MAX_FRAMES, width=200, visible=False,
                                               css_classes=["rpam-gif-progress"])
        self.status = panes.HTML("", css_classes=["rpam-gif-status"], margin=(0, 10))
        self.download = pn.widgets.FileDownload(callback=self._file, filename="rpam-element.gif",
                                                label="Download GIF", disabled=True, width=160,
                                                css_classes=["rpam-gif-download"])
        self.data = None
        self.future = None
        self._poll = None
        self._progress_path = None
        self._view = None

    def panel(self):
        return pn.Row(self.button, self.progress, self.download, self.status)

    def _file(self):
        return io.BytesIO(self.data or b"")

    def start(self, view, on_done=None):
        """Render the GIF of ``view`` (an rpam.Exploration) in the worker."""
        if self.future is not None and not self.future.done():
            return False
        models = [m for m in view.models]
        if not models:
            self.status.object = "<p>Show at least one model to make its GIF.</p>"
            return False
        frames = min(MAX_FRAMES, len(view.result(models[0]).t))
        fd, self._progress_path = tempfile.mkstemp(prefix="rpam-gif-", suffix=".txt")
        os.close(fd)
        self.data = None
        self.download.disabled = True
        self.progress.param.update(value=0, max=frames, visible=True)
        self.status.object = "<p>Making the GIF in the background …</p>"
        self._t0 = time.monotonic()
        self.future = executor().submit(render, solve_settings(view), frames, GIF_SIZE,
                                        GIF_FPS, self._progress_path)
        doc = pn.state.curdoc
        if doc is not None and doc.session_context is not None:
            self._poll = pn.state.add_periodic_callback(self.poll, period=POLL_MS)
        return True

    def poll(self):
        """Move the progress bar; when the worker is done, offer the download."""
        fut = self.future
        if fut is None:
            return True
        k, n = read_progress(self._progress_path)
        if k:
            self.progress.value = k
        elif not fut.running() and not fut.done():
            self.status.object = "<p>Waiting for another user's GIF to finish …</p>"
        if not fut.done():
            return False
        self._stop_poll()
        try:
            self.data = fut.result()
        except Exception as exc:  # the page says so; the server keeps running
            log.error("GIF failed: %s: %s", type(exc).__name__, exc)
            self.status.object = f"<p>The GIF could not be made ({type(exc).__name__}: {exc}).</p>"
            self.progress.visible = False
            return True
        finally:
            try:
                os.unlink(self._progress_path)
            except OSError:
                pass
        self.progress.visible = False
        self.download.disabled = False
        mb = len(self.data) / 1e6
        self.status.object = (f"<p>GIF ready: {mb:.1f} MB, {GIF_SIZE[0]}×{GIF_SIZE[1]} px, "
                              f"{time.monotonic() - self._t0:.1f} s to make.</p>")
        return True

    def _stop_poll(self):
        if self._poll is not None:
            self._poll.stop()
            self._poll = None

    def release(self):
        self._stop_poll()
        if self.future is not None:
            self.future.cancel()
        self.future = None
        self.data = None
