"""Faults in the explorer without a server: the RPAM_FAULT_INJECT hook, a session's own
exception handler, the hook that turns a browser leaving mid-update into one log line, and
the release of a closed session's link-registry entries. The served versions are in
tests/browser/test_reliability.py and tests/app/test_memory.py."""

import asyncio
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

APP = Path(__file__).resolve().parents[2] / "app"
sys.path.insert(0, str(APP))
pytest.importorskip("panel")

from rpam_explorer.patches import closed  # noqa: E402
from rpam_explorer import faults  # noqa: E402
from rpam_explorer.explorer import Explorer  # noqa: E402


def test_fault_hook_reads_stages_and_ignores_junk():
    assert faults.read_fault("explore:13.5,publish:14.5") == {13.5: "explore", 14.5: "publish"}
    assert faults.read_fault(None) == {} and faults.read_fault("") == {}
    assert faults.read_fault("boom:1, publish:x, explore") == {}


def test_injected_fault_inside_the_solve_keeps_the_last_good_plot(monkeypatch):
    ex = Explorer()
    shown = np.array(ex.figures.src_theta["double-shearing"].data["ys"][0], dtype=float)
    view = ex.view
    monkeypatch.setattr(faults, "FAULT", {13.5: "explore"})
    ex.state.phi = 13.5
    assert ex.view is view  # the last good result is kept
    msg = ex.controls.messages["other"]
    assert msg.visible and "InjectedFault" in msg.object and "last good plots are kept" in msg.object
    assert np.array_equal(ex.figures.src_theta["double-shearing"].data["ys"][0], shown)
    ex.state.phi = 20.0  # the next change solves again and clears the message
    assert ex.view is not view and ex.view.params["phi"] == 20.0 and not msg.visible


def test_injected_fault_after_the_solve_reaches_the_sessions_handler(monkeypatch):
    ex = Explorer()
    view = ex.view
    monkeypatch.setattr(faults, "FAULT", {14.5: "publish"})
    with pytest.raises(faults.InjectedFault) as e:
        ex.state.phi = 14.5  # unserved, nothing catches it: served, Panel hands it to the handler
    assert ex.view is view
    ex._on_callback_error(e.value)
    msg = ex.controls.messages["other"]
    assert msg.visible and "Something went wrong with this change" in msg.object
    assert "InjectedFault" in msg.object and not ex._busy


def test_release_drops_the_link_registry_entries_of_the_session():
    from panel.links import Callback

    ex = Explorer()
    ex.__panel__()
    ex.build("element")  # the time cursor's JS link to the element view's slider
    mine = [o for o in ex._tabs.select() if o in Callback.registry]
    assert mine  # (so this can fail)
    ex._release()
    assert not [o for o in ex._tabs.select() if o in Callback.registry]
    assert ex.view is None


class _Loop:
    def __init__(self):
        self.handler, self.default_calls = None, []

    def get_exception_handler(self):
        return self.handler

    def set_exception_handler(self, h):
        self.handler = h

    def default_exception_handler(self, context):
        self.default_calls.append(context)


def test_closed_connection_errors_are_one_line_and_others_pass_through(caplog):
    from tornado.websocket import WebSocketClosedError

    loop = _Loop()
    assert closed.quiet_closed_connections(loop)
    first = loop.handler
    assert closed.quiet_closed_connections(loop) and loop.handler is first  # idempotent
    with caplog.at_level("INFO", logger="bokeh.server.rpam_closed"):
        loop.handler(loop, {"message": "Task exception was never retrieved",
                            "exception": WebSocketClosedError()})
    assert loop.default_calls == []
    assert any("browser left" in r.getMessage() for r in caplog.records)
    other = {"message": "Task exception was never retrieved", "exception": ZeroDivisionError()}
    loop.handler(loop, other)
    assert loop.default_calls == [other]


def _in_thread(fn):
    """Run fn in a fresh thread: the main thread may hold a running loop (pytest-playwright)."""
    box = {}
    t = threading.Thread(target=lambda: box.update(value=fn()))
    t.start()
    t.join(30)
    return box["value"]


def test_closed_hook_needs_a_loop_and_installs_on_a_running_one():
    assert _in_thread(closed.quiet_closed_connections) is False  # no running loop there

    async def main():
        ok = closed.quiet_closed_connections()
        return ok, getattr(asyncio.get_running_loop().get_exception_handler(), closed._MARK, False)

    assert _in_thread(lambda: asyncio.run(main())) == (True, True)


def test_on_close_of_a_connection_whose_session_is_gone_drops_it_quietly(caplog):
    from bokeh.server.views.ws import WSHandler

    assert closed.tolerate_detached_sessions() and closed.tolerate_detached_sessions()  # idempotent
    lost = []

    class Conn:
        _session = None

        @property
        def session(self):  # what Bokeh's own on_close reads, and asserts on
            raise AssertionError("session read")

    class App:
        def client_lost(self, conn):
            lost.append(conn)

    handler = WSHandler.__new__(WSHandler)  # no socket needed for on_close's bookkeeping
    handler.connection, handler.application, handler.close_code, handler.close_reason = Conn(), App(), 1001, None
    with caplog.at_level("INFO", logger="bokeh.server.rpam_closed"):
        WSHandler.on_close(handler)
    assert lost == [handler.connection]
    assert any("session was discarded" in r.getMessage() for r in caplog.records)
    # with a session attached, Bokeh's own on_close runs (and reads it)
    handler.connection._session = object()
    with pytest.raises(AssertionError, match="session read"):
        WSHandler.on_close(handler)


def test_a_message_handled_after_its_connection_lost_the_session_is_dropped_quietly(caplog):
    """Seen in benchmarks/soak.py: a PATCH-DOC sent just before the page closed, handled after
    the connection let go of its session; Bokeh's handler asserted and logged a traceback."""
    from bokeh.server.protocol_handler import ProtocolHandler

    closed.tolerate_detached_sessions()
    calls = []

    async def patch(message, connection):
        calls.append(connection)
        return "work"

    handler = ProtocolHandler.__new__(ProtocolHandler)
    handler._handlers = {"PATCH-DOC": patch}

    class Msg:
        msgtype = "PATCH-DOC"

    class Conn:
        _session = None

    with caplog.at_level("INFO", logger="bokeh.server.rpam_closed"):
        assert _in_thread(lambda: asyncio.run(ProtocolHandler.handle(handler, Msg(), Conn()))) is None
    assert calls == [] and any("arrived after its websocket closed" in r.getMessage() for r in caplog.records)
    live = Conn()
    live._session = object()  # a connection with its session: handled as before
    assert _in_thread(lambda: asyncio.run(ProtocolHandler.handle(handler, Msg(), live))) == "work"
    assert calls == [live]
