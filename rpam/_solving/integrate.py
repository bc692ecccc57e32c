"""Integrators of the rate models: the paper's Euler (32) and a high-order adaptive scheme.

Radians inside.  Both integrate every trajectory of a batch at once:
``coef`` and ``theta0`` are arrays of one length, one trajectory each.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .models import _shearing_rate_rad
from .validate import MAX_EULER_STEPS, ParameterError

__all__ = ["METHODS", "ADAPTIVE_RTOL", "ADAPTIVE_ATOL", "MAX_PYTHON_EULER_STEPS", "MAX_PYTHON_NFEV",
           "euler_grid", "integrate", "integrate_scipy", "integrate_strain"]

#: Tolerances of the adaptive method (compiled Dormand-Prince 5(4)), relative and
#: absolute [rad], on the local error of every step.
ADAPTIVE_RTOL = 1e-12
ADAPTIVE_ATOL = 1e-12
#: Steps one adaptive trajectory may take (the work bound of solve_batch stays far below).
MAX_ADAPTIVE_STEPS = 50_000_000

METHODS = ("adaptive", "euler")

#: Euler steps x sets of one call for a flow that is not compiled (a Python object with
#: ``rates(t)``, stepped in plain Python): a hundredth of MAX_EULER_STEPS, about 1 s.
MAX_PYTHON_EULER_STEPS = 1_000_000
#: Rate evaluations of one adaptive call (or one numerical strain) for a Python flow
#: (scipy DOP853, not compiled): a few seconds of work for a simple ``rates``.
MAX_PYTHON_NFEV = 300_000


@dataclass(frozen=True)
class Stats:
    """What the integrator did: the method, its step or tolerances, and its work."""

    method: str
    dt: float | None
    rtol: float | None
    atol: float | None
    n_steps: int | None  # steps per trajectory (Euler), accepted steps of all (adaptive)
    nfev: int
    status: int
    message: str


def euler_grid(t_end, dt, n_points=None):
    """Steps and output stride of an Euler run: (n_steps, stride, n_points).

    The samples are at t_j = j dt exactly, so ``t_end`` must be a whole number of
    steps and the number of intervals ``n_points - 1`` must divide the step count.
    With ``n_points=None`` the densest grid of at most 2001 samples is chosen.
    """
    ratio = t_end / dt
    n_steps = int(round(ratio))
    if n_steps < 1 or abs(n_steps - ratio) > 1e-9 * max(1.0, ratio):
        raise ParameterError(
            "dt", dt, f"a step that divides t_end = {t_end:g} s into a whole number of steps"
        )
    if n_steps > MAX_EULER_STEPS:
        raise ParameterError(
            "dt", dt, f"t_end / dt <= {MAX_EULER_STEPS:.0e} steps (here {n_steps:.3g})"
        )
    if n_points is None:
        intervals = max(d for d in _divisors_upto(n_steps, 2000))
    else:
        intervals = n_points - 1
        if n_steps % intervals:
            best = max(d for d in _divisors_upto(n_steps, max(intervals, 1)))
            raise ParameterError(
                "n_points",
                n_points,
                f"n_points - 1 must divide the {n_steps} Euler steps so that every sample "
                f"is at t = j dt; e.g. n_points = {best + 1}",
            )
    return n_steps, n_steps // intervals, intervals + 1


def _divisors_upto(n, cap):
    small = [d for d in range(1, int(n**0.5) + 1) if n % d == 0]
    every = set(small) | {n // d for d in small}
    return [d for d in every if d <= cap] or [1]


def integrate(flow, coef, theta0, *, t_end, n_points, method, dt=None):
    """theta_T [rad] on the output grid for each (coef, theta0) pair; returns (t, theta, Stats)."""
    coef = np.ascontiguousarray(coef, dtype=float).ravel()
    theta0 = np.ascontiguousarray(theta0, dtype=float).ravel()
    if not getattr(flow, "compiled", True):
        return _integrate_python(flow, coef, theta0, t_end=t_end, n_points=n_points, method=method, dt=dt)
    if method == "euler":
        from .kernels import euler_kernel, euler_pieces_kernel

        n_steps, stride, n_points = euler_grid(t_end, dt, n_points)
        if flow.code == 5:  # a table: its piecewise-linear rates at t^j = j dt
            seg_t, ra, rb = flow.pieces(t_end)
            theta = euler_pieces_kernel(seg_t, ra, rb, coef, theta0, float(dt), stride, n_points)
        else:
            p0, p1 = flow.params()
            theta = euler_kernel(flow.code, p0, p1, coef, theta0, float(dt), stride, n_points)
        t = np.arange(n_points) * (stride * dt)
        stats = Stats("euler", float(dt), None, None, n_steps, n_steps * coef.size, 0, "Euler steps done")
        return t, theta, stats

    from .kernels import dopri5_kernel, dopri5_pieces_kernel

    t = np.linspace(0.0, t_end, n_points)
    pieces = flow.pieces(t_end)
    if pieces is None:
        p0, p1 = flow.params()
        theta, n_acc, n_rej, nfev, status = dopri5_kernel(
            flow.code, p0, p1, coef, theta0, t, ADAPTIVE_RTOL, ADAPTIVE_ATOL, MAX_ADAPTIVE_STEPS
        )
        how = "Dormand-Prince 5(4)"
    else:  # kinks or jumps of the rates: step onto every one (a table's rows, the reversals)
        seg_t, ra, rb = (np.ascontiguousarray(a, dtype=float) for a in pieces)
        theta, n_acc, n_rej, nfev, status = dopri5_pieces_kernel(
            seg_t, ra, rb, coef, theta0, t, ADAPTIVE_RTOL, ADAPTIVE_ATOL, MAX_ADAPTIVE_STEPS
        )
        how = f"Dormand-Prince 5(4) in {ra.shape[0]} pieces, stepping onto each kink"
    if status != 0:  # pragma: no cover - the work bound of solve_batch keeps us below it
        raise RuntimeError("adaptive integration needed more than the allowed steps")
    stats = Stats(
        "adaptive", None, ADAPTIVE_RTOL, ADAPTIVE_ATOL, int(n_acc), int(nfev), 0,
        f"{how}: {n_acc} steps accepted, {n_rej} rejected",
    )
    return t, theta, stats


# --- flows that are not compiled: any object with rates(t) (rpam._solving.flows.PythonFlow) -------------
class _Budget:
    """Counts a Python flow's rate evaluations and refuses the call beyond MAX_PYTHON_NFEV."""

    def __init__(self, what):
        self.n = 0
        self.what = what

    def tick(self):
        self.n += 1
        if self.n > MAX_PYTHON_NFEV:
            raise ParameterError(
                "t_end", self.what, f"at most {MAX_PYTHON_NFEV:.0e} evaluations of a Python flow's "
                "rates (scipy DOP853, not compiled): lower t_end or the number of sets, or use "
                "method='euler'"
            )


def _edges(flow, t_end):
    return np.concatenate(([0.0], flow.breakpoints_until(t_end), [float(t_end)]))


def _integrate_python(flow, coef, theta0, *, t_end, n_points, method, dt):
    """Euler (32) in plain Python, or scipy's DOP853 between breakpoints, one set at a time."""
    import math

    n_sets = coef.size
    if method == "euler":
        n_steps, stride, n_points = euler_grid(t_end, dt, n_points)
        if n_steps * n_sets > MAX_PYTHON_EULER_STEPS:
            raise ParameterError(
                "dt", dt, f"t_end / dt x number of sets <= {MAX_PYTHON_EULER_STEPS:.0e} Euler steps for "
                f"a Python flow (not compiled; here {n_steps} x {n_sets})"
            )
        out = np.empty((n_sets, n_points))
        out[:, 0] = theta0
        th = [float(x) for x in theta0]
        per_chunk = max(1, 8192 // stride)  # samples per call of rates(t)
        for m0 in range(1, n_points, per_chunk):
            m1 = min(n_points, m0 + per_chunk)  # samples m0 .. m1 - 1
            j0 = (m0 - 1) * stride
            # t^j = j dt exactly as the compiled kernel has it
            D11, D22, D12, W12 = flow.rates(np.arange(j0, (m1 - 1) * stride) * dt)
            Da, D12, W12 = (D11 - D22).tolist(), D12.tolist(), W12.tolist()
            for k in range(n_sets):
                c, y = float(coef[k]), th[k]
                q = 0
                for m in range(m0, m1):
                    for _ in range(stride):
                        y += (c * (Da[q] * math.sin(2.0 * y) - 2.0 * D12[q] * math.cos(2.0 * y)) - W12[q]) * dt
                        q += 1
                    out[k, m] = y
                th[k] = y
        if not np.all(np.isfinite(out)):
            raise ParameterError("flow", flow.obj, "rates(t) finite at every Euler step")
        t = np.arange(n_points) * (stride * dt)
        stats = Stats("euler", float(dt), None, None, n_steps, n_steps * n_sets, 0,
                      "Euler steps done in Python (a Python flow, not compiled)")
        return t, out, stats

    t = np.linspace(0.0, t_end, n_points)
    edges = _edges(flow, t_end)
    budget = _Budget(t_end)
    out = np.empty((n_sets, n_points))
    for k in range(n_sets):
        c = float(coef[k])

        def rhs(time, y, c=c):
            budget.tick()
            D11, D22, D12, W12 = flow.rate_at(time)
            return [c * ((D11 - D22) * math.sin(2.0 * y[0]) - 2.0 * D12 * math.cos(2.0 * y[0])) - W12]

        out[k] = _dop853_between(rhs, float(theta0[k]), t, edges, flow)[:, 0]
    stats = Stats("adaptive", None, ADAPTIVE_RTOL, ADAPTIVE_ATOL, None, budget.n, 0,
                  f"scipy DOP853 (a Python flow, not compiled) in {edges.size - 1} pieces between "
                  f"breakpoints: {budget.n} rate evaluations")
    return t, out, stats


def integrate_scipy(flow, coef, theta0, *, t_end, n_points):
    """The same problem by scipy's DOP853 (rtol = atol = 1e-12): an independent check."""
    t = np.linspace(0.0, t_end, n_points)

    def rhs(time, y):
        D11, D22, D12, W12 = flow.rates(time)
        return _shearing_rate_rad(y, D11, D22, D12, W12, coef)

    sol = solve_ivp(rhs, (0.0, t_end), np.asarray(theta0, dtype=float), method="DOP853", t_eval=t,
                    rtol=ADAPTIVE_RTOL, atol=ADAPTIVE_ATOL)
    return t, sol.y


def _dop853_between(rhs, y0, t, edges, flow):
    """y at the times ``t`` (t[0] = edges[0] = 0, t[-1] = edges[-1]) by scipy's DOP853
    (rtol = atol = 1e-12), one solve_ivp per piece between consecutive edges, so that no
    step crosses a breakpoint; returns an array (t.size, len(y0))."""
    y = np.atleast_1d(np.asarray(y0, dtype=float))
    out = np.empty((t.size, y.size))
    out[0] = y
    for a, b in zip(edges[:-1], edges[1:]):
        inside = np.nonzero((t > a) & (t <= b))[0]
        t_eval = t[inside]
        if t_eval.size == 0 or t_eval[-1] != b:
            t_eval = np.append(t_eval, b)
        sol = solve_ivp(rhs, (a, b), y, method="DOP853", t_eval=t_eval, rtol=ADAPTIVE_RTOL,
                        atol=ADAPTIVE_ATOL)
        if not sol.success or sol.y.shape[1] != t_eval.size:
            raise ParameterError("flow", getattr(flow, "obj", flow), "rates the integrator can follow",
                                 f"scipy DOP853 stopped on [{a!r}, {b!r}] s: {sol.message}")
        out[inside] = sol.y[:, : inside.size].T
        y = sol.y[:, -1]
    if not np.all(np.isfinite(out)):
        raise ParameterError("flow", getattr(flow, "obj", flow), "rates(t) finite at every time [s] "
                             "the integrator asks for")
    return out


def integrate_strain(flow, t):
    """E11, E22, E12 [-] at times ``t`` >= 0 [s] by integrating a flow's rates from 0
    (scipy DOP853, rtol = atol = 1e-12, stepping onto its breakpoints): the strain of a
    Python flow that has no ``strain(t)``."""
    t = np.asarray(t, dtype=float)
    flat = t.ravel()
    if flat.size == 0:
        return tuple(np.zeros(t.shape) for _ in range(3))
    if not np.all(np.isfinite(flat)) or flat.min() < 0.0:
        raise ParameterError("t", "not all finite and >= 0", "times >= 0 [s] (the strain integrates from 0)")
    grid = np.unique(np.concatenate(([0.0], flat)))
    budget = _Budget(float(grid[-1]))

    def rhs(time, y):
        budget.tick()
        D11, D22, D12, _ = flow.rate_at(time)
        return [D11, D22, D12]

    if grid[-1] == 0.0:
        E = np.zeros((1, 3))
    else:
        E = _dop853_between(rhs, np.zeros(3), grid, _edges(flow, grid[-1]), flow)
    idx = np.searchsorted(grid, flat)
    return tuple(E[idx, c].reshape(t.shape) for c in range(3))
