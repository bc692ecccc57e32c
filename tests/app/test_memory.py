"""Memory held per session is released when the session closes (issue 3 item 9, issue 6
item 5): the served app.py in a real Bokeh server (in this process, so its objects can be
counted), sessions opened and closed by Bokeh's own client, reaped, then garbage-collected.
benchmarks/soak.py measures the same thing as server RSS over hundreds of browser sessions."""

from __future__ import annotations

import asyncio
import gc
import socket
import sys
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytest.importorskip("panel")
if str(ROOT / "app") not in sys.path:
    sys.path.insert(0, str(ROOT / "app"))

from rpam_explorer import serving  # noqa: E402
from rpam_explorer.explorer import Explorer  # noqa: E402
from rpam_explorer.views.plots import Figures  # noqa: E402

CHECK_MS, LIFETIME_MS = 200, 400


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def app_server():
    """app/app.py served by Panel's server in a thread, reaping unused sessions quickly."""
    from panel.io.server import get_server
    from tornado.ioloop import IOLoop

    port = _free_port()
    box, started = {}, threading.Event()

    def run():
        asyncio.set_event_loop(asyncio.new_event_loop())
        loop = IOLoop.current()
        srv = get_server({"app": str(serving.APP)}, port=port, address="127.0.0.1", loop=loop,
                         start=False, websocket_origin=[f"127.0.0.1:{port}"],
                         check_unused_sessions_milliseconds=CHECK_MS,
                         unused_session_lifetime_milliseconds=LIFETIME_MS)
        box["srv"], box["loop"] = srv, loop
        srv.start()
        started.set()
        loop.start()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    assert started.wait(60), "server did not start"
    yield box["srv"], f"http://127.0.0.1:{port}/app"
    box["loop"].add_callback(box["loop"].stop)
    thread.join(10)


def _alive(cls):
    gc.collect()
    return sum(1 for o in gc.get_objects() if isinstance(o, cls))


def _sessions(srv):
    return len(srv.get_sessions("/app"))


def _wait_reaped(srv, timeout=30.0):
    deadline = time.monotonic() + timeout
    while _sessions(srv) and time.monotonic() < deadline:
        time.sleep(0.1)
    return _sessions(srv)


class _Clients:
    """n sessions opened, then closed, by Bokeh's client in a thread of its own (with its own
    event loop: the main thread may be running pytest-playwright's)."""

    def __init__(self, url, n):
        self.opened, self.close_now, self.closed = (threading.Event() for _ in range(3))
        self.error = None

        def run():
            asyncio.set_event_loop(asyncio.new_event_loop())
            from bokeh.client import pull_session

            clients = []
            try:
                clients = [pull_session(url=url) for _ in range(n)]
            except Exception as exc:  # reported by the test
                self.error = exc
            self.opened.set()
            self.close_now.wait(60)
            for c in clients:
                c.close()
            self.closed.set()

        threading.Thread(target=run, daemon=True).start()

    def open(self):
        assert self.opened.wait(60) and self.error is None, self.error

    def close(self):
        self.close_now.set()
        assert self.closed.wait(60)


def test_closed_sessions_release_their_explorer_and_figures(app_server):
    srv, url = app_server
    assert _wait_reaped(srv) == 0
    base_explorers, base_figures = _alive(Explorer), _alive(Figures)
    n = 6
    clients = _Clients(url, n)
    try:
        clients.open()
        assert _sessions(srv) == n
        # each open session holds its own Explorer (so the count below can fail)
        assert _alive(Explorer) - base_explorers == n
        assert _alive(Figures) - base_figures == n
    finally:
        clients.close()
    assert _wait_reaped(srv) == 0, "closed sessions were not reaped"
    time.sleep(0.3)  # the session-destroyed callbacks run on the server's loop
    assert _alive(Explorer) == base_explorers
    assert _alive(Figures) == base_figures


def _blocks():
    """Python's allocated memory blocks once every cycle is collected (``sys.getallocatedblocks``:
    every live object and buffer the interpreter allocated), the leak measure that RSS is not:
    RSS also counts allocator pages kept after their objects were freed."""
    gc.collect()
    gc.collect()
    return sys.getallocatedblocks()


def _round(srv, url, n):
    clients = _Clients(url, n)
    try:
        clients.open()
        held = _blocks()
    finally:
        clients.close()
    assert _wait_reaped(srv) == 0, "closed sessions were not reaped"
    time.sleep(0.3)
    return held


def test_sessions_leave_no_residue_in_python_memory(app_server):
    """After a first round has filled the libraries' caches, further rounds of sessions opened
    and closed leave the interpreter's allocated blocks where they were: a residue of even
    1 % of what a session holds, per session, would fail."""
    if sys.getallocatedblocks() == 0:
        pytest.skip("blocks are counted by Python's own allocator only (PYTHONMALLOC=malloc here)")
    srv, url = app_server
    n = 4
    assert _wait_reaped(srv) == 0
    _round(srv, url, n)  # warm-up: first-use caches of Panel, Bokeh, param, rpam
    before = _blocks()
    held = _round(srv, url, n) - before  # what n open sessions hold
    _round(srv, url, n)
    residue = _blocks() - before
    per_session = held / n
    assert per_session > 10_000, f"a session holds only {per_session:.0f} blocks: not measured"
    assert residue / (2 * n) < 0.01 * per_session, (
        f"{residue} blocks left by {2 * n} closed sessions (a session holds {per_session:.0f})")
