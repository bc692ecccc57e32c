"""Compiled kernels (numba) of the lock map: du/dtau = 1 + a cos u - b cos tau.

Radians, dimensionless time tau = 2 omega t. Two computations per (a, b):

* the rotation number rho from the monodromy matrix of the linear system behind the
  phase equation (exact up to the quadrature error of one forcing period);
* the mean of u over a window of tau from u(0) = u0: RK4 on the same linear system
  (no cos of u per stage), u = 2 x the lifted angle of the vector, the integral by the
  end-corrected trapezoid; steps doubled until the estimate meets the tolerance.

The linear system. With psi = u/2 and (p, q) = r (cos psi, sin psi),

    dp/dtau = (a - f)/2 q,   dq/dtau = (a + f)/2 p,   f(tau) = 1 - b cos tau,

gives d psi/dtau = f/2 + (a/2) cos 2 psi, i.e. the phase equation (the phase equation
is a Riccati equation in tan(u/2)). Its trace is zero, so the monodromy matrix M (the
fundamental matrix at tau = 2 pi) has det M = 1 and the period map of u is the Moebius
map of M. The rotation number of an SL(2, R) path follows from M and the turn of one
vector along the path: see ``_rho_from_monodromy``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .._solving.kernels import _jit

TWO_PI = 2.0 * math.pi


@_jit(inline="always")
def _quadrant(p, q):
    """Quadrant 0..3 of the vector (p, q), counter-clockwise from the +p axis."""
    if p > 0.0 and q >= 0.0:
        return 0
    if p <= 0.0 and q > 0.0:
        return 1
    if p < 0.0 and q <= 0.0:
        return 2
    return 3


@_jit(inline="always")
def _forcing_step(b, ct, st, ch, sh):
    """f = 1 - b cos tau at the start, middle and end of one step, from (cos, sin) of tau at
    its start by rotation through half a step (ch, sh: cos, sin of it); also (cos, sin) at
    its end. One cos/sin per call of a kernel, not per stage."""
    f0 = 1.0 - b * ct
    ct, st = ct * ch - st * sh, st * ch + ct * sh
    fm = 1.0 - b * ct
    ct, st = ct * ch - st * sh, st * ch + ct * sh
    f1 = 1.0 - b * ct
    return f0, fm, f1, ct, st


@_jit(inline="always")
def _rk4_linear(p, q, a, f0, fm, f1, hstep):
    """One RK4 step of the linear system (p, q)' = K(tau) (p, q),
    K = [[0, (a - f)/2], [(a + f)/2, 0]], with f at the step's start, middle and end."""
    c0, d0 = 0.5 * (a - f0), 0.5 * (a + f0)
    cm, dm = 0.5 * (a - fm), 0.5 * (a + fm)
    c1, d1 = 0.5 * (a - f1), 0.5 * (a + f1)
    k1p, k1q = c0 * q, d0 * p
    k2p, k2q = cm * (q + 0.5 * hstep * k1q), dm * (p + 0.5 * hstep * k1p)
    k3p, k3q = cm * (q + 0.5 * hstep * k2q), dm * (p + 0.5 * hstep * k2p)
    k4p, k4q = c1 * (q + hstep * k3q), d1 * (p + hstep * k3p)
    return (p + hstep / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p),
            q + hstep / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q))


@_jit()
def monodromy(a, b, n):
    """Monodromy matrix of the linear system over one period, by RK4 with n steps.

    Returns (m11, m12, m21, m22, turn): M and the lifted turn [rad] of the vector
    e1 = (1, 0) (psi0 = 0) over the period. The turn is counted by quadrant crossings,
    so a step must turn a vector by less than a quarter turn: n >= 2 (1 + |a| + b).
    """
    hstep = TWO_PI / n
    # columns (p1, q1) = X e1 and (p2, q2) = X e2
    p1, q1, p2, q2 = 1.0, 0.0, 0.0, 1.0
    quad = 0
    quarter_turns = 0
    # cos tau on the half-step grid by rotation (one cos/sin per call, not per stage)
    ch, sh = math.cos(0.5 * hstep), math.sin(0.5 * hstep)
    ct, st = 1.0, 0.0
    for k in range(n):
        f0, fm, f1, ct, st = _forcing_step(b, ct, st, ch, sh)
        p1, q1 = _rk4_linear(p1, q1, a, f0, fm, f1, hstep)  # column 1
        p2, q2 = _rk4_linear(p2, q2, a, f0, fm, f1, hstep)  # column 2
        nq = _quadrant(p1, q1)
        d = (nq - quad) % 4
        if d == 1:
            quarter_turns += 1
        elif d == 3:
            quarter_turns -= 1
        quad = nq
    # lifted angle of X e1: quadrant count (from quadrant 0) fixes the whole turns
    ang = math.atan2(q1, p1)
    if ang < 0.0:
        ang += TWO_PI
    turn = ang + TWO_PI * math.floor(quarter_turns / 4.0)
    # quarter_turns = 4 w + quad, quad the quadrant of ang: floor(q/4) = w
    return p1, p2, q1, q2, turn


@_jit()
def _rho_from_monodromy(m11, m12, m21, m22, turn0):
    """Rotation number rho (u per tau) of the period map with monodromy M.

    ``turn0`` is the lifted turn Delta(0) of e1 over the period. For any vector at angle
    psi the lifted turn is Delta(psi) = Delta(0) + delta(psi) - psi, delta in [0, pi) the
    turn of M v(psi) from M e1 (M keeps orientation). The rotation number r of psi per
    period is theta + 2 pi j, where tr M = 2 cos theta (theta = 0 if tr >= 2, pi if
    tr <= -2, signed as M21 if elliptic: every vector turns the same way), and j is fixed
    by the lift: at a fixed direction (hyperbolic) Delta = r exactly; elliptic, every
    Delta lies with r in one window of width pi, so j = round((mid Delta - theta) / 2 pi).
    rho = r / pi (u = 2 psi, one period of tau is 2 pi).
    """
    tr = m11 + m22
    a0 = math.atan2(m21, m11)
    if abs(tr) >= 2.0:
        theta = 0.0 if tr > 0.0 else math.pi
        # eigenvector of lambda = (tr +- sqrt(tr^2 - 4)) / 2: (M - lambda) v = 0
        disc = math.sqrt(max(tr * tr - 4.0, 0.0))
        lam = 0.5 * (tr + disc) if tr > 0.0 else 0.5 * (tr - disc)
        # rows (m11 - lam, m12), (m21, m22 - lam); take the larger row
        r1 = abs(m11 - lam) + abs(m12)
        r2 = abs(m21) + abs(m22 - lam)
        if r1 >= r2:
            vx, vy = m12, lam - m11
        else:
            vx, vy = lam - m22, m21
        if vx == 0.0 and vy == 0.0:  # M = +-I
            vx, vy = 1.0, 0.0
        psi = math.atan2(vy, vx)
        if psi < 0.0:
            psi += math.pi
        if psi >= math.pi:
            psi -= math.pi
        mx, my = m11 * math.cos(psi) + m12 * math.sin(psi), m21 * math.cos(psi) + m22 * math.sin(psi)
        dl = (math.atan2(my, mx) - a0) % TWO_PI
        if dl > 1.5 * math.pi:  # psi ~ 0 read as a full turn
            dl -= TWO_PI
        mid = turn0 + dl - psi
    else:
        theta = math.acos(0.5 * tr)
        if m21 < 0.0:
            theta = -theta
        lo = 1e300
        hi = -1e300
        K = 16
        prev = 0.0
        for k in range(K):
            psi = math.pi * k / K
            mx = m11 * math.cos(psi) + m12 * math.sin(psi)
            my = m21 * math.cos(psi) + m22 * math.sin(psi)
            dl = (math.atan2(my, mx) - a0) % TWO_PI
            if k == 0:
                dl = 0.0
            elif dl < prev - math.pi:  # keep delta monotone over [0, pi)
                dl += TWO_PI
            prev = dl
            d = turn0 + dl - psi
            lo = min(lo, d)
            hi = max(hi, d)
        mid = 0.5 * (lo + hi)
    j = math.floor((mid - theta) / TWO_PI + 0.5)
    return (theta + TWO_PI * j) / math.pi


@_jit()
def steps_per_period(a, b, base):
    """RK4 steps per forcing period for rates up to (1 + |a| + b)/2: base times the rate."""
    scale = 0.5 * (1.0 + abs(a) + b)
    if scale < 1.0:
        scale = 1.0
    n = int(math.ceil(base * scale))
    return n + (n % 2)  # even, so that n / 2 steps is the coarse estimate


@_jit()
def rotation_number(a, b, base, tol):
    """(rho, err): rho from n steps per period, err = |rho(n) - rho(n/2)|.

    n starts at ``steps_per_period(a, b, base)`` and doubles (at most 4 times) while
    err > tol; err is an upper estimate (RK4: the error of rho(n) is about err / 15).
    For |a| > 1 + b the phase is trapped (u' > 0 at cos u = sgn(a), < 0 at cos u = -sgn(a)),
    so rho = 0 exactly; no integration is done.
    """
    if abs(a) > 1.0 + b:
        return 0.0, 0.0
    n = steps_per_period(a, b, base)
    m11, m12, m21, m22, t0 = monodromy(a, b, n // 2)
    coarse = _rho_from_monodromy(m11, m12, m21, m22, t0)
    for _ in range(5):
        m11, m12, m21, m22, t0 = monodromy(a, b, n)
        rho = _rho_from_monodromy(m11, m12, m21, m22, t0)
        err = abs(rho - coarse)
        if err <= tol:
            break
        coarse = rho
        n *= 2
    return rho, err


@_jit()
def is_locked(a, b, base):
    """True when rho = 0 (the trace of M is >= 2 and the lift does not turn)."""
    if abs(a) > 1.0 + b:
        return True
    n = steps_per_period(a, b, base)
    m11, m12, m21, m22, t0 = monodromy(a, b, n)
    return _rho_from_monodromy(m11, m12, m21, m22, t0) == 0.0


@_jit()
def lock_boundary(b, base, n_scan, tol):
    """a_c(b): the smallest a >= 0 with rho = 0, by a scan of [0, 1 + b] and bisection.

    The scan has n_scan points; a locked interval narrower than (1 + b)/n_scan below the
    first one found would be missed. Bisection stops when the bracket is below tol.
    """
    top = 1.0 + b
    lo = 0.0
    hi = top * (1.0 + 1e-12) + 1e-12
    for k in range(1, n_scan + 1):
        a = top * k / n_scan
        if is_locked(a, b, base):
            hi = a
            lo = top * (k - 1) / n_scan
            break
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if is_locked(mid, b, base):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


@_jit(inline="always")
def _rate(u, a, fb):
    return fb + a * math.cos(u)


@_jit()
def _advance(u, s, a, b, tau, hstep, n):
    """n RK4 steps of (u, s) with u' = 1 + a cos u - b cos tau, s' = u."""
    ch, sh = math.cos(0.5 * hstep), math.sin(0.5 * hstep)
    ct, st = math.cos(tau), math.sin(tau)
    for k in range(n):
        f0, fm, f1, ct, st = _forcing_step(b, ct, st, ch, sh)
        k1 = _rate(u, a, f0)
        u2 = u + 0.5 * hstep * k1
        k2 = _rate(u2, a, fm)
        u3 = u + 0.5 * hstep * k2
        k3 = _rate(u3, a, fm)
        u4 = u + hstep * k3
        k4 = _rate(u4, a, f1)
        s += hstep / 6.0 * (u + 2.0 * u2 + 2.0 * u3 + u4)
        u += hstep / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return u, s


@_jit()
def window_mean_u(a, b, u0, tau1, tau2, base):
    """Mean of u over tau1 <= tau <= tau2 from u(0) = u0, by RK4 on (u, integral of u) at
    ``base`` x rate steps per period on [0, tau1] and on [tau1, tau2]. The independent
    reference of ``window_mean_u_linear`` (which the map uses: faster, with an error
    estimate)."""
    n = steps_per_period(a, b, base)
    h = TWO_PI / n
    n1 = int(math.ceil(tau1 / h)) if tau1 > 0.0 else 0
    n2 = max(int(math.ceil((tau2 - tau1) / h)), 1)
    u, s = u0, 0.0
    if n1 > 0:
        u, s = _advance(u, 0.0, a, b, 0.0, tau1 / n1, n1)
    u, s = _advance(u, 0.0, a, b, tau1, (tau2 - tau1) / n2, n2)
    return s / (tau2 - tau1)


@_jit(parallel=True)
def map_kernel(a, b, u0, tau1, tau2, base_rho, tol_rho, base_mean, tol_mean):
    """rho, rho_err, mean u, its err over the window, for every (b[j], a[k]):
    arrays of shape (len(b), len(a)). Parallel over cells."""
    na = a.shape[0]
    nb = b.shape[0]
    rho = np.empty((nb, na))
    err = np.empty((nb, na))
    mu = np.empty((nb, na))
    mu_err = np.empty((nb, na))
    for idx in numba.prange(na * nb):
        j = idx // na
        k = idx % na
        r, e = rotation_number(a[k], b[j], base_rho, tol_rho)
        rho[j, k] = r
        err[j, k] = e
        m, me = window_mean_u_linear(a[k], b[j], u0, tau1, tau2, base_mean, tol_mean)
        mu[j, k] = m
        mu_err[j, k] = me
    return rho, err, mu, mu_err


@_jit(parallel=True)
def boundary_kernel(b, base, n_scan, tol):
    """a_c for every b."""
    out = np.empty(b.shape[0])
    for j in numba.prange(b.shape[0]):
        out[j] = lock_boundary(b[j], base, n_scan, tol)
    return out


@_jit(parallel=True)
def points_kernel(a, b, u0, tau1, tau2, base_mean, tol_mean):
    """Mean u over the window and its err at the points (a[k], b[k]) (1-D arrays)."""
    n = a.shape[0]
    mu = np.empty(n)
    err = np.empty(n)
    for k in numba.prange(n):
        m, e = window_mean_u_linear(a[k], b[k], u0, tau1, tau2, base_mean, tol_mean)
        mu[k] = m
        err[k] = e
    return mu, err


@_jit()
def birkhoff_rotation_number(a, b, u0, periods, n):
    """(rho, err) by direct integration of the phase equation from u(0) = u0 over
    ``periods`` forcing periods (RK4, n steps per period) and a weighted Birkhoff
    average of the advance per period, weights exp(-1/(s(1-s))), s = (p + 1/2)/P
    (Das, Sander, Saiki & Yorke 2017). err = |average over P - average over P/2|.
    An independent check of the monodromy method; it depends on nothing but the ODE."""
    h = TWO_PI / n
    u = u0
    adv = np.empty(periods)
    for p in range(periods):
        un, _ = _advance(u, 0.0, a, b, TWO_PI * p, h, n)
        adv[p] = un - u
        u = un
    out = np.empty(2)
    for m in range(2):
        P = periods if m == 0 else periods // 2
        sw = 0.0
        sd = 0.0
        for p in range(P):
            s = (p + 0.5) / P
            w = math.exp(-1.0 / (s * (1.0 - s)))
            sw += w
            sd += w * adv[periods - P + p]
        out[m] = sd / sw / TWO_PI
    return out[0], abs(out[0] - out[1])


@_jit()
def _advance_linear(p, q, psi, a, b, tau, hstep, n):
    """n RK4 steps of the linear system from the unit vector (p, q) at lifted angle psi.

    Returns the new (p, q, psi) and the trapezoidal sum of psi over the steps.
    """
    ch, sh = math.cos(0.5 * hstep), math.sin(0.5 * hstep)
    ct, st = math.cos(tau), math.sin(tau)
    acc = 0.5 * psi
    for k in range(n):
        f0, fm, f1, ct, st = _forcing_step(b, ct, st, ch, sh)
        pn, qn = _rk4_linear(p, q, a, f0, fm, f1, hstep)
        psi += math.atan2(p * qn - q * pn, p * pn + q * qn)
        r = 1.0 / math.sqrt(pn * pn + qn * qn)
        p, q = pn * r, qn * r
        acc += psi
    acc -= 0.5 * psi
    return p, q, psi, acc * hstep


@_jit(inline="always")
def _dpsi(psi, a, b, tau):
    """d psi / d tau = f/2 + (a/2) cos 2 psi."""
    return 0.5 * (1.0 - b * math.cos(tau)) + 0.5 * a * math.cos(2.0 * psi)


@_jit()
def _window_mean_u_n(a, b, u0, tau1, tau2, n):
    h = TWO_PI / n
    n1 = int(math.ceil(tau1 / h)) if tau1 > 0.0 else 0
    n2 = max(int(math.ceil((tau2 - tau1) / h)), 1)
    psi = 0.5 * u0
    p, q = math.cos(psi), math.sin(psi)
    if n1 > 0:
        p, q, psi, _ = _advance_linear(p, q, psi, a, b, 0.0, tau1 / n1, n1)
    psi1 = psi
    h2 = (tau2 - tau1) / n2
    p, q, psi, s = _advance_linear(p, q, psi, a, b, tau1, h2, n2)
    # Euler-Maclaurin end correction: trapezoid + h^2/12 (psi'(tau1) - psi'(tau2)), O(h^4)
    s += h2 * h2 / 12.0 * (_dpsi(psi1, a, b, tau1) - _dpsi(psi, a, b, tau2))
    return 2.0 * s / (tau2 - tau1)


@_jit()
def window_mean_u_linear(a, b, u0, tau1, tau2, base, tol):
    """(mean u over [tau1, tau2], err) through the linear system (no cos of u per stage):
    u = 2 psi, psi the lifted angle of (p, q), the integral by the end-corrected trapezoid
    on the RK4 steps. err = |value(n) - value(n/2)|; n doubles (at most 4 times) while
    err > tol."""
    n = steps_per_period(a, b, base)
    coarse = _window_mean_u_n(a, b, u0, tau1, tau2, n // 2)
    for _ in range(5):
        fine = _window_mean_u_n(a, b, u0, tau1, tau2, n)
        err = abs(fine - coarse)
        if err <= tol:
            break
        coarse = fine
        n *= 2
    return fine, err
