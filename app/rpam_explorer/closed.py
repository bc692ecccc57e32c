"""One log line, not two tracebacks, when a browser leaves before an update reaches it.

Panel sends a session's changes from an asyncio task; when the browser has closed its
websocket in the meantime, tornado raises ``WebSocketClosedError`` inside that task, nobody
awaits it, and asyncio logs "Task exception was never retrieved" with two tracebacks per
message (holoviz/panel#3341). Nothing is wrong: Bokeh drops the connection and reaps the
session. This hook, installed once on the server's event loop, logs such a task as one
line; every other unhandled exception still goes to the loop's default handler.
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
