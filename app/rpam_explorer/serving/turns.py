"""Sessions of a process built one at a time, each in steps between the other work waiting.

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
session's change, a page's GET, a document being pulled), until nothing else is ready and
no websocket message is being handled (a change waits on its socket between its parts), at
most :data:`MAX_YIELDS` times. Nothing is built twice or dropped, and the builds go in the
order of the connections.

That alone leaves a change waiting for the one build under way (its p95 0.36 s). So an
application may also say how its sessions are built in steps (:func:`build_in_steps`; the
explorer does, serving.session_in_steps): the future then runs them itself, a part of at
most a few tens of ms at a time, and waits again for the loop to be idle between two
parts. The script that Bokeh runs next finds the session built and returns it.

"Nothing else is ready" reads the asyncio loop's queue of ready callbacks (``_ready``, a
private attribute of CPython's event loop); where a loop has none, a turn yields
:data:`FALLBACK_YIELDS` times instead.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import logging
import threading
import weakref

# a child of Bokeh's logger, so that the server's log shows it next to Bokeh's own lines
log = logging.getLogger("bokeh.server.rpam_turns")

#: At most this many yields before a build (a busy loop can't hold a build off for ever).
MAX_YIELDS = 200
#: Yields before a build where the loop's ready queue can't be read.
FALLBACK_YIELDS = 3
#: While a message is being handled and nothing is ready, look again after this [s], at
#: most HANDLING_WAITS times (a client that reads its replies slowly keeps its message
#: "being handled": it can't hold a build off for more than about 10 ms a step).
HANDLING_WAIT_S = 0.0005
HANDLING_WAITS = 20
_locks = weakref.WeakKeyDictionary()  # event loop -> its lock (an asyncio.Lock is one loop's)
_steps = weakref.WeakKeyDictionary()  # application -> how its sessions are built in steps
_handling = [0]  # websocket messages of this process being handled now


def _lock(loop):
    lock = _locks.get(loop)
    if lock is None:
        lock = _locks[loop] = asyncio.Lock()
    return lock


def _others_ready(loop):
    """The number of callbacks ready to run on ``loop`` (None where it can't be read)."""
    ready = getattr(loop, "_ready", None)
    return None if ready is None else len(ready)


async def _idle(loop):
    """Return once nothing else ``loop`` has is ready and no websocket message is being
    handled (or after MAX_YIELDS yields, of which at most HANDLING_WAITS for a message)."""
    waits = 0
    for _ in range(MAX_YIELDS):
        await asyncio.sleep(0)
        waiting = _others_ready(loop)
        if waiting is None:
            for _ in range(FALLBACK_YIELDS - 1):
                await asyncio.sleep(0)
            return
        if waiting == 0:
            if not _handling[0] or waits >= HANDLING_WAITS:
                return
            waits += 1
            await asyncio.sleep(HANDLING_WAIT_S)  # its next part waits for the socket


@contextlib.asynccontextmanager
async def _turn():
    """This build's turn, held for the ``async with`` block: entered once the builds before
    it are done, nothing else the loop has is ready and no message is being handled
    (:func:`_idle`); the next build waits until the block ends."""
    loop = asyncio.get_running_loop()
    async with _lock(loop):
        await _idle(loop)
        yield loop


async def turn():
    """Return when it is this build's turn (:func:`_turn`). Build right after
    (synchronously), so that no other build starts in between. (The hook of
    :func:`build_in_turns` holds the turn through the steps of a build.)"""
    async with _turn():
        pass


def build_in_steps(application, steps):
    """Build the later sessions of ``application`` (a Bokeh Application) in steps, before its
    script runs: ``steps(session_context)`` is a generator that does one part of the build
    per ``next``, with the session's document as Panel's current document; the loop runs what
    is waiting between two parts. What it builds is the script's to pick up (serving.py)."""
    _steps[application] = steps


async def _run_steps(loop, application, session_context, steps):
    from panel.io.state import set_curdoc, state

    doc = session_context._document
    # what Panel's initialize_document does before it runs a script: the document claimed
    # for this thread, and the page's prefix (state.rel_path: the stylesheets' URLs)
    state._thread_id_[doc] = threading.get_ident()
    application._set_session_prefix(doc)
    parts = steps(session_context)
    for k in itertools.count():
        try:
            with set_curdoc(doc):
                next(parts)
        except StopIteration:
            log.info("session %s built in %d steps", getattr(session_context, "id", "?"), k)
            return
        except Exception:  # the script then builds the session as it would without steps
            log.exception("building a session in steps failed; its script builds it instead")
            parts.close()
            doc.clear()
            return
        await _idle(loop)


def servable_in_parts(obj, doc, title, layouts, per_part):
    """Put the Panel object ``obj`` in the session's document ``doc`` as ``servable(title)``
    does, a part at a time (a generator that pauses between parts): first ``obj`` with every
    layout of ``layouts`` (Panel layouts inside ``obj``, each before those inside it) empty,
    then each layout's objects back, ``per_part`` at a time. Panel makes the Bokeh models of
    the objects added to a layout and keeps those it has, so the document ends with the
    models that ``servable`` makes, the same JSON (tests/app/test_document.py).

    As in one ``get_root``, Panel's preprocessing (the JS links) runs over the whole tree
    once and the document collects its models once, at the end: meanwhile Bokeh's
    ``doc.models`` is frozen (``_push_freeze``; its public ``freeze()`` would stay frozen
    after an exception), and Panel's ``_batch_update`` is set for each part (its layouts set
    it while they update their children, so that the preprocessing is not repeated). Each
    part, and each JS link made, would otherwise walk every model of the document again.
    Last, each layout and ``obj`` get their objects once more, so that Panel sizes them from
    their children (it does so when a layout's children are set)."""
    from panel.layout.base import Panel as Layout

    from ..patches import active

    if not active("in_parts"):  # Panel's own: the whole layout in one get_root
        obj.server_doc(doc, title=title)
        yield
        return
    held = {layout: list(layout.objects) for layout in layouts}
    for layout in layouts:
        layout.objects = []
    parts = [(layout, objects[:k + per_part]) for layout, objects in held.items()
             for k in range(0, max(len(objects), 1), per_part)]
    parts += [(layout, None) for layout in [*reversed(layouts), obj]]
    doc.models._push_freeze()
    try:
        obj.server_doc(doc, title=title)
        root = next(r for r in doc.roots if r.ref["id"] in obj._models)
        yield
        for layout, objects in parts:
            batch, Layout._batch_update = Layout._batch_update, True
            try:
                layout.objects = list(layout.objects if objects is None else objects)
            finally:
                Layout._batch_update = batch
            yield
        obj._preprocess(root)
        yield
    finally:
        doc.models._pop_freeze()
