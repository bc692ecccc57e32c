"""Sessions of a process built one at a time, each after the work already waiting.

When a class opens the link together, every websocket that connects builds its session:
the app script and its document, about 0.3 s of the process's time (docs/deployment.md),
in one synchronous step on the process's event loop. That loop runs whatever is ready
first come, first served. So the slider change of a student who is already in waits
behind every build queued before its message was read, and each later step of handling
it waits behind the builds queued meanwhile: its p95 was 12.3 s while 40 opened at once,
against 12 ms alone (benchmarks/opening.py, one process).

Bokeh's ``Application.on_session_created`` may return a future that delays the creation of
the session (its documented contract). Here that future first waits for its turn: one
build at a time in the process, in the order the websockets came. Before each build, the
loop runs every callback already waiting, and those that become ready meanwhile (another
session's change, a page's GET, a document being pulled), until nothing else is ready, at
most :data:`MAX_YIELDS` times. A change then waits for at most the one build under way,
not the whole queue. Nothing is built twice or dropped, and the order of the builds is the
order of the connections, so the last student waits no longer than before.

"Nothing else is ready" reads the asyncio loop's queue of ready callbacks (``_ready``, a
private attribute of CPython's event loop); where a loop has none, a turn yields
:data:`FALLBACK_YIELDS` times instead.
"""

from __future__ import annotations

import asyncio
import weakref

#: At most this many yields before a build (a busy loop can't hold a build off for ever).
MAX_YIELDS = 200
#: Yields before a build where the loop's ready queue can't be read.
FALLBACK_YIELDS = 3
_MARK = "_rpam_turns_applied"
_locks = weakref.WeakKeyDictionary()  # event loop -> its lock (an asyncio.Lock is one loop's)


def _lock(loop):
    lock = _locks.get(loop)
    if lock is None:
        lock = _locks[loop] = asyncio.Lock()
    return lock


def _others_ready(loop):
    """The number of callbacks ready to run on ``loop`` (None where it can't be read)."""
    ready = getattr(loop, "_ready", None)
    return None if ready is None else len(ready)


async def turn():
    """Return when it is this build's turn: the builds before it are done and nothing else
    the loop has is ready. Return at once and build right after (synchronously), so that no
    other build starts in between."""
    loop = asyncio.get_running_loop()
    async with _lock(loop):
        for _ in range(MAX_YIELDS):
            await asyncio.sleep(0)
            waiting = _others_ready(loop)
            if waiting is None:
                for _ in range(FALLBACK_YIELDS - 1):
                    await asyncio.sleep(0)
                break
            if waiting == 0:
                break


def build_in_turns():
    """Make every Panel application of this process wait :func:`turn` before it creates a
    session. Idempotent; returns True once the hook is in place."""
    from panel.io.application import Application

    if getattr(Application, _MARK, False):
        return True
    original = Application.on_session_created

    async def on_session_created(self, session_context):
        await turn()
        # Panel's hooks, then Bokeh's handlers, then (in Bokeh's create_session_if_needed)
        # the app script: no suspension from here on, so this build runs before the next turn
        return await original(self, session_context)

    on_session_created.__wrapped__ = original
    on_session_created.__doc__ = original.__doc__
    Application.on_session_created = on_session_created
    setattr(Application, _MARK, True)
    return True


def is_applied():
    from panel.io.application import Application

    return bool(getattr(Application, _MARK, False))
