"""asyncio in the suite: in the whole suite the main thread holds pytest-playwright's
event loop, so a test's own loop runs in a thread of its own."""

from __future__ import annotations

import asyncio
import threading


def run_in_thread(coro_fn, timeout):
    """``asyncio.run(coro_fn())`` in a thread of its own; its value, or its exception raised
    here."""
    box = {}

    def in_thread():
        try:
            box["value"] = asyncio.run(coro_fn())
        except BaseException as exc:  # reported below, in the test's thread
            box["error"] = exc

    t = threading.Thread(target=in_thread)
    t.start()
    t.join(timeout)
    if "error" in box:
        raise box["error"]
    assert "value" in box, f"not done within {timeout} s"
    return box["value"]
