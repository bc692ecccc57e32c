"""Axis ranges that stay still while a slider moves.

Bokeh's automatic ranges (DataRange1d) follow the data: each slider step moves them a little,
the tick labels change, an axis can change width, and BokehJS lays the plot out again and
repaints it — the most of a change's tail on a slow phone (benchmarks/latency.py
--cpu-throttle 4: p95 162 -> 111 ms with the ranges held, on one page alternating). A class
also reads still axes more easily: a curve that moves against fixed ticks shows what the
slider did.

So the θ_T–θ_D and i plots get ranges the server sets: the extent of what they draw (rpam's
arrays, as drawn), padded and rounded out to a tick step, and kept while the data still
fills most of them (:func:`sticky_range`). A user's pan or zoom is kept until they press
reset (:class:`ZoomWatch`). The module picks bounds; it computes nothing of the physics.
"""

from __future__ import annotations

import math

import numpy as np

#: Share of the data's span added on each side (Bokeh's DataRange1d default is 0.1 in all).
PAD = 0.05
#: A range is kept while the padded data spans at least this share of it.
FILL = 0.6
#: A range's ends are rounded out to a step of about its span over this (1, 2, 2.5 or 5
#: times a power of ten): round ends, with at most a twentieth of the plot left empty.
STEPS = 20


def extent(arrays):
    """(least, greatest) finite value over ``arrays`` (numbers, lists or arrays, nested one
    level as Bokeh's multi-line columns are), or None when there is none."""
    lo, hi = math.inf, -math.inf
    for a in arrays:
        a = np.asarray(a, dtype=float).ravel() if not isinstance(a, np.ndarray) else a.ravel()
        if a.dtype.kind not in "fiu" or a.size == 0:
            continue
        finite = a[np.isfinite(a)]
        if finite.size:
            lo, hi = min(lo, float(finite.min())), max(hi, float(finite.max()))
    return None if lo > hi else (lo, hi)


def _step(span):
    raw = span / STEPS
    power = 10.0 ** math.floor(math.log10(raw))
    for m in (1.0, 2.0, 2.5, 5.0, 10.0):
        if m * power >= raw * (1 - 1e-12):
            return m * power
    return 10.0 * power


def nice_range(lo, hi):
    """(start, end) holding [lo, hi] with :data:`PAD` of its span on each side, rounded out
    to a tick step; a single value gets a range of ±1 (or ±5 % of its size)."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
        raise ValueError(f"nice_range: bounds must be finite and ordered, got {lo!r}, {hi!r}")
    span = hi - lo
    if span <= 1e-12 * max(1.0, abs(lo), abs(hi)):
        half = max(1.0, 0.05 * abs(lo))
        lo, hi, span = lo - half, hi + half, 2 * half
    else:
        lo, hi = lo - PAD * span, hi + PAD * span
        span = hi - lo
    step = _step(span)
    start, end = math.floor(lo / step) * step, math.ceil(hi / step) * step
    return float(round(start, 12)), float(round(end, 12))


def sticky_range(lo, hi, current=None):
    """The range to show data from ``lo`` to ``hi``: ``current`` (start, end) while it still
    holds the data and the data spans at least :data:`FILL` of it, else :func:`nice_range`
    (whose padding is then the room the data can move in before the range changes)."""
    if current is not None:
        start, end = current
        if start is not None and end is not None and end > start:
            if start <= lo and hi <= end and (hi - lo) >= FILL * (end - start):
                return float(start), float(end)
    return nice_range(lo, hi)


class ZoomWatch:
    """Whether the user has panned or zoomed a figure since its last reset, from Bokeh's own
    events (``RangesUpdate`` after a tool moved the ranges; ``Reset`` after the reset tool,
    which BokehJS sends after its RangesUpdate), so that new ranges from the server do not
    undo a user's zoom."""

    def __init__(self, fig):
        from bokeh.events import RangesUpdate, Reset

        self.zoomed = False
        fig.on_event(RangesUpdate, self._moved)
        fig.on_event(Reset, self._reset)

    def _moved(self, event):
        self.zoomed = True

    def _reset(self, event):
        self.zoomed = False


def set_range(rng, bounds, zoomed):
    """Show ``bounds`` (start, end) on the Range1d ``rng``: its reset bounds always, its
    shown bounds unless the user has zoomed (``zoomed``). Only what changes is set (each
    change is a websocket message)."""
    start, end = bounds
    for attr, v in (("reset_start", start), ("reset_end", end)) + (
            () if zoomed else (("start", start), ("end", end))):
        if getattr(rng, attr) != v:
            setattr(rng, attr, v)
