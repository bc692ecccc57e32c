"""Compiled kernels (numba): the paper's Euler integrator, eq (32).

The kernel sees a flow by its code (``Flow.code``) and two numbers, and a model of
the double-shearing family by its coefficient c in
d theta_T/dt = c [(D11 - D22) sin 2 theta_T - 2 D12 cos 2 theta_T] - W12
(see ``rpam._models._shearing_coefficient``). Radians throughout.

Compilation is cached on disk where the package folder (or NUMBA_CACHE_DIR) is
writable; where it is not (a read-only install) the kernel is compiled in memory.
"""

from __future__ import annotations

import os
import tempfile
import warnings

import numpy as np


def _jit(**kw):
    """numba.njit with an on-disk cache when one can be written, in memory otherwise."""
    import numba

    def deco(fn):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return numba.njit(cache=True, **kw)(fn)
        except Exception:  # no cache locator can write (read-only install, no HOME)
            return numba.njit(cache=False, **kw)(fn)

    return deco


if "NUMBA_CACHE_DIR" not in os.environ:
    _pkg = os.path.dirname(os.path.abspath(__file__))
    if not os.access(_pkg, os.W_OK):
        os.environ["NUMBA_CACHE_DIR"] = os.path.join(tempfile.gettempdir(), "rpam-numba-cache")


@_jit(inline="always")
def _flow_rates(flow, p0, p1, t):
    """D11, D22, D12, W12 [1/s] of flow ``flow`` at time t (codes of rpam._flows)."""
    if flow == 0:  # RPAM field, eq (9): p0 = A, p1 = omega
        a = 2.0 * p1 * t
        s = p0 * np.sin(a)
        c = p0 * np.cos(a)
        return s, -s, c, c
    # simple shear: p0 = gamma_dot
    half = 0.5 * p0
    return 0.0, 0.0, half, half


@_jit()
def euler_kernel(flow, p0, p1, coef, theta0, dt, stride, n_out):
    """Euler's method, eq (32): theta^{j+1} = theta^j + f(theta^j, t^j) dt with t^j = j dt.

    ``coef`` and ``theta0`` [rad] are arrays of one length (one trajectory each);
    the result holds theta at steps 0, stride, 2 stride, ... ((n_out - 1) * stride).
    """
    n_sets = coef.shape[0]
    out = np.empty((n_sets, n_out))
    for k in range(n_sets):
        c = coef[k]
        th = theta0[k]
        out[k, 0] = th
        j = 0
        for m in range(1, n_out):
            for _ in range(stride):
                t = j * dt
                D11, D22, D12, W12 = _flow_rates(flow, p0, p1, t)
                th += (c * ((D11 - D22) * np.sin(2.0 * th) - 2.0 * D12 * np.cos(2.0 * th)) - W12) * dt
                j += 1
            out[k, m] = th
    return out


def warm_up():
    """Compile (or load from the cache) every kernel once; returns nothing."""
    one = np.ones(1)
    euler_kernel(0, 1.0, 1.0, one, one, 1e-3, 1, 2)
    euler_kernel(1, 1.0, 0.0, one, one, 1e-3, 1, 2)
