"""Curves thinned for display: which of a curve's samples the plots draw.

A curve of rpam has about 2000 samples; a plot is 350-700 CSS px wide, so most samples fall
on a pixel column another one has drawn. Drawing, hit-testing and sending them is the most
of a slider change's cost in a phone's browser (benchmarks/latency.py --cpu-throttle 4). The
plots draw a subset chosen here, which keeps the curve's shape: the samples are cut into
:data:`COLUMNS` runs of consecutive samples, and of each run those holding its least and
greatest y and its least and greatest x are kept, in their order (for an x that only grows,
as t and θ_D in the RPAM field, the run's first and last: the M4 thinning of a line chart,
Jugel et al. 2014), with the curve's first and last samples and both sides of every gap
(a NaN where rpam has no value), so no peak, no end and no gap is lost.

Only what is drawn is thinned: the CSV download, the readouts, the fit and the time cursor
read rpam's results, with every sample. The module selects samples; it computes nothing.
"""

from __future__ import annotations

import numpy as np

#: Runs a curve is cut into: with up to four samples kept of each, about 1000 of the
#: 2001 of a default solve, and about a sample per pixel column of a laptop's plot.
COLUMNS = 250


def thin_index(x, y, columns=COLUMNS):
    """Indices (ascending, ints) of the samples of the curve ``(x, y)`` that are drawn.

    Every index when the curve has at most ``4 * columns + 2`` samples."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = y.size
    if x.size != n:
        raise ValueError(f"x and y of a curve differ in length: {x.size} and {n}")
    if n <= 4 * columns + 2:
        return np.arange(n)
    edges = np.linspace(0, n, columns + 1).astype(np.intp)
    starts = edges[:-1]
    finite = np.isfinite(y) & np.isfinite(x)
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    # both sides of every gap (a change between finite and not)
    change = np.flatnonzero(finite[1:] != finite[:-1])
    keep[change] = keep[change + 1] = True
    run = np.repeat(np.arange(columns), np.diff(edges))  # the run of each sample
    for a in (y, x):
        lo = np.where(finite, a, np.inf)
        hi = np.where(finite, a, -np.inf)
        # the first index of each run's minimum / maximum (reduceat over runs)
        for vals, pick in ((lo, np.minimum), (hi, np.maximum)):
            best = pick.reduceat(vals, starts)
            # index of the first sample of each run equal to its best value
            hit = vals == best[run]
            first = np.full(columns, -1, dtype=np.intp)
            idx = np.flatnonzero(hit)
            # the first hit of each run: hits are ascending, so keep each run's first
            r = run[idx]
            take = np.concatenate([[True], r[1:] != r[:-1]]) if idx.size else np.zeros(0, bool)
            first[r[take]] = idx[take]
            ok = (first >= 0) & np.isfinite(best)
            keep[first[ok]] = True
    return np.flatnonzero(keep)


def thin(x, y, columns=COLUMNS):
    """``(x, y)`` with only the samples :func:`thin_index` keeps (numpy arrays)."""
    x = np.asarray(x)
    y = np.asarray(y)
    k = thin_index(x, y, columns)
    if k.size == y.size:
        return x, y
    return _frozen(x[k]), _frozen(y[k])


def thin_band(x, lower, upper, columns=COLUMNS):
    """A band's two edges over the same x, thinned together (the samples either edge
    keeps), so that the polygon's two sides stay over the same x."""
    x = np.asarray(x)
    lower, upper = np.asarray(lower), np.asarray(upper)
    k = np.union1d(thin_index(x, lower, columns), thin_index(x, upper, columns))
    if k.size == x.size:
        return x, lower, upper
    return _frozen(x[k]), _frozen(lower[k]), _frozen(upper[k])


def _frozen(a):
    """``a`` read-only, as rpam's own arrays are (a session's figures share them)."""
    a.flags.writeable = False
    return a
