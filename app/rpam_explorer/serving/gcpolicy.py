"""Garbage collection of a server holding many sessions: full collections when sessions
close, not in the middle of other sessions' updates. Enabled once per process by the one
serve entry point (serving.main); the Explorer reports its session's start and end.

Every session holds tens of thousands of objects tracked by Python's cyclic collector
(Bokeh and Panel models, param watchers). Each automatic collection of the oldest
generation walks all of them: measured with gc.callbacks while benchmarks/load.py opened
50 sessions, its pause grew with the sessions open, to 1.1 s with 50, and every session's
update waiting behind it took that long.

The policy: once a session has started, ``gc.freeze()`` moves every object then alive
to the permanent generation, which automatic collections skip, so they only walk what
was made since (tens of ms). What a closed session leaves behind is still collected:
when a session closes, a full collection is scheduled ``COLLECT_DELAY_S`` later (after
Panel and Bokeh have let go of the session), which first unfreezes everything, collects,
and freezes the survivors again, then returns the C allocator's free pages to the system
(glibc's ``malloc_trim``; with ``PYTHONMALLOC=malloc``, which ``python -m app.serve`` sets on
glibc Linux, that is nearly all a closed session used: serving.exec_with_allocator).
Reference counting frees everything that is not in a cycle at once, as always. Nothing
here changes what the app computes or shows.
"""

from __future__ import annotations

import ctypes
import gc
import logging
import time

log = logging.getLogger("bokeh.server.rpam_gcpolicy")

#: Seconds between a session closing and the full collection (Panel destroys a closed
#: session's document and schedules its own collection 5 s after the close).
COLLECT_DELAY_S = 10.0

_state = {"enabled": False, "pending": None, "said": False}


def enable():
    """Turn the policy on for this process (idempotent)."""
    _state["enabled"] = True


def session_started():
    """A session has been built and shown: freeze what is alive now."""
    if _state["enabled"]:
        gc.freeze()
        if not _state["said"]:  # once, in the server's log (set up after enable() runs)
            _state["said"] = True
            log.info("gc policy: objects frozen once a session has started; full collections "
                     "%g s after a session closes", COLLECT_DELAY_S)


def session_closed(call_later=None):
    """A session has closed: schedule one full collection (one for all sessions that close
    before it runs). ``call_later(delay, fn)``: the server's loop (the default) or a test's."""
    if not _state["enabled"] or _state["pending"] is not None:
        return
    if call_later is None:
        from tornado.ioloop import IOLoop

        call_later = IOLoop.current().call_later
    _state["pending"] = call_later(COLLECT_DELAY_S, full_collection)


def _malloc_trim():
    """glibc's ``malloc_trim(0)``, or None where the C library has none (musl, macOS)."""
    try:
        fn = ctypes.CDLL(None).malloc_trim
    except (AttributeError, OSError):
        return None
    fn.argtypes, fn.restype = [ctypes.c_size_t], ctypes.c_int
    return lambda: fn(0)


def full_collection(trim=None):
    """Unfreeze, collect every generation, freeze the survivors, then hand the C allocator's
    free pages back to the system (``trim``: glibc's malloc_trim by default; nothing where
    there is none). Returns what was collected."""
    _state["pending"] = None
    gc.unfreeze()
    n = gc.collect()
    if _state["enabled"]:
        gc.freeze()
    trim = _malloc_trim() if trim is None else trim
    t0 = time.perf_counter()
    if trim is not None:
        trim()
    log.info("gc policy: full collection after a session closed: %d objects collected; "
             "free memory %s in %.1f ms", n, "returned" if trim else "kept (no malloc_trim)",
             (time.perf_counter() - t0) * 1e3)
    return n
