"""Homogeneous planar flows: rate tensor D, spin W and accumulated strain E at any time.

Every flow here is isochoric (D11 + D22 = 0) and homogeneous, so the models of
``rpam._solving.models`` only ever see the four numbers D11, D22, D12, W12 at a time t.
Angles are radians inside this module; the public :class:`Flow` methods that
return angles say so in their names (``theta_D`` is in radians here, degrees in
:class:`rpam.Result`). The one exception is :class:`PureShearFlow`'s ``angle``,
given in degrees as at the public boundary.

A new compiled flow is one small class with ``code`` (its number in the compiled kernel),
``rates`` and ``strain``, registered in :data:`FLOWS` and :data:`FLOW_PARAMETERS`, plus
one branch in ``rpam._solving.kernels._flow_rates``. A flow whose rates jump or kink (the
triangle wave, a table) also gives ``pieces``: the integrators then step exactly onto
every kink. Any other object with ``rates(t)`` is a flow too (the protocol of
:class:`Flow`), integrated by a non-compiled path (``rpam._solving.integrate``).
"""

from __future__ import annotations

import hashlib
import math
import os
import stat
from dataclasses import dataclass, field

import numpy as np

from . import validate as V
from .kept import Kept
from .validate import ParameterError

__all__ = ["FLOWS", "Flow", "RPAMFlow", "SimpleShearFlow", "PureShearFlow", "CyclicSimpleShearFlow",
           "TableFlow", "read_table"]


def _sinc(x):
    """sin(x)/x with the limit 1 at x = 0 (numpy's sinc is normalised by pi)."""
    return np.sinc(np.asarray(x, dtype=float) / np.pi)


@dataclass(frozen=True)
class Flow:
    """Base of the homogeneous planar flows (all isochoric), and the flow protocol.

    rpam's own flows (:data:`FLOWS`: ``rpam``, ``simple-shear``, ``pure-shear``,
    ``cyclic-simple-shear``, ``table``) are integrated by compiled kernels. Any other
    object is a flow of ``rpam.solve(model, flow=obj)`` and ``rpam.solve_batch`` if it has

    - ``rates(t)`` -> ``(D11, D22, D12, W12)`` [1/s], each an array of t's shape
      (``t`` [s] is a float or an array); isochoric, ``|D11 + D22|`` <= 1e-9 max|D|;

    and optionally

    - ``breakpoints``: the times [s] where the rates have a kink or a jump (a sequence,
      or a method returning one); the integrators step exactly onto them;
    - ``strain(t)`` -> ``(E11, E22, E12)`` [-], the integral of D from 0 to t
      (else rpam integrates the rates: scipy DOP853, rtol = atol = 1e-12).

    Such an object is not compiled: rpam integrates it with scipy's ``solve_ivp``
    (DOP853, rtol = atol = 1e-12, one trajectory at a time, segment by segment between
    the breakpoints) or, with ``method="euler"``, by eq (32) in plain Python/numpy, at
    most :data:`rpam._solving.integrate.MAX_PYTHON_EULER_STEPS` steps x sets (a hundredth of the
    compiled cap) and :data:`rpam._solving.integrate.MAX_PYTHON_NFEV` rate evaluations. Its
    work bounds (rate scale, forcing rate, the strain-rate circle's largest radius) are
    estimated from the rates at 4097 times of the run and at the breakpoints, and its
    ``Result.flow`` is ``"python:<class name>"`` (no ``rpam solve`` line regenerates it).

    Example::

        class Shear:                      # simple shear at 0.3/s, reversed at t = 5 s
            breakpoints = (5.0,)
            def rates(self, t):
                g = np.where(np.asarray(t) < 5.0, 0.15, -0.15)
                return 0 * g, 0 * g, g, g
        r = rpam.solve("double-shearing", phi=35, flow=Shear(), t_end=10)
    """

    code = -1
    name = "flow"
    equations = ""
    #: True for rpam's own flows (compiled kernels); False for :class:`PythonFlow`.
    compiled = True

    def params(self) -> tuple[float, float]:
        """The two numbers the compiled kernel receives for this flow."""
        raise NotImplementedError

    def rates(self, t):
        """D11, D22, D12, W12 [1/s] at times ``t`` [s] (arrays of t's shape)."""
        raise NotImplementedError

    def strain(self, t):
        """E11, E22, E12 [-] at times ``t`` [s]: E_ij = integral of D_ij from 0 to t, eq (2)."""
        raise NotImplementedError

    # Derived quantities, the same for every flow -------------------------------------
    def deviators(self, t):
        """E_alpha, E_beta, D_alpha, D_beta, eq (6): E11 - E22, 2 E12, D11 - D22, 2 D12."""
        E11, E22, E12 = self.strain(t)
        D11, D22, D12, _ = self.rates(t)
        return E11 - E22, 2.0 * E12, D11 - D22, 2.0 * D12

    def theta_D(self, t):
        """Angle of the major principal strain-rate axis [rad], eq (7b), continuous in t.

        ``np.unwrap`` removes jumps of more than 90 deg in theta_D (180 deg in 2 theta_D)
        and leaves a jump of exactly 90 deg as it is: where D reverses (a reversal of
        cyclic simple shear), theta_D jumps by -90 or +90 deg and back, it does not drift.
        """
        _, _, Da, Db = self.deviators(t)
        return 0.5 * np.unwrap(np.arctan2(Db, Da))

    def theta_E(self, t):
        """Angle of the major principal strain axis [rad], eq (7a), continuous in t."""
        Ea, Eb, _, _ = self.deviators(t)
        return 0.5 * np.unwrap(np.arctan2(Eb, Ea))

    def rate_scale(self) -> float:
        """An upper bound of ``|D|`` and ``|W|`` [1/s], used to bound the work of a solve."""
        raise NotImplementedError

    def forcing_rate(self) -> float:
        """How fast the rates themselves turn [rad/s] (0 for a steady flow)."""
        return 0.0

    def deviator_radius_max(self) -> float:
        """The largest radius of the strain-rate circle over all t [1/s]:
        max sqrt(D_alpha^2 + D_beta^2), eq (6). The rate models' right-hand side
        c (D_alpha sin 2 theta_T - D_beta cos 2 theta_T) - W12 changes with theta_T at
        most 2 ``|c|`` times this, which sets Euler's stability limit."""
        raise NotImplementedError

    # What the integrators and the solver ask of a flow --------------------------------
    def breakpoints_until(self, t_end):
        """The times in (0, t_end) [s] where the rates kink or jump (sorted; none here)."""
        return np.empty(0)

    def pieces(self, t_end):
        """None for a smooth flow (the compiled kernels evaluate it by ``code``); for a
        piecewise-linear one (seg_t, ra, rb): piece p runs from seg_t[p] to seg_t[p + 1]
        (seg_t[0] = 0, seg_t[-1] >= t_end) with rates D11, D22, D12, W12 going linearly
        from ra[p] to rb[p] (shape (pieces, 4)); rb[p] != ra[p + 1] where the rates jump."""
        return None

    def cache_key(self):
        """Bytes that identify the flow's samples (``rpam._solving.solve._flow_samples``), or None
        when they must not be kept."""
        return np.asarray(self.params(), dtype=float).tobytes()

    def solve_kwargs(self) -> dict:
        """The keyword arguments of :func:`rpam.solve` that give this flow."""
        raise NotImplementedError

    def check_t_end(self, t_end):
        """Refuse (ParameterError) a duration the flow is not defined over; None if fine."""
        return None


@dataclass(frozen=True)
class RPAMFlow(Flow):
    """The designed velocity field of RPAM, eq (8).

    V1 = 2 A X2 cos 2wt + A X1 sin 2wt,  V2 = -A X2 sin 2wt.

    Parameters
    ----------
    A : float
        Rate amplitude [1/s].
    omega : float
        Angular rate of the principal axes [rad/s]; positive turns them clockwise.

    Notes
    -----
    D11 = A sin 2wt = -D22, D12 = W12 = A cos 2wt                        (9)
    E11 = (A/2w)(1 - cos 2wt) = -E22, E12 = (A/2w) sin 2wt             (10)
    theta_E = pi/4 - wt/2, theta_D = pi/4 - wt                          (14)
    """

    A: float
    omega: float
    code = 0
    name = "rpam"
    equations = "(8)-(15)"

    def params(self):
        return float(self.A), float(self.omega)

    def rates(self, t):
        t = np.asarray(t, dtype=float)
        s = np.sin(2.0 * self.omega * t)
        c = np.cos(2.0 * self.omega * t)
        return self.A * s, -self.A * s, self.A * c, self.A * c

    def strain(self, t):
        t = np.asarray(t, dtype=float)
        wt = self.omega * t
        # (A/2w)(1 - cos 2wt) = A t sin(wt) sinc(wt); (A/2w) sin 2wt = A t sinc(2wt):
        # the same numbers, with the omega -> 0 limit (steady pure shear) included.
        E11 = self.A * t * np.sin(wt) * _sinc(wt)
        E12 = self.A * t * _sinc(2.0 * wt)
        return E11, -E11, E12

    def theta_D(self, t):
        return np.pi / 4 - self.omega * np.asarray(t, dtype=float)

    def theta_E(self, t):
        return np.pi / 4 - 0.5 * self.omega * np.asarray(t, dtype=float)

    def rate_scale(self):
        return abs(self.A)

    def forcing_rate(self):
        return 2.0 * abs(self.omega)

    def deviator_radius_max(self):
        return 2.0 * abs(self.A)  # D_alpha^2 + D_beta^2 = 4 A^2, eq (13)

    def solve_kwargs(self):
        return {"flow": self.name, "A": self.A, "omega": self.omega}


@dataclass(frozen=True)
class SimpleShearFlow(Flow):
    """Simple shear, V1 = gamma_dot X2, V2 = 0.

    Parameters
    ----------
    gamma_dot : float
        Shear rate [1/s].

    Notes
    -----
    D11 = D22 = 0, D12 = W12 = gamma_dot / 2; E12 = gamma_dot t / 2.
    theta_D = theta_E = 45 deg for gamma_dot > 0 (-45 deg for gamma_dot < 0).
    """

    gamma_dot: float
    code = 1
    name = "simple-shear"
    equations = "V1 = gamma_dot X2, V2 = 0"

    def params(self):
        return float(self.gamma_dot), 0.0

    def rates(self, t):
        t = np.asarray(t, dtype=float)
        half = 0.5 * self.gamma_dot * np.ones_like(t)
        zero = np.zeros_like(t)
        return zero, zero, half, half

    def strain(self, t):
        t = np.asarray(t, dtype=float)
        zero = np.zeros_like(t)
        return zero, zero, 0.5 * self.gamma_dot * t

    def theta_D(self, t):
        t = np.asarray(t, dtype=float)
        return np.full_like(t, np.copysign(np.pi / 4, self.gamma_dot))

    theta_E = theta_D  # E is parallel to D at every t > 0

    def rate_scale(self):
        return abs(self.gamma_dot)

    def deviator_radius_max(self):
        return abs(self.gamma_dot)  # D_alpha = 0, D_beta = gamma_dot

    def solve_kwargs(self):
        return {"flow": self.name, "gamma_dot": self.gamma_dot}


@dataclass(frozen=True)
class PureShearFlow(Flow):
    """Pure shear: a constant isochoric stretching with fixed principal axes, no spin.

    Parameters
    ----------
    rate : float
        The principal stretching rate D_I [1/s], > 0: D has eigenvalues +rate, -rate.
    angle : float
        The angle of the major stretching axis to X [deg] (degrees, as in :func:`rpam.solve`).

    Notes
    -----
    D11 = rate cos 2a = -D22, D12 = rate sin 2a, W12 = 0; E = D t;
    theta_D = theta_E = a, the eigenvector (cos a, sin a) of eigenvalue +rate.
    """

    rate: float
    angle: float
    code = 2
    name = "pure-shear"
    equations = "D11 = -D22 = rate cos 2a, D12 = rate sin 2a, W12 = 0"

    def params(self):
        return float(self.rate), math.radians(self.angle)

    def _components(self):
        a2 = 2.0 * math.radians(self.angle)
        return self.rate * math.cos(a2), self.rate * math.sin(a2)

    def rates(self, t):
        t = np.asarray(t, dtype=float)
        c, s = self._components()
        return np.full_like(t, c), np.full_like(t, -c), np.full_like(t, s), np.zeros_like(t)

    def strain(self, t):
        t = np.asarray(t, dtype=float)
        c, s = self._components()
        return c * t, -c * t, s * t

    def theta_D(self, t):
        return np.full_like(np.asarray(t, dtype=float), math.radians(self.angle))

    theta_E = theta_D  # E = D t is parallel to D (and at t = 0 the limit t -> 0+)

    def rate_scale(self):
        return abs(self.rate)

    def deviator_radius_max(self):
        return 2.0 * abs(self.rate)  # D_alpha = 2 rate cos 2a, D_beta = 2 rate sin 2a

    def solve_kwargs(self):
        return {"flow": self.name, "rate": self.rate, "angle": self.angle}


#: The wave forms of :class:`CyclicSimpleShearFlow`.
SHAPES = ("triangle", "sine")


@dataclass(frozen=True)
class CyclicSimpleShearFlow(Flow):
    """Strain-controlled cyclic simple shear: V1 = gamma_dot(t) X2, V2 = 0, with the shear
    strain gamma(t) cycling between +gamma_amplitude and -gamma_amplitude.

    Parameters
    ----------
    gamma_dot : float
        The peak shear rate [1/s], > 0.
    gamma_amplitude : float
        The strain amplitude gamma_a [-], > 0.
    shape : {"triangle", "sine"}
        ``triangle``: ``|d gamma/dt|`` = gamma_dot throughout; gamma goes 0 -> +gamma_a ->
        -gamma_a -> +gamma_a ..., reversing at t = gamma_a/gamma_dot, 3 gamma_a/gamma_dot, ...
        ``sine``: gamma = gamma_a sin(gamma_dot t / gamma_a), the same peak rate.

    Notes
    -----
    D11 = D22 = 0, D12 = W12 = gamma_dot(t)/2, E12 = gamma(t)/2.
    theta_D = +45 deg while gamma is increasing, -45 deg while it decreases: the axes jump by
    90 deg at each reversal (at a zero of the rate of the sine, where D = 0, the sign of the
    rate just after is taken; the triangle's rate at a reversal is the one after it).
    theta_E = +45 deg where gamma > 0, -45 deg where gamma < 0 (where gamma = 0, as theta_D).
    Both alternate between +45 and -45 deg, as the generic :meth:`Flow.theta_D` (np.unwrap
    leaves a jump of exactly 90 deg as it is) gives too.
    """

    gamma_dot: float
    gamma_amplitude: float
    shape: str = "triangle"
    name = "cyclic-simple-shear"
    equations = "V1 = gamma_dot(t) X2, V2 = 0, |gamma| <= gamma_amplitude"

    @property
    def code(self):
        return 3 if self.shape == "triangle" else 4

    def params(self):
        return float(self.gamma_dot), float(self.gamma_amplitude)

    def cache_key(self):
        return np.asarray((self.code, *self.params()), dtype=float).tobytes()

    def _phase(self, t):
        """gamma_dot t / gamma_a [-], as the compiled kernel computes it."""
        return np.asarray(t, dtype=float) * (self.gamma_dot / self.gamma_amplitude)

    def shear_rate(self, t):
        """d gamma/dt [1/s] at ``t`` (the triangle's at a reversal: the rate after it)."""
        s = self._phase(t)
        if self.shape == "sine":
            return self.gamma_dot * np.cos(s)
        return self.gamma_dot * np.where(self._segment(t) % 2 == 0, 1.0, -1.0)

    def _segment(self, t):
        """The triangle's reversals passed by ``t``: k with t_k <= t < t_(k+1), t_0 = 0 and
        t_k = (2k - 1) gamma_a/gamma_dot, compared exactly with :meth:`reversal_times`."""
        t = np.asarray(t, dtype=float)
        unit = self.gamma_amplitude / self.gamma_dot
        k = np.maximum(np.floor((self._phase(t) + 1.0) / 2.0), 0.0)
        k = np.where(t >= (2.0 * k + 1.0) * unit, k + 1.0, k)  # round-off of the phase
        k = np.where((k > 0) & (t < (2.0 * k - 1.0) * unit), k - 1.0, k)
        return k

    def shear(self, t):
        """The shear strain gamma [-] at ``t``."""
        s = self._phase(t)
        if self.shape == "sine":
            return self.gamma_amplitude * np.sin(s)
        m = s - 4.0 * np.floor(s / 4.0)
        return self.gamma_amplitude * np.where(m < 1.0, m, np.where(m < 3.0, 2.0 - m, m - 4.0))

    def _rate_sign(self, t):
        g = self.shear_rate(t)
        if self.shape == "sine":  # at a zero of cos, the sign just after: that of -sin
            g = np.where(g == 0.0, -np.sin(self._phase(t)), g)
        return np.where(g < 0.0, -1.0, 1.0)

    def rates(self, t):
        half = 0.5 * self.shear_rate(t)
        zero = np.zeros_like(half)
        return zero, zero, half, half

    def strain(self, t):
        half = 0.5 * self.shear(t)
        zero = np.zeros_like(half)
        return zero, zero, half

    def theta_D(self, t):
        return np.pi / 4 * self._rate_sign(t)

    def theta_E(self, t):
        g = self.shear(t)
        sign = np.where(g > 0.0, 1.0, np.where(g < 0.0, -1.0, self._rate_sign(t)))
        return np.pi / 4 * sign

    def reversal_times(self, t_end):
        """The times in (0, t_end) [s] where the shear rate reverses: (2k + 1) gamma_a /
        gamma_dot for the triangle, (k + 1/2) pi gamma_a / gamma_dot for the sine."""
        unit = self.gamma_amplitude / self.gamma_dot
        step = 2.0 if self.shape == "triangle" else math.pi
        first = 1.0 if self.shape == "triangle" else 0.5 * math.pi
        n = int(max(0.0, math.floor((t_end / unit - first) / step)) + 2)
        tr = (first + step * np.arange(n)) * unit
        return tr[(tr > 0.0) & (tr < t_end)]

    def breakpoints_until(self, t_end):
        return self.reversal_times(t_end) if self.shape == "triangle" else np.empty(0)

    def pieces(self, t_end):
        if self.shape != "triangle":
            return None  # smooth: the kernel evaluates it by code
        rev = self.reversal_times(t_end)
        seg_t = np.concatenate(([0.0], rev, [float(t_end)]))
        sign = np.where(np.arange(seg_t.size - 1) % 2 == 0, 1.0, -1.0)
        half = 0.5 * (self.gamma_dot * sign)
        ra = np.stack([np.zeros_like(half), np.zeros_like(half), half, half], axis=1)
        return seg_t, ra, ra

    def rate_scale(self):
        return abs(self.gamma_dot)

    def forcing_rate(self):
        # 2 pi / period: the rates reverse twice a period (the triangle: period 4 gamma_a/gamma_dot)
        w = self.gamma_dot / self.gamma_amplitude
        return 0.5 * math.pi * w if self.shape == "triangle" else w

    def deviator_radius_max(self):
        return abs(self.gamma_dot)  # D_alpha = 0, |D_beta| <= gamma_dot

    def solve_kwargs(self):
        return {"flow": self.name, "gamma_dot": self.gamma_dot,
                "gamma_amplitude": self.gamma_amplitude, "shape": self.shape}


# --- the table flow -----------------------------------------------------------------------
#: The header of a table of L(t): time [s] and the velocity gradient L_ij = dV_i/dX_j [1/s].
TABLE_HEADER = ("t_s", "L11_per_s", "L12_per_s", "L21_per_s", "L22_per_s")
#: Most rows of a table.
MAX_TABLE_ROWS = 10**6
#: Largest table file [bytes] (50 MB), checked before it is read.
MAX_TABLE_BYTES = 50 * 10**6
#: ``|L11 + L22|`` <= TABLE_TRACE_TOL x max|L| (over the table) at every row: the models are
#: incompressible, so the table must be isochoric to round-off.
TABLE_TRACE_TOL = 1e-9
#: Largest ``|L_ij|`` of a table [1/s], the bound of A and gamma_dot (keeps every solve finite).
TABLE_RATE_MAX = 100.0


@dataclass(frozen=True, eq=False)
class TableFlow(Flow):
    """A flow given as a table of the velocity gradient L(t), piecewise linear between rows.

    Read one with :func:`read_table` (``rpam.solve(..., flow="table", flow_file=PATH)``):
    a CSV with the header ``t_s,L11_per_s,L12_per_s,L21_per_s,L22_per_s`` (lines starting
    with '#' are comments), t strictly increasing from 0.

    Notes
    -----
    D = sym(L): D11 = L11, D22 = L22, D12 = (L12 + L21)/2; W12 = (L12 - L21)/2 (eq 3),
    linear in t between rows (held at the last row's value beyond it). E = integral of D,
    exact for the piecewise-linear D (a trapezoid per row interval, a quadratic inside).
    The integrators step exactly onto every row (the kinks); Euler evaluates the
    piecewise-linear rates at t^j = j dt.
    """

    t: np.ndarray
    L: np.ndarray  # (rows, 4): L11, L12, L21, L22 [1/s]
    path: str | None = None
    sha256: str = ""
    code = 5
    name = "table"
    equations = "L(t) from a table, piecewise linear"
    _R: np.ndarray = field(init=False, repr=False)  # D11, D22, D12, W12 at the rows
    _E: np.ndarray = field(init=False, repr=False)  # E11, E22, E12 at the rows

    def __post_init__(self):
        t = np.array(self.t, dtype=float)
        L = np.array(self.L, dtype=float).reshape(-1, 4)
        L11, L12, L21, L22 = L.T
        R = np.stack([L11, L22, 0.5 * (L12 + L21), 0.5 * (L12 - L21)], axis=1)
        dt = np.diff(t)[:, None]
        inc = 0.5 * (R[:-1, :3] + R[1:, :3]) * dt  # the trapezoid is exact for linear D
        E = np.vstack([np.zeros((1, 3)), np.cumsum(inc, axis=0)])
        for name, arr in (("t", t), ("L", L), ("_R", R), ("_E", E)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __repr__(self):
        return f"TableFlow(path={self.path!r}, rows={self.t.size}, sha256={self.sha256[:12]!r}...)"

    def params(self):
        return 0.0, 0.0  # the kernels receive the table itself (pieces)

    def cache_key(self):
        return ("sha256:" + self.sha256).encode() if self.sha256 else None

    def _locate(self, t):
        t = np.asarray(t, dtype=float)
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 2)
        return t, k

    def rates(self, t):
        t = np.asarray(t, dtype=float)
        return tuple(np.interp(t, self.t, self._R[:, c]) for c in range(4))

    def strain(self, t):
        t, k = self._locate(t)
        t0, t1 = self.t[k], self.t[k + 1]
        tau = np.clip(t, self.t[0], self.t[-1]) - t0
        out = []
        for c in range(3):
            Da, Db = self._R[k, c], self._R[k + 1, c]
            E = self._E[k, c] + Da * tau + (Db - Da) * tau * tau / (2.0 * (t1 - t0))
            # beyond the table the rates are held at the end rows' values
            E = E + np.where(t > self.t[-1], self._R[-1, c] * (t - self.t[-1]), 0.0)
            E = E + np.where(t < self.t[0], self._R[0, c] * (t - self.t[0]), 0.0)
            out.append(E)
        return tuple(out)

    def breakpoints_until(self, t_end):
        return np.array(self.t[(self.t > 0.0) & (self.t < t_end)])

    def pieces(self, t_end):
        n = int(np.searchsorted(self.t, t_end, side="left"))  # first row at or after t_end
        n = min(max(n, 1), self.t.size - 1)
        return np.array(self.t[: n + 1]), np.array(self._R[:n]), np.array(self._R[1 : n + 1])

    def rate_scale(self):
        return float(np.max(np.abs(self.L)))

    def _direction(self):
        return np.unwrap(np.arctan2(2.0 * self._R[:, 2], self._R[:, 0] - self._R[:, 1]))

    def forcing_rate(self):
        # the mean rate at which 2 theta_D turns over the table (a reversal counts pi)
        span = float(self.t[-1] - self.t[0])
        return float(np.sum(np.abs(np.diff(self._direction())))) / span

    def deviator_radius_max(self):
        # each component is linear between rows, so the radius is largest at a row
        return float(np.max(np.hypot(self._R[:, 0] - self._R[:, 1], 2.0 * self._R[:, 2])))

    def solve_kwargs(self):
        if self.path is None:
            raise ParameterError("flow", "TableFlow without a file", "a table read by read_table(path)")
        return {"flow": self.name, "flow_file": self.path}

    @property
    def isochoric(self) -> bool:
        """True when ``|L11 + L22| <= TABLE_TRACE_TOL x max|L|`` at every row (the check of
        :func:`read_table` with ``isochoric=True``)."""
        scale = float(np.max(np.abs(self.L)))
        return bool(np.all(np.abs(self.L[:, 0] + self.L[:, 3]) <= TABLE_TRACE_TOL * scale))

    def check_t_end(self, t_end):
        if not t_end <= self.t[-1]:
            raise ParameterError("t_end", t_end, f"t_end <= {float(self.t[-1])!r} s, the last time of "
                                 f"flow_file {self.path!r}")


def _table_error(path, allowed, detail=""):
    return ParameterError("flow_file", path, allowed, detail)


def _short(text, n=40):
    return repr(text if len(text) <= n else text[:n] + "...")


#: Tables kept parsed by :func:`read_table`, keyed by name, SHA-256 and the isochoric check
#: (a view solves every model with the same file: it is read each time, parsed once).
TABLES_KEPT = 4
_tables = Kept(TABLES_KEPT)


def read_table(path, *, isochoric=True) -> TableFlow:
    """Read and check a table of L(t) (see :class:`TableFlow`); ParameterError naming the
    file and the first failing row otherwise.

    The checks, in order: a path without control characters; an existing regular file
    (not a directory) of at most :data:`MAX_TABLE_BYTES`, checked before it is read;
    text (UTF-8, no NUL byte); the header :data:`TABLE_HEADER`; five numbers per row,
    finite, ``|L_ij|`` <= :data:`TABLE_RATE_MAX`; t_s starting at 0 and strictly increasing;
    at least 2 and at most :data:`MAX_TABLE_ROWS` rows; and, with ``isochoric``,
    ``|L11 + L22|`` <= :data:`TABLE_TRACE_TOL` x max|L| at every row.
    """
    if isinstance(path, bytes) or not isinstance(path, (str, os.PathLike)):
        raise ParameterError("flow_file", path, "a file name (str or path)")
    p = os.fspath(path)
    if not isinstance(p, str) or not p:
        raise ParameterError("flow_file", path, "a file name (str or path)")
    if any(ord(ch) < 32 or ord(ch) == 127 for ch in p):
        raise _table_error(p, "a file name without control characters")
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise _table_error(p, "an existing file", "no such file") from None
    except OSError as exc:
        raise _table_error(p, "a readable file", exc.strerror or str(exc)) from None
    if stat.S_ISDIR(st.st_mode):
        raise _table_error(p, "a file, not a directory")
    if not stat.S_ISREG(st.st_mode):
        raise _table_error(p, "a regular file", "a device, pipe or socket")
    too_big = f"a file of at most {MAX_TABLE_BYTES / 1e6:g} MB ({MAX_TABLE_BYTES} bytes)"
    if st.st_size > MAX_TABLE_BYTES:
        raise _table_error(p, too_big, f"it has {st.st_size} bytes")
    try:
        with open(p, "rb") as fh:
            data = fh.read(MAX_TABLE_BYTES + 1)
    except OSError as exc:
        raise _table_error(p, "a readable file", exc.strerror or str(exc)) from None
    if len(data) > MAX_TABLE_BYTES:
        raise _table_error(p, too_big, "it grew while being read")
    nul = data.find(b"\0")
    if nul >= 0:
        line = data.count(b"\n", 0, nul) + 1
        raise _table_error(p, "a text file, not binary", f"line {line} holds a NUL byte")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise _table_error(p, "a text file (UTF-8), not binary",
                           f"line {line}: byte {exc.start} is not UTF-8") from None
    sha = hashlib.sha256(data).hexdigest()
    key = (p, sha, bool(isochoric))
    hit = _tables.get(key)
    if hit is not None:  # the same bytes under the same name: parsed and checked before
        return hit
    header = ",".join(TABLE_HEADER)
    rows: list[str] = []
    lines: list[int] = []
    seen_header = False
    n_fields = len(TABLE_HEADER)
    for lineno, raw in enumerate(text.split("\n"), 1):
        s = raw.strip()
        if not s or s[0] == "#":
            continue
        if not seen_header:
            if tuple(f.strip() for f in s.split(",")) != TABLE_HEADER:
                raise _table_error(p, f"the header {header}", f"line {lineno} reads {_short(s)}")
            seen_header = True
            continue
        if len(rows) >= MAX_TABLE_ROWS:
            raise _table_error(p, f"at most {MAX_TABLE_ROWS} rows",
                               f"row {len(rows) + 1} (line {lineno}) is one more")
        if s.count(",") != n_fields - 1:
            raise _table_error(p, f"{n_fields} comma-separated numbers per row",
                               f"row {len(rows) + 1} (line {lineno}) has {s.count(',') + 1} fields")
        rows.append(s)
        lines.append(lineno)
    if not seen_header:
        raise _table_error(p, f"a CSV table with the header {header}", "it has no header line")
    try:  # numpy's parser (fast); on a bad number, find the first one row by row
        arr = (np.loadtxt(rows, delimiter=",", dtype=float, ndmin=2, comments=None) if rows
               else np.empty((0, n_fields)))
    except ValueError:
        arr = np.empty((len(rows), n_fields))
        for k, s in enumerate(rows):
            for c, tok in enumerate(s.split(",")):
                tok = tok.strip()
                try:
                    if not tok or "_" in tok:
                        raise ValueError
                    arr[k, c] = float(tok)
                except ValueError:
                    raise _table_error(p, "numbers in every row", f"row {k + 1} (line {lines[k]}): "
                                       f"{_short(tok)} is not a number") from None
    lines_a = np.array(lines)

    def first(bad, allowed, what):
        k = int(np.argmax(bad))
        raise _table_error(p, allowed, f"row {k + 1} (line {lines_a[k]}): {what(k)}")

    finite = np.isfinite(arr)
    if not finite.all():
        bad = ~finite.all(axis=1)
        first(bad, "finite numbers", lambda k: ", ".join(
            f"{TABLE_HEADER[c]} = {float(arr[k, c])!r}" for c in range(5) if not finite[k, c]))
    big = np.abs(arr[:, 1:]) > TABLE_RATE_MAX
    if big.any():
        first(big.any(axis=1), f"|L_ij| <= {TABLE_RATE_MAX:g} [1/s]", lambda k: ", ".join(
            f"{TABLE_HEADER[c + 1]} = {float(arr[k, c + 1])!r}" for c in range(4) if big[k, c]))
    t = arr[:, 0]
    if t.size and t[0] != 0.0:
        first(np.ones(1, bool), "t_s starting at 0 [s]", lambda k: f"t_s = {float(t[0])!r}")
    if t.size > 1 and not np.all(np.diff(t) > 0.0):
        bad = np.concatenate(([False], ~(np.diff(t) > 0.0)))
        first(bad, "t_s strictly increasing [s]", lambda k: f"t_s = {float(t[k])!r} after {float(t[k - 1])!r}")
    if t.size < 2:
        raise _table_error(p, "at least 2 rows", f"it has {t.size}")
    L = arr[:, 1:]  # L11, L12, L21, L22
    if isochoric:
        scale = float(np.max(np.abs(L)))
        trace = np.abs(L[:, 0] + L[:, 3])
        bad = trace > TABLE_TRACE_TOL * scale
        if bad.any():
            first(bad, f"|L11 + L22| <= {TABLE_TRACE_TOL:g} x max|L| (isochoric: the models are "
                  f"incompressible)", lambda k: f"L11 + L22 = {float(L[k, 0] + L[k, 3])!r}, max|L| = {scale!r}")
    return _tables.put(key, TableFlow(t=t, L=L, path=p, sha256=sha))


# --- any object with rates(t): the Python flow protocol -------------------------------------
class PythonFlow(Flow):
    """A user's flow object (any object with ``rates(t)``, see :class:`Flow`), checked and
    wrapped for rpam's non-compiled integrators (``rpam._solving.integrate``)."""

    compiled = False
    __eq__ = object.__eq__
    __hash__ = object.__hash__
    #: Times at which the rates are sampled to check them and estimate the work bounds.
    N_CHECK = 4097

    def __init__(self, obj, *, isochoric=True):
        rates = getattr(obj, "rates", None)
        if not callable(rates):
            raise ParameterError("flow", obj, "a flow name, or an object with rates(t)")
        object.__setattr__(self, "obj", obj)
        object.__setattr__(self, "name", f"python:{type(obj).__name__}")
        object.__setattr__(self, "isochoric", isochoric)
        object.__setattr__(self, "_estimates", None)
        object.__setattr__(self, "_breakpoints", self._read_breakpoints())

    def __repr__(self):
        return f"PythonFlow({self.obj!r})"

    def _bad(self, allowed, detail=""):
        return ParameterError("flow", self.obj, allowed, detail)

    def _read_breakpoints(self):
        bp = getattr(self.obj, "breakpoints", None)
        if bp is None:
            return np.empty(0)
        if callable(bp):
            bp = bp()
        try:
            arr = np.asarray(bp, dtype=float).ravel()
        except (TypeError, ValueError):
            raise self._bad("breakpoints: a sequence of times [s]") from None
        if not np.all(np.isfinite(arr)):
            raise self._bad("breakpoints: finite times [s]")
        return np.unique(arr)

    def params(self):
        return 0.0, 0.0

    def cache_key(self):
        return None  # a user's object may change: its samples are not kept

    def _arrays(self, out, n, shape, what):
        try:
            parts = tuple(out)
        except TypeError:
            parts = ()
        if len(parts) != n:
            raise self._bad(f"{what} returning {n} arrays of t's shape")
        try:
            return tuple(np.array(np.broadcast_to(np.asarray(x, dtype=float), shape)) for x in parts)
        except (TypeError, ValueError):
            raise self._bad(f"{what} returning {n} arrays of t's shape") from None

    def rates(self, t):
        t = np.asarray(t, dtype=float)
        return self._arrays(self.obj.rates(t), 4, t.shape, "rates(t)")

    def rate_at(self, t):
        """D11, D22, D12, W12 at one time as floats (the integrators' inner loop)."""
        D11, D22, D12, W12 = self.obj.rates(np.float64(t))
        return float(D11), float(D22), float(D12), float(W12)

    def strain(self, t):
        t = np.asarray(t, dtype=float)
        own = getattr(self.obj, "strain", None)
        if callable(own):
            return self._arrays(own(t), 3, t.shape, "strain(t)")
        from .integrate import integrate_strain

        return integrate_strain(self, t)

    def breakpoints_until(self, t_end):
        b = self._breakpoints
        return np.array(b[(b > 0.0) & (b < t_end)])

    def check_t_end(self, t_end):
        """Sample the rates over [0, t_end]: finite, of t's shape, isochoric; and estimate
        the work bounds from these samples."""
        t = np.union1d(np.linspace(0.0, t_end, self.N_CHECK), self.breakpoints_until(t_end))
        D11, D22, D12, W12 = self.rates(t)
        R = np.stack([D11, D22, D12, W12])
        if not np.all(np.isfinite(R)):
            k = int(np.argmax(~np.all(np.isfinite(R), axis=0)))
            raise self._bad("rates(t) finite at every time", f"not at t = {float(t[k])!r} s")
        scale = float(np.max(np.abs(R)))
        if not scale <= TABLE_RATE_MAX:
            k = int(np.argmax(np.max(np.abs(R), axis=0)))
            raise self._bad(f"rates |D_ij|, |W12| <= {TABLE_RATE_MAX:g} [1/s]",
                            f"{scale!r} at t = {float(t[k])!r} s")
        if self.isochoric:
            tr = np.abs(D11 + D22)
            bad = tr > TABLE_TRACE_TOL * scale
            if bad.any():
                k = int(np.argmax(bad))
                raise self._bad(f"|D11 + D22| <= {TABLE_TRACE_TOL:g} x max|D| (isochoric: the "
                                "models are incompressible)", f"D11 + D22 = {float(D11[k] + D22[k])!r} at t = {float(t[k])!r} s")
        direction = np.unwrap(np.arctan2(2.0 * D12, D11 - D22))
        object.__setattr__(self, "_estimates", (
            scale,
            float(np.sum(np.abs(np.diff(direction)))) / t_end,
            float(np.max(np.hypot(D11 - D22, 2.0 * D12))),
        ))
        return None

    def _estimate(self, k):
        if self._estimates is None:
            raise RuntimeError("PythonFlow.check_t_end(t_end) estimates the work bounds first")
        return self._estimates[k]

    def rate_scale(self):
        return self._estimate(0)

    def forcing_rate(self):
        return self._estimate(1)

    def deviator_radius_max(self):
        return self._estimate(2)

    def solve_kwargs(self):
        return {"flow": self.obj}


# --- the registry ---------------------------------------------------------------------------
#: Flow name -> its class: the names ``rpam.solve(..., flow=NAME)`` and ``rpam solve --flow`` take.
FLOWS = {
    "rpam": RPAMFlow,
    "simple-shear": SimpleShearFlow,
    "pure-shear": PureShearFlow,
    "cyclic-simple-shear": CyclicSimpleShearFlow,
    "table": TableFlow,
}

#: The keyword arguments of :func:`rpam.solve` each flow uses.
FLOW_PARAMETERS = {
    "rpam": ("A", "omega"),
    "simple-shear": ("gamma_dot",),
    "pure-shear": ("rate", "angle"),
    "cyclic-simple-shear": ("gamma_dot", "gamma_amplitude", "shape"),
    "table": ("flow_file",),
}
#: Every flow keyword of :func:`rpam.solve`, in the order of Result.params.
_FLOW_KEYWORDS = ("A", "omega", "gamma_dot", "rate", "angle", "gamma_amplitude", "shape", "flow_file")


def make_flow(name: str, *, A=None, omega=None, gamma_dot=None, rate=None, angle=None,
              gamma_amplitude=None, shape=None, flow_file=None) -> Flow:
    """Build a flow by its registry name from already validated parameters."""
    if name == "rpam":
        return RPAMFlow(A=float(A), omega=float(omega))
    if name == "simple-shear":
        return SimpleShearFlow(gamma_dot=float(gamma_dot))
    if name == "pure-shear":
        return PureShearFlow(rate=float(rate), angle=float(angle))
    if name == "cyclic-simple-shear":
        return CyclicSimpleShearFlow(gamma_dot=float(gamma_dot), gamma_amplitude=float(gamma_amplitude),
                                     shape=shape or "triangle")
    if name == "table":
        return read_table(flow_file)
    raise KeyError(name)


def flow_of_params(name, params) -> Flow:
    """The flow of a :class:`rpam.Result` (its ``flow`` and ``params``). A table is read
    again and must still have the SHA-256 the result recorded."""
    if name not in FLOWS:
        raise ParameterError("flow", name, "a flow of rpam (" + ", ".join(FLOWS) + "): a Python "
                             "flow object is not kept in a result")
    fl = make_flow(name, **{k: params.get(k) for k in FLOW_PARAMETERS[name]})
    want = params.get("flow_file_sha256")
    if name == "table" and want and fl.sha256 != want:
        raise ParameterError("flow_file", fl.path, f"the file the result was solved with (SHA-256 {want})",
                             f"its SHA-256 is now {fl.sha256}")
    return fl


def dilatant_chi(chi) -> bool:
    """True when ``chi`` is a number > 0 (a dilatant model: its flow may have a trace);
    anything else is refused or means an incompressible model."""
    import numbers

    return isinstance(chi, numbers.Real) and not isinstance(chi, bool) and chi > 0


def _users(key):
    return " or ".join(f"flow={n!r}" for n, keys in FLOW_PARAMETERS.items() if key in keys)


def build_flow(flow, *, defaults, isochoric=True, **given):
    """Validate a flow and its parameters as :func:`rpam.solve` receives them.

    ``flow`` is a registry name, one of rpam's flow objects (rebuilt from its parameters,
    so that it is validated and solved as by name), or any object with ``rates(t)``
    (:class:`PythonFlow`). ``given`` holds the flow keywords (None where not given);
    ``defaults`` the defaults of A and omega. Returns (flow, name, params): params has
    every key of _FLOW_KEYWORDS and ``flow_file_sha256``, None where the flow does not use it.
    """
    unknown = set(given) - set(_FLOW_KEYWORDS)
    if unknown:  # pragma: no cover - a programming error of the caller
        raise TypeError(f"unknown flow keywords {sorted(unknown)}")
    given = {k: given.get(k) for k in _FLOW_KEYWORDS}
    if not isinstance(flow, str):
        passed = [k for k, v in given.items() if v is not None]
        if passed:
            raise ParameterError(passed[0], given[passed[0]],
                                 "only with a flow name: a flow object has its own parameters")
        if isinstance(flow, TableFlow) and flow.path is not None and flow.sha256:
            # a table read_table made (immutable): solved as it is, not read again; one that
            # must be isochoric and is not is read again, so that the message names its row
            if isochoric and not flow.isochoric:
                flow = read_table(flow.path, isochoric=True)
            p = {**given, "flow_file": flow.path, "flow_file_sha256": flow.sha256}
            return flow, flow.name, p
        if isinstance(flow, Flow) and flow.compiled:
            kw = flow.solve_kwargs()
            return build_flow(kw.pop("flow"), defaults=defaults, isochoric=isochoric, **kw)
        if isinstance(flow, PythonFlow):
            flow = flow.obj
        fl = PythonFlow(flow, isochoric=isochoric)
        return fl, fl.name, {**given, "flow_file_sha256": None}
    name = V.choice("flow", flow, tuple(FLOWS))
    for k, v in given.items():
        if v is not None and k not in FLOW_PARAMETERS[name]:
            raise ParameterError(k, v, "only with " + _users(k))

    def required(key, limit=None):
        v = given[key]
        if v is None:
            raise ParameterError(key, None, f"required with flow={name!r}: " + V.describe(limit or key))
        return V.in_range(key, v, limit)

    p = dict.fromkeys(_FLOW_KEYWORDS)
    p["flow_file_sha256"] = None
    if name == "rpam":
        p["A"] = defaults["A"] if given["A"] is None else V.in_range("A", given["A"])
        p["omega"] = defaults["omega"] if given["omega"] is None else V.in_range("omega", given["omega"])
    elif name == "simple-shear":
        p["gamma_dot"] = required("gamma_dot")
    elif name == "pure-shear":
        p["rate"] = required("rate")
        p["angle"] = 0.0 if given["angle"] is None else V.in_range("angle", given["angle"])
    elif name == "cyclic-simple-shear":
        p["gamma_dot"] = required("gamma_dot", "gamma_dot_cyclic")
        p["gamma_amplitude"] = required("gamma_amplitude")
        p["shape"] = "triangle" if given["shape"] is None else V.choice("shape", given["shape"], SHAPES)
    else:  # table
        if given["flow_file"] is None:
            raise ParameterError("flow_file", None, "required with flow='table': a CSV file with the "
                                 "header " + ",".join(TABLE_HEADER))
        fl = read_table(given["flow_file"], isochoric=isochoric)
        p["flow_file"], p["flow_file_sha256"] = fl.path, fl.sha256
        return fl, name, p
    return make_flow(name, **{k: p[k] for k in FLOW_PARAMETERS[name]}), name, p
