"""Integrators of the rate models: the paper's Euler (32) and a high-order adaptive scheme.

Radians inside.  Both integrate every trajectory of a batch at once:
``coef`` and ``theta0`` are arrays of one length, one trajectory each.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ._models import _shearing_rate_rad
from ._validate import MAX_EULER_STEPS, ParameterError

__all__ = ["METHODS", "ADAPTIVE_RTOL", "ADAPTIVE_ATOL", "euler_grid", "integrate", "integrate_scipy"]

#: Tolerances of the adaptive method (compiled Dormand-Prince 5(4)), relative and
#: absolute [rad], on the local error of every step.
ADAPTIVE_RTOL = 1e-12
ADAPTIVE_ATOL = 1e-12
#: Steps one adaptive trajectory may take (the work bound of solve_batch stays far below).
MAX_ADAPTIVE_STEPS = 50_000_000

METHODS = ("adaptive", "euler")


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
    if method == "euler":
        from ._kernels import euler_kernel

        n_steps, stride, n_points = euler_grid(t_end, dt, n_points)
        p0, p1 = flow.params()
        theta = euler_kernel(flow.code, p0, p1, coef, theta0, float(dt), stride, n_points)
        t = np.arange(n_points) * (stride * dt)
        stats = Stats("euler", float(dt), None, None, n_steps, n_steps * coef.size, 0, "Euler steps done")
        return t, theta, stats

    from ._kernels import dopri5_kernel

    t = np.linspace(0.0, t_end, n_points)
    p0, p1 = flow.params()
    theta, n_acc, n_rej, nfev, status = dopri5_kernel(
        flow.code, p0, p1, coef, theta0, t, ADAPTIVE_RTOL, ADAPTIVE_ATOL, MAX_ADAPTIVE_STEPS
    )
    if status != 0:  # pragma: no cover - the work bound of solve_batch keeps us below it
        raise RuntimeError("adaptive integration needed more than the allowed steps")
    stats = Stats(
        "adaptive", None, ADAPTIVE_RTOL, ADAPTIVE_ATOL, int(n_acc), int(nfev), 0,
        f"Dormand-Prince 5(4): {n_acc} steps accepted, {n_rej} rejected",
    )
    return t, theta, stats


def integrate_scipy(flow, coef, theta0, *, t_end, n_points):
    """The same problem by scipy's DOP853 (rtol = atol = 1e-12): an independent check."""
    t = np.linspace(0.0, t_end, n_points)

    def rhs(time, y):
        D11, D22, D12, W12 = flow.rates(time)
        return _shearing_rate_rad(y, D11, D22, D12, W12, coef)

    sol = solve_ivp(rhs, (0.0, t_end), np.asarray(theta0, dtype=float), method="DOP853", t_eval=t,
                    rtol=ADAPTIVE_RTOL, atol=ADAPTIVE_ATOL)
    return t, sol.y
