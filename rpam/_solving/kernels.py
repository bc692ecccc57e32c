"""Compiled kernels (numba): the paper's Euler integrator, eq (32).

The kernel sees a flow by its code (``Flow.code``) and two numbers, and a model of
the double-shearing family by its coefficient c in
d theta_T/dt = c [(D11 - D22) sin 2 theta_T - 2 D12 cos 2 theta_T] - W12
(see ``rpam._solving.models._shearing_coefficient``). Radians throughout. A flow whose rates kink
or jump (a table of L(t), the triangle wave of cyclic simple shear) is given to the
``*_pieces_kernel`` functions as pieces with linear rates instead (``Flow.pieces``), and
the adaptive one steps exactly onto every piece boundary.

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
    """D11, D22, D12, W12 [1/s] of flow ``flow`` at time t (codes of rpam._solving.flows)."""
    if flow == 0:  # RPAM field, eq (9): p0 = A, p1 = omega
        a = 2.0 * p1 * t
        s = p0 * np.sin(a)
        c = p0 * np.cos(a)
        return s, -s, c, c
    if flow == 2:  # pure shear: p0 = rate, p1 = angle of the major stretching [rad]
        c = p0 * np.cos(2.0 * p1)
        return c, -c, p0 * np.sin(2.0 * p1), 0.0
    if flow == 3:  # cyclic simple shear, triangle: p0 = gamma_dot, p1 = gamma_amplitude
        # reversals passed: k with t_k <= t < t_(k+1), t_k = (2k - 1) p1/p0, as
        # rpam._solving.flows.CyclicSimpleShearFlow._segment (the rate after a reversal at t_k)
        unit = p1 / p0
        k = np.floor((t * (p0 / p1) + 1.0) / 2.0)
        if k < 0.0:
            k = 0.0
        if t >= (2.0 * k + 1.0) * unit:
            k += 1.0
        elif k > 0.0 and t < (2.0 * k - 1.0) * unit:
            k -= 1.0
        half = 0.5 * p0 if k - 2.0 * np.floor(0.5 * k) == 0.0 else -0.5 * p0
        return 0.0, 0.0, half, half
    if flow == 4:  # cyclic simple shear, sine: gamma = p1 sin(p0 t / p1)
        half = 0.5 * p0 * np.cos(t * (p0 / p1))
        return 0.0, 0.0, half, half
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
    grid = np.linspace(0.0, 1.0, 3)
    for flow in (0, 1):
        euler_kernel(flow, 1.0, 1.0, one, one, 1e-3, 1, 2)
        dopri5_kernel(flow, 1.0, 1.0, one, one, grid, 1e-12, 1e-12, 1000)
    seg_t = np.array([0.0, 0.5, 1.0])
    r = np.ones((2, 4))
    euler_pieces_kernel(seg_t, r, r, one, one, 1e-3, 1, 2)
    dopri5_pieces_kernel(seg_t, r, r, one, one, grid, 1e-12, 1e-12, 1000)


@_jit(inline="always")
def _rate(flow, p0, p1, c, t, th):
    D11, D22, D12, W12 = _flow_rates(flow, p0, p1, t)
    return c * ((D11 - D22) * np.sin(2.0 * th) - 2.0 * D12 * np.cos(2.0 * th)) - W12


# --- the Dormand-Prince 5(4) tableau, shared by the kernels (Dormand & Prince 1980) -------------
@_jit(inline="always")
def _dp_y2(y, hh, f1):
    return y + hh * (f1 / 5.0)


@_jit(inline="always")
def _dp_y3(y, hh, f1, f2):
    return y + hh * (3.0 / 40.0 * f1 + 9.0 / 40.0 * f2)


@_jit(inline="always")
def _dp_y4(y, hh, f1, f2, f3):
    return y + hh * (44.0 / 45.0 * f1 - 56.0 / 15.0 * f2 + 32.0 / 9.0 * f3)


@_jit(inline="always")
def _dp_y5(y, hh, f1, f2, f3, f4):
    return y + hh * (19372.0 / 6561.0 * f1 - 25360.0 / 2187.0 * f2
                     + 64448.0 / 6561.0 * f3 - 212.0 / 729.0 * f4)


@_jit(inline="always")
def _dp_y6(y, hh, f1, f2, f3, f4, f5):
    return y + hh * (9017.0 / 3168.0 * f1 - 355.0 / 33.0 * f2 + 46732.0 / 5247.0 * f3
                     + 49.0 / 176.0 * f4 - 5103.0 / 18656.0 * f5)


@_jit(inline="always")
def _dp_solution(y, hh, f1, f3, f4, f5, f6):
    """The fifth-order solution at the end of the step."""
    return y + hh * (35.0 / 384.0 * f1 + 500.0 / 1113.0 * f3 + 125.0 / 192.0 * f4
                     - 2187.0 / 6784.0 * f5 + 11.0 / 84.0 * f6)


@_jit(inline="always")
def _dp_error(hh, f1, f3, f4, f5, f6, f7):
    """The local error estimate (fifth minus fourth order)."""
    return hh * (71.0 / 57600.0 * f1 - 71.0 / 16695.0 * f3 + 71.0 / 1920.0 * f4
                 - 17253.0 / 339200.0 * f5 + 22.0 / 525.0 * f6 - 1.0 / 40.0 * f7)


@_jit(inline="always")
def _dp_first_step(f1, t_out):
    """The first trial step: 1e-3 rad of turn at the starting rate f1, at most 1% of the span."""
    h = 1e-3 / max(abs(f1), 1e-3)
    span = t_out[t_out.shape[0] - 1] - t_out[0]
    if h > 0.01 * span:
        h = 0.01 * span
    return h


@_jit(inline="always")
def _dp_scaled_error(hh, y, y5, f1, f3, f4, f5, f6, f7, rtol, atol):
    """The local error estimate over its tolerance atol + rtol max(|y|, |y5|): accept at <= 1."""
    return abs(_dp_error(hh, f1, f3, f4, f5, f6, f7)) / (atol + rtol * max(abs(y), abs(y5)))


@_jit(inline="always")
def _dp_grow(e):
    """Step factor after an accepted step of scaled error e <= 1."""
    return 5.0 if e == 0.0 else min(5.0, max(0.2, 0.9 * e ** -0.2))


@_jit(inline="always")
def _dp_shrink(e):
    """Step factor after a rejected step of scaled error e > 1."""
    return max(0.2, 0.9 * e ** -0.2)


# The two Dormand-Prince drivers (dopri5_kernel for the analytic flows, dopri5_pieces_kernel
# for piecewise-linear rates) share the tableau, the error norm, the first step and the step
# factors above; their stepping loops stay apart. A single loop would take the right-hand side
# as a first-class function (or one rate function branching on the flow kind inside every
# stage), and the piecewise driver's extra level (no step crosses a piece boundary, each piece
# starts from its own rate, no first-same-as-last across a kink, its own step count check)
# would become branches in the analytic loop that benchmarks/euler.py times; the loops are
# kept as they are, bit for bit (tests/rpam/test_bitwise.py), rather than merged at that cost.
@_jit()
def dopri5_kernel(flow, p0, p1, coef, theta0, t_out, rtol, atol, max_steps):
    """Dormand-Prince 5(4) with error control, stepping exactly onto every output time.

    Each trajectory (one per entry of ``coef``/``theta0``, radians) has its own step-size
    control, so a batch gives bit for bit what one solve per set gives. Local error
    per step is kept below atol + rtol |theta| (Hairer, Norsett & Wanner, II.4; the
    coefficients are those of Dormand & Prince 1980). Returns (theta, n_accepted,
    n_rejected, nfev, status) with status 0 on success and -1 if a trajectory needed more
    than ``max_steps`` steps.
    """
    n_sets = coef.shape[0]
    n_out = t_out.shape[0]
    out = np.empty((n_sets, n_out))
    n_acc = 0
    n_rej = 0
    nfev = 0
    status = 0
    for k in range(n_sets):
        c = coef[k]
        y = theta0[k]
        t = t_out[0]
        out[k, 0] = y
        f1 = _rate(flow, p0, p1, c, t, y)
        nfev += 1
        h = _dp_first_step(f1, t_out)
        j = 1
        steps = 0
        while j < n_out:
            target = t_out[j]
            room = target - t
            # land on the sample when the step would reach it, or when it is too small to
            # move t at all (a span of a few ulps, e.g. t_end = 5e-324, found by the fuzz test)
            landing = h >= room or t + h <= t
            hh = room if landing else h
            f2 = _rate(flow, p0, p1, c, t + hh * (1.0 / 5.0), _dp_y2(y, hh, f1))
            f3 = _rate(flow, p0, p1, c, t + hh * (3.0 / 10.0), _dp_y3(y, hh, f1, f2))
            f4 = _rate(flow, p0, p1, c, t + hh * (4.0 / 5.0), _dp_y4(y, hh, f1, f2, f3))
            f5 = _rate(flow, p0, p1, c, t + hh * (8.0 / 9.0), _dp_y5(y, hh, f1, f2, f3, f4))
            f6 = _rate(flow, p0, p1, c, t + hh, _dp_y6(y, hh, f1, f2, f3, f4, f5))
            y5 = _dp_solution(y, hh, f1, f3, f4, f5, f6)
            t_new = target if landing else t + hh
            f7 = _rate(flow, p0, p1, c, t_new, y5)
            nfev += 6
            e = _dp_scaled_error(hh, y, y5, f1, f3, f4, f5, f6, f7, rtol, atol)
            if e <= 1.0:
                t = t_new
                y = y5
                f1 = f7  # first same as last
                n_acc += 1
                if landing:
                    out[k, j] = y
                    j += 1
                h_next = hh * _dp_grow(e)
                h = max(h, h_next) if landing else h_next
            else:
                n_rej += 1
                h = hh * _dp_shrink(e)
            steps += 1
            if steps > max_steps:
                status = -1
                for m in range(j, n_out):
                    out[k, m] = np.nan
                break
    return out, n_acc, n_rej, nfev, status


# --- piecewise-linear rates: the table flow and the triangle wave ---------------------------
@_jit(inline="always")
def _piece_rate(seg_t, ra, rb, p, c, t, th):
    """The rate model's right-hand side on piece p, whose rates D11, D22, D12, W12 go
    linearly from ra[p] at seg_t[p] to rb[p] at seg_t[p + 1]."""
    ta = seg_t[p]
    w = (t - ta) / (seg_t[p + 1] - ta)
    D11 = ra[p, 0] + (rb[p, 0] - ra[p, 0]) * w
    D22 = ra[p, 1] + (rb[p, 1] - ra[p, 1]) * w
    D12 = ra[p, 2] + (rb[p, 2] - ra[p, 2]) * w
    W12 = ra[p, 3] + (rb[p, 3] - ra[p, 3]) * w
    return c * ((D11 - D22) * np.sin(2.0 * th) - 2.0 * D12 * np.cos(2.0 * th)) - W12


@_jit()
def euler_pieces_kernel(seg_t, ra, rb, coef, theta0, dt, stride, n_out):
    """Euler's method (32) for piecewise-linear rates (see :func:`dopri5_pieces_kernel` for
    seg_t, ra, rb): the rates at t^j = j dt are those of the piece holding t^j (the later
    piece where t^j is a boundary). Otherwise as :func:`euler_kernel`."""
    n_sets = coef.shape[0]
    n_pieces = ra.shape[0]
    out = np.empty((n_sets, n_out))
    for k in range(n_sets):
        c = coef[k]
        th = theta0[k]
        out[k, 0] = th
        j = 0
        p = 0
        for m in range(1, n_out):
            for _ in range(stride):
                t = j * dt
                while p < n_pieces - 1 and t >= seg_t[p + 1]:
                    p += 1
                th += _piece_rate(seg_t, ra, rb, p, c, t, th) * dt
                j += 1
            out[k, m] = th
    return out


@_jit()
def dopri5_pieces_kernel(seg_t, ra, rb, coef, theta0, t_out, rtol, atol, max_steps):
    """Dormand-Prince 5(4) for piecewise-linear rates, stepping exactly onto every piece
    boundary (a kink of a table, a reversal of the triangle wave) and every output time.

    Piece p runs from seg_t[p] to seg_t[p + 1] (seg_t[0] = t_out[0], seg_t[-1] >= t_out[-1])
    with rates D11, D22, D12, W12 linear from ra[p] to rb[p] (shape (pieces, 4)); the rates
    may jump between pieces. No step crosses a boundary, and each piece starts with its own
    rate (no first-same-as-last across a boundary), so a step never sees a kink. The
    tableau, error norm and step control are those of :func:`dopri5_kernel`, whose docstring
    says what is returned; the step size carries over from one piece to the next.
    """
    n_sets = coef.shape[0]
    n_out = t_out.shape[0]
    n_pieces = ra.shape[0]
    out = np.empty((n_sets, n_out))
    n_acc = 0
    n_rej = 0
    nfev = 0
    status = 0
    for k in range(n_sets):
        c = coef[k]
        y = theta0[k]
        t = t_out[0]
        out[k, 0] = y
        f1 = _piece_rate(seg_t, ra, rb, 0, c, t, y)
        nfev += 1
        h = _dp_first_step(f1, t_out)
        j = 1
        steps = 0
        p = 0
        failed = False
        while j < n_out and not failed:
            end = seg_t[p + 1]
            while j < n_out:
                target = t_out[j] if t_out[j] <= end else end
                room = target - t
                landing = h >= room or t + h <= t
                hh = room if landing else h
                f2 = _piece_rate(seg_t, ra, rb, p, c, t + hh * (1.0 / 5.0), _dp_y2(y, hh, f1))
                f3 = _piece_rate(seg_t, ra, rb, p, c, t + hh * (3.0 / 10.0), _dp_y3(y, hh, f1, f2))
                f4 = _piece_rate(seg_t, ra, rb, p, c, t + hh * (4.0 / 5.0), _dp_y4(y, hh, f1, f2, f3))
                f5 = _piece_rate(seg_t, ra, rb, p, c, t + hh * (8.0 / 9.0), _dp_y5(y, hh, f1, f2, f3, f4))
                f6 = _piece_rate(seg_t, ra, rb, p, c, t + hh, _dp_y6(y, hh, f1, f2, f3, f4, f5))
                y5 = _dp_solution(y, hh, f1, f3, f4, f5, f6)
                t_new = target if landing else t + hh
                f7 = _piece_rate(seg_t, ra, rb, p, c, t_new, y5)
                nfev += 6
                e = _dp_scaled_error(hh, y, y5, f1, f3, f4, f5, f6, f7, rtol, atol)
                steps += 1
                if e <= 1.0:
                    t = t_new
                    y = y5
                    f1 = f7
                    n_acc += 1
                    h_next = hh * _dp_grow(e)
                    h = max(h, h_next) if landing else h_next
                    if landing:
                        if target == t_out[j]:
                            out[k, j] = y
                            j += 1
                        # on to the next piece once no output is left at its end (a t_end of a
                        # few subnormals repeats output times: t_out = linspace(0, 5e-324, n))
                        if target == end and (j >= n_out or t_out[j] > end):
                            break
                else:
                    n_rej += 1
                    h = hh * _dp_shrink(e)
                if steps > max_steps:
                    failed = True
                    break
            if not failed and j < n_out:  # on to the next piece, with its own rate at its start
                p += 1
                failed = p >= n_pieces  # never: seg_t[-1] >= t_out[-1]
            if failed:
                status = -1
                for m in range(j, n_out):
                    out[k, m] = np.nan
                break
            if j < n_out:
                f1 = _piece_rate(seg_t, ra, rb, p, c, t, y)
                nfev += 1
    return out, n_acc, n_rej, nfev, status
