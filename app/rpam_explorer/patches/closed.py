"""One log line, not two tracebacks, when a browser leaves before an update reaches it.

Panel sends a session's changes from an asyncio task; when the browser has closed its
websocket in the meantime, tornado raises ``WebSocketClosedError`` inside that task, nobody
awaits it, and asyncio logs "Task exception was never retrieved" with two tracebacks per
message (holoviz/panel#3341). Nothing is wrong: Bokeh drops the connection and reaps the
session. This hook, installed once on the server's event loop, logs such a task as one
line; every other unhandled exception still goes to the loop's default handler.
:func:`tolerate_detached_sessions` does the same for a websocket that closes after its
session was discarded (Bokeh's ``on_close`` asserts there), and for a message handled after
its websocket closed (Bokeh's message handler asserts there).
"""

from __future__ import annotations

import asyncio
import logging

log = logging.getLogger("bokeh.server.rpam_closed")
_MARK = "_rpam_closed_handler"


def _closed_errors():
    from tornado.iostream import StreamClosedError
    from tornado.websocket import WebSocketClosedError

    return (WebSocketClosedError, StreamClosedError)


def is_closed_connection(context):
    """True when an asyncio error context is a write to a websocket the browser has closed."""
    return isinstance(context.get("exception"), _closed_errors())


def quiet_closed_connections(loop=None):
    """Install the hook on ``loop`` (default: the running loop). Idempotent; returns True once
    installed, False when there is no running loop to install it on."""
    if loop is None:
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:
            return False
    previous = loop.get_exception_handler()
    if getattr(previous, _MARK, False):
        return True

    def handler(lp, context):
        if is_closed_connection(context):
            log.info("a browser left before an update reached it (%s); its session will be reaped",
                     type(context["exception"]).__name__)
        elif previous is not None:
            previous(lp, context)
        else:
            lp.default_exception_handler(context)

    setattr(handler, _MARK, True)
    loop.set_exception_handler(handler)
    return True


_MARK_CLOSE = "_rpam_tolerant_on_close"


def tolerate_detached_sessions():
    """Bokeh's ``WSHandler.on_close`` asserts that its connection still has a session; when a
    browser leaves while its session is being discarded (seen with a tab closed during a
    heavy update, tests/browser/test_reliability.py), the session is already detached and
    the assertion logs an "Uncaught exception GET /ws" traceback. Then this hook does what
    on_close would have done next (drop the connection) and logs one line. Idempotent."""
    from bokeh.server.views.ws import WSHandler

    original = WSHandler.on_close
    if getattr(original, _MARK_CLOSE, False):
        return True

    def on_close(self):
        conn = self.connection
        if conn is not None and getattr(conn, "_session", None) is None:
            log.info("websocket closed after its session was discarded (code=%s)", self.close_code)
            self.application.client_lost(conn)
            return None
        return original(self)

    on_close.__wrapped__ = original
    setattr(on_close, _MARK_CLOSE, True)
    WSHandler.on_close = on_close
    _tolerate_late_messages()
    return True


def _tolerate_late_messages():
    """A message that the browser sent just before it left can be handled after the
    websocket has closed and its connection has let go of the session (Bokeh's handler
    reads ``connection.session``, which asserts, and logs "error handling message" with a
    traceback: 5 times in 200 sessions of benchmarks/soak.py). Then there is no one to apply
    it for or answer: drop it with one log line. Idempotent."""
    from bokeh.server.protocol_handler import ProtocolHandler

    original = ProtocolHandler.handle
    if getattr(original, _MARK_CLOSE, False):
        return

    async def handle(self, message, connection):
        if connection is not None and getattr(connection, "_session", True) is None:
            log.info("a %s arrived after its websocket closed; dropped", message.msgtype)
            return None
        return await original(self, message, connection)

    handle.__wrapped__ = original
    setattr(handle, _MARK_CLOSE, True)
    ProtocolHandler.handle = handle
