"""Workarounds for Panel behaviour, per session, in one place: the JS link registry's entries
of a closed session dropped (drop_links), a widget's changes handled at once (no_debounce), a
slider's value put on its step (slider_on_step), a change's messages sent as one when the
websocket is free (one_message). Each function says in a paragraph what it works around; each
is a patch registered in patches/__init__.py (PATCHES, with the versions it was checked on and
its tests) and does nothing where that patch is not in use (patches.active).
"""

from __future__ import annotations

import panel as pn
from panel.io import hold
from panel.io.state import set_curdoc

from . import active


def served():
    """True inside a served session (not in tests that build an Explorer directly)."""
    return pn.state.curdoc is not None and pn.state.curdoc.session_context is not None


def busy_write_lock():
    """The write lock of this session's websocket when a message is being written on it
    (the same private check Panel makes in ``panel.io.document.unlocked``)."""
    doc = pn.state.curdoc
    ctx = getattr(doc, "session_context", None)
    session = getattr(ctx, "session", None)
    for conn in getattr(session, "_subscribed_connections", ()):
        lock = getattr(conn._socket, "write_lock", None)
        if lock is not None and lock._block._value == 0:
            return lock
    return None


def drop_links(root):
    """Forget the JS links Panel registered for the widgets under ``root``.

    ``panel.links.Callback.registry`` is a class-level WeakKeyDictionary keyed by widget; a
    link's value holds its target, which (through its watchers) can hold the source and this
    Explorer again (Panel's EditableFloatSlider, which the sidebar used before its
    BoxSliders, registered such a jscallback on its own text box; the time cursor's link to
    the element view's slider is one now): the value keeps its weak key alive, so without
    this every closed session stayed in memory for the life of the process (found by benchmarks/soak.py; tests/app/test_memory.py; tests/app/test_faults.py checks the entries go).
    """
    if not active("drop_links"):
        return
    from panel.links import Callback

    for obj in root.select():
        Callback.registry.pop(obj, None)


def no_debounce(widget):
    """Handle this widget's browser changes at once instead of after Panel's 50 ms debounce,
    and without Panel's busy bookkeeping.

    Panel delays each browser-side change by ``Syncable._debounce`` (50 ms) to coalesce
    bursts; changes arriving while one is handled are merged anyway, and a solve here takes
    ~10-30 ms, so the delay only adds latency (benchmarks/latency.py). Panel also
    records every change in the process-wide ``pn.state.busy`` counter (for busy indicators,
    which this app has none of; with 50 sessions it is ~1 ms of each change, measured under
    benchmarks/load.py): ``_busy__ignore`` names the properties it skips. Private attributes
    of Panel 1.x, set per instance; harmless if a later Panel drops them.
    """
    if not active("no_debounce"):
        return
    for w in parts(widget):
        w._debounce = 0
        w._busy__ignore = [*type(w)._busy__ignore, "value", "value_throttled"]


def decimals(x):
    """Decimal places of ``x`` as written (0.05 -> 2, 0.5 -> 1, 90.0 -> 0, 1e-05 -> 5)."""
    text = repr(float(x))
    if "e" in text:
        mantissa, exp = text.split("e")
        return max(0, decimals(float(mantissa)) - int(exp))
    digits = text.split(".")[1].rstrip("0")
    return len(digits)


def on_step(value, start, step):
    """``value`` moved onto the slider's grid ``start + n * step``, written with the
    grid's decimals (34.49999999999999 -> 34.5, 1.9500000000000002 -> 1.95); a value off
    the grid by more than round-off (1e-9 of a step) is returned as it is."""
    if value is None or not step:
        return value
    n = round((value - start) / step)
    snapped = round(start + n * step, max(decimals(start), decimals(step)))
    return snapped if abs(snapped - value) <= 1e-9 * abs(step) else value


def slider_on_step(widget):
    """The values a :class:`~.controls.BoxSlider`'s slider sends from the browser, moved onto
    its step grid (:func:`on_step`).

    The page's slider (noUiSlider in BokehJS) works a value out from the handle's position
    in per cent of the range: one keyboard step of φ from 35 (0.5 to 90 by 0.5) sent
    34.49999999999999, and θ_T⁰ 44.49999999999997, which the solve then used and the text
    box, the link and the CSV showed. Panel hands the browser's value to the widget in
    ``_process_property_change`` (private, Panel 1.x); here it is wrapped per instance on the
    slider part, so the text box, where a user types any value, is left alone. If a later
    Panel drops the method, values pass as before."""
    if not active("slider_on_step"):
        return
    s = getattr(widget, "slider", None)
    handle = getattr(s, "_process_property_change", None)
    if handle is None:
        return

    def process(msg):
        msg = handle(msg)
        for key in ("value", "value_throttled"):
            if isinstance(msg.get(key), float):
                msg[key] = on_step(msg[key], s.start, s.step)
        return msg

    s._process_property_change = process


def parts(widget):
    """A widget and the widgets it is made of (a :class:`~.controls.BoxSlider`'s slider and box)."""
    return [widget] + [getattr(widget, a) for a in ("slider", "box") if hasattr(widget, a)]


def one_message(widget):
    """Everything one browser change or click of ``widget`` changes leaves in one message,
    sent the moment the websocket is free.

    Panel handles a browser change in ``_change_event`` (a click in ``_process_bokeh_event``)
    while Bokeh is still writing its "OK" reply to the browser's message: the websocket's
    write lock is held, so each message made then is queued and retried after a 10 ms sleep
    (``panel.io.document._dispatch_msgs``). A BoxSlider's slider change also
    sets its text box (one such message) before the solve publishes the plots (another).
    Here the handling waits for the lock (the reply is written within a few milliseconds of
    the patch arriving) and runs under one ``hold`` of the document: the text box and the
    plots go out together, at once. Each message costs the server its serialisation over
    all of the session's models (~2 ms with 50 sessions open, measured with
    benchmarks/load.py). Private methods of Panel 1.x, wrapped per instance; if a later
    Panel drops them, changes are handled as before. Applied to the widget and its parts
    (:func:`parts`), as :func:`no_debounce` is."""
    if not active("one_message"):
        return
    for w in parts(widget):
        for name in ("_change_event", "_process_bokeh_event"):
            handle = getattr(w, name, None)
            if handle is not None:
                setattr(w, name, held_when_free(handle))


def held_when_free(handle):
    """``handle(doc, *args)`` under one hold of ``doc``, once its websocket is free."""

    def held(doc, *args):
        lock = busy_write_lock()
        if lock is None:
            with hold(doc):
                handle(doc, *args)
            return

        async def when_free():
            async with lock:
                pass
            ctx = doc.session_context
            if ctx is not None and ctx.destroyed:  # the browser left meanwhile
                return
            with set_curdoc(doc):
                try:
                    with hold(doc):
                        handle(doc, *args)
                except Exception as exc:  # as Panel's own _change_coroutine does
                    pn.state._handle_exception(exc)

        doc.add_next_tick_callback(when_free)

    return held
