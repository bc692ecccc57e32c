"""TCP_NODELAY on the server's websocket connections, set once per process.

Bokeh's websocket handler leaves Nagle's algorithm on. Then a reply sent right after
the previous one waits for the browser's delayed ACK (about 40 ms on Linux loopback):
measured on a bare Bokeh page, slider -> update p50 49 ms stock against 6 ms with
TCP_NODELAY (benchmarks/latency.py measures it on the explorer). Tornado's public
``WebSocketHandler.set_nodelay(True)``, called as each connection opens, removes it.

This lives in a normal module, not in the served script: a served script runs in a
throwaway module per session, so a hook defined there would not persist.
"""

from __future__ import annotations

import logging
import socket

# a child of Bokeh's logger, so that the server's log shows it next to Bokeh's own lines
log = logging.getLogger("bokeh.server.rpam_nodelay")
_MARK = "_rpam_nodelay_applied"


def apply_nodelay():
    """Make every Bokeh/Panel websocket connection of this process set TCP_NODELAY.

    Idempotent. Panel's own handler subclasses Bokeh's and calls its ``open``, so
    patching Bokeh's class covers both. Returns True once the hook is in place.
    """
    from bokeh.server.views.ws import WSHandler

    if getattr(WSHandler, _MARK, False):
        return True
    original_open = WSHandler.open

    def open(self, *args, **kwargs):
        self.set_nodelay(True)  # tornado's public API: Nagle off on this socket
        log.info("websocket TCP_NODELAY=%s", socket_nodelay(self))
        return original_open(self, *args, **kwargs)

    open.__wrapped__ = original_open
    open.__doc__ = original_open.__doc__
    WSHandler.open = open
    setattr(WSHandler, _MARK, True)
    return True


def is_applied():
    from bokeh.server.views.ws import WSHandler

    return bool(getattr(WSHandler, _MARK, False))


def socket_nodelay(handler):
    """The TCP_NODELAY option as the kernel reports it on a handler's socket (1 = Nagle off),
    or None if the socket cannot be reached."""
    try:
        sock = handler.ws_connection.stream.socket
        return sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY)
    except (AttributeError, OSError):
        return None
